"""Finding a free slot in a lot nobody mapped, and parking in it, in closed loop.

The car knows the lot's layout (an aisle lot's ``meta``: the aisle, known to be free, and the
rows of stalls, :mod:`parkplan.world.aisles`) but not which stalls are taken, nor any obstacle:
it starts with an empty map. It cruises along the aisle's centreline at ``cruise_speed``,
scanning every ``scan_every_s`` with the range sensor (:mod:`parkplan.sim.sensor`) into its map
(:mod:`parkplan.sim.lotmap`). Every ``check_every_s`` it looks for free stalls in what it has seen
(:func:`parkplan.sim.slots.free_slots`) and takes the first one ahead (:func:`~parkplan.sim.slots.choose`).
It stops, plans into it with the map's occupied cells as the obstacles, and parks, scanning on:

* a newly seen obstacle on the rest of the trajectory: stop and replan with the map as it is now
  (:meth:`~parkplan.planning.planner.ParkingPlanner.replan`: the target tree is kept, cut where the
  new cells block it);
* the chosen stall seen taken (a car got there first): stop, drop it and take the next, or cruise
  on;
* a stall the planner cannot reach: drop it and cruise on.

The map's cells are 0.1 m (at 0.2 m, the boxes' rounding put the car, stopped a few centimetres
from its stall's pose in a parallel bay, in collision with the map); the boxes under the car's own
body are left out of what the planner is given (the car stands there). The run ends as
:func:`parkplan.sim.run.simulate`'s do, "parked" judged at the chosen stall's
pose, or "gave_up" when the car reaches the aisle's end with no stall it could use. The sensor
scans from the true pose (the map has no pose error), the car steers on its estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from parkplan.checks import positive, setting, validate
from parkplan.planning.planner import ParkingPlanner
from parkplan.sim.controller import Command, Tracker
from parkplan.sim.lotmap import LotMap, MapSettings
from parkplan.sim.run import Appearance, Mover, SimRun, SimSettings, _blocked, _bodies, _finish, _Loop
from parkplan.sim.sensor import RangeSensor, SensorSettings
from parkplan.sim.slots import Candidate, SlotSettings, aisle_axis, choose, free_slots
from parkplan.world.scenario import Scenario
from parkplan.world.trajectory import Trajectory


@dataclass(frozen=True)
class ExploreSettings:
    """How the car explores (module docstring); ``sim`` holds the car, controller and planner."""

    sim: SimSettings = field(default_factory=SimSettings)
    sensor: SensorSettings = field(default_factory=SensorSettings)
    map: MapSettings = field(default_factory=lambda: MapSettings(cell=0.1))
    slots: SlotSettings = field(default_factory=SlotSettings)
    cruise_speed: float = setting(1.0, positive)
    scan_every_s: float = setting(0.5, positive)
    check_every_s: float = setting(1.0, positive)

    def __post_init__(self) -> None:
        validate(self, "explore.")


def cruise(start: np.ndarray, end: np.ndarray, speed: float, step: float = 0.1) -> Trajectory:
    """A straight drive from ``start`` (x, y) to ``end`` at ``speed``, from rest to rest: the samples
    the tracker follows along the aisle (its times are nominal; the tracker reads the poses)."""
    d = np.asarray(end, dtype=float) - np.asarray(start, dtype=float)
    n = max(2, int(math.ceil(float(np.hypot(*d)) / step)) + 1)
    f = np.linspace(0.0, 1.0, n)
    x, y = start[0] + f * d[0], start[1] + f * d[1]
    yaw = np.full(n, math.atan2(d[1], d[0]))
    v = np.full(n, speed)
    v[0] = v[-1] = 0.0
    z = np.zeros(n)
    return Trajectory(f * float(np.hypot(*d)) / speed, x, y, yaw, v, z, z, z.copy())


class _Explorer(_Loop):
    """The state of an exploring run (module docstring)."""

    def __init__(self, lot: Scenario, s: ExploreSettings, seed, appearances, movers) -> None:
        blind = replace(lot, obstacles=())  # what the car knows at the start: the layout, no obstacle
        super().__init__(blind, s.sim, seed, appearances, movers, None, planner=False)
        self.world = type(self.world)(lot.obstacles, tuple(movers), lot.bounds)
        self.lot, self.es = lot, s
        self.sensor = RangeSensor(lot.obstacles, s.sensor, vehicle=lot.vehicle)
        self.map = LotMap(lot.bounds, s.map)
        self.axis = aisle_axis(lot.meta)
        self.rows = lot.meta["rows"]
        self.target: Candidate | None = None
        self.dropped: set[tuple[int, int]] = set()
        self.scan_rng = np.random.default_rng(self.plan_rng.integers(2**63))
        self.last_scan = self.last_check = -math.inf
        self.start_cruise(lot.start)

    def start_cruise(self, pose: np.ndarray) -> None:
        """Cruise from the centreline point abreast of ``pose`` to the aisle's end."""
        (xa, ya), (xb, yb) = self.lot.meta["aisle"]["centreline"]
        a, b = np.array([xa, ya]), np.array([xb, yb])
        along = float(np.clip((pose[:2] - a) @ self.axis, 0.0, float(np.hypot(*(b - a)))))
        end = b - (self.vehicle.length - self.vehicle.rear_overhang + 0.5) * self.axis
        begin = a + along * self.axis
        if float((end - begin) @ self.axis) < 0.5:
            self.tracker = None
            return
        self.tracker = Tracker(
            cruise(begin, end, self.es.cruise_speed), self.vehicle, self.s.controller, self.s.car.speed_lag_s
        )
        self.target = None

    def sense(self, t: float) -> None:
        if t - self.last_scan < self.es.scan_every_s:
            return
        self.last_scan = t
        appeared = self.world.obstacles[len(self.lot.obstacles) :]  # the sensor sees the world as it is now
        moving = [*appeared, *self.world.movers_at(t)]
        self.map.add(self.sensor.scan(self.car.state.pose, self.scan_rng, moving))
        if t - self.last_check < self.es.check_every_s or self.pending is not None:
            return
        self.last_check = t
        if self.target is None:
            found = [
                c
                for c in free_slots(self.map, self.rows, self.vehicle, self.es.slots)
                if (c.row, c.index) not in self.dropped
            ]
            pick = choose(found, self.car.state.pose, self.vehicle, self.axis)
            if pick is not None:
                self.target, self.pending = pick, f"free stall {pick.index} of row {pick.row} seen"
            return
        if self.map.stall_state(self.target.polygon) == "taken":
            self.drop("the chosen stall is taken")
            return
        if self.tracker is not None and _blocked(
            self.vehicle,
            self.tracker.remaining_poses(),
            list(self.map.obstacles()),
            self.s.planner.safety_margin,
        ):
            self.pending = "a newly seen obstacle on the path"

    def drop(self, why: str) -> None:
        self.dropped.add((self.target.row, self.target.index))
        self.target, self.pending = None, why

    def scenario_for(self, c: Candidate, pose: np.ndarray) -> Scenario:
        meta = {"slot_polygon": np.asarray(c.polygon).tolist()}
        return Scenario(
            start=pose,
            goal=c.pose,
            obstacles=tuple(self.mapped(pose)),
            vehicle=self.vehicle,
            slot=c.kind,
            bounds=self.lot.bounds,
            name=f"{self.lot.name} stall {c.index}",
            either_facing=c.kind == "parallel",
            meta=meta,
        )

    def plan_here(self, t: float, reason: str, pose: np.ndarray) -> None:
        """At a stop: plan into the target (a new planner for a new target, else a replan), or
        cruise on when there is none or it cannot be reached."""
        if self.target is None:
            self.leave(t, pose)
            return
        key = (self.target.row, self.target.index)
        if self.planner is None or getattr(self, "_planned_for", None) != key:
            self.planner = ParkingPlanner(self.scenario_for(self.target, pose), self.s.planner)
            self._planned_for = key
            result = self.plan(t, reason, None)
        else:
            result = self.plan(t, reason, pose)
        if not result.success:
            self.drop(f"stall {self.target.index} cannot be reached ({result.status.value})")
            self.pending = None
            self.leave(t, pose)

    def leave(self, t: float, pose: np.ndarray) -> None:
        """Back to cruising: from the centreline at once, or from off it (half-way into a stall)
        by a plan to the centreline a few metres on."""
        (xa, ya), _ = self.lot.meta["aisle"]["centreline"]
        rel = pose[:2] - np.array([xa, ya])
        lateral = float(self.axis[0] * rel[1] - self.axis[1] * rel[0])
        heading = abs(
            math.atan2(
                math.sin(pose[2] - math.atan2(*self.axis[::-1])),
                math.cos(pose[2] - math.atan2(*self.axis[::-1])),
            )
        )
        if abs(lateral) < 0.5 and heading < math.radians(15.0):
            self.start_cruise(pose)
            return
        a = np.array([xa, ya])
        along = float((pose[:2] - a) @ self.axis) + 4.0
        goal = np.array([*(a + along * self.axis), math.atan2(self.axis[1], self.axis[0])])
        back = Scenario(
            start=pose,
            goal=goal,
            obstacles=tuple(self.mapped(pose)),
            vehicle=self.vehicle,
            slot="open",
            bounds=self.lot.bounds,
            name=f"{self.lot.name} back to the aisle",
        )
        self.planner, self._planned_for = ParkingPlanner(back, self.s.planner), None
        if not self.plan(t, "back to the aisle", None).success:
            self.tracker = None  # nowhere to go: the run gives up
        self.returning = True

    def known_obstacles(self) -> list[np.ndarray]:
        return self.mapped(self.estimate.pose)

    def mapped(self, pose: np.ndarray) -> list[np.ndarray]:
        """The map's occupied boxes, but those under the car's own body at ``pose`` (the car stands
        there, so that space is free: the cells are its own edges or the map's rounding)."""
        import shapely

        body = shapely.Polygon(self.vehicle.footprint(pose, 0.05))
        boxes = self.map.obstacles()
        if not boxes:
            return []
        hit = set(
            shapely.STRtree([shapely.Polygon(b) for b in boxes]).query(body, predicate="intersects").tolist()
        )
        return [b for k, b in enumerate(boxes) if k not in hit]

    def appear(self, t: float) -> None:
        """An obstacle that appears joins the world; the car learns of it by its scans."""
        while self.appearances and self.appearances[0].t <= t:
            self.world.add(self.appearances.pop(0).polygon)

    def end_error(self) -> tuple[float, float]:
        goal = self.target.pose if self.target is not None else self.lot.goal
        poses = (
            [goal]
            if self.target is None or self.target.kind != "parallel"
            else _both_facings(goal, self.vehicle)
        )
        pose = self.car.state.pose
        errs = [
            (
                float(np.hypot(*(pose[:2] - p[:2]))),
                abs(math.atan2(math.sin(pose[2] - p[2]), math.cos(pose[2] - p[2]))),
            )
            for p in poses
        ]
        return min(errs, key=lambda e: e[0] / self.s.goal_tolerance_xy + e[1] / self.s.goal_tolerance_yaw)


def _both_facings(goal: np.ndarray, vehicle) -> list[np.ndarray]:
    off = 2.0 * vehicle.center_offset
    x, y, yaw = goal
    return [goal, np.array([x + off * math.cos(yaw), y + off * math.sin(yaw), yaw + math.pi])]


def explore(
    lot: Scenario,
    settings: ExploreSettings | None = None,
    seed: int | np.random.Generator | None = None,
    appearances: tuple[Appearance, ...] = (),
    movers: tuple[Mover, ...] = (),
) -> SimRun:
    """Explore an aisle lot, find a free stall and park in it (module docstring)."""
    if "rows" not in lot.meta or "aisle" not in lot.meta:
        raise ValueError(
            "scenario: exploring needs an aisle lot's layout (meta rows and aisle; parkplan.world.aisles)"
        )
    s = settings or ExploreSettings()
    ex = _Explorer(lot, s, seed, appearances, movers)
    dt, t = s.sim.car.dt, 0.0
    while t < s.sim.time_limit_s:
        ex.appear(t)
        ex.sense(t)
        m = ex.car.measure()
        est = ex.estimate.update(m, dt)
        reason = ex.pending or ex.off_track()
        if reason is None and ex.about_to_touch(est, m.v, m.steer):
            reason = "about to touch an obstacle"
        if reason is not None:
            cmd = ex.brake(est, m)
            if abs(m.v) <= s.sim.controller.standstill:
                if len(ex.replans) > s.sim.max_replans:
                    return _explored(
                        ex, t, "gave_up", f"out of replans ({s.sim.max_replans}); last: {reason}", None
                    )
                ex.pending = None
                ex.plan_here(t, reason, est)
        elif ex.tracker is None:
            return _explored(ex, t, "gave_up", "no free stall it could use along the aisle", None)
        elif ex.must_wait(t):
            cmd = Command(0.0, m.steer, "wait")
            ex.waits += dt
        else:
            cmd = ex.tracker.step(est, m.v, m.steer)
            if cmd.phase == "done" and getattr(ex, "returning", False):
                ex.returning = False
                ex.start_cruise(est)
            elif cmd.phase == "done":
                if ex.target is None:  # the cruise ended: the aisle's end
                    return _explored(ex, t, "gave_up", "no free stall it could use along the aisle", None)
                e_xy, e_yaw = ex.end_error()
                if e_xy <= s.sim.goal_tolerance_xy and e_yaw <= s.sim.goal_tolerance_yaw:
                    ex.record(t, est, cmd)
                    return _explored(ex, t, "parked", f"in stall {ex.target.index}", t)
                ex.pending = f"stopped {e_xy:.2f} m / {math.degrees(e_yaw):.1f} deg from the stall"
        ex.record(t, est, cmd)
        poses = ex.car.step(cmd.v, cmd.steer)
        ex.world.walk(t, dt, _bodies(ex.vehicle, poses[-1:])[0])
        t += dt
        touched = ex.world.hits(_bodies(ex.vehicle, poses), t)
        if touched is not None:
            ex.record(t, est, cmd)
            return _explored(ex, t, "collision", touched, None)
    return _explored(ex, t, "gave_up", f"out of time ({s.sim.time_limit_s:g} s)", None)


def _explored(ex: _Explorer, t: float, outcome: str, reason: str, parked_at: float | None) -> SimRun:
    run = _finish(ex, t, outcome, reason, parked_at)
    c = ex.target
    run.extra["slot"] = (
        None
        if c is None
        else {"row": c.row, "index": c.index, "kind": c.kind, "pose": [float(u) for u in c.pose]}
    )
    run.extra["scans"] = ex.map.scans
    run.extra["dropped"] = sorted([list(k) for k in ex.dropped])
    return run
