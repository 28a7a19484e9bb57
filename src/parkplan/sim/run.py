"""One closed-loop run: plan, drive the plan with the simulated car, replan on the way, park.

The loop, at the car's control rate (:class:`~parkplan.sim.car.CarSettings`):

1. events: an obstacle that appears (:class:`Appearance`) joins the world and, in a lot the car
   knows, its map at once; if it lies on the rest of the trajectory, the car stops and replans;
2. the car measures its pose and odometry and updates its estimate
   (:mod:`parkplan.sim.estimator`);
3. replanning: when the tracking error passes ``replan_lateral`` or ``replan_heading``, on the
   ``replan_every_s`` timer, for a blocked path, or when the car stopped at the end out of the goal
   tolerance, the car stops, then :meth:`~parkplan.planning.planner.ParkingPlanner.replan` plans
   from its estimated pose (the target tree kept, the collision model rebuilt only when the
   obstacles changed); at most ``max_replans`` times. Where the planner's safety margin leaves
   no way out of where the car stands (``invalid_start``), it plans from there with each of
   ``fallback_margins`` in turn, and the guard keeps to that plan's margin;
4. the guard: when the body, over the distance the car needs to stop (``guard_s`` of travel and
   the braking distance) along the run it drives, would come within ``guard_margin`` of a known
   obstacle, the car stops and replans (an emergency brake); every stop for a replan keeps
   steering along the run until the car stands;
5. a moving obstacle (:class:`Mover`) within ``wait_distance`` of the path ahead, now or within
   ``wait_horizon_s``, makes the car stop and wait;
6. the tracking controller (:mod:`parkplan.sim.controller`) commands speed and steering, and the
   car moves; a body that touches an obstacle (true world, movers included) or reaches out of
   the lot's bounds ends the run as a collision.

``max_speed`` caps the speed of the plans the car drives (and the car), below the car's own limit.

A run ends ``"parked"`` when the controller has finished the trajectory and the true pose is
within the goal tolerance (``goal_tolerance_xy``, ``goal_tolerance_yaw``) of a parked pose,
``"collision"``, or ``"gave_up"`` with the reason (no plan, out of replans, out of time). The
executed states are checked afterwards by :func:`parkplan.verify.verify_motion`, which trusts
neither the planner nor this loop.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import shapely

from parkplan.checks import each, in_range, integer, non_negative, optional, positive, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.slot_exit import ExitSettings
from parkplan.sim.car import Car, CarSettings
from parkplan.sim.controller import Command, ControllerSettings, Tracker
from parkplan.sim.estimator import EstimatorSettings, PoseEstimate
from parkplan.world.result import PlanResult, Status
from parkplan.world.scenario import Scenario

#: The planner of a closed-loop run: a 5 cm safety margin for the tracking error, and plans that end
#: within 4 cm and 1 degree of the goal, so that the car, tracking them to a few centimetres, parks
#: within the run's tolerance (0.1 m, 2 degrees) rather than on its edge. No driver's exit
#: (planning/slot_exit.py): its moves end against the margin, and a car tracking them with pose
#: noise 1 ran out of replans or time, or touched a car, in more generated parallel lots than
#: without it (benchmarks/closed_loop.py: 94 of 100 parked and 1 collision with 5 cm more margin
#: for the exit, against 95 and none without).
CLOSED_LOOP_PLANNER = PlannerSettings(
    safety_margin=0.05, goal_tolerance_xy=0.04, goal_tolerance_yaw=math.radians(1.0),
    exit=ExitSettings(enabled=False),
)


@dataclass(frozen=True)
class SimSettings:
    """A closed-loop run's parts and thresholds (module docstring)."""

    car: CarSettings = field(default_factory=CarSettings)
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    planner: PlannerSettings = field(default_factory=lambda: CLOSED_LOOP_PLANNER)
    replan_lateral: float = setting(0.2, positive)
    replan_heading: float = setting(math.radians(8.0), positive)
    replan_every_s: float | None = setting(None, optional(positive))
    max_replans: int = setting(12, integer(0))
    time_limit_s: float = setting(240.0, positive)
    goal_tolerance_xy: float = setting(0.1, positive)
    goal_tolerance_yaw: float = setting(math.radians(2.0), positive)
    wait_distance: float = setting(4.0, non_negative)
    wait_horizon_s: float = setting(2.0, non_negative)
    margin: float = setting(0.0, in_range(0.0, 1.0))
    guard_s: float = setting(0.5, non_negative)
    guard_margin: float = setting(0.01, non_negative)
    fallback_margins: tuple[float, ...] = setting((0.02, 0.0), each(in_range(0.0, 1.0)))
    max_speed: float | None = setting(1.5, optional(positive))

    def __post_init__(self) -> None:
        validate(self, "sim.")


@dataclass(frozen=True)
class Appearance:
    """An obstacle that is not there until ``t`` [s] (a car pulling out, a cone put down)."""

    t: float
    polygon: np.ndarray


@dataclass(frozen=True)
class Mover:
    """A moving obstacle: ``polygon`` (where it is at ``t_start``) walking at ``velocity`` (vx, vy)
    [m/s] for ``duration`` seconds of walking; it is in the world from ``t_start`` until it has
    walked them (a pedestrian crossing). Like a pedestrian, it does not walk into the car: it
    pauses while its next step would come within ``keep_off`` of the car's body, and after
    ``patience`` seconds of that it turns back and leaves the way it came."""

    polygon: np.ndarray
    velocity: tuple[float, float]
    t_start: float
    duration: float
    keep_off: float = 0.3
    patience: float = 2.0

    def after(self, walked: float) -> np.ndarray:
        """Where it is after ``walked`` seconds of walking."""
        return np.asarray(self.polygon, dtype=float) + walked * np.asarray(self.velocity, dtype=float)


@dataclass
class Replan:
    """One plan of the run: when, why, from where, and what the planner said."""

    t: float
    reason: str
    pose: list[float]
    status: str
    time_s: float
    stop_reason: str


@dataclass
class SimRun:
    """A run's outcome and its record (module docstring)."""

    outcome: str
    reason: str
    t: np.ndarray
    states: np.ndarray  # (N, 5): x, y, yaw, v, steer (true)
    estimates: np.ndarray  # (N, 3)
    commands: np.ndarray  # (N, 2): v, steer
    phases: list[str]
    replans: list[Replan]
    final_error_xy: float
    final_error_yaw: float
    time_to_park_s: float | None
    waits_s: float
    min_clearance: float
    verified: bool
    violations: tuple[str, ...]
    plans: list[PlanResult] = field(default_factory=list, repr=False)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def parked(self) -> bool:
        return self.outcome == "parked"

    def to_dict(self) -> dict:
        """The run file's form (``parkplan simulate --out``)."""
        return {
            "outcome": self.outcome,
            "reason": self.reason,
            "time_to_park_s": self.time_to_park_s,
            "final_error_xy_m": self.final_error_xy,
            "final_error_yaw_rad": self.final_error_yaw,
            "min_clearance_m": self.min_clearance,
            "verified": self.verified,
            "violations": list(self.violations),
            "replans": [vars(r) for r in self.replans],
            "waits_s": self.waits_s,
            "states": {
                "t": self.t.tolist(),
                **{k: self.states[:, i].tolist() for i, k in enumerate(("x", "y", "yaw", "v", "steer"))},
            },
            "estimates": self.estimates.tolist(),
            "commands": {
                "v": self.commands[:, 0].tolist(),
                "steer": self.commands[:, 1].tolist(),
                "phase": self.phases,
            },
            **self.extra,
        }


def _rngs(seed: int | np.random.Generator | None) -> tuple[np.random.Generator, np.random.Generator]:
    """The car's noise and the planner's draws, from one seed (independent streams)."""
    if isinstance(seed, np.random.Generator):
        return seed, np.random.default_rng(seed.integers(2**63))
    car, plan = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(car), np.random.default_rng(plan)


class _World:
    """The true obstacles (and movers) for the collision test of the car's motion."""

    def __init__(self, obstacles: tuple[np.ndarray, ...], movers: tuple[Mover, ...],
                 bounds: tuple[float, float, float, float] | None = None) -> None:  # fmt: skip
        self.obstacles = list(obstacles)
        self.bounds = bounds
        self.movers = movers
        self.walked = [0.0] * len(movers)
        self.heading = [1.0] * len(movers)  # +1 on its way, -1 turned back
        self.blocked = [0.0] * len(movers)
        self._tree = shapely.STRtree([shapely.Polygon(p) for p in self.obstacles])

    def add(self, polygon: np.ndarray) -> None:
        self.obstacles.append(np.asarray(polygon, dtype=float))
        self._tree = shapely.STRtree([shapely.Polygon(p) for p in self.obstacles])

    def _present(self, k: int, t: float) -> bool:
        m = self.movers[k]
        return m.t_start <= t and 0.0 <= self.walked[k] < m.duration

    def movers_at(self, t: float) -> list[np.ndarray]:
        """The movers' polygons now."""
        return [m.after(self.walked[k]) for k, m in enumerate(self.movers) if self._present(k, t)]

    def predicted(self, t: float, horizon: np.ndarray, body: shapely.Polygon) -> list[np.ndarray]:
        """Where the movers will be over ``horizon`` (seconds from now) as they walk, each up to
        where it would stop for the car's body as it is now."""
        out = []
        for k, m in enumerate(self.movers):
            if not self._present(k, t):
                continue
            for h in horizon:
                p = m.after(min(self.walked[k] + self.heading[k] * h, m.duration))
                if h > 0 and shapely.Polygon(p).distance(body) <= m.keep_off:
                    break
                out.append(p)
        return out

    def walk(self, t: float, dt: float, body: shapely.Polygon) -> None:
        """Every mover present walks ``dt`` on, unless that step comes too near the car."""
        for k, m in enumerate(self.movers):
            if not self._present(k, t):
                continue
            step = shapely.Polygon(m.after(self.walked[k] + self.heading[k] * dt))
            if step.distance(body) > m.keep_off:
                self.walked[k] += self.heading[k] * dt
                continue
            self.blocked[k] += dt
            if self.blocked[k] > m.patience and self.heading[k] > 0:
                self.heading[k] = -1.0

    def hits(self, bodies: list[shapely.Polygon], t: float) -> str | None:
        """What the bodies touch (an obstacle, a mover, the lot's bounds), or None."""
        if len(self._tree.query(bodies, predicate="intersects")[0]):
            return "the body touched an obstacle"
        moving = [shapely.Polygon(p) for p in self.movers_at(t)]
        if any(b.intersects(m) for b in bodies for m in moving):
            return "the body touched a moving obstacle"
        return "the body left the lot's bounds" if _outside(bodies, self.bounds) else None


def _outside(bodies: list[shapely.Polygon], bounds: tuple[float, float, float, float] | None) -> bool:
    """Does any body reach out of ``bounds`` (which are walls to the car)?"""
    if bounds is None or not bodies:
        return False
    box = np.array([b.bounds for b in bodies])  # minx, miny, maxx, maxy of each
    xmin, xmax, ymin, ymax = bounds
    return bool(np.any((box[:, 0] < xmin) | (box[:, 2] > xmax) | (box[:, 1] < ymin) | (box[:, 3] > ymax)))


def _bodies(vehicle: Vehicle, poses: np.ndarray, margin: float = 0.0) -> list[shapely.Polygon]:
    return [shapely.Polygon(vehicle.footprint(p, margin)) for p in poses]


def _blocked(vehicle: Vehicle, path: np.ndarray, polygons: list[np.ndarray], margin: float) -> bool:
    """Does any of ``polygons`` touch the body at the poses ``path`` (every fifth, and the last)?"""
    if not polygons or len(path) == 0:
        return False
    picks = np.unique(np.append(np.arange(0, len(path), 5), len(path) - 1))
    tree = shapely.STRtree([shapely.Polygon(p) for p in polygons])
    return bool(len(tree.query(_bodies(vehicle, path[picks], margin), predicate="intersects")[0]))


class _Loop:
    """The state of one run while it goes (module docstring)."""

    def __init__(self, scenario: Scenario, s: SimSettings, seed, appearances, movers, car_start,
                 planner: bool = True) -> None:  # fmt: skip
        if s.max_speed is not None and s.max_speed < scenario.vehicle.max_speed:
            scenario = replace(scenario, vehicle=replace(scenario.vehicle, max_speed=s.max_speed))
        self.sc, self.s, self.vehicle = scenario, s, scenario.vehicle
        self.car_rng, self.plan_rng = _rngs(seed)
        self.world = _World(scenario.obstacles, tuple(movers), scenario.bounds)
        self.known = list(scenario.obstacles)
        self.appearances = sorted(appearances, key=lambda a: a.t)
        self.planner = ParkingPlanner(scenario, s.planner) if planner else None
        self.replans: list[Replan] = []
        self.plans: list[PlanResult] = []
        start = scenario.start if car_start is None else np.asarray(car_start, dtype=float)
        self.car = Car(self.vehicle, start, s.car, self.car_rng)
        self.estimate = PoseEstimate(self.car.measure(), self.vehicle, s.estimator)
        self.tracker: Tracker | None = None
        self.pending: str | None = None
        self.log: dict[str, list] = {"t": [], "states": [], "estimates": [], "commands": [], "phases": []}
        self.waits = 0.0
        self._guard_tree, self._guard_n = None, -1
        self.plan_margin = s.planner.safety_margin

    def plan(self, t: float, reason: str, pose: np.ndarray | None) -> PlanResult:
        t0 = time.perf_counter()
        if pose is None:
            result = self.planner.plan(self.plan_rng)
        else:
            result = self.planner.replan(pose, self.known_obstacles(), seed=self.plan_rng)
        start = self.planner.scenario.start
        result = self._with_fallback_margins(result, start)
        self.replans.append(
            Replan(
                t,
                reason,
                [float(u) for u in start],
                result.status.value,
                time.perf_counter() - t0,
                result.stats.stop_reason,
            )
        )
        self.plans.append(result)
        if result.success and result.trajectory is not None:
            self.tracker = Tracker(result.trajectory, self.vehicle, self.s.controller, self.s.car.speed_lag_s)
        else:
            self.tracker = None
        return result

    def _with_fallback_margins(self, result: PlanResult, start: np.ndarray) -> PlanResult:
        """Where the safety margin leaves the car no way out of where it stands
        (``invalid_start``: a start tight against a wall or a car, or a stop close to one), plan
        from there with each smaller ``fallback_margins`` in turn; the planner that keeps the
        full margin stays the one the run replans with."""
        self.plan_margin = self.s.planner.safety_margin
        for margin in self.s.fallback_margins:
            if result.status is not Status.INVALID_START or margin >= self.s.planner.safety_margin:
                continue
            self.plan_margin = margin
            known = tuple(self.known_obstacles())
            here = replace(self.sc, start=np.asarray(start, dtype=float), obstacles=known)
            result = ParkingPlanner(here, replace(self.s.planner, safety_margin=margin)).plan(self.plan_rng)
        return result

    def known_obstacles(self) -> list[np.ndarray]:
        """The obstacles the car knows of (here: the scenario's and those that appeared)."""
        return self.known

    def appear(self, t: float) -> None:
        while self.appearances and self.appearances[0].t <= t:
            a = self.appearances.pop(0)
            self.world.add(a.polygon)
            self.known.append(np.asarray(a.polygon, dtype=float))
            if self.tracker is not None and _blocked(
                self.vehicle, self.tracker.remaining_poses(), [a.polygon], self.s.planner.safety_margin
            ):
                self.pending = "an obstacle appeared on the path"

    def must_wait(self, t: float) -> bool:
        """A mover near the path ahead, now or soon (module docstring)."""
        if not self.world.movers or self.tracker is None or self.tracker.done:
            return False
        ahead = self.tracker.remaining_poses()
        if len(ahead) == 0:
            return False
        s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(ahead[:, :2], axis=0).T))))
        near = ahead[s <= self.s.wait_distance]
        horizon = np.linspace(0.0, self.s.wait_horizon_s, 9)
        body = shapely.Polygon(self.vehicle.footprint(self.car.state.pose))
        polys = self.world.predicted(t, horizon, body)
        return _blocked(self.vehicle, near, polys, 0.3)

    def about_to_touch(self, est: np.ndarray, v: float, steer: float) -> bool:
        """The guard (module docstring): would the body come within ``guard_margin`` of a known
        obstacle before the car could stand, were it to brake now?

        While it drives a run, the car is predicted along the run ahead (its present errors kept,
        :meth:`~parkplan.sim.controller.Tracker.path_ahead`) for the distance it needs to stop:
        ``guard_s`` of travel plus the braking distance at the acceleration limit. Always also
        on the arc of its present steering for ``guard_s`` (all there is while it does not drive a
        run).
        """
        if abs(v) < 1e-3 or self.s.guard_s <= 0:
            return False
        known = self.known_obstacles()
        if self._guard_tree is None or self._guard_n != len(known):
            self._guard_tree, self._guard_n = shapely.STRtree([shapely.Polygon(p) for p in known]), len(known)
        reach = abs(v) * (self.s.guard_s + self.s.car.speed_lag_s) + v * v / (2.0 * self.vehicle.max_accel)
        ahead = self.tracker.path_ahead(est, reach) if self.tracker is not None else None
        if ahead is not None:
            picks = np.unique(np.append(np.arange(0, len(ahead), 2), len(ahead) - 1))
            # a plan made with a smaller margin (fallback_margins) is guarded within that margin
            bodies = _bodies(self.vehicle, ahead[picks], min(self.s.guard_margin, self.plan_margin))
            hit = bool(len(self._guard_tree.query(bodies, predicate="intersects")[0]))
            if hit or _outside(bodies, self.sc.bounds):
                return True
        # and where the wheels are now: the run's steering may be out of their reach (full lock)
        return self._touch_on_arc(est, v, steer)

    def brake(self, est: np.ndarray, m) -> Command:
        """Stop for a replan, steering along the run until the car stands."""
        if self.tracker is None:
            return Command(0.0, m.steer, "replan")
        return self.tracker.brake(est, m.v, m.steer, "replan")

    def _touch_on_arc(self, est: np.ndarray, v: float, steer: float) -> bool:
        ds = v * self.s.guard_s
        kappa = math.tan(steer) / self.vehicle.wheelbase
        x, y, yaw = est
        turn = kappa * ds
        if abs(turn) < 1e-9:
            ahead = np.array([x + ds * math.cos(yaw), y + ds * math.sin(yaw), yaw])
        else:
            ahead = np.array([x + (math.sin(yaw + turn) - math.sin(yaw)) / kappa,
                              y - (math.cos(yaw + turn) - math.cos(yaw)) / kappa, yaw + turn])  # fmt: skip
        body = shapely.Polygon(self.vehicle.footprint(ahead, self.s.guard_margin))
        hit = bool(len(self._guard_tree.query(body, predicate="intersects")))
        return hit or _outside([body], self.sc.bounds)

    def off_track(self) -> str | None:
        tr, s = self.tracker, self.s
        if tr is None or tr.errors is None or tr.phase != "drive":
            return None
        if abs(tr.errors.lateral) > s.replan_lateral:
            return f"tracking error {abs(tr.errors.lateral):.2f} m"
        if abs(tr.errors.heading) > s.replan_heading:
            return f"heading error {math.degrees(abs(tr.errors.heading)):.1f} deg"
        return None

    def end_error(self) -> tuple[float, float]:
        pose = self.car.state.pose
        errs = [
            (
                float(np.hypot(*(pose[:2] - p[:2]))),
                abs(math.atan2(math.sin(pose[2] - p[2]), math.cos(pose[2] - p[2]))),
            )
            for p in self.sc.parked_poses()
        ]
        return min(errs, key=lambda e: e[0] / self.s.goal_tolerance_xy + e[1] / self.s.goal_tolerance_yaw)

    def record(self, t: float, est: np.ndarray, cmd: Command) -> None:
        st = self.car.state
        self.log["t"].append(t)
        self.log["states"].append((st.x, st.y, st.yaw, st.v, st.steer))
        self.log["estimates"].append(est.copy())
        self.log["commands"].append((cmd.v, cmd.steer))
        self.log["phases"].append(cmd.phase)


def simulate(
    scenario: Scenario,
    settings: SimSettings | None = None,
    seed: int | np.random.Generator | None = None,
    appearances: tuple[Appearance, ...] = (),
    movers: tuple[Mover, ...] = (),
    car_start: np.ndarray | None = None,
) -> SimRun:
    """Drive ``scenario`` in closed loop (module docstring); the same seed gives the same run.

    ``car_start`` puts the car somewhere else than the plan's start (a car that starts off its
    trajectory): it measures where it is and replans when the error is too large.
    """
    s = settings or SimSettings()
    loop = _Loop(scenario, s, seed, appearances, movers, car_start)
    first = loop.plan(0.0, "initial plan", None)
    if not first.success:
        return _finish(
            loop, 0.0, "gave_up", f"no plan: {first.status.value} ({first.stats.stop_reason})", None
        )
    dt, t = s.car.dt, 0.0
    while t < s.time_limit_s:
        loop.appear(t)
        m = loop.car.measure()
        est = loop.estimate.update(m, dt)
        reason = loop.pending or loop.off_track()
        if reason is None and loop.about_to_touch(est, m.v, m.steer):
            reason = "about to touch an obstacle"
        if reason is None and s.replan_every_s and loop.replans[-1].t + s.replan_every_s <= t:
            reason = "timer"
        if reason is not None:
            loop.pending = reason
            cmd = loop.brake(est, m)
            if abs(m.v) <= s.controller.standstill:
                if len(loop.replans) > s.max_replans:
                    return _finish(
                        loop, t, "gave_up", f"out of replans ({s.max_replans}); last: {reason}", None
                    )
                loop.pending = None
                result = loop.plan(t, reason, est)
                if not result.success:
                    loop.pending = reason  # try again from here, next tick, while replans last
        elif loop.must_wait(t):
            cmd = Command(0.0, m.steer, "wait")
            loop.waits += dt
        else:
            cmd = loop.tracker.step(est, m.v, m.steer)
            if cmd.phase == "done":
                e_xy, e_yaw = loop.end_error()
                if e_xy <= s.goal_tolerance_xy and e_yaw <= s.goal_tolerance_yaw:
                    loop.record(t, est, cmd)
                    return _finish(loop, t, "parked", "within the goal tolerance", t)
                loop.pending = f"stopped {e_xy:.2f} m / {math.degrees(e_yaw):.1f} deg from the goal"
        loop.record(t, est, cmd)
        poses = loop.car.step(cmd.v, cmd.steer)
        loop.world.walk(t, dt, shapely.Polygon(loop.vehicle.footprint(poses[-1])))
        t += dt
        touched = loop.world.hits(_bodies(loop.vehicle, poses), t)
        if touched is not None:
            loop.record(t, est, cmd)
            return _finish(loop, t, "collision", touched, None)
    return _finish(loop, t, "gave_up", f"out of time ({s.time_limit_s:g} s)", None)


def _finish(loop: _Loop, t: float, outcome: str, reason: str, parked_at: float | None) -> SimRun:
    from parkplan.verify import verify_motion

    lg = loop.log
    states = np.array(lg["states"], dtype=float).reshape(-1, 5)
    e_xy, e_yaw = loop.end_error()
    world = Scenario(
        start=loop.sc.start,
        goal=loop.sc.goal,
        obstacles=tuple(loop.world.obstacles),
        vehicle=loop.vehicle,
        bounds=loop.sc.bounds,
    )
    poses = states[:, :3] if len(states) else loop.sc.start[None]
    check = verify_motion(world, poses, margin=loop.s.margin)
    return SimRun(
        outcome,
        reason,
        np.array(lg["t"]),
        states,
        np.array(lg["estimates"]).reshape(-1, 3),
        np.array(lg["commands"], dtype=float).reshape(-1, 2),
        lg["phases"],
        loop.replans,
        e_xy,
        e_yaw,
        parked_at,
        loop.waits,
        check.min_clearance,
        check.ok,
        check.violations,
        loop.plans,
    )
