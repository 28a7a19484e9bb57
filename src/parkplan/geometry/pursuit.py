"""Point pursuit (paper Algorithm 1): the one motion that brings the car closest to a pose.

From pose N, every candidate motion (forward and reverse, each steering angle of a uniform grid
over [-max_steer, max_steer]) is propagated by one step, and the one whose end minimises the
paper's distance d = dx^2 + dy^2 + dyaw^2 to the sampled pose P is chosen. If that motion's swept
footprint collides, the steering angle is lowered step by step to the first collision-free angle
phi_s and raised to the first collision-free phi_l (same direction), and the one whose end is
closer to P is kept. The pseudo-code's loops are written loosely; this is their meaning. If no
angle in that direction is free, the pursuit fails and the caller adds nothing.

The steering grid is a choice (the paper does not give one): 1 deg by default
(``PlannerSettings.steer_resolution``). Angles are stored as curvatures kappa = tan(phi) / L.

The scans for phi_s and phi_l (:func:`first_free`) give the answer of testing one angle after
another, but rule out a block of neighbouring angles that all collide with one rectangle test;
against a parked car most of a scan is such blocks (``benchmarks/micro.py``, "point_pursuit (scan)").
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan.geometry.collision import CollisionModel, motion_free, motion_samples, rect_collides
from parkplan.geometry.poses import angle_diff, compose, in_frame, pose_distance, wrap
from parkplan.geometry.vehicle import Vehicle, arc_step


class Motions(NamedTuple):
    """Point pursuit's candidate motions: the steering grid and each motion's end in the start frame.

    A forward motion k ends at (lx[k], ly[k], dyaw[k]) in the frame of its start; the reverse one
    at (-lx[k], ly[k], -dyaw[k]). Precomputing these saves two sines per candidate and call; the
    chosen motion itself is always propagated with :func:`parkplan.geometry.vehicle.arc_step`.
    """

    kappa: np.ndarray  # (K,) curvatures, -max..max
    lx: np.ndarray
    ly: np.ndarray
    dyaw: np.ndarray
    step: float


def motions(vehicle: Vehicle, resolution: float) -> Motions:
    """The candidate motions of point pursuit for ``vehicle`` on a ``resolution`` [rad] grid."""
    kappa = steering_grid(vehicle, resolution)
    ends = np.array([arc_step(0.0, 0.0, 0.0, k, vehicle.step) for k in kappa])
    return Motions(kappa, ends[:, 0].copy(), ends[:, 1].copy(), ends[:, 2].copy(), float(vehicle.step))


def steering_grid(vehicle: Vehicle, resolution: float) -> np.ndarray:
    """Curvatures of the candidate steering angles, from -max to +max, at most ``resolution`` [rad]
    apart (evenly spaced).

    The grid always contains 0 and both limits, so a steering limit below the resolution (a car
    with ``max_steer_deg=0.5`` and the 1 deg default) gives the grid -max, 0, +max.
    """
    if not resolution > 0:
        raise ValueError(f"steer_resolution: must be positive, got {resolution!r}")
    half = int(np.ceil(vehicle.max_steer / resolution - 1e-9))
    angles = np.linspace(-vehicle.max_steer, vehicle.max_steer, 2 * half + 1)
    return np.tan(angles) / vehicle.wheelbase


@njit(cache=True)
def point_pursuit(
    model: CollisionModel,
    mo: Motions,
    x: float,
    y: float,
    yaw: float,
    tx: float,
    ty: float,
    tyaw: float,
    allow_reverse: bool,
):
    """One collision-free motion from (x, y, yaw) towards (tx, ty, tyaw) (Algorithm 1).

    Returns
    -------
    ok : bool
        False if no collision-free motion exists in the best direction.
    nx, ny, nyaw : float
        End pose A.
    direction : int
        +1 forward, -1 reverse (the motion E together with ``k``).
    k : int
        Index of the steering angle in ``kappas``.
    """
    best_dir, best_k = best_candidate(mo, x, y, yaw, tx, ty, tyaw, allow_reverse)
    return resolve(model, mo, x, y, yaw, tx, ty, tyaw, best_dir, best_k)


@njit(cache=True)
def best_candidate(
    mo: Motions, x: float, y: float, yaw: float, tx: float, ty: float, tyaw: float, allow_reverse: bool
):
    """Direction and steering index of the candidate motion whose end is closest to the target."""
    nk = mo.kappa.shape[0]
    best_d = np.inf
    best_k = -1
    best_dir = 1
    # The target in the start frame: candidate ends are then table lookups.
    qx, qy, qyaw = in_frame(x, y, yaw, tx, ty, tyaw)
    for direction in (1, -1):
        if direction == -1 and not allow_reverse:
            break
        for k in range(nk):
            dyaw = angle_diff(qyaw, direction * mo.dyaw[k])
            d = (qx - direction * mo.lx[k]) ** 2 + (qy - mo.ly[k]) ** 2 + dyaw * dyaw
            if d < best_d:
                best_d = d
                best_k = k
                best_dir = direction
    return best_dir, best_k


@njit(cache=True)
def resolve(
    model: CollisionModel,
    mo: Motions,
    x: float,
    y: float,
    yaw: float,
    tx: float,
    ty: float,
    tyaw: float,
    best_dir: int,
    best_k: int,
):
    """The collision part of Algorithm 1: the best motion, or the nearest free smaller / larger angle."""
    kappas = mo.kappa
    nk = kappas.shape[0]
    s = best_dir * mo.step
    if motion_free(model, x, y, yaw, kappas[best_k], s):
        ex, ey, eyaw = arc_step(x, y, yaw, kappas[best_k], s)
        return True, ex, ey, eyaw, best_dir, best_k
    lo = first_free(model, mo, x, y, yaw, s, best_k - 1, -1)
    hi = first_free(model, mo, x, y, yaw, s, best_k + 1, nk)
    if lo < 0 and hi < 0:
        return False, x, y, yaw, best_dir, best_k
    if lo >= 0 and hi >= 0:
        lx, ly, lyaw = arc_step(x, y, yaw, kappas[lo], s)
        hx, hy, hyaw = arc_step(x, y, yaw, kappas[hi], s)
        if pose_distance(lx, ly, lyaw, tx, ty, tyaw) < pose_distance(hx, hy, hyaw, tx, ty, tyaw):
            return True, lx, ly, lyaw, best_dir, lo
        return True, hx, hy, hyaw, best_dir, hi
    k = lo if lo >= 0 else hi
    ex, ey, eyaw = arc_step(x, y, yaw, kappas[k], s)
    return True, ex, ey, eyaw, best_dir, k


#: Steering angles :func:`first_free` rules out with one rectangle test where they all collide.
#: Not a setting: the answer is the angle-by-angle scan's whatever the block size.
BLOCK = 4


@njit(cache=True)
def first_free(model: CollisionModel, mo: Motions, x: float, y: float, yaw: float, s: float, k: int,
               stop: int) -> int:  # fmt: skip
    """The first steering index from ``k`` towards ``stop`` (exclusive) whose motion of arc length
    ``s`` is free, as :func:`~parkplan.geometry.collision.motion_free` answers it; -1 if none is.

    The same answer as testing the angles one by one, found faster where many collide: a block of
    up to ``BLOCK`` neighbouring angles ends at nearly the same pose, so where one rectangle lies
    inside every one of their end rectangles and collides, every motion of the block collides
    (its end test fails; the quick accept cannot pass either, since it proves the end free). That
    rectangle is the middle angle's end rectangle, grown by the block's least growth (the exact
    test's, :func:`~parkplan.geometry.collision.motion_samples`) and shrunk by ``delta``: how far any of its
    points moves when the middle end is carried onto another angle's end (axle displacement plus
    heading change times the farthest corner's distance), plus 1e-9 m against rounding. Where
    that shrinks the rectangle to nothing (very long steps) the angles are tested one by one.
    """
    inc = 1 if stop > k else -1
    body = model.body
    while k != stop:
        last = k + inc * (BLOCK - 1)
        last = min(last, stop - 1) if inc > 0 else max(last, stop + 1)
        if abs(last - k) >= 2:
            mid = (k + last) // 2
            cx, cy, cyaw = arc_step(x, y, yaw, mo.kappa[mid], s)
            g = np.inf
            for q in range(min(k, last), max(k, last) + 1):
                g = min(g, motion_samples(model, mo.kappa[q], s)[2])
            rho = math.hypot(max(body[0], body[1]) + g, body[2] + g)
            delta = 0.0
            for q in range(min(k, last), max(k, last) + 1):
                ex, ey, eyaw = arc_step(x, y, yaw, mo.kappa[q], s)
                delta = max(delta, math.hypot(ex - cx, ey - cy) + abs(angle_diff(eyaw, cyaw)) * rho)
            shrunk = g - delta - 1e-9
            empty = body[2] + shrunk <= 0.0 or body[0] + body[1] + 2.0 * shrunk <= 0.0
            if not empty and rect_collides(model, cx, cy, cyaw, shrunk):
                k = last + inc
                continue
        for q in range(k, last + inc, inc):
            if motion_free(model, x, y, yaw, mo.kappa[q], s):
                return q
        k = last + inc
    return -1


@njit(cache=True)
def largest_curvature(mo: Motions) -> float:
    """The largest |curvature| of the steering grid (no temporary array: called per pursuit chain)."""
    k = 0.0
    for i in range(mo.kappa.shape[0]):
        k = max(k, abs(mo.kappa[i]))
    return k


@njit(cache=True)
def within(x: float, y: float, yaw: float, tx: float, ty: float, tyaw: float, tol_xy: float, tol_yaw: float):
    """Is pose (x, y, yaw) within ``tol_xy`` metres and ``tol_yaw`` radians of the target?"""
    return (x - tx) ** 2 + (y - ty) ** 2 <= tol_xy * tol_xy and abs(wrap(yaw - tyaw)) <= tol_yaw


@njit(cache=True)
def pursue(
    model: CollisionModel,
    mo: Motions,
    start: np.ndarray,
    target: np.ndarray,
    max_steps: int,
    rel: np.ndarray,
    final: np.ndarray,
    tol_xy: float,
    tol_yaw: float,
    reach_xy: float = math.inf,
    reach_yaw: float = math.inf,
):
    """Chain point pursuit from ``start`` towards ``target`` for at most ``max_steps`` motions.

    Used by the smoother (Algorithm 4). The chain has arrived at a pose q when q * rel lies within
    tolerance of ``final``: with ``rel`` the identity and ``final = target`` that is "q is within
    tolerance of the target"; the smoother passes the rest of its path as ``rel`` so that arriving
    means "replaying the rest from q still ends within tolerance of the path's end".

    A caller that knows arriving needs q within ``reach_xy`` [m] and ``reach_yaw`` [rad] of
    ``target`` lets the chain give up as soon as the motions left cannot get it there (a motion
    moves the car at most one step and turns it at most one step times the largest curvature), so
    ``reached`` is the same, only found sooner when false.

    Returns
    -------
    reached : bool
    poses : (n + 1, 3) array
        Visited poses, ``start`` first.
    directions : (n,) int array
    ks : (n,) int array
        Steering indices into ``mo.kappa``.
    """
    poses = np.empty((max_steps + 1, 3))
    dirs = np.empty(max_steps, dtype=np.int64)
    ks = np.empty(max_steps, dtype=np.int64)
    poses[0] = start
    x, y, yaw = start[0], start[1], start[2]
    turn = mo.step * largest_curvature(mo)
    for i in range(max_steps):
        left = max_steps - i
        far = math.hypot(x - target[0], y - target[1]) - reach_xy > left * mo.step + 1e-9
        if far or abs(angle_diff(yaw, target[2])) - reach_yaw > left * turn + 1e-9:
            return False, poses[: i + 1], dirs[:i], ks[:i]
        ok, x, y, yaw, d, k = point_pursuit(model, mo, x, y, yaw, target[0], target[1], target[2], True)
        if not ok:
            return False, poses[: i + 1], dirs[:i], ks[:i]
        poses[i + 1, 0] = x
        poses[i + 1, 1] = y
        poses[i + 1, 2] = yaw
        dirs[i] = d
        ks[i] = k
        fx, fy, fyaw = compose(x, y, yaw, rel[0], rel[1], rel[2])
        if within(fx, fy, fyaw, final[0], final[1], final[2], tol_xy, tol_yaw):
            return True, poses[: i + 2], dirs[: i + 1], ks[: i + 1]
    return False, poses, dirs, ks
