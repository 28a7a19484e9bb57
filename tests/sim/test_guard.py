"""Stopping safely: the guard looks along the run, braking keeps steering, bounds are walls, and a
start too tight for the safety margin plans with a smaller one."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

import parkplan
from parkplan.sim.car import CarSettings
from parkplan.sim.controller import Tracker
from parkplan.sim.run import SimSettings, _World, simulate
from parkplan.world.generate import lots
from parkplan.world.lots import perpendicular_lot


def _square(centre: np.ndarray, half: float = 0.2) -> np.ndarray:
    x, y = centre
    return np.array([[x - half, y - half], [x + half, y - half], [x + half, y + half], [x - half, y + half]])


def _curved_run(tracker: Tracker) -> tuple[int, int]:
    """A gear run and a sample in its middle where the reference steers hard."""
    for k, run in enumerate(tracker.runs):
        i = len(run.poses) // 2
        if len(run.poses) > 20 and abs(run.steer[i]) > 0.3:
            return k, i
    raise AssertionError("no curved run in this plan")


def test_braking_for_a_replan_keeps_steering_along_the_run():
    sc = perpendicular_lot()
    tracker = Tracker(parkplan.plan(sc, seed=0).trajectory, sc.vehicle)
    k, i = _curved_run(tracker)
    tracker.run, tracker.index, tracker.phase = k, i - 5, "drive"
    run = tracker.runs[k]
    cmd = tracker.brake(run.poses[i], 1.0 * run.direction, 0.0, "replan")
    assert cmd.v == 0.0 and cmd.phase == "replan"
    # the wheels are told to follow the curve, not frozen where they are (0 here)
    assert np.sign(cmd.steer) == np.sign(run.steer[i]) and abs(cmd.steer) > 0.5 * abs(run.steer[i])
    standing = tracker.brake(run.poses[i], 0.0, 0.2, "replan")
    assert standing.steer == 0.2  # at a stand nothing turns the wheels but the next plan


def test_the_guard_looks_along_the_run_and_as_far_as_braking_needs():
    sc = perpendicular_lot()
    sim = SimSettings(car=CarSettings().scaled(0.0))
    tracker = Tracker(parkplan.plan(sc, sim.planner, seed=0).trajectory, sc.vehicle)
    k, i = _curved_run(tracker)
    run = tracker.runs[k]
    pose = run.poses[i]
    v = 2.0 * run.direction
    reach = abs(v) * (sim.guard_s + sim.car.speed_lag_s) + v * v / (2.0 * sc.vehicle.max_accel)
    tracker.run, tracker.index, tracker.phase = k, i, "drive"
    ahead = tracker.path_ahead(pose, reach)
    assert ahead is not None and np.allclose(ahead[0], pose)
    travelled = np.sum(np.hypot(*np.diff(ahead[:, :2], axis=0).T))
    assert travelled >= min(reach, run.length - run.s[i]) - 0.2

    def guard_with(obstacle: np.ndarray) -> bool:
        from parkplan.sim.run import _Loop

        lot = parkplan.Scenario(start=sc.start, goal=sc.goal, obstacles=(obstacle,), vehicle=sc.vehicle)
        loop = _Loop(lot, sim, 0, (), (), None, planner=False)
        loop.tracker = tracker
        tracker.run, tracker.index, tracker.phase = k, i, "drive"
        return loop.about_to_touch(pose, v, float(run.steer[i]))

    # a box on the run, further than the old guard's half second but within the braking distance
    end = ahead[-1]
    assert np.hypot(*(end[:2] - pose[:2])) > abs(v) * sim.guard_s
    assert guard_with(_square(end[:2]))
    # the same box beside the run: no stop
    beside = end[:2] + 2.5 * np.array([-np.sin(end[2]), np.cos(end[2])])
    swept = shapely.unary_union([shapely.Polygon(sc.vehicle.footprint(p, 0.3)) for p in ahead])
    assert not shapely.Polygon(_square(beside)).intersects(swept)  # the premise
    assert not guard_with(_square(beside))


def test_leaving_the_bounds_is_a_collision():
    world = _World((), (), bounds=(-5.0, 5.0, -5.0, 5.0))
    inside, across = shapely.box(-1, -1, 1, 1), shapely.box(4, -1, 6, 1)
    assert world.hits([inside], 0.0) is None
    assert world.hits([inside, across], 0.0) == "the body left the lot's bounds"


@pytest.mark.parametrize(("kind", "index", "noise"), [("parallel", 99, 0.0), ("parallel", 38, 1.0)])
def test_generated_lots_that_used_to_fail_park_cleanly(kind, index, noise):
    """Regressions from the closed-loop benchmark: parallel lot 99 braked with its wheels frozen
    into the car its plan curved around; lot 38's start is boxed in at the 5 cm margin."""
    sc = lots(kind, index + 1, 0)[index]
    run = simulate(sc, SimSettings(car=CarSettings().scaled(noise)), seed=index)
    assert run.outcome == "parked", run.reason
    assert run.verified, run.violations[:3]


def test_fallback_margins_are_checked_item_by_item():
    with pytest.raises(ValueError, match=r"sim.fallback_margins: item 1 must lie in \[0, 1\]"):
        SimSettings(fallback_margins=(0.02, -1.0))
    with pytest.raises(ValueError, match="sim.fallback_margins: must be a tuple"):
        SimSettings(fallback_margins=0.02)
    with pytest.raises(ValueError, match="sim.max_speed: must be None or positive"):
        SimSettings(max_speed=0.0)
