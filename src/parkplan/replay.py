"""Motion sequences replayed from a pose: their poses, their collision check, their direction changes.

The smoothers (:mod:`parkplan.smoothing`, :mod:`parkplan.cusp_pass`) keep a path's rest (its later
motions, the target-tree line included) as motions and replay them from wherever a new piece ends,
so the rest moves rigidly and stays drivable motion by motion.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from parkplan.collision import CollisionModel, motion_free
from parkplan.poses import compose, inverse
from parkplan.vehicle import arc_step


@njit(cache=True)
def rest_free(
    model: CollisionModel, start: np.ndarray, dirs: np.ndarray, kap: np.ndarray, step: float
) -> bool:
    """Are the motions ``dirs``/``kap`` replayed from ``start`` collision-free?

    Checked from the last motion back: a rest moved by a smoothing shortcut usually collides at its
    end, the target-tree line in the slot, where there is least room.
    """
    poses = replay(start, dirs, kap, step)
    for i in range(len(dirs) - 1, -1, -1):
        if not motion_free(model, poses[i, 0], poses[i, 1], poses[i, 2], kap[i], dirs[i] * step):
            return False
    return True


@njit(cache=True)
def replay(start: np.ndarray, dirs: np.ndarray, kap: np.ndarray, step: float) -> np.ndarray:
    """Poses of the motions ``dirs``/``kap`` replayed from ``start``."""
    poses = np.empty((len(dirs) + 1, 3))
    poses[0] = start
    x, y, yaw = start[0], start[1], start[2]
    for i in range(len(dirs)):
        x, y, yaw = arc_step(x, y, yaw, kap[i], dirs[i] * step)
        poses[i + 1, 0] = x
        poses[i + 1, 1] = y
        poses[i + 1, 2] = yaw
    return poses


@njit(cache=True)
def direction_changes(directions: np.ndarray) -> int:
    """Direction changes within a run of motions."""
    n = 0
    for i in range(1, directions.shape[0]):
        n += directions[i] != directions[i - 1]
    return n


@njit(cache=True)
def rest_transforms(poses: np.ndarray) -> np.ndarray:
    """For each pose j, the path's end in pose j's frame: pose_j^-1 * end."""
    out = np.empty_like(poses)
    ex, ey, eyaw = poses[-1, 0], poses[-1, 1], poses[-1, 2]
    for j in range(poses.shape[0]):
        ix, iy, iyaw = inverse(poses[j, 0], poses[j, 1], poses[j, 2])
        out[j, 0], out[j, 1], out[j, 2] = compose(ix, iy, iyaw, ex, ey, eyaw)
    return out
