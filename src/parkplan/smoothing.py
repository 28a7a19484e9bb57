"""Smoothing under kinematic constraints (paper Algorithm 4): divide and conquer with point pursuit.

For a path of n motions, chain point pursuit from its first pose towards its last for at most n
motions. If the chain arrives (within ``tol_xy`` / ``tol_yaw``), the chain replaces the path, which
is then no longer than before; otherwise split at the middle pose, smooth the halves, and join.
Every motion comes from point pursuit (or is an original motion), each checked for collision, so
the result is drivable by construction, unlike a spline or Bezier fit.

Where the paper is silent: "arrives" needs a tolerance, so an accepted chain ends at a pose q
slightly off the original pose j. Replaying the original motions from q instead of from pose j
moves the rest of the path rigidly, so its end becomes q * (pose_j^-1 * end). A chain is accepted
only if that end still lies within tolerance of ``goal`` and the rigidly moved rest of the path
(including the part that is not smoothed, the target-tree line) is collision-free. This keeps one
invariant: from the current pose, replaying the rest gives a valid path that ends within
tolerance. The second half is then smoothed from where the first half really ended, every later
piece starts from a pose for which the invariant holds, and the tolerance is a budget for the
whole path rather than for each piece.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from parkplan.collision import CollisionModel, motion_free
from parkplan.poses import compose, inverse
from parkplan.pursuit import pursue
from parkplan.vehicle import arc_step


@njit(cache=True)
def _rest_free(
    model: CollisionModel, start: np.ndarray, dirs: np.ndarray, kap: np.ndarray, step: float
) -> bool:
    """Are the motions ``dirs``/``kap`` replayed from ``start`` collision-free?"""
    x, y, yaw = start[0], start[1], start[2]
    for i in range(len(dirs)):
        if not motion_free(model, x, y, yaw, kap[i], dirs[i] * step):
            return False
        x, y, yaw = arc_step(x, y, yaw, kap[i], dirs[i] * step)
    return True


@njit(cache=True)
def _replay(start: np.ndarray, dirs: np.ndarray, kap: np.ndarray, step: float) -> np.ndarray:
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


def _rest_transforms(poses: np.ndarray) -> np.ndarray:
    """For each pose j, the path's end in pose j's frame: pose_j^-1 * end."""
    out = np.empty_like(poses)
    for j, p in enumerate(poses):
        out[j] = compose(*inverse(*p), *poses[-1])
    return out


def smooth(
    model: CollisionModel,
    kappas: np.ndarray,
    step: float,
    poses: np.ndarray,
    directions: np.ndarray,
    curvatures: np.ndarray,
    n_smooth: int,
    goal: np.ndarray,
    tol_xy: float,
    tol_yaw: float,
):
    """Smooth the first ``n_smooth`` motions of a path (Algorithm 4); replay the rest.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the scenario.
    kappas : (K,) array
        Point pursuit's steering grid, as curvatures.
    step : float
        Motion length [m].
    poses : (n + 1, 3) array
        The whole path; its end is within tolerance of ``goal``.
    directions, curvatures : (n,) arrays
        Its motions.
    n_smooth : int
        Motions to smooth (the RRT part); the rest (the target-tree part) is only replayed.
    goal : (3,) array
        Where the path must end.
    tol_xy, tol_yaw : float
        Goal tolerance [m, rad].

    Returns
    -------
    poses, directions, curvatures, n_smoothed
        The new path and how many of its motions come from the smoothed part.
    """
    rels = _rest_transforms(poses)
    out_poses: list[np.ndarray] = [poses[:1]]
    out_dirs: list[np.ndarray] = []
    out_kap: list[np.ndarray] = []

    def piece(i: int, j: int, start: np.ndarray) -> np.ndarray:
        n = j - i
        if n == 0:
            return start
        if n > 1:
            reached, p, d, k = pursue(model, kappas, step, start, poses[j], n, rels[j], goal, tol_xy, tol_yaw)
            if reached and _rest_free(model, p[-1], directions[j:], curvatures[j:], step):
                out_poses.append(p[1:])
                out_dirs.append(d)
                out_kap.append(kappas[k])
                return p[-1]
            mid = (i + j) // 2
            return piece(mid, j, piece(i, mid, start))
        # One original motion, replayed: free by the invariant (module docstring).
        p = _replay(start, directions[i:j], curvatures[i:j], step)
        out_poses.append(p[1:])
        out_dirs.append(directions[i:j])
        out_kap.append(curvatures[i:j])
        return p[-1]

    end = piece(0, n_smooth, poses[0])
    n_smoothed = int(sum(len(d) for d in out_dirs))
    rest = _replay(end, directions[n_smooth:], curvatures[n_smooth:], step)
    out_poses.append(rest[1:])
    out_dirs.append(directions[n_smooth:])
    out_kap.append(curvatures[n_smooth:])
    return (
        np.vstack(out_poses),
        np.concatenate(out_dirs).astype(np.int64),
        np.concatenate(out_kap),
        n_smoothed,
    )
