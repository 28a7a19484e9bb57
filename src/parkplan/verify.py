"""Independent verification of a planned path: kinematics, goal and swept-footprint collision.

The verifier trusts no planner. It imports no planning, pose or collision code of parkplan (only
the :class:`~parkplan.world.scenario.Scenario` and :class:`~parkplan.geometry.vehicle.Vehicle`
data), derives the kinematics again from the poses alone and checks collisions with shapely rather
than the numba kernels, so a bug in the planner's own checker cannot hide in the verdict (the CommonRoad
drivability checker is kept apart from its planners for the same reason).

Kinematics. A step from pose ``i`` to pose ``i + 1`` must be a circular arc or straight segment
leaving tangent to pose ``i``'s heading. With the end at ``(lx, ly)`` in pose ``i``'s frame, such
an arc turns by ``a = 2 atan(ly / lx)`` (the chord bisects the turned angle), which must equal the
recorded heading change to within ``1e-6`` rad (or move the end sideways by at most ``1e-6`` m, so
very short steps are not judged by rounding noise). The signed arc length is
``s = sign(lx) * chord * (|a| / 2) / sin(|a| / 2)`` and the curvature ``kappa = a / s``; the turned
angle is taken from the recorded headings, which are exact, once the positions have confirmed
it. ``|s|`` must not exceed ``vehicle.step`` and the implied front wheel angle
``atan(|kappa| * wheelbase)`` not the steering limit (both to ``1e-9``).

Swept footprint. Each arc is sampled so that no body point moves more than ``resolution``
between samples (a body point at distance ``rho`` from the turning centre travels
``|s| * |kappa| * rho``). The area swept between two samples is covered by the convex hull of the
two body rectangles grown by a bound on the arc's sagitta: a body point travels along an arc of
angle ``t`` and radius ``rho``, which stays within ``rho * t**2 / 8`` of its chord, and the chord
lies in the hull. The union of the hulls therefore contains the whole swept area (conservative:
no obstacle, however thin, slips between samples), and every hull point lies within half the
travel between samples of one of the two rectangles, so the cover exceeds the true swept area by
at most ``resolution / 2`` plus the sagitta bound (tight: a path that clears every obstacle by
more than that is never refused). The hulls are grown by a further ``1e-9`` m so that touching,
even up to rounding, counts as a collision. Within bounds means every hull corner lies inside the
bounds box; touching the box from inside is allowed, as in the planner, up to ``1e-9`` m of
rounding.

Clearance. ``min_clearance`` is the shapely distance from the body rectangle (without margin) at
every sample to the nearest obstacle; between samples the body may come up to ``resolution / 2``
closer.

Examples
--------
>>> import numpy as np
>>> from parkplan.world.scenario import Scenario
>>> poses = np.column_stack((np.linspace(0.0, 1.0, 11), np.zeros(11), np.zeros(11)))
>>> scenario = Scenario(start=poses[0], goal=poses[-1], obstacles=())
>>> verify_path(scenario, poses).ok
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from parkplan.geometry.vehicle import Vehicle
from parkplan.world.scenario import Scenario

# Tolerances that define "exact" (rounding allowances of the contract, not tuning knobs).
_POSE_TOL = 1e-6  # start pose match and arc consistency, position [m] and angle [rad]
_LIMIT_TOL = 1e-9  # step length [m] and steering limit [rad]
_CONTROL_TOL = 1e-6  # reported steering against the geometry [rad]
_ZERO_CHORD = 1e-9  # a step shorter than this [m] is a stop, not an arc
_ULPS = 32  # rounding allowance, in units of the spacing of doubles at the path's coordinates
_COARSEST = 1e-3  # largest rounding allowance [m] a verdict may rest on (about 2e11 m from the origin)


@dataclass(frozen=True)
class _Tol:
    """The tolerances above, widened by the rounding of coordinates far from the origin.

    Near the origin this changes nothing (1e-14 m); at 5e9 m doubles are 1e-6 m apart, so a pose
    is only known to that, and the angle of a 0.1 m step to about 1e-5 rad.
    """

    pose: float  # position [m]
    angle: float  # heading and arc consistency [rad]
    length: float  # step length [m]
    steer: float  # steering limit and reported steering [rad]
    control: float


def _unresolved(tol: _Tol) -> list[str]:
    """A violation when the coordinates are so far out that rounding alone (:data:`_COARSEST`) could
    hide a wrong step: at 1e15 m doubles are 0.125 m apart, more than a step's error."""
    pos = tol.pose - _POSE_TOL
    if pos <= _COARSEST:
        return []
    return [f"coordinates too far from the origin to resolve: rounding there allows {pos:.3g} m "
            f"(at most {_COARSEST:g} m)"]


def _tolerances(poses: np.ndarray, step: float) -> _Tol:
    ulp = float(np.spacing(max(1.0, float(np.max(np.abs(poses[:, :2]), initial=0.0)))))
    pos = _ULPS * ulp
    ang = _ULPS * ulp / step
    return _Tol(_POSE_TOL + pos, _POSE_TOL + ang, _LIMIT_TOL + pos, _LIMIT_TOL + ang, _CONTROL_TOL + ang)
_TOUCH = 1e-9  # extra growth of the swept hulls so that touching counts as a collision [m]
_BOUNDS_TOL = 1e-9  # rounding allowance of the bounds test [m]; touching the box is allowed
_MAX_SAMPLES = 1000  # per step; only over-long steps reach it (the cover stays conservative)
_MAX_SAMPLE_TURN = 0.5  # largest turn between samples [rad]; keeps the sagitta bound valid


@dataclass(frozen=True)
class Verification:
    """The verdict on a path.

    Attributes
    ----------
    ok : bool
        True when no check failed.
    violations : tuple of str
        Every failed check, naming the step or pose index (at most ``max_violations``, plus one
        line counting the rest).
    min_clearance : float
        Smallest distance from the body at the samples to any obstacle [m]; inf without obstacles.
    max_step : float
        Longest step arc length [m] (the chord for a step that is not an arc).
    max_steer : float
        Largest front wheel angle implied by the geometry [rad].
    end_error_xy, end_error_yaw : float
        Distance [m] and heading difference [rad] of the last pose from the closest parked pose.
    """

    ok: bool
    violations: tuple[str, ...]
    min_clearance: float
    max_step: float
    max_steer: float
    end_error_xy: float
    end_error_yaw: float


@dataclass(frozen=True)
class _Steps:
    """Geometry of every step as derived from the poses alone."""

    s: np.ndarray  # signed arc length [m]
    kappa: np.ndarray  # signed curvature [1/m]
    turn: np.ndarray  # turned angle [rad]
    chord: np.ndarray  # straight distance [m]
    is_arc: np.ndarray  # bool: a tangent arc (or a stop)
    stop: np.ndarray  # bool: zero length, heading unchanged


def _wrap(angle: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def _fail(violations: list[str]) -> Verification:
    nan = float("nan")
    return Verification(False, tuple(violations), nan, nan, nan, nan, nan)


def _as_poses(poses: object) -> tuple[np.ndarray | None, str]:
    """The poses as a finite (N + 1, 3) float array, or None and the reason."""
    try:
        arr = np.asarray(poses, dtype=float)
    except (TypeError, ValueError):
        return None, "poses: must be an (N+1, 3) array of numbers"
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        return None, f"poses: must be an (N+1, 3) array with N >= 0, got shape {arr.shape}"
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
    if bad.size:
        return None, f"pose {bad[0]}: contains NaN or infinite values"
    return arr, ""


def _check_ends(
    scenario: Scenario, poses: np.ndarray, tol_xy: float, tol_yaw: float, tol: _Tol
) -> tuple[list[str], float, float]:
    """Start equals the scenario start; the end is near a parked pose. Returns errors of the end."""
    out = []
    d_xy = math.hypot(*(poses[0, :2] - scenario.start[:2]))
    d_yaw = abs(float(_wrap(poses[0, 2] - scenario.start[2])))
    if d_xy > tol.pose or d_yaw > tol.angle:
        out.append(f"pose 0: {d_xy:.3g} m and {d_yaw:.3g} rad from the scenario start")
    parked = scenario.parked_poses()
    e_xy = np.hypot(parked[:, 0] - poses[-1, 0], parked[:, 1] - poses[-1, 1])
    e_yaw = np.abs(_wrap(parked[:, 2] - poses[-1, 2]))
    # The goal tolerance holds up to the rounding of the coordinates (nothing near the origin).
    inside = (e_xy <= tol_xy + tol.length - _LIMIT_TOL) & (e_yaw <= tol_yaw + tol.steer - _LIMIT_TOL)
    # The closest parked pose: among those reached if any, by distance.
    k = int(np.argmin(np.where(inside, e_xy, np.inf))) if inside.any() else int(np.argmin(e_xy))
    if not inside.any():
        out.append(
            f"pose {len(poses) - 1}: {e_xy[k]:.3g} m and {e_yaw[k]:.3g} rad from the nearest parked pose "
            f"(tolerance {tol_xy:g} m, {tol_yaw:.3g} rad)"
        )
    return out, float(e_xy[k]), float(e_yaw[k])


def _step_geometry(poses: np.ndarray, tol: _Tol) -> _Steps:
    """Arc length, curvature and validity of every step, from the poses alone (module docstring)."""
    p, q = poses[:-1], poses[1:]
    c, sn = np.cos(p[:, 2]), np.sin(p[:, 2])
    dx, dy = q[:, 0] - p[:, 0], q[:, 1] - p[:, 1]
    lx, ly = c * dx + sn * dy, -sn * dx + c * dy
    chord = np.hypot(lx, ly)
    dyaw = _wrap(q[:, 2] - p[:, 2])
    sign = np.where(lx < 0, -1.0, 1.0)
    a = 2.0 * np.arctan2(ly * sign, lx * sign)  # 2 atan(ly / lx), defined at lx = 0
    err = _wrap(dyaw - a)
    consistent = (np.abs(err) <= tol.angle) | (chord * np.abs(np.sin(0.5 * err)) <= tol.pose)
    stop = (chord <= _ZERO_CHORD) & (np.abs(dyaw) <= tol.angle)
    is_arc = stop | ((chord > _ZERO_CHORD) & (lx != 0) & consistent)
    turn = np.where(stop, 0.0, a + err)  # equals dyaw modulo 2 pi, kept next to a
    half = 0.5 * np.abs(turn)
    ratio = np.where(half > 1e-12, half / np.sin(np.maximum(half, 1e-12)), 1.0)
    s = np.where(stop, 0.0, sign * chord * ratio)
    kappa = np.where(s != 0, turn / np.where(s != 0, s, 1.0), 0.0)
    return _Steps(s, kappa, turn, chord, is_arc, stop)


def _check_steps(steps: _Steps, vehicle: Vehicle, tol: _Tol) -> tuple[list[str], np.ndarray]:
    """Violations of the arc shape, step length and steering limit; the implied steering per step."""
    steer = np.arctan(steps.kappa * vehicle.wheelbase)
    too_long = steps.is_arc & (np.abs(steps.s) > vehicle.step + tol.length)
    too_sharp = steps.is_arc & (np.abs(steer) > vehicle.max_steer + tol.steer)
    out = []
    for i in np.flatnonzero(~steps.is_arc | too_long | too_sharp):
        if not steps.is_arc[i] and steps.chord[i] <= _ZERO_CHORD:
            out.append(f"step {i}: turns {abs(steps.turn[i]):.3g} rad without moving")
        elif not steps.is_arc[i]:
            out.append(f"step {i}: not a circular arc tangent to pose {i}'s heading")
        if too_long[i]:
            out.append(f"step {i}: arc length {abs(steps.s[i]):.4g} m exceeds the step {vehicle.step:g} m")
        if too_sharp[i]:
            out.append(
                f"step {i}: steering {abs(steer[i]):.4g} rad ({math.degrees(abs(steer[i])):.2f} deg) "
                f"exceeds the limit {vehicle.max_steer_deg:g} deg"
            )
    return out, steer


def _as_controls(values: object, n: int, name: str) -> tuple[np.ndarray | None, str]:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None, f"{name}: must be an array of {n} numbers"
    if arr.shape != (n,):
        return None, f"{name}: must have shape ({n},), got {arr.shape}"
    if not np.all(np.isfinite(arr)):
        return None, f"{name}: contains NaN or infinite values"
    return arr, ""


def _check_controls(
    steps: _Steps, steer: np.ndarray, directions: object, steering: object, vehicle: Vehicle, tol: _Tol
) -> list[str]:
    """The reported directions and steering agree with the geometry."""
    out = []
    n = len(steps.s)
    moving = steps.is_arc & ~steps.stop
    if directions is not None:
        d, why = _as_controls(directions, n, "directions")
        if d is None:
            return [why]
        for i in np.flatnonzero(~np.isin(d, (-1.0, 1.0))):
            out.append(f"step {i}: direction {d[i]:g} is not +1 or -1")
        for i in np.flatnonzero(moving & np.isin(d, (-1.0, 1.0)) & (d != np.sign(steps.s))):
            word = "forward" if steps.s[i] > 0 else "in reverse"
            out.append(f"step {i}: direction {d[i]:+g} but the step drives {word}")
    if steering is not None:
        g, why = _as_controls(steering, n, "steering")
        if g is None:
            return out + [why]
        for i in np.flatnonzero(moving & (np.abs(g - steer) > tol.control)):
            out.append(f"step {i}: steering {g[i]:.6g} rad disagrees with the geometry ({steer[i]:.6g} rad)")
        for i in np.flatnonzero(np.abs(g) > vehicle.max_steer + tol.steer):
            out.append(f"step {i}: reported steering {g[i]:.6g} rad exceeds the limit")
    return out


def _body(vehicle: Vehicle, margin: float) -> tuple[float, float, float]:
    """Rear extent, front extent and half width of the body grown by ``margin``."""
    return (
        vehicle.rear_overhang + margin,
        vehicle.length - vehicle.rear_overhang + margin,
        0.5 * vehicle.width + margin,
    )


def _samples(
    poses: np.ndarray, steps: _Steps, vehicle: Vehicle, resolution: float, margin: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dense poses along every step, the step of each, and the sagitta bound of each step.

    Each step contributes its poses at ``j / n`` of its length, ``j = 0 .. n - 1`` (``j = 0`` is
    the recorded pose); the last recorded pose closes the list, so samples ``k`` and ``k + 1``
    always bound one stretch of step ``step_of[k]``. Steps that are not arcs get their two ends only.
    """
    rear, front, half = _body(vehicle, margin)
    k = np.abs(steps.kappa)
    travel = np.abs(steps.s) * np.sqrt((1.0 + k * half) ** 2 + (k * max(rear, front)) ** 2)
    n = np.maximum(np.ceil(travel / resolution - 1e-12), np.ceil(np.abs(steps.turn) / _MAX_SAMPLE_TURN))
    n = np.where(steps.is_arc, np.clip(n, 1, _MAX_SAMPLES), 1).astype(np.int64)
    # A point travelling d on an arc of angle t stays within d * t / 8 of its chord.
    sagitta = np.where(steps.is_arc, (travel / n) * (np.abs(steps.turn) / n) / 8.0, 0.0)
    step_of = np.repeat(np.arange(len(n)), n)
    j = np.arange(step_of.size) - np.repeat(np.cumsum(n) - n, n)
    sigma = np.where(steps.is_arc, steps.s, 0.0)[step_of] * j / n[step_of]
    kap = steps.kappa[step_of]
    th = kap * sigma
    safe = np.where(kap != 0, kap, 1.0)
    fx = np.where(kap != 0, np.sin(th) / safe, sigma)
    fy = np.where(kap != 0, 2.0 * np.sin(0.5 * th) ** 2 / safe, 0.0)
    base = poses[step_of]
    c, sn = np.cos(base[:, 2]), np.sin(base[:, 2])
    dense = np.column_stack((base[:, 0] + c * fx - sn * fy, base[:, 1] + sn * fx + c * fy, base[:, 2] + th))
    return np.vstack((dense, poses[-1:])), step_of, sagitta


def _corners(poses: np.ndarray, rear: np.ndarray, front: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Corners (M, 4, 2) of the body rectangles at ``poses`` with per-pose extents."""
    lx = np.stack((-rear, front, front, -rear), axis=1)
    ly = np.stack((-half, -half, half, half), axis=1)
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    return np.stack((poses[:, 0:1] + c * lx - s * ly, poses[:, 1:2] + s * lx + c * ly), axis=2)


def _pair_corners(dense: np.ndarray, vehicle: Vehicle, grow: np.ndarray) -> np.ndarray:
    """Corners (M - 1, 8, 2) of consecutive sample rectangles, pair ``k`` grown by ``grow[k]``."""
    rear0, front0, half0 = _body(vehicle, 0.0)
    rear, front, half = rear0 + grow, front0 + grow, half0 + grow
    if len(dense) == 1:
        return _corners(dense, rear, front, half)
    a = _corners(dense[:-1], rear, front, half)
    b = _corners(dense[1:], rear, front, half)
    return np.concatenate((a, b), axis=1)


def _label(index: int, n_steps: int) -> str:
    return f"step {index}: swept footprint" if n_steps else f"pose {index}: footprint"


def _check_sweep(
    scenario: Scenario, poses: np.ndarray, steps: _Steps, resolution: float, margin: float
) -> tuple[list[str], float]:
    """Swept-footprint collisions and bounds (module docstring); the clearance at the samples."""
    v = scenario.vehicle
    n_steps = len(poses) - 1
    dense, step_of, sagitta = _samples(poses, steps, v, resolution, margin)
    pair_step = step_of if n_steps else np.zeros(1, dtype=np.int64)
    grow = margin + sagitta[pair_step] if n_steps else np.full(1, margin)
    out = []
    if scenario.bounds is not None:
        xmin, xmax = scenario.bounds[0] - _BOUNDS_TOL, scenario.bounds[1] + _BOUNDS_TOL
        ymin, ymax = scenario.bounds[2] - _BOUNDS_TOL, scenario.bounds[3] + _BOUNDS_TOL
        pts = _pair_corners(dense, v, grow)
        outside = np.any(
            (pts[..., 0] < xmin) | (pts[..., 0] > xmax) | (pts[..., 1] < ymin) | (pts[..., 1] > ymax), axis=1
        )
        out += [f"{_label(i, n_steps)} leaves the bounds" for i in np.unique(pair_step[outside])]
    if not scenario.obstacles:
        return out, math.inf
    tree = shapely.STRtree([shapely.Polygon(p) for p in scenario.obstacles])
    hulls = shapely.convex_hull(shapely.linestrings(_pair_corners(dense, v, grow + _TOUCH)))
    hit_pair, hit_obs = tree.query(hulls, predicate="intersects")
    hits = np.unique(np.column_stack((pair_step[hit_pair], hit_obs)), axis=0)
    out += [f"{_label(i, n_steps)} hits obstacle {j}" for i, j in hits]
    return out, _clearance(tree, dense, poses, v)


def _clearance(tree: shapely.STRtree, dense: np.ndarray, poses: np.ndarray, vehicle: Vehicle) -> float:
    """Smallest distance from the body (no margin) at the samples to the obstacles in ``tree``.

    The recorded poses give an upper bound ``u`` cheaply; only sample-obstacle pairs within ``u``
    (found by the tree) need an exact distance.
    """
    rear, front, half = _body(vehicle, 0.0)

    def bodies(at: np.ndarray) -> np.ndarray:
        ones = np.ones(len(at))
        return shapely.polygons(_corners(at, rear * ones, front * ones, half * ones))

    _, near = tree.query_nearest(bodies(poses), return_distance=True, all_matches=False)
    upper = float(near.min())
    dense_bodies = bodies(dense)
    i_body, i_obs = tree.query(dense_bodies, predicate="dwithin", distance=upper)
    if i_body.size == 0:
        return upper
    d = shapely.distance(dense_bodies[i_body], tree.geometries[i_obs])
    return min(upper, float(d.min()))


def verify_path(
    scenario: Scenario,
    poses: object,
    directions: object = None,
    steering: object = None,
    *,
    goal_tolerance_xy: float = 0.1,
    goal_tolerance_yaw: float = math.radians(2.0),
    resolution: float = 0.01,
    margin: float = 0.0,
    max_violations: int = 20,
) -> Verification:
    """Check a path against the scenario without trusting whoever planned it (module docstring).

    Parameters
    ----------
    scenario : Scenario
        World, car, start and goal.
    poses : (N + 1, 3) array_like
        Rear-axle poses, start first.
    directions : (N,) array_like, optional
        +1 forward, -1 reverse per step; checked against the geometry when given.
    steering : (N,) array_like, optional
        Front wheel angle per step [rad]; checked against the geometry when given.
    goal_tolerance_xy, goal_tolerance_yaw : float
        How close [m, rad] the last pose must be to a parked pose.
    resolution : float
        Largest travel of any body point between two collision samples [m].
    margin : float
        Safety margin added on every side of the body [m].
    max_violations : int
        Most violations listed; the rest are counted in one more line.

    Returns
    -------
    Verification
        Malformed input gives ``ok=False`` with a violation saying why, never an exception.

    Raises
    ------
    ValueError
        If a tolerance, ``resolution``, ``margin`` or ``max_violations`` is out of range.
    """
    _check_settings(goal_tolerance_xy, goal_tolerance_yaw, resolution, margin, max_violations)
    arr, why = _as_poses(poses)
    if arr is None:
        return _fail([why])
    tol = _tolerances(arr, scenario.vehicle.step)
    violations, e_xy, e_yaw = _check_ends(scenario, arr, goal_tolerance_xy, goal_tolerance_yaw, tol)
    violations = _unresolved(tol) + violations
    steps = _step_geometry(arr, tol)
    step_issues, steer = _check_steps(steps, scenario.vehicle, tol)
    violations += step_issues
    violations += _check_controls(steps, steer, directions, steering, scenario.vehicle, tol)
    sweep_issues, clearance = _check_sweep(scenario, arr, steps, resolution, margin)
    violations += sweep_issues
    if len(violations) > max_violations:
        rest = len(violations) - max_violations
        violations = violations[:max_violations] + [f"... and {rest} more violations"]
    lengths = np.where(steps.is_arc, np.abs(steps.s), steps.chord)
    return Verification(
        ok=not violations,
        violations=tuple(violations),
        min_clearance=clearance,
        max_step=float(lengths.max()) if lengths.size else 0.0,
        max_steer=float(np.abs(steer[steps.is_arc]).max()) if steps.is_arc.any() else 0.0,
        end_error_xy=e_xy,
        end_error_yaw=e_yaw,
    )


def verify_motion(scenario: Scenario, poses: object, *, resolution: float = 0.01, margin: float = 0.0,
                  max_violations: int = 20) -> Verification:  # fmt: skip
    """The swept-footprint and bounds test alone, for a motion no planner made: the executed
    states of a simulated car (:mod:`parkplan.sim`), whose steps are as long as one control tick
    and whose steering changes along them.

    Consecutive poses are joined as :func:`verify_path` joins them: by the arc through both where
    one fits (to the contract's rounding), else by the convex hull of the two bodies (which covers
    a short step's sweep when the heading changes little between them). Start, goal, step length
    and steering are not checked; ``end_error_*`` are NaN and ``max_steer`` is the arcs' largest.
    """
    _check_settings(0.1, 0.1, resolution, margin, max_violations)
    arr, why = _as_poses(poses)
    if arr is None:
        return _fail([why])
    steps = _step_geometry(arr, _tolerances(arr, scenario.vehicle.step))
    violations, clearance = _check_sweep(scenario, arr, steps, resolution, margin)
    if len(violations) > max_violations:
        rest = len(violations) - max_violations
        violations = violations[:max_violations] + [f"... and {rest} more violations"]
    lengths = np.where(steps.is_arc, np.abs(steps.s), steps.chord)
    steer = np.arctan(np.abs(steps.kappa) * scenario.vehicle.wheelbase)
    return Verification(ok=not violations, violations=tuple(violations), min_clearance=clearance,
                        max_step=float(lengths.max()) if lengths.size else 0.0,
                        max_steer=float(steer[steps.is_arc].max()) if steps.is_arc.any() else 0.0,
                        end_error_xy=math.nan, end_error_yaw=math.nan)  # fmt: skip


def _check_settings(tol_xy: float, tol_yaw: float, resolution: float, margin: float, cap: int) -> None:
    for name, value in (("goal_tolerance_xy", tol_xy), ("goal_tolerance_yaw", tol_yaw), ("margin", margin)):
        if not value >= 0:
            raise ValueError(f"{name}: must be non-negative, got {value!r}")
    if not resolution > 0:
        raise ValueError(f"resolution: must be positive, got {resolution!r}")
    if int(cap) < 1:
        raise ValueError(f"max_violations: must be at least 1, got {cap!r}")


def verify_result(scenario: Scenario, result: object, **kw) -> Verification:
    """:func:`verify_path` on a planner result (anything with ``.path.poses``, ``.directions``,
    ``.steering``); a result without a path fails with the violation "no path"."""
    path = getattr(result, "path", None)
    if path is None or getattr(path, "poses", None) is None:
        return _fail(["no path"])
    return verify_path(
        scenario, path.poses, getattr(path, "directions", None), getattr(path, "steering", None), **kw
    )


# --------------------------------------------------------------------------- trajectories

_TRAJ_COLUMNS = ("t", "x", "y", "yaw", "v", "a", "steer", "steer_rate")
_LIMIT_SLACK = 1e-9  # rounding allowance of every limit (relative to the limit)
_HOLD_TOL = 1e-6  # v and steer after an interval against the held controls [m/s, rad]
_REST_TOL = 1e-9  # |v| that counts as at rest [m/s]


@dataclass(frozen=True)
class TrajectoryVerification:
    """The verdict on a trajectory (:func:`verify_trajectory`).

    Attributes
    ----------
    ok : bool
        True when no check failed.
    violations : tuple of str
        Every failed check, naming the sample or interval (capped as for paths).
    min_clearance : float
        Smallest distance from the body at the dense samples to any obstacle [m]; inf without any.
    max_pose_error, max_yaw_error : float
        Largest gap between a sample's pose and the verifier's own integration of the controls
        held from the sample before [m, rad].
    end_error_xy, end_error_yaw : float
        Of the last pose from the closest parked pose [m, rad].
    duration : float
        Seconds from the first sample to the last.
    """

    ok: bool
    violations: tuple[str, ...]
    min_clearance: float
    max_pose_error: float
    max_yaw_error: float
    end_error_xy: float
    end_error_yaw: float
    duration: float


def _traj_fail(violations: list[str]) -> TrajectoryVerification:
    nan = float("nan")
    return TrajectoryVerification(False, tuple(violations), nan, nan, nan, nan, nan, nan)


def _as_trajectory(trajectory: object) -> tuple[dict | None, str]:
    """The trajectory's columns as finite float arrays of one length, or None and the reason."""
    cols = {}
    for name in _TRAJ_COLUMNS:
        value = getattr(trajectory, name, None)
        if value is None:
            return None, f"trajectory.{name}: missing"
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return None, f"trajectory.{name}: must be an array of numbers"
        if arr.ndim != 1 or arr.size < 1:
            return None, f"trajectory.{name}: must be a 1-d array with at least one sample"
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            return None, f"sample {bad[0]}: {name} is NaN or infinite"
        cols[name] = arr
    sizes = {len(a) for a in cols.values()}
    if len(sizes) != 1:
        return None, f"trajectory: arrays of different lengths {sorted(sizes)}"
    return cols, ""


def _integrate(p0: np.ndarray, v0: np.ndarray, a: np.ndarray, phi0: np.ndarray, w: np.ndarray,
               dt: np.ndarray, n: np.ndarray, wheelbase: float) -> np.ndarray:  # fmt: skip
    """The verifier's own integration of the bicycle model over each interval: RK4 in ``n[i]``
    equal sub-steps from pose ``p0[i]`` with ``v = v0 + a tau`` and ``phi = phi0 + w tau``.
    Returns the dense poses, interval after interval, each interval's start included and its
    end (``n[i] + 1`` poses per interval)."""
    idx = np.repeat(np.arange(len(n)), n + 1)
    out = np.empty((idx.size, 3))
    first = np.cumsum(n + 1) - (n + 1)
    out[first] = p0
    h = dt / n
    state = p0.copy()

    def f(st: np.ndarray, tau: np.ndarray, rows: np.ndarray) -> np.ndarray:
        v = v0[rows] + a[rows] * tau
        k = np.tan(phi0[rows] + w[rows] * tau) / wheelbase
        return np.column_stack((v * np.cos(st[:, 2]), v * np.sin(st[:, 2]), v * k))

    for j in range(1, int(n.max()) + 1):
        rows = np.flatnonzero(n >= j)
        st, hh = state[rows], h[rows][:, None]
        tau = (j - 1) * h[rows]
        k1 = f(st, tau, rows)
        k2 = f(st + 0.5 * hh * k1, tau + 0.5 * h[rows], rows)
        k3 = f(st + 0.5 * hh * k2, tau + 0.5 * h[rows], rows)
        k4 = f(st + hh * k3, tau + h[rows], rows)
        state[rows] = st + hh * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        out[first[rows] + j] = state[rows]
    return out


def _traj_limits(c: dict, vehicle: Vehicle) -> list[str]:
    out = []
    checks = (("v", vehicle.max_speed, "speed"), ("a", vehicle.max_accel, "acceleration"),
              ("steer", vehicle.max_steer, "steering"),
              ("steer_rate", vehicle.max_steer_rate, "steering rate"))  # fmt: skip
    for name, limit, word in checks:
        over = np.flatnonzero(np.abs(c[name]) > limit * (1.0 + _LIMIT_SLACK) + _LIMIT_SLACK)
        for i in over[:3]:
            out.append(f"sample {i}: {word} {c[name][i]:.6g} exceeds the limit {limit:g}")
        if over.size > 3:
            out.append(f"... {word} over the limit at {over.size - 3} more samples")
    return out


def _traj_timing(c: dict, dt_max: float) -> list[str]:
    out = []
    dt = np.diff(c["t"])
    for i in np.flatnonzero(dt <= 0)[:3]:
        out.append(f"interval {i}: time does not increase ({c['t'][i]:.6g} -> {c['t'][i + 1]:.6g} s)")
    for i in np.flatnonzero(dt > dt_max + 1e-9)[:3]:
        out.append(f"interval {i}: samples {dt[i]:.4g} s apart (at most {dt_max:g} s)")
    held_v = c["v"][:-1] + c["a"][:-1] * dt
    held_p = c["steer"][:-1] + c["steer_rate"][:-1] * dt
    for i in np.flatnonzero(np.abs(held_v - c["v"][1:]) > _HOLD_TOL)[:3]:
        out.append(f"interval {i}: speed {c['v'][i + 1]:.6g} is not the held acceleration's {held_v[i]:.6g}")
    for i in np.flatnonzero(np.abs(held_p - c["steer"][1:]) > _HOLD_TOL)[:3]:
        out.append(f"interval {i}: steering {c['steer'][i + 1]:.6g} is not the held rate's {held_p[i]:.6g}")
    for i in np.flatnonzero(c["v"][:-1] * c["v"][1:] < 0)[:3]:
        out.append(f"interval {i}: changes direction without stopping at a sample")
    if abs(c["v"][0]) > _REST_TOL:
        out.append(f"sample 0: not at rest (v = {c['v'][0]:.6g} m/s)")
    if abs(c["v"][-1]) > _REST_TOL:
        out.append(f"sample {len(dt)}: not at rest at the end (v = {c['v'][-1]:.6g} m/s)")
    return out


def _sweep_bound(c: dict, vehicle: Vehicle, n: np.ndarray) -> np.ndarray:
    """Per interval, how far a body point strays from the chord between two dense samples:
    ``h^2 / 8`` times a bound on its acceleration (module docstring of the trajectory section)."""
    dt = np.diff(c["t"])
    h = dt / n
    v = np.maximum(np.abs(c["v"][:-1]), np.abs(c["v"][1:]))
    phi = np.maximum(np.abs(c["steer"][:-1]), np.abs(c["steer"][1:]))
    kap = np.tan(np.minimum(phi, 1.5)) / vehicle.wheelbase
    kdot = np.abs(c["steer_rate"][:-1]) / np.cos(np.minimum(phi, 1.5)) ** 2 / vehicle.wheelbase
    rear, front, half = _body(vehicle, 0.0)
    rho = math.hypot(max(rear, front), half)
    acc = np.abs(c["a"][:-1])
    bound = acc + v * v * kap + (acc * kap + v * kdot) * rho + v * v * kap * kap * rho
    return h * h / 8.0 * bound


def verify_trajectory(
    scenario: Scenario,
    trajectory: object,
    *,
    goal_tolerance_xy: float = 0.1,
    goal_tolerance_yaw: float = math.radians(2.0),
    dt_max: float = 0.1,
    pose_tolerance: float = 0.01,
    yaw_tolerance: float = 0.01,
    resolution: float = 0.01,
    margin: float = 0.0,
    max_violations: int = 20,
) -> TrajectoryVerification:
    """Check a timed trajectory against the scenario and its car's limits, trusting nothing else.

    The contract (any object with arrays ``t, x, y, yaw, v, a, steer, steer_rate``): samples at
    most ``dt_max`` apart in increasing time; from sample ``i`` to ``i + 1`` the acceleration
    ``a[i]`` and steering rate ``steer_rate[i]`` are held, so ``v`` and ``steer`` change by them
    (to 1e-6), and the pose at ``i + 1`` is within ``pose_tolerance`` / ``yaw_tolerance`` of the
    verifier's own integration of the bicycle model (RK4) from sample ``i``; ``|v|``, ``|a|``,
    ``|steer|`` and ``|steer_rate|`` within ``scenario.vehicle``'s limits at every sample; at rest
    at the start, at the end and at every direction change (no interval reverses); the first pose
    the scenario's start, the last within the goal tolerance of a parked pose.

    Collision: every interval is integrated again in sub-steps over which no body point moves more
    than ``resolution``; the area swept between two sub-steps is covered by the convex hull of the
    two body rectangles grown by how far a point's path can stray from its chord (``h^2 / 8``
    times a bound on the acceleration of any body point, from the speed, acceleration, curvature
    and steering rate) plus ``margin``, and checked against the obstacles and bounds with shapely,
    as for paths. The integration starts each interval from the reported pose, so a car that
    executes the controls from any sample is checked, not only the reported poses.

    Returns
    -------
    TrajectoryVerification
        Malformed input gives ``ok=False`` with a violation saying why, never an exception.
    """
    _check_settings(goal_tolerance_xy, goal_tolerance_yaw, resolution, margin, max_violations)
    c, why = _as_trajectory(trajectory)
    if c is None:
        return _traj_fail([why])
    v = scenario.vehicle
    poses = np.column_stack((c["x"], c["y"], c["yaw"]))
    tol = _tolerances(poses, v.step)
    violations, e_xy, e_yaw = _check_ends(scenario, poses, goal_tolerance_xy, goal_tolerance_yaw, tol)
    violations = _unresolved(tol) + violations
    violations += _traj_timing(c, dt_max) + _traj_limits(c, v)
    duration = float(c["t"][-1] - c["t"][0])
    clearance, pose_err, yaw_err = math.inf, 0.0, 0.0
    if len(poses) > 1 and not any(s.startswith("interval") and "time" in s for s in violations):
        dt = np.diff(c["t"])
        rear, front, half = _body(v, margin)
        reach = math.hypot(max(rear, front), half)
        speed = np.maximum(np.abs(c["v"][:-1]), np.abs(c["v"][1:]))
        phi = np.minimum(np.maximum(np.abs(c["steer"][:-1]), np.abs(c["steer"][1:])), 1.5)
        kap = np.tan(phi) / v.wheelbase
        travel = speed * dt * (1.0 + kap * reach)
        n = np.clip(np.ceil(travel / resolution), 1, _MAX_SAMPLES).astype(np.int64)
        n = np.maximum(n, np.ceil(dt / 0.02).astype(np.int64))  # RK4 steps of at most 20 ms
        dense = _integrate(poses[:-1], c["v"][:-1], c["a"][:-1], c["steer"][:-1], c["steer_rate"][:-1], dt, n,
                           v.wheelbase)  # fmt: skip
        ends = np.cumsum(n + 1) - 1
        gap = np.hypot(*(dense[ends, :2] - poses[1:, :2]).T)
        dyaw = np.abs(_wrap(dense[ends, 2] - poses[1:, 2]))
        pose_err, yaw_err = float(gap.max()), float(dyaw.max())
        for i in np.flatnonzero((gap > pose_tolerance) | (dyaw > yaw_tolerance))[:3]:
            violations.append(f"interval {i}: the held controls end {gap[i]:.3g} m and {dyaw[i]:.3g} rad "
                              f"from sample {i + 1}")  # fmt: skip
        sweep, clearance = _sweep_trajectory(scenario, dense, n, _sweep_bound(c, v, n) + margin)
        violations += sweep
    if len(violations) > max_violations:
        rest = len(violations) - max_violations
        violations = violations[:max_violations] + [f"... and {rest} more violations"]
    return TrajectoryVerification(not violations, tuple(violations), clearance, pose_err, yaw_err, e_xy,
                                  e_yaw, duration)  # fmt: skip


def _sweep_trajectory(
    scenario: Scenario, dense: np.ndarray, n: np.ndarray, grow: np.ndarray
) -> tuple[list[str], float]:
    """Collisions and bounds of the dense poses (``n[i] + 1`` per interval), hulls of consecutive
    sub-step rectangles grown by ``grow[i]``; the clearance at the dense poses."""
    v = scenario.vehicle
    first = np.cumsum(n + 1) - (n + 1)
    pair = np.concatenate([np.arange(f, f + k) for f, k in zip(first, n, strict=True)])
    interval = np.repeat(np.arange(len(n)), n)
    rear, front, half = _body(v, 0.0)
    g = grow[interval]
    pts = np.concatenate((_corners(dense[pair], rear + g, front + g, half + g),
                          _corners(dense[pair + 1], rear + g, front + g, half + g)), axis=1)  # fmt: skip
    out = []
    if scenario.bounds is not None:
        xmin, xmax = scenario.bounds[0] - _BOUNDS_TOL, scenario.bounds[1] + _BOUNDS_TOL
        ymin, ymax = scenario.bounds[2] - _BOUNDS_TOL, scenario.bounds[3] + _BOUNDS_TOL
        outside = np.any((pts[..., 0] < xmin) | (pts[..., 0] > xmax) | (pts[..., 1] < ymin)
                         | (pts[..., 1] > ymax), axis=1)  # fmt: skip
        out += [f"interval {i}: swept footprint leaves the bounds" for i in np.unique(interval[outside])[:5]]
    if not scenario.obstacles:
        return out, math.inf
    tree = shapely.STRtree([shapely.Polygon(p) for p in scenario.obstacles])
    t = g + _TOUCH  # touching, even up to rounding, counts as a collision
    touch = np.concatenate((_corners(dense[pair], rear + t, front + t, half + t),
                            _corners(dense[pair + 1], rear + t, front + t, half + t)), axis=1)  # fmt: skip
    hulls = shapely.convex_hull(shapely.linestrings(touch))
    hit_pair, hit_obs = tree.query(hulls, predicate="intersects")
    hits = np.unique(np.column_stack((interval[hit_pair], hit_obs)), axis=0)
    out += [f"interval {i}: swept footprint hits obstacle {j}" for i, j in hits[:10]]
    return out, _clearance(tree, dense, dense[first], v)
