"""The trajectory stage: a path of arcs in, a timed trajectory within the car's limits out.

Every planner's path goes through :func:`make_trajectory` (the model-based planner and basic RRT
in :mod:`parkplan.planning.planner`, Hybrid A* and OMPL in theirs), so trajectories compare like
with like. The stage times the path as :mod:`parkplan.trajectory.profile` describes: steering
ramps where the steering changes little between two steps and both steps clear the obstacles by
the ramp's largest deviation, stops (with the wheels turned at rest) everywhere else and at every
direction change, and the fastest speed profile within ``max_speed``, ``max_accel`` and
``max_steer_rate`` (:class:`~parkplan.geometry.vehicle.Vehicle`) between the stops.

Before timing, the steering-rate pass (:mod:`parkplan.trajectory.steer_pass`, when
``TrajectorySettings.steer_pass``) smooths the curvature of every gear run, its ends held: the
result is a path of arcs like any other (every motion checked against the obstacles), with fewer
and smaller steering jumps, so fewer stops and faster ramps, and the stage times it instead of the
path (``python benchmarks/trajectory.py --variants`` times both: the pass's was never the slower
one over the built-in lots' and the TPCAP cases' plans).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan.checks import flag, integer, non_negative, one_of, positive, setting, validate
from parkplan.geometry.collision import CollisionModel, arcs_free, motion_free
from parkplan.geometry.poses import compose, inverse
from parkplan.geometry.replay import replay_arcs
from parkplan.geometry.vehicle import Vehicle
from parkplan.trajectory.profile import caps, knot_speeds, phases, pieces, ramp_deviation, sample
from parkplan.trajectory.steer_pass import PassParams, fit_run, steer_pass
from parkplan.world.result import Path
from parkplan.world.scenario import Scenario
from parkplan.world.trajectory import Trajectory, arc_lengths

PROFILES = ("fastest", "comfort")


@dataclass(frozen=True)
class TrajectorySettings:
    """Parameters of the trajectory stage (module docstring).

    Parameters
    ----------
    enabled : bool
        Make a trajectory for every successful plan.
    dt_max : float
        Largest time between two samples [s].
    ramp_max_steer : float
        Largest steering change [rad] between two steps that is ramped while moving; larger ones
        are stops. The ramps' obstacle check grows the body by the deviation of a ramp this large.
    profile : {"fastest", "comfort"}
        "fastest": time-optimal within the car's limits; "comfort": the same with ``comfort``
        times the speed, acceleration and steering-rate limits.
    comfort : float
        Share of the limits the comfort profile uses.
    steer_pass : bool
        Run the steering-rate pass (module docstring) and time its path instead of the planner's.
    pass_ramp_steer : float
        The pass checks its motions with the margin a ramp of this steering change needs.
    pass_weight : float
        How strongly the pass keeps each run near the path where nothing collides (``lambda``,
        [1/m^4], :mod:`parkplan.trajectory.steer_pass`): smaller spreads curvature jumps further
        and straightens the path's meanders more. Over the built-in lots and the TPCAP cases the
        median duration over its bound falls from 0.05 down to about 1e-4 and hardly below it
        (``python benchmarks/trajectory.py`` with each value).
    pass_stiff_weight : float
        Where the pass kept some of a run's own motions (every round from ``pass_weight`` collided
        somewhere), it also smooths the whole run from this ``lambda`` and keeps the faster of the
        two by the profile's estimate: a run kept close to the path everywhere may fit where a
        loose one, pushed against the obstacles in one place after another, does not. At most
        ``pass_weight``: not tried.
    pass_raise_by, pass_raise_reach, pass_rounds : float, int, int
        Around a collision ``lambda`` is multiplied by ``pass_raise_by`` over ``pass_raise_reach``
        poses either side, and the run solved again, at most ``pass_rounds`` times in all.
    pass_end_weight : float
        Each gear run is also smoothed with its curvature at direction changes drawn halfway to the
        next gear's with this weight (0: not), so that the wheels turn while the car brakes and
        speeds up, not all at rest; the run keeps whichever of the two is faster by the profile's
        estimate.
    pass_whole_pull_max : int
        A run of more motions is drawn together at its ends only: the braking distance from top
        speed at each end is smoothed again, not the whole run. That costs as much as the run's own
        pass and gains as much on such long runs (TPCAP case 19's 46 m), but less on short ones
        (the parallel lot's 8-15 m).
    pass_join_weight : float
        Where the pass keeps the path's own motions about a collision, how strongly the smoothed
        spans either side are drawn to their steering (so that they join without a jump).
    """

    enabled: bool = setting(True, flag)
    dt_max: float = setting(0.1, positive)
    ramp_max_steer: float = setting(0.8, positive)
    profile: str = setting("fastest", one_of(*PROFILES))
    comfort: float = setting(0.6, positive)
    steer_pass: bool = setting(True, flag)
    pass_ramp_steer: float = setting(0.2, positive)
    pass_weight: float = setting(1e-4, positive)
    pass_stiff_weight: float = setting(0.05, positive)
    pass_raise_by: float = setting(30.0, positive)
    pass_raise_reach: int = setting(15, integer(0))
    pass_rounds: int = setting(8, integer(1))
    pass_end_weight: float = setting(1.0, non_negative)
    pass_join_weight: float = setting(1.0, non_negative)
    pass_whole_pull_max: int = setting(200, integer(4))

    def __post_init__(self) -> None:
        validate(self, "trajectory.")
        if self.comfort > 1.0:
            raise ValueError(f"trajectory.comfort: must be at most 1, got {self.comfort!r}")


@dataclass(frozen=True)
class Limits:
    """The limits a trajectory is made for [m/s, m/s^2, rad, rad/s]."""

    max_speed: float
    max_accel: float
    max_steer: float
    max_steer_rate: float

    @classmethod
    def of(cls, vehicle: Vehicle, settings: TrajectorySettings) -> Limits:
        share = settings.comfort if settings.profile == "comfort" else 1.0
        return cls(share * vehicle.max_speed, share * vehicle.max_accel, vehicle.max_steer,
                   share * vehicle.max_steer_rate)  # fmt: skip

    def to_dict(self) -> dict:
        return {"max_speed": self.max_speed, "max_accel": self.max_accel, "max_steer": self.max_steer,
                "max_steer_rate": self.max_steer_rate}  # fmt: skip


def step_lengths(path: Path) -> np.ndarray:
    """Signed arc length of every step of ``path`` (negative in reverse) [m]."""
    return path.directions * arc_lengths(path.poses)


def body_reach(vehicle: Vehicle) -> float:
    """Distance from the rear axle to the body's farthest corner [m]."""
    front = vehicle.length - vehicle.rear_overhang
    return math.hypot(max(front, vehicle.rear_overhang), 0.5 * vehicle.width)


@njit(cache=True)
def _free_at_levels(grown, poses: np.ndarray, kappa: np.ndarray, s: np.ndarray, level: np.ndarray):
    """Per step: free with the body grown as ``grown[level]`` (every step with a level of -1 or
    beyond ``grown`` counts as free: it needs no check)."""
    out = np.ones(s.shape[0], dtype=np.bool_)
    for k in range(s.shape[0]):
        if 0 <= level[k] < len(grown):
            out[k] = motion_free(grown[level[k]], poses[k, 0], poses[k, 1], poses[k, 2], kappa[k], s[k])
    return out


def ramp_margin(vehicle: Vehicle, settings: TrajectorySettings, dphi: float | None = None) -> float:
    """The extra margin [m] a ramp of ``dphi`` (default ``ramp_max_steer``) needs: its largest
    deviation from the arcs (:func:`~parkplan.trajectory.profile.ramp_deviation`) at the steepest
    curvature change."""
    phi = vehicle.max_steer
    dphi = settings.ramp_max_steer if dphi is None else dphi
    d_kappa = (math.tan(phi) - math.tan(max(phi - dphi, -phi))) / vehicle.wheelbase
    return ramp_deviation(d_kappa, 0.5 * vehicle.step, body_reach(vehicle)) + 1e-6


#: Shares of the full ramp margin a junction is checked with, by the deviation its ramp needs.
MARGIN_LEVELS = (1 / 64, 1 / 32, 1 / 16, 1 / 8, 1 / 4, 1 / 2, 1.0)


def ramped_junctions(path: Path, model: CollisionModel, vehicle: Vehicle, settings: TrajectorySettings):
    """Which junctions are ramps (module docstring of :mod:`parkplan.trajectory.profile`): one
    gear on both sides, a steering change of at most ``ramp_max_steer``, and both steps free with
    the margin the ramp's deviation needs (the least of :data:`MARGIN_LEVELS` of the full ramp
    margin that covers it; none where the curvature does not change). Returns (ramped, signed step
    lengths, curvatures)."""
    s = step_lengths(path)
    kappa = np.tan(path.steering) / vehicle.wheelbase
    if len(s) < 2:
        return np.zeros(0, dtype=bool), s, kappa
    same_gear = path.directions[1:] == path.directions[:-1]
    small = np.abs(np.diff(path.steering)) <= settings.ramp_max_steer
    half = 0.5 * np.minimum(np.abs(s[1:]), np.abs(s[:-1]))
    need = ramp_deviation(np.diff(kappa), half, body_reach(vehicle))  # per junction [m]
    full = ramp_margin(vehicle, settings)
    level = np.searchsorted(np.array(MARGIN_LEVELS) * full, need - 1e-15)  # 0.. len: the level that covers
    level = np.where(need <= 0.0, -1, level)  # no change of curvature: nothing to check
    per_step = np.full(len(s), -1)
    per_step[:-1] = level
    per_step[1:] = np.maximum(per_step[1:], level)
    possible = same_gear & small
    beside = np.zeros(len(s), dtype=bool)  # a step beside a junction that may be ramped
    beside[:-1] |= possible
    beside[1:] |= possible
    per_step[~beside] = -1
    grown = tuple(model._replace(body=model.body + np.array([0.0, 0.0, 0.0, share * full]))
                  for share in MARGIN_LEVELS)  # fmt: skip
    free = _free_at_levels(grown, np.ascontiguousarray(path.poses), kappa, s, per_step)
    covered = level < len(MARGIN_LEVELS)
    return possible & covered & free[1:] & free[:-1], s, kappa


def time_path(
    path: Path, model: CollisionModel, vehicle: Vehicle, settings: TrajectorySettings
) -> Trajectory:
    """The trajectory of ``path`` (module docstring), in the path's frame; the car starts at rest
    with the first step's steering."""
    lim = Limits.of(vehicle, settings)
    if path.n_steps == 0:
        z = np.zeros(1)
        p = path.poses[0]
        return Trajectory(z, p[:1].copy(), p[1:2].copy(), p[2:3].copy(), z, z, z, z, lim.to_dict())
    ramped, s, kappa = ramped_junctions(path, model, vehicle, settings)
    length, k0, k1, dirs, stop = pieces(s, kappa, ramped)
    cap = caps(length, k0, k1, lim.max_speed, lim.max_steer_rate, vehicle.wheelbase)
    knots = knot_speeds(length, cap, stop, lim.max_accel)
    ph = phases(length, cap, knots, lim.max_accel)
    start = np.ascontiguousarray(path.poses[0], dtype=float)
    rows = sample(start, length, k0, k1, dirs, stop, *ph, vehicle.wheelbase, lim.max_steer_rate,
                  settings.dt_max, float(path.steering[0]))  # fmt: skip
    return Trajectory(*(np.ascontiguousarray(rows[:, i]) for i in range(8)), limits=lim.to_dict())


def planned_speeds(s: np.ndarray, lim: Limits) -> np.ndarray:
    """The speed planned at the middle of each motion [m/s] before the steering is known: the top
    speed, or less near the ends of its gear run, where the car speeds up from rest or brakes to
    rest at ``max_accel``."""
    ell = np.abs(s)
    d = s > 0
    cut = np.flatnonzero(d[1:] != d[:-1]) + 1
    out = np.empty(len(s))
    for seg in np.split(np.arange(len(s)), cut):
        mid = np.cumsum(ell[seg]) - 0.5 * ell[seg]  # from the run's start to each motion's middle
        room = np.minimum(mid, np.sum(ell[seg]) - mid)
        out[seg] = np.minimum(lim.max_speed, np.sqrt(2.0 * lim.max_accel * room))
    return out


def pass_params(vehicle: Vehicle, settings: TrajectorySettings) -> PassParams:
    """The steering pass's parameters for this car and these settings."""
    st, lim = settings, Limits.of(vehicle, settings)
    return PassParams(float(vehicle.max_curvature), float(st.pass_weight), float(st.pass_stiff_weight),
                      float(st.pass_raise_by),
                      int(st.pass_raise_reach), int(st.pass_rounds), float(st.pass_join_weight),
                      float(st.pass_end_weight), float(vehicle.wheelbase), float(lim.max_speed),
                      float(lim.max_accel), float(lim.max_steer_rate), float(st.ramp_max_steer),
                      int(st.pass_whole_pull_max), 30, 1e-8)  # fmt: skip


#: Steps shorter than this [m] are merged into a neighbour of the same gear before the steering
#: pass (:func:`refine`): the pass's fit divides by the squared step lengths.
MIN_PASS_STEP = 0.01


def refine(path: Path, model: CollisionModel, vehicle: Vehicle, settings: TrajectorySettings) -> Path | None:
    """The path after the steering-rate pass (:mod:`parkplan.trajectory.steer_pass`), or None if
    the pass smoothed no run (or its fit found no finite answer).

    Steps shorter than ``MIN_PASS_STEP`` (a word piece of a few millimetres, a path rebuilt from
    another planner's states) are merged first into the next step of the same gear, or the one
    before at the end of a gear run, with the curvature that keeps their turn: the pass then sees
    no step much shorter than the others, and every gear run still starts and ends where it did.
    """
    kappa = np.tan(path.steering) / vehicle.wheelbase
    poses, s, kappa = _merge_short(np.asarray(path.poses, dtype=float), step_lengths(path), kappa)
    with np.errstate(all="ignore"):
        try:
            return _refined(poses, s, kappa, model, vehicle, settings)
        except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError):  # a fit with no answer
            return None


def _merge_short(poses: np.ndarray, s: np.ndarray, kappa: np.ndarray):
    """``poses``, ``s``, ``kappa`` with steps shorter than ``MIN_PASS_STEP`` merged (:func:`refine`)."""
    if len(s) == 0 or np.abs(s).min() >= MIN_PASS_STEP:
        return poses, s, kappa  # the usual case: nothing to merge
    groups: list[list[int]] = []
    for i in range(len(s)):
        same_gear = groups and np.sign(s[groups[-1][0]]) == np.sign(s[i])
        if same_gear and abs(s[groups[-1]].sum()) < MIN_PASS_STEP:
            groups[-1].append(i)  # the group so far is too short: this step joins it
        else:
            groups.append([i])
        last_of_run = i == len(s) - 1 or np.sign(s[i + 1]) != np.sign(s[i])
        short = abs(s[groups[-1]].sum()) < MIN_PASS_STEP
        if last_of_run and short and len(groups) > 1 and np.sign(s[groups[-2][0]]) == np.sign(s[i]):
            tail = groups.pop()  # a short end of a run joins the step before (popped first: with
            groups[-1] += tail  # ``groups[-2] += groups.pop()`` the target was taken before the pop)
    if len(groups) == len(s):
        return poses, s, kappa
    starts = [g[0] for g in groups]
    length = np.array([s[g].sum() for g in groups])
    turn = np.array([(kappa[g] * s[g]).sum() for g in groups])
    return np.vstack((poses[starts], poses[-1:])), length, turn / length


def _refined(poses, s, kappa, model, vehicle, settings) -> Path | None:
    """:func:`refine` on the (merged) steps."""
    kappa = np.ascontiguousarray(kappa)
    poses = np.ascontiguousarray(poses)
    margin = ramp_margin(vehicle, settings, settings.pass_ramp_steer)
    grown = model._replace(body=model.body + np.array([0.0, 0.0, 0.0, margin]))
    lim = Limits.of(vehicle, settings)
    params = pass_params(vehicle, settings)
    speed = planned_speeds(s, lim)
    wj = 0.5 * (speed[1:] + speed[:-1]) / vehicle.max_speed + 0.01  # at the junctions
    # The runs end within 1e-8 m of the path's poses, so the pass checks its own motions with 1e-6 m
    # more margin than the model at least: they stay free replayed from the ends the runs reach. The
    # path's motions it kept are replayed from there and checked again.
    tight = model._replace(body=model.body + np.array([0.0, 0.0, 0.0, 1e-6]))
    wj = np.ascontiguousarray(wj)
    new_k, new_s, checked, changed, _ = steer_pass(grown, tight, poses, s, kappa, wj, params)
    if not changed or not (np.isfinite(new_k).all() and np.isfinite(new_s).all()):
        return None
    new_p = replay_arcs(poses[0], new_k, new_s)
    kept = np.flatnonzero(~checked)
    if kept.size and not arcs_free(model, new_p[kept], new_k[kept], new_s[kept]).all():
        return None
    dirs = np.where(new_s > 0, 1, -1).astype(np.int64)
    return Path(new_p, dirs, np.arctan(new_k * vehicle.wheelbase), np.zeros(len(dirs), dtype=np.int64))


class Arrival(NamedTuple):
    """Where a trajectory must end: within ``tol_xy`` [m] and ``tol_yaw`` [rad] of one of the
    ``parked`` poses (k, 3), in the frame the path is planned in."""

    parked: np.ndarray
    tol_xy: float
    tol_yaw: float

    def reached(self, x: float, y: float, yaw: float) -> bool:
        d_xy = np.hypot(self.parked[:, 0] - x, self.parked[:, 1] - y)
        d_yaw = np.abs(np.angle(np.exp(1j * (self.parked[:, 2] - yaw))))
        return bool(np.any((d_xy <= self.tol_xy - 1e-9) & (d_yaw <= self.tol_yaw - 1e-9)))


def land(path: Path, traj: Trajectory, model: CollisionModel, vehicle: Vehicle,
         settings: TrajectorySettings, arrival: Arrival) -> Trajectory:  # fmt: skip
    """``traj`` (timed from ``path``), or where it misses ``arrival``, the trajectory of ``path``
    with its last gear run fitted to end a little off the path's end, so that the trajectory ends
    there instead.

    A trajectory ramps the steering between steps, so it drifts from the path's arcs by about a
    tenth of a millimetre; a path that ends right at the edge of the goal tolerance can then end
    just outside it. The drift of the last run hardly changes when the run's end moves by as much,
    so aiming the run at the path's end moved back by the drift (twice at most) lands the
    trajectory on the path's end. Returns ``traj`` itself if that fails (the verifier then says
    where it ends)."""
    poses = np.ascontiguousarray(path.poses, dtype=float)
    s = step_lengths(path)
    kappa = np.ascontiguousarray(np.tan(path.steering) / vehicle.wheelbase)
    cut = np.flatnonzero(np.diff(path.directions)) + 1
    c = int(cut[-1]) if cut.size else 0
    if len(s) - c < 2:
        return traj
    params = pass_params(vehicle, settings)
    end = poses[-1]
    aim = end.copy()
    best = traj
    for _ in range(2):
        drift = compose(*inverse(*end), best.x[-1], best.y[-1], best.yaw[-1])  # the end = end * drift
        aim = np.array(compose(*aim, *inverse(*drift)))
        ok, k, seg = fit_run(poses[c], aim, kappa[c:], s[c:], float(np.abs(s).max()), params)
        if not ok:
            return traj
        new_p = np.vstack((poses[:c], replay_arcs(poses[c], k, seg)))
        if not arcs_free(model, np.ascontiguousarray(new_p[c:]), k, seg).all():
            return traj
        dirs = np.r_[path.directions[:c], np.where(seg > 0, 1, -1)].astype(np.int64)
        steer = np.r_[path.steering[:c], np.arctan(k * vehicle.wheelbase)]
        landed = Path(new_p, dirs, steer, np.zeros(len(dirs), dtype=np.int64))
        best = time_path(landed, model, vehicle, settings)
        if arrival.reached(best.x[-1], best.y[-1], best.yaw[-1]):
            return best
    return traj


def timed_trajectory(path: Path, model: CollisionModel, vehicle: Vehicle, settings: TrajectorySettings,
                     stats, arrival: Arrival | None = None) -> Trajectory | None:  # fmt: skip
    """:func:`make_trajectory` for a planner: None where the settings turn the stage off, its time
    added to ``stats.trajectory_time_s`` (a :class:`~parkplan.world.result.PlanStats`)."""
    if not settings.enabled:
        return None
    with stats.timed("trajectory_time_s"):
        return make_trajectory(path, model, vehicle, settings, arrival)


def trajectory_of(scenario: Scenario, path: Path, settings: TrajectorySettings | None = None, *,
                  margin: float = 0.0, goal_tolerance_xy: float = 0.1,
                  goal_tolerance_yaw: float = math.radians(2.0)) -> Trajectory:  # fmt: skip
    """The trajectory stage for a path in ``scenario``'s frame, from any planner: checked against
    the scenario's obstacles and bounds with ``margin``, landed within the goal tolerances.

    Examples
    --------
    >>> import parkplan
    >>> sc = parkplan.echelon_lot()
    >>> path = parkplan.plan(sc, seed=0).path  # or a Path of your own planner's poses
    >>> tr = parkplan.trajectory_of(sc, path)
    >>> parkplan.verify_trajectory(sc, tr).ok
    True
    """
    from parkplan.geometry.collision import CollisionChecker

    checker = CollisionChecker(scenario.obstacles, scenario.vehicle, scenario.bounds, margin)
    arrival = Arrival(scenario.parked_poses(), goal_tolerance_xy, goal_tolerance_yaw)
    return make_trajectory(path, checker.model, scenario.vehicle, settings, arrival)


def check_trajectory_limits(vehicle: Vehicle, settings: TrajectorySettings) -> None:
    """Refuse, before any planning, a car whose limits the stage cannot keep (a jerk limit)."""
    if settings.enabled and vehicle.max_jerk is not None:
        raise ValueError("vehicle.max_jerk: the trajectory stage does not limit the jerk yet; leave it unset "
                         "(or turn the stage off)")


def make_trajectory(
    path: Path,
    model: CollisionModel,
    vehicle: Vehicle,
    settings: TrajectorySettings | None = None,
    arrival: Arrival | None = None,
) -> Trajectory:
    """The trajectory stage (module docstring) for ``path``, checked against ``model``, ending in
    ``arrival`` where the path does (:func:`land`).

    Raises
    ------
    ValueError
        If the car has a jerk limit (``vehicle.max_jerk``): the stage cannot keep one yet.
    """
    s = settings or TrajectorySettings()
    check_trajectory_limits(vehicle, s)
    refined = refine(path, model, vehicle, s) if s.steer_pass and path.n_steps >= 2 else None
    driven = path if refined is None else refined
    best = time_path(driven, model, vehicle, s)
    if arrival is not None and not arrival.reached(best.x[-1], best.y[-1], best.yaw[-1]):
        best = land(driven, best, model, vehicle, s, arrival)
    return best
