"""Planner regression tests: success rates, verified paths, budgets, determinism (Algorithms 2-5)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely

from parkplan.geometry.collision import CollisionChecker
from parkplan.planning.planner import ParkingPlanner, PlannerSettings, plan
from parkplan.planning.shortcut import ShortcutSettings
from parkplan.verify import verify_result
from parkplan.world.lots import echelon_lot, parallel_lot, perpendicular_lot
from parkplan.world.result import SOURCE_RRT, SOURCE_SHORTCUT, SOURCE_TREE, Status
from tests.shared import NO_SHORTCUT

LOTS = {"perpendicular": perpendicular_lot, "parallel": parallel_lot, "echelon": echelon_lot}
EARLY = PlannerSettings(stop="early")
PAPER_EARLY = PlannerSettings(stop="early", shortcut=NO_SHORTCUT)  # the paper's pipeline alone


def _in_slot_steps(scenario, path) -> np.ndarray:
    """Which steps start with more than half the body inside the goal stall."""
    slot = shapely.Polygon(scenario.meta["slot_polygon"])
    half = 0.5 * scenario.vehicle.length * scenario.vehicle.width
    return np.array([shapely.Polygon(scenario.vehicle.footprint(p)).intersection(slot).area > half
                     for p in path.poses[:-1]])


@pytest.mark.parametrize("name", LOTS)
def test_model_planner_succeeds_and_verifies(name):
    scenario = LOTS[name]()
    results = [plan(scenario, PAPER_EARLY, seed=seed) for seed in range(12)]
    assert all(r.success for r in results), [r.status for r in results]
    for r in results:
        check = verify_result(scenario, r)
        assert check.ok, check.violations
        # The part inside the slot comes from the target tree.
        inside = _in_slot_steps(scenario, r.path)
        assert np.all(r.path.source[inside] == SOURCE_TREE)
        # RRT part first, then the tree part: one junction.
        assert np.all(np.diff(r.path.source) >= 0)


@pytest.mark.parametrize("name", LOTS)
def test_with_the_shortcut_every_path_verifies_and_is_no_dearer(name):
    scenario = LOTS[name]()
    planner, paper = ParkingPlanner(scenario, EARLY), ParkingPlanner(scenario, PAPER_EARLY)
    for seed in range(8):
        r, p = planner.plan(seed), paper.plan(seed)
        check = verify_result(scenario, r)
        assert check.ok, check.violations
        assert set(np.unique(r.path.source)) <= {SOURCE_RRT, SOURCE_TREE, SOURCE_SHORTCUT}
        assert r.path.source[-1] in (SOURCE_TREE, SOURCE_SHORTCUT)
        assert r.stats.path_cost <= p.stats.path_cost + 1e-9
        if r.stats.shortcut_from is not None or r.stats.shortcut_tightened:
            assert np.any(r.path.source == SOURCE_SHORTCUT) and r.stats.path_cost < p.stats.path_cost


@pytest.mark.parametrize("name", LOTS)
def test_paper_stopping_rule_runs_whole_batches(name):
    r = plan(LOTS[name](), PlannerSettings(stop="paper"), seed=3)
    assert r.success
    assert r.stats.rrt_steps % 1000 == 0
    assert verify_result(LOTS[name](), r).ok


def test_same_seed_same_path_and_generator_accepted():
    scenario = perpendicular_lot()
    a = plan(scenario, PAPER_EARLY, seed=11)
    b = plan(scenario, PAPER_EARLY, seed=11)
    c = plan(scenario, PAPER_EARLY, seed=np.random.default_rng(11))
    np.testing.assert_array_equal(a.path.poses, b.path.poses)
    np.testing.assert_array_equal(a.path.poses, c.path.poses)
    d = plan(scenario, PAPER_EARLY, seed=12)
    assert d.path.n_steps != a.path.n_steps or not np.array_equal(d.path.poses, a.path.poses)


def test_smoothing_never_lengthens_and_keeps_validity():
    scenario = parallel_lot()
    for seed in range(6):
        r = plan(scenario, PAPER_EARLY, seed=seed)
        assert r.unsmoothed is not None
        assert r.path.n_steps <= r.unsmoothed.n_steps
        assert r.path.length <= r.unsmoothed.length + 1e-9
        assert verify_result(scenario, r).ok
        raw = dataclasses.replace(r, path=r.unsmoothed)
        assert verify_result(scenario, raw).ok
        # The target-tree part is kept motion for motion.
        n_tree = int(np.sum(r.path.source == SOURCE_TREE))
        assert n_tree == int(np.sum(r.unsmoothed.source == SOURCE_TREE))
        np.testing.assert_array_equal(r.path.directions[-n_tree:], r.unsmoothed.directions[-n_tree:])


def test_basic_rrt_reaches_goal_from_the_slot_mouth():
    # Basic RRT (Algorithm 2) needs thousands of steps from the aisle (the benchmark measures that);
    # from in front of the slot, aligned with it, it must back straight in.
    scenario = dataclasses.replace(perpendicular_lot(), start=np.array([0.0, 1.5, np.pi / 2]))
    for seed in range(3):
        r = plan(scenario, PlannerSettings(method="rrt", stop="early", max_steps=5000), seed=seed)
        assert r.success, r.stats
        assert np.all(r.path.source == SOURCE_RRT)
        assert r.stats.target_nodes == 1
        assert verify_result(scenario, r).ok


def test_step_budget_is_reported():
    settings = PlannerSettings(stop="early", max_steps=50, batch_steps=25, shortcut=NO_SHORTCUT)
    r = plan(perpendicular_lot(), settings, seed=0)
    assert r.status is Status.STEP_BUDGET_EXHAUSTED
    assert r.path is None
    assert r.stats.rrt_steps == 50
    assert "50 steps" in r.stats.stop_reason


def test_time_budget_is_reported():
    """The budget covers the whole plan (issue 23): 1 us runs out while the target tree is built."""
    settings = PlannerSettings(stop="paper", time_limit_s=1e-6, batch_steps=10, shortcut=NO_SHORTCUT)
    r = plan(perpendicular_lot(), settings, seed=0)
    assert r.status is Status.TIME_BUDGET_EXHAUSTED
    assert r.stats.rrt_steps == 0 and "target tree" in r.stats.stop_reason


def test_a_reeds_shepp_expansion_connects_where_the_rrt_has_not_yet():
    # 10 steps reach no target-tree pose; from the nodes they added a word into the tree is free.
    sc = perpendicular_lot()
    r = plan(sc, PlannerSettings(max_steps=10), seed=0)
    assert r.success and r.stats.rrt_steps == 10
    assert r.stats.stop_reason.endswith("by a Reeds-Shepp expansion")
    assert verify_result(sc, r).ok
    off = plan(sc, PlannerSettings(max_steps=10, shortcut=ShortcutSettings(expand_nodes=0)), seed=0)
    assert off.status is Status.STEP_BUDGET_EXHAUSTED


def test_invalid_start_and_goal_are_statuses():
    scenario = perpendicular_lot()
    blocked = dataclasses.replace(scenario, start=np.array([2.6, -2.0, np.pi / 2]))  # inside a neighbour
    assert plan(blocked).status is Status.INVALID_START
    bad_goal = dataclasses.replace(scenario, goal=np.array([2.6, -4.0, np.pi / 2]))
    assert plan(bad_goal).status is Status.INVALID_GOAL


def test_model_method_classifies_a_missing_slot_kind():
    scenario = dataclasses.replace(perpendicular_lot(), slot=None)
    r = plan(scenario, EARLY, seed=0)
    assert r.success
    assert (r.stats.slot.kind, r.stats.slot.source) == ("perpendicular", "classifier")
    given = plan(perpendicular_lot(), EARLY, seed=0)
    assert (given.stats.slot.kind, given.stats.slot.source) == ("perpendicular", "file")


@pytest.mark.parametrize("seed", range(6))
def test_varied_lots_from_files(seed, tmp_path):
    """Scenario files of the three kinds with varied dimensions, neighbours and starts plan and verify."""
    rng = np.random.default_rng(seed)
    kind = ("perpendicular", "parallel", "echelon")[seed % 3]
    if kind == "perpendicular":
        sc = perpendicular_lot(slot_width=rng.uniform(2.5, 3.0), slot_depth=rng.uniform(5.1, 5.8),
                               aisle_width=rng.uniform(6.0, 7.5), neighbours=int(rng.integers(1, 5)),
                               start=(rng.uniform(-9, -5), rng.uniform(2.5, 4.0), rng.uniform(-0.2, 0.2)))
    elif kind == "parallel":
        sc = parallel_lot(slot_length=rng.uniform(6.8, 8.0), lane_width=rng.uniform(2.1, 2.6),
                          road_width=rng.uniform(5.0, 6.5), neighbours=int(rng.integers(1, 3)),
                          start=(rng.uniform(-10, -8), rng.uniform(3.8, 4.6), rng.uniform(-0.1, 0.1)))
    else:
        sc = echelon_lot(slot_angle_deg=rng.uniform(45, 75), slot_width=rng.uniform(2.5, 3.0),
                         aisle_width=rng.uniform(4.5, 6.0), neighbours=int(rng.integers(1, 4)),
                         start=(rng.uniform(-10, -7), rng.uniform(2.0, 3.0), rng.uniform(-0.1, 0.1)))
    path = tmp_path / f"{kind}.json"
    sc.save(path)
    from parkplan.world.scenario import load_scenario

    loaded = load_scenario(path)
    r = plan(loaded, EARLY, seed=seed)
    assert r.success, r.stats
    assert verify_result(loaded, r).ok


def test_safety_margin_is_respected():
    scenario = parallel_lot(slot_length=8.0, lane_width=2.6)
    r = plan(scenario, PlannerSettings(stop="early", safety_margin=0.1), seed=2)
    assert r.success
    check = verify_result(scenario, r, margin=0.1)
    assert check.ok, check.violations
    assert check.min_clearance >= 0.1 - 1e-9


def test_checker_reuse_gives_same_path():
    scenario = echelon_lot()
    checker = CollisionChecker(scenario.obstacles, scenario.vehicle, scenario.bounds, 0.0, 0.05)
    a = plan(scenario, EARLY, seed=5, checker=checker)
    b = plan(scenario, EARLY, seed=5)
    np.testing.assert_array_equal(a.path.poses, b.path.poses)


def test_next_nearest_retry_setting() -> None:
    with pytest.raises(ValueError, match="nearest_alternates"):
        PlannerSettings(nearest_alternates=-1)
    with pytest.raises(ValueError, match="nearest_alternates"):
        PlannerSettings(nearest_alternates=1.5)
    # The default leaves basic RRT the paper's step (no retry), step for step.
    sc = perpendicular_lot()
    a = plan(sc, PlannerSettings(method="rrt", max_steps=3000), seed=4)
    b = plan(sc, PlannerSettings(method="rrt", max_steps=3000, nearest_alternates=0), seed=4)
    assert a.stats.rrt_steps == b.stats.rrt_steps
    assert np.array_equal(a.search_tree.nodes, b.search_tree.nodes)


def test_next_nearest_retry_unsticks_a_long_route() -> None:
    """50 m before the slot the frontier sticks against the parked row (rrt.py); with the retry
    the planner needs far fewer steps, and every path still verifies."""
    sc = perpendicular_lot(neighbours=22, start=(-50.0, 3.25, 0.0))
    steps = {}
    for alt in (0, 1):
        settings = PlannerSettings(stop="early", nearest_alternates=alt, shortcut=NO_SHORTCUT)
        planner = ParkingPlanner(sc, settings)
        results = [planner.plan(seed) for seed in range(4)]
        assert all(r.success and verify_result(sc, r).ok for r in results)
        steps[alt] = np.median([r.stats.rrt_steps for r in results])
    assert steps[1] < 0.6 * steps[0]


def test_tracking_join_settings() -> None:
    nan = float("nan")
    for bad in (dict(track_motions=-1), dict(track_motions=60.0), dict(track_motions=True),
                dict(track_motions=10**6), dict(track_lead=0), dict(track_lead="8"),
                dict(track_basin_xy=-0.1, track_basin_yaw=0.1), dict(track_basin_yaw=nan, track_basin_xy=0.1),
                dict(track_basin_yaw=4.0, track_basin_xy=0.1), dict(track_basin_xy=0.3)):  # fmt: skip
        with pytest.raises(ValueError, match=next(iter(bad))):
            PlannerSettings(**bad)
    # Basic RRT never tracks: its "tree" is the goal pose alone, and the setting leaves it alone.
    sc = perpendicular_lot()
    a = plan(sc, PlannerSettings(method="rrt", max_steps=3000), seed=4)
    b = plan(sc, PlannerSettings(method="rrt", max_steps=3000, track_motions=0), seed=4)
    assert np.array_equal(a.search_tree.nodes, b.search_tree.nodes)
    assert a.stats.track_motions == 0


def test_tracking_basin_option_plans_verified_paths() -> None:
    """With a basin, nodes merely near a tree line are tracked too; every path still verifies."""
    sc = perpendicular_lot(neighbours=14, start=(-30.0, 3.25, 0.0))
    s = PlannerSettings(stop="early", track_basin_xy=0.5, track_basin_yaw=math.radians(10.0))
    planner = ParkingPlanner(sc, s)
    results = [planner.plan(seed) for seed in range(3)]
    assert all(r.success and verify_result(sc, r).ok for r in results)
    assert any(r.stats.track_motions > 0 for r in results)
