"""Smoothing under kinematic constraints (paper Algorithm 4): divide and conquer with point pursuit.

For a path of n motions, chain point pursuit from its first pose towards its last for fewer than n
motions ("while new_path is shorter than path"). If the chain arrives (within ``tol_xy`` /
``tol_yaw``) with no more direction changes than the piece it replaces (greedy pursuit may
choose to reverse; a shortcut that adds a cusp is not smoother), the chain replaces the path,
which is then shorter than before; otherwise split at the middle pose, smooth the halves, and
join. A single motion is kept as it is.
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
from parkplan.pursuit import Motions, pursue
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


@njit(cache=True)
def _cusps(directions: np.ndarray) -> int:
    """Direction changes within a run of motions."""
    n = 0
    for i in range(1, directions.shape[0]):
        n += directions[i] != directions[i - 1]
    return n


@njit(cache=True)
def _rest_transforms(poses: np.ndarray) -> np.ndarray:
    """For each pose j, the path's end in pose j's frame: pose_j^-1 * end."""
    out = np.empty_like(poses)
    ex, ey, eyaw = poses[-1, 0], poses[-1, 1], poses[-1, 2]
    for j in range(poses.shape[0]):
        ix, iy, iyaw = inverse(poses[j, 0], poses[j, 1], poses[j, 2])
        out[j, 0], out[j, 1], out[j, 2] = compose(ix, iy, iyaw, ex, ey, eyaw)
    return out


@njit(cache=True)
def _smooth_kernel(
    model: CollisionModel,
    mo: Motions,
    poses: np.ndarray,
    directions: np.ndarray,
    curvatures: np.ndarray,
    n_smooth: int,
    goal: np.ndarray,
    tol_xy: float,
    tol_yaw: float,
):
    """Algorithm 4 over pieces [i, j) in depth-first, left-to-right order, with an explicit stack."""
    step = mo.step
    rels = _rest_transforms(poses)
    out_p = np.empty((n_smooth + 1, 3))
    out_d = np.empty(n_smooth, dtype=np.int64)
    out_k = np.empty(n_smooth)
    out_p[0] = poses[0]
    m = 0  # motions written so far
    stack = np.empty((2 * n_smooth + 2, 2), dtype=np.int64)
    stack[0, 0] = 0
    stack[0, 1] = n_smooth
    top = 1
    while top > 0:
        top -= 1
        i, j = stack[top, 0], stack[top, 1]
        n = j - i
        if n == 0:
            continue
        if n > 1:
            reached, p, d, k = pursue(model, mo, out_p[m], poses[j], n - 1, rels[j], goal, tol_xy, tol_yaw)
            fewer = _cusps(d) <= _cusps(directions[i:j])
            if reached and fewer and _rest_free(model, p[-1], directions[j:], curvatures[j:], step):
                for q in range(d.shape[0]):
                    out_p[m + 1 + q] = p[q + 1]
                    out_d[m + q] = d[q]
                    out_k[m + q] = mo.kappa[k[q]]
                m += d.shape[0]
                continue
            mid = (i + j) // 2
            stack[top, 0], stack[top, 1] = mid, j  # second half after the first
            stack[top + 1, 0], stack[top + 1, 1] = i, mid
            top += 2
            continue
        # One original motion, replayed: free by the invariant (module docstring).
        x, y, yaw = arc_step(out_p[m, 0], out_p[m, 1], out_p[m, 2], curvatures[i], directions[i] * step)
        out_p[m + 1, 0], out_p[m + 1, 1], out_p[m + 1, 2] = x, y, yaw
        out_d[m] = directions[i]
        out_k[m] = curvatures[i]
        m += 1
    return out_p[: m + 1], out_d[:m], out_k[:m]


def smooth(
    model: CollisionModel,
    mo: Motions,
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
    mo : Motions
        Point pursuit's candidate motions (:func:`parkplan.pursuit.motions`).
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
    poses = np.ascontiguousarray(poses, dtype=float)
    directions = np.ascontiguousarray(directions, dtype=np.int64)
    curvatures = np.ascontiguousarray(curvatures, dtype=float)
    goal = np.asarray(goal, dtype=float)
    head_p, head_d, head_k = _smooth_kernel(
        model, mo, poses, directions, curvatures, int(n_smooth), goal, tol_xy, tol_yaw
    )
    rest = _replay(head_p[-1], directions[n_smooth:], curvatures[n_smooth:], mo.step)
    return (
        np.vstack((head_p, rest[1:])),
        np.concatenate((head_d, directions[n_smooth:])),
        np.concatenate((head_k, curvatures[n_smooth:])),
        len(head_d),
    )
