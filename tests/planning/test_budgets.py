"""The time limit holds over a whole plan (issue 23): target tree, fall-back searches, RRT, and
the early statuses of a start boxed in and a goal walled in.

The bounds on wall time here are loose (several times the limit) so that a loaded machine does not
fail them, and each is timed on a second plan, after the first has compiled the kernels it needs;
before the deadline these problems ran for 1.3-90 s past a 1 s limit.
``benchmarks/budgets.py`` measures the overshoot itself.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from parkplan import budget
from parkplan.planning.planner import ParkingPlanner, PlannerSettings, plan
from parkplan.world.lots import perpendicular_lot
from parkplan.world.result import Status


def _rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def _ring(cx: float, cy: float, r: float, width: float = 0.3, n: int = 48) -> list[np.ndarray]:
    out = []
    for a0 in (0.0, math.pi):
        t = np.linspace(a0, a0 + math.pi, n)
        outer = np.column_stack((cx + (r + width) * np.cos(t), cy + (r + width) * np.sin(t)))
        inner = np.column_stack((cx + r * np.cos(t[::-1]), cy + r * np.sin(t[::-1])))
        out.append(np.vstack((outer, inner)))
    return out


LOT = perpendicular_lot()
#: Three walls close the stall's mouth 2.5 m out: the car can move, never leave (the target tree's
#: fall-back searches ran 2.6 s here with a 1 s limit).
_WALLS = (_rect(-1.35, 0.0, -1.3, 2.5), _rect(1.3, 0.0, 1.35, 2.5), _rect(-1.35, 2.5, 1.35, 2.8))
BOXED_MOUTH = replace(LOT, obstacles=(*LOT.obstacles, *_WALLS), meta={})
_C = LOT.start[:2] + LOT.vehicle.center_offset * np.array([math.cos(LOT.start[2]), math.sin(LOT.start[2])])
_HALF_DIAG = math.hypot(0.5 * LOT.vehicle.length, 0.5 * LOT.vehicle.width)


def _start_in_ring(clear: float):
    return replace(LOT, obstacles=(*LOT.obstacles, *_ring(*_C, _HALF_DIAG + clear)), meta={})


def test_the_target_tree_search_stops_at_the_deadline() -> None:
    plan(BOXED_MOUTH, PlannerSettings(time_limit_s=0.3), seed=0)  # a fresh install compiles the search here
    t0 = time.perf_counter()
    result = plan(BOXED_MOUTH, PlannerSettings(time_limit_s=0.3), seed=0)
    wall = time.perf_counter() - t0
    assert result.status is Status.TIME_BUDGET_EXHAUSTED
    assert "target tree" in result.stats.stop_reason and "0.3 s" in result.stats.stop_reason
    assert wall < 3.0, wall


def test_the_rrt_stops_at_the_deadline_within_a_batch() -> None:
    """A start that can move but never leave its ring: the RRT runs out of time, not of steps; the
    kernel reads the clock within a batch, so the steps need not be a multiple of 1000."""
    settings = PlannerSettings(method="rrt", time_limit_s=0.2, max_steps=10**9)
    plan(_start_in_ring(1.0), settings, seed=0)  # compiled here on a fresh install
    t0 = time.perf_counter()
    result = plan(_start_in_ring(1.0), settings, seed=0)
    wall = time.perf_counter() - t0
    assert result.status is Status.TIME_BUDGET_EXHAUSTED and result.path is None
    assert result.stats.rrt_steps > 0
    assert wall < 2.0, wall


def test_a_boxed_in_start_is_invalid_at_once() -> None:
    result = plan(_start_in_ring(0.05), PlannerSettings(time_limit_s=30.0), seed=0)
    assert result.status is Status.INVALID_START
    assert "boxed in" in result.stats.stop_reason
    assert result.stats.rrt_steps == 0


def test_a_walled_in_goal_is_invalid_at_once() -> None:
    g = LOT.goal[:2] + LOT.vehicle.center_offset * np.array([math.cos(LOT.goal[2]), math.sin(LOT.goal[2])])
    sc = replace(LOT, obstacles=tuple(_ring(*g, _HALF_DIAG + 0.05)), bounds=None, meta={})
    result = plan(sc, PlannerSettings(), seed=0)
    assert result.status is Status.INVALID_GOAL and "walled in" in result.stats.stop_reason


def test_a_parked_start_in_a_tight_box_is_still_parked() -> None:
    """The boxed-in test does not refuse a start that needs no motion."""
    sc = replace(LOT, start=LOT.goal.copy(), meta={})
    result = plan(sc, PlannerSettings(), seed=0)
    assert result.status is Status.SUCCESS and result.path.n_steps == 0


def test_a_prepared_planner_has_its_own_budget_per_plan() -> None:
    planner = ParkingPlanner(LOT, PlannerSettings(stop="early", time_limit_s=5.0))
    time.sleep(0.01)
    assert planner.plan(1).status is Status.SUCCESS


def test_a_plan_within_its_budget_is_the_same_with_a_deadline() -> None:
    """The deadline changes nothing until it passes: same path with a 30 s and a 1000 s limit."""
    a = plan(LOT, PlannerSettings(time_limit_s=30.0), seed=3)
    b = plan(LOT, PlannerSettings(time_limit_s=1000.0), seed=3)
    assert np.array_equal(a.path.poses, b.path.poses)


def test_budget_context_nests_to_the_earlier_deadline() -> None:
    now = time.perf_counter()
    with budget.until(now + 100.0):
        with budget.until(now + 1000.0) as inner:
            assert inner == pytest.approx(now + 100.0)
        assert not budget.passed()
        with budget.until(now - 1.0), pytest.raises(budget.OutOfTimeError, match="in the test"):
            budget.check("the test")
    assert budget.current() == math.inf
