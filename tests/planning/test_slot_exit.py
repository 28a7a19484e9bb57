"""The driver's exit from tight slots (planning/slot_exit.py), checked by the independent verifier."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import parkplan
from parkplan import budget
from parkplan.geometry.collision import build_model
from parkplan.geometry.replay import replay_arcs
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.slot_exit import ExitSettings, exit_model, find_exit, longest_free, still_free
from parkplan.world.frames import express_in
from parkplan.world.scenario import Scenario

TPCAP_CAR = replace(parkplan.TPCAP_VEHICLE, max_steer_deg=math.degrees(0.75))
NO_TRAJECTORY = parkplan.TrajectorySettings(enabled=False)


def _tight_parallel(factor: float, car=TPCAP_CAR) -> Scenario:
    """The built-in parallel lot with a slot ``factor`` car lengths long."""
    return parkplan.parallel_lot(car, slot_length=factor * car.length)


def test_a_straight_move_runs_up_to_the_wall_less_the_margin() -> None:
    car = parkplan.Vehicle()
    wall = car.length - car.rear_overhang + 0.5  # 0.5 m ahead of the front bumper
    model = build_model([np.array([[wall, -5.0], [wall + 1.0, -5.0], [wall + 1.0, 5.0], [wall, 5.0]])], car,
                        margin=0.006, resolution=0.01)  # fmt: skip
    s = longest_free(model, 0.0, 0.0, 0.0, 0.0, 2.0)
    assert 0.5 - 0.006 - 0.001 < s < 0.5 - 0.006
    assert longest_free(model, 0.0, 0.0, 0.0, 0.0, -2.0) == 2.0  # nothing behind


def _move(kappa: float, s: float, car) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One move (curvature, signed length) from the origin in motions of at most a step."""
    n = max(1, math.ceil(abs(s) / car.step))
    poses = replay_arcs(np.zeros(3), np.full(n, kappa), np.full(n, s / n))
    return poses, np.full(n, 1 if s > 0 else -1), np.full(n, math.atan(kappa * car.wheelbase))


def test_a_turning_move_ends_where_the_verifier_says() -> None:
    sc = _tight_parallel(1.2)
    local = express_in(sc, sc.goal.copy())
    model = exit_model(local, 0.0, ExitSettings())
    k = TPCAP_CAR.max_curvature
    for kappa, gear in ((k, 1.0), (-k, 1.0), (k, -1.0), (-k, -1.0), (0.0, 1.0)):
        s = longest_free(model, 0.0, 0.0, 0.0, kappa, gear)
        assert 0.0 < s < 1.0
        for length, ok in ((s, True), (s + 0.05, False)):  # free up to its end, not 5 cm further
            poses, dirs, steer = _move(kappa, gear * length, TPCAP_CAR)
            move = replace(local, start=np.zeros(3), goal=poses[-1])
            check = parkplan.verify_path(move, poses, dirs, steer)
            assert check.ok is ok, (kappa, gear, length, check.violations[:2])


@pytest.mark.parametrize("factor", [1.2, 1.3])
def test_the_exit_of_a_tight_parallel_slot_is_a_verified_way_in(factor: float) -> None:
    sc = _tight_parallel(factor)
    local = express_in(sc, sc.goal.copy())
    s = ExitSettings()
    found = find_exit(exit_model(local, 0.0, s), TPCAP_CAR, np.zeros(3), s)
    assert found is not None
    assert 2 <= found.moves <= 12
    p = found.path
    assert p.cusps == found.moves  # every move and the way out change gear once each
    # the way in, from its outermost pose to the parked pose, checked by the verifier alone
    way_in = replace(local, start=p.poses[0].copy())
    check = parkplan.verify_path(way_in, p.poses, p.directions, p.steering)
    assert check.ok, check.violations[:3]
    assert np.allclose(p.poses[-1], 0.0)
    assert found.n_entries == math.ceil(TPCAP_CAR.length / TPCAP_CAR.step - 1e-9)


def test_the_planner_parks_in_a_slot_whose_target_tree_has_no_line() -> None:
    sc = _tight_parallel(1.25)
    settings = PlannerSettings(trajectory=NO_TRAJECTORY)
    # without the exit, the tree's whole-motion search (here its first 20,000 poses) finds no line
    small = replace(settings.tree, search_max_nodes=20_000)
    without = parkplan.plan(sc, replace(settings, exit=ExitSettings(enabled=False), tree=small), seed=0)
    assert without.status.value == "empty_target_tree"
    planner = ParkingPlanner(sc, settings)
    result = planner.plan_local(0)
    assert result.success, result.stats.stop_reason
    assert parkplan.verify_result(planner.local, result).ok
    assert result.stats.exit_used and result.stats.exit_moves == planner.exit.moves
    # the path ends with the exit's moves in the slot, exactly as the search made them
    inside = len(planner.exit.path.poses) - planner.exit.n_entries
    np.testing.assert_allclose(result.path.poses[-inside:], planner.exit.path.poses[-inside:], atol=1e-9)


@pytest.mark.parametrize("kwargs", [{"aisle_width": 3.5}, {"slot_angle_deg": 75.0}], ids=["narrow", "75deg"])
def test_an_echelon_exit_stands_in_for_the_trees_search(kwargs: dict) -> None:
    # Echelon slots whose one-move lines all meet the far side of the aisle: the driver's exit is
    # found and the tree's whole-motion search (seconds, its whole node budget) is not run.
    sc = parkplan.echelon_lot(**kwargs)
    planner = ParkingPlanner(sc)
    assert planner.exit is not None and planner.stats.target_strategy == "single"
    assert not any(line.complete for line in planner.target.lines)
    for seed in range(2):
        result = planner.plan(seed)
        assert result.success, result.stats.stop_reason
        assert parkplan.verify_result(sc, result).ok and parkplan.verify_trajectory(sc, result.trajectory).ok


def test_an_exit_is_searched_only_where_the_slot_is_tight() -> None:
    result = parkplan.plan(parkplan.parallel_lot(), PlannerSettings(trajectory=NO_TRAJECTORY), seed=0)
    assert result.stats.exit_moves is None and result.stats.exit_time_s == 0.0
    assert not result.stats.exit_used


def test_the_same_lot_gives_the_same_exit() -> None:
    sc = express_in(_tight_parallel(1.3), _tight_parallel(1.3).goal.copy())
    s = ExitSettings()
    a, b = (find_exit(exit_model(sc, 0.0, s), TPCAP_CAR, np.zeros(3), s) for _ in range(2))
    assert np.array_equal(a.path.poses, b.path.poses)


def test_an_obstacle_on_the_exit_is_seen_by_still_free() -> None:
    sc = express_in(_tight_parallel(1.3), _tight_parallel(1.3).goal.copy())
    s = ExitSettings()
    found = find_exit(exit_model(sc, 0.0, s), TPCAP_CAR, np.zeros(3), s)
    assert still_free(found, exit_model(sc, 0.0, s), TPCAP_CAR)
    x, y, _ = found.path.poses[found.n_entries // 2]
    box = np.array([[x - 0.3, y - 0.3], [x + 0.3, y - 0.3], [x + 0.3, y + 0.3], [x - 0.3, y + 0.3]])
    blocked = replace(sc, obstacles=(*sc.obstacles, box))
    assert not still_free(found, exit_model(blocked, 0.0, s), TPCAP_CAR)


def test_a_passed_deadline_stops_the_search() -> None:
    sc = express_in(_tight_parallel(1.2), _tight_parallel(1.2).goal.copy())
    s = ExitSettings()
    model = exit_model(sc, 0.0, s)
    with budget.until(0.0):
        assert find_exit(model, TPCAP_CAR, np.zeros(3), s) is None


@pytest.mark.parametrize(("field", "value"), [("n_steers", 0), ("resolution", 0.0), ("margin", -0.1),
                                              ("max_nodes", 0), ("out_length", -1.0)])  # fmt: skip
def test_bad_settings_name_the_field(field: str, value) -> None:
    with pytest.raises(ValueError, match=field):
        ExitSettings(**{field: value})


def test_a_replan_keeps_the_exit_while_it_is_free() -> None:
    sc = _tight_parallel(1.3)
    planner = ParkingPlanner(sc, PlannerSettings(trajectory=NO_TRAJECTORY))
    first = planner.exit
    assert first is not None
    far = np.array([[30.0, 30.0], [31.0, 30.0], [31.0, 31.0], [30.0, 31.0]])
    r = planner.replan(sc.start, obstacles=[*sc.obstacles, far], seed=0)
    assert planner.exit is first
    assert r.success and parkplan.verify_result(replace(sc, obstacles=(*sc.obstacles, far)), r).ok


def test_where_the_exit_alone_is_not_joined_the_trees_search_is_tried_too() -> None:
    # Generated parallel lot 298 (seed 0): its exit stands in for the tree's search, but the RRT
    # does not join the exit within its 50,000 steps; the tree's search lines then give a plan.
    sc = parkplan.random_lots("parallel", 299, seed=0)[298]
    planner = ParkingPlanner(sc)
    assert planner.search_skipped and planner.lure and planner.exit is not None
    first = planner.plan(0)
    assert first.success, first.stats.stop_reason
    assert "driver's exit alone" in first.stats.stop_reason
    assert parkplan.verify_result(sc, first).ok and parkplan.verify_trajectory(sc, first.trajectory).ok
    assert first.stats.target_strategy.startswith("search")
    assert first.target_tree.n_nodes == first.stats.target_nodes  # the tree it planned with
    # the planner's own tree is what it was, and the same seed plans the same again
    assert planner.lure and planner.stats.target_strategy == "single"
    again = planner.plan(0)
    np.testing.assert_array_equal(again.path.poses, first.path.poses)


def test_the_trees_search_after_the_exit_keeps_the_deadline() -> None:
    # The same lot with a time limit the fallback's tree search cannot keep: the first result is
    # returned with the reason, no exception escapes.
    sc = parkplan.random_lots("parallel", 299, seed=0)[298]
    result = ParkingPlanner(sc, PlannerSettings(time_limit_s=3.0)).plan(0)
    assert not result.success and result.stats.total_time_s < 3.0 + 1.0
    # out of steps, then out of time in the tree's search; or out of time already in the first
    assert "time limit" in result.stats.stop_reason or "within 3 s" in result.stats.stop_reason
