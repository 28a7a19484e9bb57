"""What the viewers play: the car's pose, speed and steering against time.

A plan with a trajectory (:mod:`parkplan.trajectory`) plays its samples as they are. A plan
without one (``--no-trajectory``, or a plan file of a failed trajectory stage) plays its path at a
constant speed, ``path_speed`` m/s, with each step's steering; the timeline says which
(``timed``), so the viewers can label it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parkplan.world.planfile import PlanFile
from parkplan.world.trajectory import arc_lengths


@dataclass(frozen=True)
class Timeline:
    """Samples in time of the car along a plan.

    Attributes
    ----------
    t : (N,) array
        Times [s], from 0, increasing.
    poses : (N, 3) array
        Rear-axle poses at ``t``.
    v : (N,) array
        Signed speed [m/s] (negative in reverse).
    steer : (N,) array
        Front wheel angle [rad].
    timed : bool
        True when the samples are the plan's trajectory, false for a path played at a constant
        speed.
    """

    t: np.ndarray
    poses: np.ndarray
    v: np.ndarray
    steer: np.ndarray
    timed: bool

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def index_at(self, time: float) -> int:
        """The last sample at or before ``time`` (clamped to the timeline)."""
        return int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 1))

    def pose_at(self, time: float) -> np.ndarray:
        """The pose at ``time``, interpolated linearly between samples (yaw the short way)."""
        i = self.index_at(time)
        if i >= len(self.t) - 1:
            return self.poses[-1].copy()
        f = (time - self.t[i]) / max(self.t[i + 1] - self.t[i], 1e-12)
        a, b = self.poses[i], self.poses[i + 1]
        dyaw = (b[2] - a[2] + np.pi) % (2 * np.pi) - np.pi
        return np.array([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * dyaw])


def timeline_of(plan: PlanFile, path_speed: float = 1.0) -> Timeline | None:
    """The timeline of ``plan``: its trajectory, or its path at ``path_speed``; none without a
    path."""
    tr = plan.trajectory
    if tr is not None and len(tr.t) >= 2:
        return Timeline(tr.t - tr.t[0], tr.poses, tr.v.copy(), tr.steer.copy(), True)
    path = plan.path
    if path is None or path.n_steps == 0:
        if path is None:
            return None
        one = path.poses[:1]
        return Timeline(np.zeros(1), one, np.zeros(1), np.zeros(1), False)
    s = np.concatenate(([0.0], np.cumsum(arc_lengths(path.poses))))
    v = np.append(path.directions * path_speed, 0.0).astype(float)
    steer = np.append(path.steering, path.steering[-1]).astype(float)
    return Timeline(s / path_speed, path.poses.copy(), v, steer, False)
