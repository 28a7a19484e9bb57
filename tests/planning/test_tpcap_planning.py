"""The model-based planner on TPCAP cases, and on moved, rotated and mirrored copies of them."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from parkplan.evaluation.tpcap_eval import draw_grid, evaluate_case, plan_case, single_move_length, table
from parkplan.geometry.collision import CollisionChecker
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.slot_exit import ExitSettings
from parkplan.verify import verify_result
from parkplan.world.frames import mirror, move
from parkplan.world.result import Status
from parkplan.world.tpcap import tpcap_scenario
from tests.shared import TPCAP_DIR

WIDE = math.degrees(0.75)
EARLY = PlannerSettings(stop="early", max_steps=60_000)


def _case(name: str, steer_deg: float = WIDE):
    path = TPCAP_DIR / f"{name}.csv"
    if not path.is_file():
        pytest.skip(f"TPCAP cases not found at {TPCAP_DIR}; they live in ../shared beside the checkout")
    return tpcap_scenario(path, max_steer_deg=steer_deg)


def _plans(scenario, seed: int = 0, settings: PlannerSettings = EARLY):
    planner = ParkingPlanner(scenario, settings)
    r = planner.plan_local(seed)
    frame_check = verify_result(planner.local, r) if r.path is not None else None
    return planner, r, frame_check


def _tree_is_free(planner: ParkingPlanner) -> None:
    """Every pose and motion of every target line is collision-free (an independent checker)."""
    v = planner.local.vehicle
    checker = CollisionChecker(planner.local.obstacles, v, planner.local.bounds)
    for line in planner.target.lines:
        assert checker.pose_free(line.poses).all()
        for p, d, k in zip(line.poses[:-1], line.directions, line.kappas, strict=True):
            assert checker.motion_free(p, math.atan(k * v.wheelbase), int(d))


@pytest.mark.parametrize(
    ("name", "kind", "strategy"),
    [("Case1", "parallel", "single"), ("Case2", "perpendicular", "single"),
     ("Case3", "echelon", "single"), ("Case11", "open", "single"),
     ("Case14", "perpendicular", "single"), ("Case16", "parallel", "shuffle-2")],
)  # fmt: skip
def test_cases_plan_and_verify(name: str, kind: str, strategy: str) -> None:
    planner, r, check = _plans(_case(name))
    assert (r.stats.slot.kind, r.stats.slot.source, r.stats.target_strategy) == (
        kind, "classifier", strategy)  # fmt: skip
    assert r.success, r.stats.stop_reason
    assert check.ok, check.violations
    _tree_is_free(planner)


def test_tree_sizes_per_class() -> None:
    # 2 deg steps: 43 fixed angles at 0.75 rad (perpendicular, parallel), 22 for echelon (one side),
    # 2 x 17 for open; 20 nodes each, minus the lines that could not be made free.
    sizes = {}
    for name in ("Case1", "Case2", "Case3", "Case11"):
        p = ParkingPlanner(_case(name), EARLY)
        sizes[p.stats.slot.kind] = (p.stats.target_lines + p.stats.target_lines_dropped,
                                        p.stats.target_nodes == 20 * p.stats.target_lines)  # fmt: skip
    assert sizes == {"parallel": (43, True), "perpendicular": (43, True), "echelon": (22, True),
                     "open": (34, True)}  # fmt: skip


@pytest.mark.parametrize("name", ["Case1", "Case3", "Case14"])
def test_moved_rotated_and_mirrored_copies_plan_as_well(name: str) -> None:
    sc = _case(name)
    rng = np.random.default_rng(len(name))
    copies = [
        move(sc, np.array([*rng.uniform(-50, 50, 2), rng.uniform(-math.pi, math.pi)])),
        mirror(sc, tuple(sc.goal[:2] + rng.uniform(-3, 3, 2)), rng.uniform(0, math.pi)),
        mirror(move(sc, np.array([0.0, 0.0, 1.0])), (0.0, 0.0), 0.0),
    ]
    base, r, check = _plans(sc)
    assert r.success and check.ok
    for copy in copies:
        planner, rc, cc = _plans(copy)
        assert planner.stats.slot.kind == base.stats.slot.kind
        assert rc.success, rc.stats.stop_reason
        assert cc.ok, cc.violations
        assert verify_result(copy, planner.to_world(rc)).ok or name == "Case14"  # 14 lies 7e9 m out


def test_far_case_plans_exactly_as_at_the_origin() -> None:
    sc = _case("Case14")
    at_origin = move(sc, np.array([-sc.goal[0], -sc.goal[1], 0.0]))
    assert np.abs(at_origin.goal[:2]).max() < 1e-6
    a = ParkingPlanner(sc, EARLY).plan(5)
    b = ParkingPlanner(at_origin, EARLY).plan(5)
    assert a.success and b.success and a.stats.rrt_steps == b.stats.rrt_steps
    np.testing.assert_array_equal(a.path.directions, b.path.directions)
    np.testing.assert_allclose(a.path.poses[:, :2] - sc.goal[:2], b.path.poses[:, :2] - at_origin.goal[:2],
                               rtol=0, atol=1e-5)  # fmt: skip
    assert verify_result(at_origin, b).ok


def test_very_narrow_parallel_slot() -> None:
    """Case 7: 5.19 m, far below the single-move length at either limit. At 0.75 rad the driver's
    exit leaves in a few dozen moves, and without it the tree's search finds a way out of many
    more, shorter ones; at 30 deg the poses reachable from the parked pose never leave the slot,
    so the target tree is empty."""
    wide = _case("Case7")
    assert single_move_length(wide) > 6.0
    planner, r, check = _plans(wide)
    assert r.success and check.ok, check.violations
    assert r.stats.exit_used and r.path.cusps <= planner.stats.exit_moves + 3 <= 30
    searched, r, check = _plans(wide, settings=replace(EARLY, exit=ExitSettings(enabled=False)))
    assert searched.stats.target_strategy.startswith("search-")
    assert r.success and check.ok, check.violations
    assert r.path.cusps > 60  # the search's lines: moves of whole 0.1 m motions
    _tree_is_free(searched)
    narrow = ParkingPlanner(_case("Case7", 30.0), EARLY)
    assert narrow.plan(0).status is Status.EMPTY_TARGET_TREE


def test_evaluation_reports_both_frames() -> None:
    result = evaluate_case(_case("Case13", 30.0), seeds=[0, 1], settings=EARLY)
    assert result.slot_class == "parallel" and result.successes == 2
    assert all(t.ok_world for t in result.trials)  # 4.5e9 m out: verified with rounding-scaled tolerances
    assert result.min_clearance_m > 0
    text = table([result])
    assert "Case13" in text and "2/2" in text and "slot 6.19 m" in text


def test_grid_figure_draws_shifted_plans(tmp_path) -> None:
    """Case 13 lies 4.5e9 m out: the drawn case and path are shifted so the goal is the origin."""
    plans = [plan_case(_case(name), seed=0, settings=EARLY) for name in ("Case1", "Case13")]
    for p, name in zip(plans, ("Case1", "Case13"), strict=True):
        sc = _case(name)
        assert p.ok and p.slot_class == "parallel" and p.cpu_s > 0
        np.testing.assert_allclose(p.scenario.goal, [0.0, 0.0, sc.goal[2]], atol=1e-9)
        np.testing.assert_allclose(p.scenario.start[:2], sc.start[:2] - sc.goal[:2], atol=1e-5)
        poses = p.result.path.poses
        np.testing.assert_allclose(poses[0, :2], p.scenario.start[:2], atol=1e-6)
        assert np.hypot(*poses[-1, :2]) <= EARLY.goal_tolerance_xy
        assert verify_result(p.scenario, p.result).ok
    out = tmp_path / "grid.png"
    draw_grid(plans, out, columns=2, steer_deg=WIDE)
    assert out.stat().st_size > 10_000
