"""ParkingPlanner.move_start: a prepared planner given a new start plans as a new planner would."""

from __future__ import annotations

import numpy as np
import pytest

import parkplan
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.world.result import Status

FAST = PlannerSettings(stop="early", trajectory=parkplan.TrajectorySettings(enabled=False))


@pytest.mark.parametrize("lot", ["perpendicular", "parallel", "echelon"])
def test_a_moved_start_gives_the_path_of_a_new_planner(lot: str) -> None:
    sc = parkplan.builtin_scenario(lot)
    kept = ParkingPlanner(sc, FAST)
    kept.plan(0)
    for k, shift in enumerate(([0.6, 0.0, 0.0], [-0.8, 0.3, 0.05], [0.0, 0.0, 0.0])):
        start = sc.start + np.array(shift)
        kept.move_start(start)
        a = kept.plan(k)
        b = ParkingPlanner(sc.with_start(start), FAST).plan(k)
        assert a.status is b.status is Status.SUCCESS
        np.testing.assert_array_equal(a.path.poses, b.path.poses)
        assert kept.stats.prepare_time_s < b.stats.prepare_time_s  # the tree was kept


def test_a_refused_start_and_a_good_one_after_it() -> None:
    sc = parkplan.builtin_scenario("perpendicular")
    planner = ParkingPlanner(sc, FAST)
    inside = sc.obstacles[0].mean(axis=0)
    planner.move_start(np.array([inside[0], inside[1], 0.0]))
    assert planner.plan(0).status is Status.INVALID_START
    planner.move_start(sc.start)
    assert planner.plan(0).status is Status.SUCCESS
    # a planner whose first start was refused has no tree yet: moving the start builds it
    first = ParkingPlanner(sc.with_start(np.array([inside[0], inside[1], 0.0])), FAST)
    assert first.target is None
    first.move_start(sc.start)
    np.testing.assert_array_equal(first.plan(1).path.poses, ParkingPlanner(sc, FAST).plan(1).path.poses)
