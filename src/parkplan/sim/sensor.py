"""A 2-D range sensor: rays from the car's centre cast against every obstacle edge.

What it models: a planar scanner (a lidar slice or a ring of ultrasonic/radar beams, idealised) at
the body centre, ``rays`` beams spread evenly over ``fov_rad`` about the heading, each returning the
distance to the first obstacle edge it meets within ``range_m``, with Gaussian noise of
``noise_sd`` on that distance. Rays that meet nothing report ``range_m`` and ``hit = False``.

How: every ray against every edge at once (numpy), solving ``o + t d = p + u (q - p)`` for the
ray parameter ``t >= 0`` and the edge parameter ``0 <= u <= 1``; the smallest ``t`` per ray wins.
Edges whose bounding box lies beyond ``range_m`` of the sensor are dropped first, and the rays are
taken in chunks so that the ray x edge arrays stay below ``chunk`` entries.

Where it departs from a real sensor: beams are infinitely thin and mounted at one point at the
height of every obstacle (no beam width, no ground or overhang returns, no blind zone near the
car); the car's own body never blocks a ray; returns never drop out, never come from beyond the
first surface and carry no angular noise; the noise is drawn only for hits, from the generator
passed in (never a global seed). Moving obstacles enter as polygons at the time of the scan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from parkplan.checks import in_range, integer, non_negative, positive, setting, validate
from parkplan.geometry.vehicle import Vehicle


@dataclass(frozen=True)
class SensorSettings:
    """The sensor: reach [m], field of view [rad, centred on the heading], beams, range noise [m].

    ``chunk`` bounds the ray x edge arrays built at once (memory, not results).
    """

    range_m: float = setting(12.0, positive)
    fov_rad: float = setting(2.0 * math.pi, in_range(0.0, 2.0 * math.pi, open_low=True))
    rays: int = setting(360, integer(1))
    noise_sd: float = setting(0.02, non_negative)
    chunk: int = setting(2_000_000, integer(1))

    def __post_init__(self) -> None:
        validate(self, "sensor.")

    def offsets(self) -> np.ndarray:
        """Ray angles relative to the heading (rays,): a full turn without repeating its end,
        otherwise from -fov/2 to +fov/2 inclusive (one ray: straight ahead)."""
        if self.rays == 1:
            return np.zeros(1)
        if self.fov_rad >= 2.0 * math.pi:
            return -math.pi + 2.0 * math.pi * np.arange(self.rays) / self.rays
        return np.linspace(-0.5 * self.fov_rad, 0.5 * self.fov_rad, self.rays)


@dataclass(frozen=True)
class Scan:
    """One scan: from ``origin`` (2,), rays at world ``angles`` (n,) reaching ``ranges`` (n,) [m];
    ``hit`` (n,) is False where the ray met nothing within ``range_m`` (its range is ``range_m``)."""

    pose: np.ndarray
    origin: np.ndarray
    angles: np.ndarray
    ranges: np.ndarray
    hit: np.ndarray
    range_m: float

    @property
    def directions(self) -> np.ndarray:
        """Unit vectors of the rays (n, 2)."""
        return np.column_stack((np.cos(self.angles), np.sin(self.angles)))

    def points(self) -> np.ndarray:
        """The hit points (k, 2), k = ``hit.sum()``."""
        return self.origin + self.ranges[self.hit, None] * self.directions[self.hit]


class RangeSensor:
    """A :class:`SensorSettings` sensor at the body centre of ``vehicle`` in a world of polygons.

    Parameters
    ----------
    obstacles : sequence of (k, 2) arrays
        The static polygons (a scenario's obstacles).
    settings : SensorSettings, optional
    vehicle : Vehicle, optional
        Places the sensor ``vehicle.center_offset`` ahead of the rear axle; ``mount`` overrides.
    mount : float, optional
        Distance of the sensor ahead of the rear axle [m].

    Examples
    --------
    >>> import numpy as np
    >>> wall = np.array([[5.0, -10.0], [6.0, -10.0], [6.0, 10.0], [5.0, 10.0]])
    >>> sensor = RangeSensor([wall], SensorSettings(rays=4, noise_sd=0.0), mount=0.0)
    >>> scan = sensor.scan(np.zeros(3), np.random.default_rng(0))
    >>> scan.ranges.tolist(), scan.hit.tolist()  # rays at -180, -90, 0, 90 deg
    ([12.0, 12.0, 5.0, 12.0], [False, False, True, False])
    """

    def __init__(self, obstacles: Sequence[np.ndarray], settings: SensorSettings | None = None,
                 vehicle: Vehicle | None = None, mount: float | None = None) -> None:  # fmt: skip
        self.settings = settings or SensorSettings()
        self.mount = float(mount) if mount is not None else (vehicle or Vehicle()).center_offset
        self.edges = edges_of(obstacles)

    def origin(self, pose: np.ndarray) -> np.ndarray:
        """The sensor's position (2,) for the rear-axle ``pose``."""
        x, y, yaw = (float(c) for c in pose)
        return np.array([x + self.mount * math.cos(yaw), y + self.mount * math.sin(yaw)])

    def scan(self, pose: np.ndarray, rng: np.random.Generator,
             moving: Sequence[np.ndarray] = ()) -> Scan:  # fmt: skip
        """Scan from the rear-axle ``pose``; ``moving`` are more polygons, where they are now."""
        s = self.settings
        origin = self.origin(pose)
        angles = float(pose[2]) + s.offsets()
        edges = self.edges if not len(moving) else np.vstack((self.edges, edges_of(moving)))
        ranges = cast(origin, angles, _near(edges, origin, s.range_m), s.range_m, s.chunk)
        hit = ranges < s.range_m
        if s.noise_sd > 0 and hit.any():
            noisy = ranges[hit] + rng.normal(0.0, s.noise_sd, size=int(hit.sum()))
            ranges[hit] = np.clip(noisy, 0.0, s.range_m)
        return Scan(np.asarray(pose, dtype=float).copy(), origin, angles, ranges, hit, s.range_m)


def edges_of(polygons: Sequence[np.ndarray]) -> np.ndarray:
    """Every edge of ``polygons`` as rows ``(x0, y0, x1, y1)`` (n, 4), each ring closed."""
    if not len(polygons):
        return np.zeros((0, 4))
    parts = []
    for p in polygons:
        p = np.asarray(p, dtype=float)
        parts.append(np.hstack((p, np.roll(p, -1, axis=0))))
    return np.vstack(parts)


def _near(edges: np.ndarray, origin: np.ndarray, reach: float) -> np.ndarray:
    """The edges whose bounding box comes within ``reach`` of ``origin``."""
    lo = np.minimum(edges[:, :2], edges[:, 2:])
    hi = np.maximum(edges[:, :2], edges[:, 2:])
    gap = np.maximum(np.maximum(lo - origin, origin - hi), 0.0)
    return edges[np.hypot(gap[:, 0], gap[:, 1]) <= reach]


def cast(origin: np.ndarray, angles: np.ndarray, edges: np.ndarray, reach: float,
         chunk: int = 2_000_000) -> np.ndarray:  # fmt: skip
    """Distance along each ray from ``origin`` at ``angles`` to the first of ``edges``, or
    ``reach`` where none is nearer (exact, no noise)."""
    out = np.full(len(angles), float(reach))
    if not len(edges) or not len(angles):
        return out
    p = edges[:, :2] - origin  # edge start relative to the sensor (m, 2)
    e = edges[:, 2:] - edges[:, :2]  # edge vector (m, 2)
    p_cross_e = p[:, 0] * e[:, 1] - p[:, 1] * e[:, 0]
    step = max(1, chunk // len(edges))
    for i in range(0, len(angles), step):
        a = angles[i : i + step, None]
        dx, dy = np.cos(a), np.sin(a)  # (k, 1)
        denom = dx * e[:, 1] - dy * e[:, 0]  # d x e (k, m)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = p_cross_e / denom
            u = (p[:, 0] * dy - p[:, 1] * dx) / denom
        ok = (np.abs(denom) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        out[i : i + step] = np.minimum(np.where(ok, t, np.inf).min(axis=1), reach)
    return out
