"""Aisle lots (world/aisles.py): valid for every kind and seed, the drawn share taken, a free stall
our car fits, meta kept through files, the goal stall plannable."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

import parkplan
from parkplan.geometry.collision import CollisionChecker
from parkplan.world.aisles import KINDS, AisleRanges, aisle_lot, aisle_lots, save_aisle_lots
from parkplan.world.scenario import load_scenario


@pytest.mark.parametrize("kind", KINDS)
def test_every_lot_is_valid_with_the_drawn_share_taken_and_a_stall_that_fits(kind) -> None:
    r = AisleRanges()
    for sc in aisle_lots(kind, 25, seed=1):
        checker = CollisionChecker(sc.obstacles, sc.vehicle, sc.bounds)
        assert checker.pose_free(sc.start[None])[0] and all(checker.pose_free(sc.parked_poses()))
        stalls = sc.meta["rows"][0]["stalls"]
        n = len(stalls)
        assert r.stalls[0] <= n <= r.stalls[1]
        share = sum(s["taken"] for s in stalls) / n
        assert sc.meta["taken_share"] - 0.5 / n <= share <= sc.meta["taken_share"] + 0.5 / n
        assert r.taken[0] - 0.5 / n <= share <= r.taken[1] + 0.5 / n
        goal = stalls[sc.meta["goal_stall"]]
        assert not goal["taken"] and goal["fits"] and np.allclose(goal["pose"], sc.goal)
        assert sc.slot == kind and sc.start[2] == 0.0 and sc.start[0] < sc.bounds[0] + 3.0
        aisle = shapely.Polygon(sc.meta["aisle"]["polygon"])
        assert aisle.contains(shapely.Polygon(sc.vehicle.footprint(sc.start)))
        cars = shapely.union_all([shapely.Polygon(o) for o in sc.obstacles])
        assert not aisle.buffer(-1e-6).intersects(cars)  # the aisle is free
        for s in stalls:  # every parked car inside its stall, none in a free stall
            held = shapely.Polygon(s["polygon"]).buffer(-0.01).intersects(cars)
            assert held == s["taken"]
            if s["fits"] and kind != "parallel":
                assert shapely.Polygon(s["polygon"]).covers(shapely.Polygon(sc.vehicle.footprint(s["pose"])))


def test_lot_i_does_not_depend_on_how_many_and_the_cars_vary() -> None:
    few, more = aisle_lots("echelon", 2, seed=4), aisle_lots("echelon", 5, seed=4)
    for a, b in zip(few, more, strict=False):
        assert all(np.array_equal(p, q) for p, q in zip(a.obstacles, b.obstacles, strict=True))
    sides = np.concatenate([np.linalg.norm(np.diff(o, axis=0), axis=1) for o in more[0].obstacles[:-2]])
    assert sides.min() < 2.0 and sides.max() > 4.0 and np.ptp(sides[sides > 3.0]) > 0.3


def test_taken_share_can_be_fixed_and_bad_ranges_name_the_field() -> None:
    sc = aisle_lot("perpendicular", np.random.default_rng(0), AisleRanges(stalls=(30, 30), taken=(0.5, 0.5)))
    assert sum(s["taken"] for s in sc.meta["rows"][0]["stalls"]) == 15
    with pytest.raises(ValueError, match="aisle.taken"):
        AisleRanges(taken=(0.5, 1.5))
    with pytest.raises(ValueError, match="aisle.stalls"):
        AisleRanges(stalls=(20.0, 30.0))
    with pytest.raises(ValueError, match="aisle.car_shift"):
        AisleRanges(car_shift=-1.0)
    with pytest.raises(ValueError, match="kind"):
        aisle_lot("diagonal", np.random.default_rng(0))


@pytest.mark.parametrize("kind", KINDS)
def test_meta_round_trips_through_files(kind, tmp_path) -> None:
    (path,) = save_aisle_lots(tmp_path, kind, 1, seed=2)
    sc, back = aisle_lots(kind, 1, seed=2)[0], load_scenario(path)
    assert back.meta == sc.meta and back.slot == kind and back.name == sc.name
    np.testing.assert_array_equal(back.goal, sc.goal)
    assert all(np.array_equal(p, q) for p, q in zip(back.obstacles, sc.obstacles, strict=True))
    assert back.either_facing == (kind == "parallel")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(3))
def test_the_goal_stall_plans(kind, seed) -> None:
    sc = aisle_lot(kind, np.random.default_rng([5, seed]))
    assert parkplan.ParkingPlanner(sc).invalid is None
    result = parkplan.plan(sc, parkplan.PlannerSettings(stop="early"), seed=0)
    assert result.status is parkplan.Status.SUCCESS
    assert parkplan.verify_result(sc, result).ok


def test_echelon_stalls_point_into_the_row_for_a_car_driving_plus_x() -> None:
    sc = aisle_lot("echelon", np.random.default_rng(3))
    yaws = {round(s["pose"][2], 9) for s in sc.meta["rows"][0]["stalls"]}
    assert len(yaws) == 1 and -math.pi / 2 < yaws.pop() < 0.0
