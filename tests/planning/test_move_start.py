"""ParkingPlanner.move_start: a prepared planner given a new start plans as a new planner would."""

from __future__ import annotations

from dataclasses import replace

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


def test_a_boxed_in_start_is_refused_at_once_by_move_start_and_replan() -> None:
    """A start whose footprint is free but from which no motion is: refused as a first plan
    refuses it (the closed loop then plans with its smaller fallback margins)."""
    sc = parkplan.builtin_scenario("perpendicular")
    v = sc.vehicle
    x, y = sc.start[0], sc.start[1]  # a box round the body, 2 cm off it, in the start's frame
    c, s_ = np.cos(sc.start[2]), np.sin(sc.start[2])
    rear, front = v.rear_overhang + 0.02, v.length - v.rear_overhang + 0.02
    half, gap = v.width / 2 + 0.02, 0.05

    def at(u: float, w: float) -> list[float]:
        return [x + c * u - s_ * w, y + s_ * u + c * w]

    def box(u0: float, w0: float, u1: float, w1: float) -> np.ndarray:
        return np.array([at(u0, w0), at(u1, w0), at(u1, w1), at(u0, w1)])

    out_r, out_f = -rear - gap, front + gap
    walls = [box(out_r, -half - gap, out_f, -half), box(out_r, half, out_f, half + gap),
             box(out_r, -half, -rear, half), box(front, -half, out_f, half)]
    boxed = replace(sc, obstacles=(*sc.obstacles, *walls))
    planner = ParkingPlanner(boxed.with_start(sc.start + np.array([3.0, 0.0, 0.0])), FAST)
    planner.move_start(sc.start)
    r = planner.plan(0)
    assert r.status is Status.INVALID_START and "boxed in" in r.stats.stop_reason
    assert ParkingPlanner(boxed, FAST).plan(0).status is Status.INVALID_START  # as a first plan
    free = ParkingPlanner(sc, FAST)
    back = free.replan(sc.start, obstacles=[*sc.obstacles, *walls], seed=0)
    assert back.status is Status.INVALID_START and "boxed in" in back.stats.stop_reason
