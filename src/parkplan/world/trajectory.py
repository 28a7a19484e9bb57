"""A timed trajectory: what the car does second by second, and the figures a benchmark scores.

Samples ``i = 0 .. N`` at times ``t[i]`` hold the rear-axle pose (``x``, ``y``, ``yaw``), the
signed speed ``v`` (negative in reverse), the front wheel angle ``steer`` and the controls held
from sample ``i`` to sample ``i + 1``: the acceleration ``a[i]`` and the steering rate
``steer_rate[i]`` (so ``v[i + 1] = v[i] + a[i] dt`` and ``steer[i + 1] = steer[i] + steer_rate[i]
dt``); the last sample's controls are 0. The poses follow the kinematic bicycle model
(``x' = v cos yaw``, ``y' = v sin yaw``, ``yaw' = v tan(steer) / wheelbase``).

:func:`tpcap_cost` is the TPCAP benchmark's score (Li et al., "Online Competition of Trajectory
Planning for Automated Parking", IEEE T-IV 8(1), 2023): ``100 tf + 10 int(a^2 + (v w)^2) dt +
10 int(phi^2) dt + 5 gear changes``, ``w`` the steering rate, each integral exact for controls
held over every interval. :func:`duration_lower_bound` is the least duration of a path's gear
runs driven rest to rest with the speed and acceleration limits alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Names of a trajectory's arrays, in the order of files and tables.
COLUMNS = ("t", "x", "y", "yaw", "v", "a", "steer", "steer_rate")

#: The best published TPCAP durations [s] known to us, by case: Hybrid A* followed by optimal
#: control, from the solutions published in wenqing-2021/AutomatedValetParking (solution/*.csv) and
#: Ekiiiim's TPCAP solutions, durations read from their CSVs (collisions not checked by them).
TPCAP_PUBLISHED_DURATIONS = {1: 10.8, 2: 14.2, 3: 14.1, 4: 38.3, 6: 13.1, 9: 18.3, 11: 15.3, 12: 11.9,
                             16: 12.0, 17: 6.2}  # fmt: skip


@dataclass(frozen=True)
class Trajectory:
    """Samples of a timed trajectory (module docstring), all arrays of one length, SI units.

    ``limits`` holds the limits it was made for (``max_speed``, ``max_accel``, ``max_steer``,
    ``max_steer_rate``).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    a: np.ndarray
    steer: np.ndarray
    steer_rate: np.ndarray
    limits: dict = field(default_factory=dict)

    @property
    def poses(self) -> np.ndarray:
        """(N + 1, 3) rear-axle poses."""
        return np.column_stack((self.x, self.y, self.yaw))

    @property
    def duration(self) -> float:
        """Seconds from the first sample to the last."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def gear_changes(self) -> int:
        """Changes between driving forward and in reverse (stops in one gear do not count)."""
        moving = np.sign(self.v[self.v != 0])
        return int(np.count_nonzero(np.diff(moving) != 0))

    @property
    def max_accel(self) -> float:
        """Largest |a| held over an interval [m/s^2]."""
        return float(np.abs(self.a).max()) if len(self.a) else 0.0

    @property
    def max_steer_rate(self) -> float:
        """Largest |steering rate| held over an interval [rad/s]."""
        return float(np.abs(self.steer_rate).max()) if len(self.steer_rate) else 0.0

    @property
    def max_speed(self) -> float:
        """Largest |v| [m/s]."""
        return float(np.abs(self.v).max()) if len(self.v) else 0.0

    def gear_runs(self) -> np.ndarray:
        """Lengths [m] of the gear runs the trajectory drives: per interval ``|v dt + a dt^2 / 2|``
        (the speed keeps its sign within an interval), summed between direction changes."""
        if len(self.t) < 2:
            return np.zeros(0)
        dt = np.diff(self.t)
        dist = np.abs(self.v[:-1] * dt + 0.5 * self.a[:-1] * dt * dt)
        gear = np.sign(self.v[:-1] + self.v[1:])
        moving = gear != 0
        return run_lengths(gear[moving], dist[moving])

    @property
    def lower_bound(self) -> float:
        """Least time [s] for its gear runs (:meth:`gear_runs`), each from rest to rest, at its
        ``limits``' speed and acceleration and nothing else (:func:`duration_lower_bound`): no
        trajectory of the same geometry can be faster."""
        runs = self.gear_runs()
        if runs.size == 0:
            return 0.0
        return duration_lower_bound(runs, self.limits["max_speed"], self.limits["max_accel"])

    @property
    def tpcap_cost(self) -> float:
        """The TPCAP score of this trajectory (module docstring); lower is better."""
        return tpcap_cost(self)

    def to_dict(self) -> dict:
        """The plan file's ``trajectory`` object: the arrays by name, and the limits."""
        out: dict = {name: getattr(self, name).tolist() for name in COLUMNS}
        out["limits"] = dict(self.limits)
        return out

    def moved(self, poses: np.ndarray) -> Trajectory:
        """The same trajectory with the poses replaced by ``poses`` (N + 1, 3): mapped into another
        frame rigidly, so speeds, steering and times are the same."""
        return Trajectory(self.t, poses[:, 0].copy(), poses[:, 1].copy(), poses[:, 2].copy(), self.v, self.a,
                          self.steer, self.steer_rate, dict(self.limits))  # fmt: skip


def write_tpcap_csv(trajectory: Trajectory, path: str | Path) -> tuple[Path, Path]:
    """Write the TPCAP submission form (one row per sample: time, x, y, heading; no header) to
    ``path``, and every column with a header to ``<stem>_full.csv`` beside it. Returns both paths."""
    path = Path(path)
    full = path.with_name(f"{path.stem}_full{path.suffix or '.csv'}")
    t = trajectory
    np.savetxt(path, np.column_stack((t.t, t.x, t.y, t.yaw)), delimiter=",", fmt="%.9g")
    np.savetxt(full, np.column_stack([getattr(t, c) for c in COLUMNS]), delimiter=",", fmt="%.9g",
               header=",".join(COLUMNS), comments="")  # fmt: skip
    return path, full


def tpcap_cost(trajectory: Trajectory) -> float:
    """``100 tf + 10 int(a^2 + (v w)^2) dt + 10 int(phi^2) dt + 5 gear changes`` (module docstring).

    Over each interval ``a`` and ``w`` are held and ``v`` and ``phi`` change linearly, so the
    integrals are exact: ``int v^2 dt = dt (v0^2 + v0 v1 + v1^2) / 3``, and likewise for ``phi``.

    Examples
    --------
    >>> z = np.zeros(2)
    >>> tr = Trajectory(np.array([0.0, 2.0]), z, z, z, np.array([0.0, 2.0]), np.array([1.0, 0.0]), z, z)
    >>> round(tpcap_cost(tr), 6)  # 100 * 2 s + 10 * (1 m/s^2)^2 * 2 s
    220.0
    """
    t = trajectory
    if len(t.t) < 2:
        return 0.0
    dt = np.diff(t.t)
    a, w = t.a[:-1], t.steer_rate[:-1]
    v0, v1, p0, p1 = t.v[:-1], t.v[1:], t.steer[:-1], t.steer[1:]
    v2 = dt * (v0 * v0 + v0 * v1 + v1 * v1) / 3.0
    p2 = dt * (p0 * p0 + p0 * p1 + p1 * p1) / 3.0
    smooth = float(np.sum(a * a * dt + w * w * v2))
    steer = 10.0 * float(np.sum(p2))
    return 100.0 * trajectory.duration + 10.0 * smooth + steer + 5.0 * trajectory.gear_changes


def run_lengths(directions: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Lengths [m] of a path's gear runs: ``lengths`` (per step, unsigned) summed between
    direction changes."""
    if len(directions) == 0:
        return np.zeros(0)
    cut = np.flatnonzero(np.diff(directions)) + 1
    return np.array([float(np.sum(seg)) for seg in np.split(np.abs(lengths), cut)])


def duration_lower_bound(run_length: np.ndarray, max_speed: float, max_accel: float) -> float:
    """Least time [s] to drive gear runs of these lengths, each from rest to rest, with ``|v| <=
    max_speed`` and ``|a| <= max_accel`` and nothing else: ``L / v + v / a`` for a run that reaches
    the top speed (``L >= v^2 / a``), else ``2 sqrt(L / a)``.

    >>> round(duration_lower_bound(np.array([10.0, 1.0]), 2.5, 1.0), 6)  # 10 / 2.5 + 2.5, 2 sqrt(1)
    8.5
    """
    full = run_length >= max_speed * max_speed / max_accel
    fast = run_length / max_speed + max_speed / max_accel
    slow = 2.0 * np.sqrt(np.maximum(run_length, 0.0) / max_accel)
    return float(np.sum(np.where(full, fast, slow)))


def arc_lengths(poses: np.ndarray) -> np.ndarray:
    """Arc length [m] of every step between consecutive poses (each step an arc: the chord
    lengthened by the turn)."""
    d = np.diff(poses, axis=0)
    chord = np.hypot(d[:, 0], d[:, 1])
    half = 0.5 * np.abs(np.angle(np.exp(1j * d[:, 2])))
    return chord * np.where(half > 1e-9, half / np.sin(np.maximum(half, 1e-12)), 1.0)


def gear_runs_of(path) -> np.ndarray:
    """The gear-run lengths of a :class:`~parkplan.world.result.Path` (its step arc lengths)."""
    return run_lengths(path.directions, arc_lengths(path.poses))
