"""Where the RRT samples: the scenario bounds, or a region derived from start, goal and obstacles.

Free-space samples (paper Algorithm 3) are drawn uniformly from a box, headings uniformly from
[-pi, pi). With bounds, the box is the bounds box in the scenario's frame, mapped into the
planning frame (the goal frame, :mod:`parkplan.frames`) sample by sample, so the planner draws
exactly the samples it would draw in the scenario's frame. A scenario whose bounds were rotated
away (:func:`parkplan.frames.move` turns them into walls) keeps the box in ``meta["bounds_box"]``
(four corners, counter-clockwise), and samples are drawn in that box's own frame (corner 0, x
along the side from corner 0 to corner 1): a moved copy of a bounded scenario draws the moved
samples, and so plans the moved path. In both cases the start and goal footprints must lie inside
the box.

Without bounds the box is derived in the goal frame (axes along and across the parked car):

1. the box around the start and goal positions, grown on every side by
   ``pad_lengths * L + pad_fraction * d`` (``L`` the car length, ``d`` the start-goal distance):
   room to manoeuvre at both ends, and for detours that grow with the route;
2. clipped to the convex hull of the obstacles, start and goal, grown by ``clip_lengths * L``:
   beyond the outermost obstacle there is nothing to drive around. The box is clipped to the
   hull's bounding box, and samples falling outside the hull itself are drawn again (up to
   ``hull_redraws`` rounds; the few left are kept, they are only samples).

So the planner never samples the whole plane, and the region moves with the problem (a moved,
rotated or mirrored copy of a scenario gets the moved, rotated or mirrored region).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from parkplan.frames import poses_from, poses_to
from parkplan.scenario import Scenario, ScenarioError
from parkplan.vehicle import Vehicle


@dataclass(frozen=True)
class RegionSettings:
    """Size of the derived sampling region (module docstring); lengths in car lengths."""

    pad_lengths: float = 1.5
    pad_fraction: float = 0.25
    clip_lengths: float = 1.0
    hull_redraws: int = 8

    def __post_init__(self) -> None:
        for name in ("pad_lengths", "pad_fraction", "clip_lengths", "hull_redraws"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"region.{name}: must be non-negative, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class SamplingRegion:
    """A box ``lo .. hi`` (x, y) in some frame, and how to map its samples into the planning frame.

    ``origin`` is the planning frame's pose in the box's frame (None: the box is in the planning
    frame already). ``hull`` (vertices, counter-clockwise, in the planning frame) further limits
    the samples of a derived region.
    """

    lo: np.ndarray
    hi: np.ndarray
    origin: np.ndarray | None = None
    is_bounds: bool = False  # the box bounds the car (not only the samples)
    hull: np.ndarray | None = None
    redraws: int = 0

    def draw(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """Samples ``shape + (3,)`` in the planning frame: one ``rng.random`` call for the box, and
        more only to redraw samples outside the hull."""
        out = self._box(rng.random((*shape, 3)))
        if self.hull is None:
            return out
        flat = out.reshape(-1, 3)
        hull = shapely.Polygon(self.hull)
        outside = ~shapely.contains_xy(hull, flat[:, 0], flat[:, 1])
        for _ in range(self.redraws):
            if not outside.any():
                break
            again = self._box(rng.random((int(outside.sum()), 3)))
            flat[outside] = again
            outside[outside] = ~shapely.contains_xy(hull, again[:, 0], again[:, 1])
        return np.ascontiguousarray(out)

    def _box(self, u: np.ndarray) -> np.ndarray:
        """Box samples from uniform numbers ``u`` (..., 3) in [0, 1), mapped to the planning frame."""
        lo = np.array([self.lo[0], self.lo[1], -math.pi])
        hi = np.array([self.hi[0], self.hi[1], math.pi])
        box = lo + (hi - lo) * u
        if self.origin is None:
            return box
        return np.ascontiguousarray(poses_to(self.origin, box.reshape(-1, 3)).reshape(u.shape))

    def holds(self, vehicle: Vehicle, pose: np.ndarray) -> bool:
        """Does the body at ``pose`` (planning frame) lie inside the box (touching allowed)?"""
        if self.origin is not None:
            pose = poses_from(self.origin, pose)[0]
        corners = vehicle.footprint(pose)
        tol = 1e-9 + 8.0 * float(np.spacing(np.abs(corners).max()))  # rounding of far coordinates
        return bool(np.all(corners >= self.lo - tol) and np.all(corners <= self.hi + tol))

    @property
    def area(self) -> float:
        """Area of the region [m^2] (the box, or its part inside the hull)."""
        box = float(np.prod(self.hi - self.lo))
        if self.hull is None:
            return box
        return float(shapely.Polygon(self.hull).intersection(shapely.box(*self.lo, *self.hi)).area)


def sampling_region(
    world: Scenario, local: Scenario, settings: RegionSettings | None = None
) -> SamplingRegion:
    """The sampling region of ``local`` (``world`` expressed in the goal frame), see module docstring."""
    if world.bounds is not None:
        xmin, xmax, ymin, ymax = world.bounds
        return SamplingRegion(np.array([xmin, ymin]), np.array([xmax, ymax]), world.goal.copy(), True)
    if world.meta.get("bounds_box") is not None:
        return _box_region(world)
    s = settings or RegionSettings()
    length = local.vehicle.length
    ends = np.vstack((local.start[:2], local.goal[:2]))
    pad = s.pad_lengths * length + s.pad_fraction * float(np.hypot(*(ends[0] - ends[1])))
    lo, hi = ends.min(axis=0) - pad, ends.max(axis=0) + pad
    hull = None
    if local.obstacles:
        pts = np.vstack((ends, *local.obstacles))
        grown = shapely.MultiPoint(pts).convex_hull.buffer(s.clip_lengths * length, quad_segs=4)
        hull = np.asarray(shapely.get_coordinates(shapely.normalize(grown).exterior))[:-1]
        lo = np.maximum(lo, hull.min(axis=0))
        hi = np.minimum(hi, hull.max(axis=0))
    return SamplingRegion(lo, hi, hull=hull, redraws=s.hull_redraws)


def _box_region(world: Scenario) -> SamplingRegion:
    """The region of a rotated bounds box ``meta["bounds_box"]`` (module docstring)."""
    try:
        box = np.asarray(world.meta["bounds_box"], dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError("bounds_box: must be four [x, y] corners") from None
    if box.shape != (4, 2) or not np.all(np.isfinite(box)):
        raise ScenarioError(f"bounds_box: must be four [x, y] corners, got shape {box.shape}")
    rel = box - box[0]
    a, b = rel[1], rel[3]
    size = np.array([np.hypot(*a), np.hypot(*b)])
    scale = float(max(size.max(), 1e-300))
    tol = 1e-9 * scale + 8.0 * float(np.spacing(np.abs(box).max()))  # far corners carry rounding
    is_rect = np.allclose(rel[2], a + b, rtol=0.0, atol=tol) and abs(float(a @ b)) <= tol * scale
    if not (size.min() > 0 and is_rect and a[0] * b[1] - a[1] * b[0] > 0):
        raise ScenarioError("bounds_box: must be a rectangle with counter-clockwise corners")
    frame = np.array([box[0, 0], box[0, 1], math.atan2(a[1], a[0])])
    return SamplingRegion(np.zeros(2), size, poses_to(frame, world.goal)[0], True)


def box_around(scenario: Scenario, pad: float) -> tuple[float, float, float, float]:
    """The scenario bounds, or the box around start, parked poses and obstacles grown by ``pad``.

    The simple region of the baselines (Hybrid A*, OMPL); the model-based planner uses
    :func:`sampling_region`.
    """
    if scenario.bounds is not None:
        return scenario.bounds
    pts = np.vstack([scenario.start[:2], scenario.parked_poses()[:, :2], *scenario.obstacles])
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])
