"""Reeds-Shepp shortcuts into the target tree (planning/shortcut.py) and the path cost that ranks them
(planning/cost.py): the ranked cost is the cost of the path that results, the bound prunes nothing it
should keep, every shortcut path verifies, and the settings refuse what they cannot do."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

import parkplan
from parkplan.cli import main
from parkplan.planning import shortcut
from parkplan.planning.cost import CostSettings, path_cost, run_time
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.shortcut import ShortcutSettings
from parkplan.trajectory.stage import TrajectorySettings
from parkplan.verify import verify_result, verify_trajectory
from parkplan.world.lots import builtin_scenario
from parkplan.world.result import SOURCE_SHORTCUT, Path, PlanResult, PlanStats, Status
from parkplan.world.tpcap import tpcap_scenario
from tests.shared import NO_SHORTCUT, TPCAP_DIR

LOTS = ("perpendicular", "parallel", "echelon")


def _paper_path(name: str, seed: int = 0):
    planner = ParkingPlanner(builtin_scenario(name), PlannerSettings(shortcut=NO_SHORTCUT))
    return planner, planner.plan_local(seed).path


def test_run_time_is_the_rest_to_rest_bound_and_never_gains_by_splitting() -> None:
    assert run_time(10.0, 2.5, 1.0) == pytest.approx(10.0 / 2.5 + 2.5)
    assert run_time(1.0, 2.5, 1.0) == pytest.approx(2.0)
    assert run_time(0.0, 2.5, 1.0) == 0.0
    rng = np.random.default_rng(0)
    for a, b in rng.uniform(0.0, 20.0, size=(200, 2)):  # the bound in _costs relies on this
        assert run_time(a + b, 2.5, 1.0) <= run_time(a, 2.5, 1.0) + run_time(b, 2.5, 1.0) + 1e-12


def test_path_cost_counts_time_gears_and_wheel_turns_at_direction_changes() -> None:
    v = builtin_scenario("parallel").vehicle
    # 2 m forward straight, 1 m back at a left steering of 0.3 rad: two runs, one gear change.
    n1, n2 = 20, 10
    dirs = np.r_[np.ones(n1, dtype=np.int64), -np.ones(n2, dtype=np.int64)]
    steer = np.r_[np.zeros(n1), np.full(n2, 0.3)]
    poses = np.zeros((n1 + n2 + 1, 3))
    x, y, yaw = 0.0, 0.0, 0.0
    for i in range(n1 + n2):
        kappa, ds = math.tan(steer[i]) / v.wheelbase, dirs[i] * 0.1
        if abs(kappa) > 0:
            x, y, yaw = (x + (math.sin(yaw + kappa * ds) - math.sin(yaw)) / kappa,
                         y - (math.cos(yaw + kappa * ds) - math.cos(yaw)) / kappa, yaw + kappa * ds)
        else:
            x, y = x + ds * math.cos(yaw), y + ds * math.sin(yaw)
        poses[i + 1] = x, y, yaw
    path = Path(poses, dirs, steer, np.zeros(n1 + n2, dtype=np.int64))
    want = 100.0 * (run_time(2.0, v.max_speed, v.max_accel) + run_time(1.0, v.max_speed, v.max_accel)
                    + 0.3 / v.max_steer_rate) + 5.0
    assert path_cost(path, v, CostSettings()) == pytest.approx(want)
    assert path_cost(path, v, CostSettings(time_weight=0.0, gear_weight=1.0)) == pytest.approx(1.0)


@pytest.mark.parametrize("name", LOTS)
def test_the_runs_before_and_after_each_pose_add_up_to_the_path_cost(name) -> None:
    planner, path = _paper_path(name)
    v, cost = planner.local.vehicle, CostSettings()
    runs = shortcut._runs(path, v, cost)
    assert runs.cost == pytest.approx(path_cost(path, v, cost))
    lim = np.array([v.max_speed, v.max_accel, v.max_steer_rate])
    for at in range(0, path.n_steps + 1, 7):  # cutting the path anywhere and joining it again
        head, tail = runs.head[at], runs.tail[at]
        t, g = head[2] + tail[2], head[3] + tail[3]
        if head[0] != 0 and tail[0] != 0 and head[0] != tail[0]:
            t += run_time(head[1], *lim[:2]) + run_time(tail[1], *lim[:2]) + abs(tail[4] - head[4]) / lim[2]
            g += 1
        else:
            t += run_time(head[1] + tail[1], *lim[:2])
        assert 100.0 * t + 5.0 * g == pytest.approx(runs.cost)


@pytest.mark.parametrize("name", ["perpendicular", "parallel"])  # echelon's RRT path has none cheaper
def test_the_ranked_cost_is_the_cost_of_the_path_it_gives(name) -> None:
    planner, path = _paper_path(name)
    v, s, cost = planner.local.vehicle, ShortcutSettings(), CostSettings()
    found = shortcut.search(path, path.n_steps, planner.entries, (planner.checker.model,), v, s, cost)
    assert found is not None and found.cost < path_cost(path, v, cost)
    new = shortcut.apply(path, found, planner.entries, v)
    assert path_cost(new, v, cost) == pytest.approx(found.cost, rel=1e-9)
    check = verify_result(planner.local, _result_like(planner, new))
    assert check.ok, check.violations


def test_the_bound_prunes_only_words_at_or_above_the_limit() -> None:
    planner, path = _paper_path("perpendicular")
    v, ent = planner.local.vehicle, planner.entries
    lim = np.array([v.max_speed, v.max_accel, v.max_steer_rate])
    which = np.arange(0, len(ent.poses), 3)
    radius = v.min_turning_radius * 1.25

    def ranked(limit: float):
        c, o, w = shortcut._costs(*path.poses[0], which, ent.poses, ent.rest, np.zeros(5), radius,
                                  v.wheelbase, lim, np.array([100.0, 5.0]), limit)  # fmt: skip
        return sorted(zip(c.round(9), o, w, strict=True))

    every = ranked(np.inf)
    limit = float(np.median([c for c, _, _ in every]))
    assert ranked(limit) == [row for row in every if row[0] < limit]


def test_tightening_keeps_the_ends_never_costs_more_and_verifies() -> None:
    planner, path = _paper_path("parallel", seed=3)
    v, cost = planner.local.vehicle, CostSettings()
    model = planner.checker.model
    tight, done = shortcut.tighten(path, model, model, v, ShortcutSettings(), cost)
    assert done >= 1 and np.any(tight.source == SOURCE_SHORTCUT)
    assert path_cost(tight, v, cost) < path_cost(path, v, cost)
    np.testing.assert_allclose(tight.poses[[0, -1]], path.poses[[0, -1]], atol=1e-9)
    assert verify_result(planner.local, _result_like(planner, tight)).ok


def test_the_shortcut_keeps_the_soft_margin_where_the_lot_allows() -> None:
    # In the perpendicular lot the word from the start passes the neighbours' corners: with the hard
    # margin alone it grazes them, with the soft margin (0.2 m) it keeps its distance. One turning
    # radius: the timed ones may choose a wider word that keeps its distance anyway.
    sc = builtin_scenario("perpendicular")
    one = ShortcutSettings(timed_scales=())
    for seed in range(3):
        soft = ParkingPlanner(sc, PlannerSettings(shortcut=one)).plan(seed)
        hard = ParkingPlanner(sc, PlannerSettings(soft_margin=0.0, shortcut=one)).plan(seed)
        assert verify_result(sc, soft).min_clearance >= 0.15 > 0.1 > verify_result(sc, hard).min_clearance
        assert soft.path.length >= hard.path.length
        assert verify_result(sc, ParkingPlanner(sc).plan(seed)).min_clearance >= 0.15  # the defaults too


@pytest.mark.parametrize("name", LOTS)
def test_default_plans_are_shorter_deterministic_and_verify_with_their_trajectories(name) -> None:
    sc = builtin_scenario(name)
    new, old = ParkingPlanner(sc), ParkingPlanner(sc, PlannerSettings(shortcut=NO_SHORTCUT))
    for seed in range(4):
        a, b, p = new.plan(seed), new.plan(seed), old.plan(seed)
        np.testing.assert_array_equal(a.path.poses, b.path.poses)
        assert verify_result(sc, a).ok and verify_trajectory(sc, a.trajectory).ok
        assert a.stats.path_cost <= p.stats.path_cost + 1e-9
        assert a.path.cusps <= p.path.cusps


@pytest.mark.skipif(not TPCAP_DIR.is_dir(), reason=f"the TPCAP cases are not at {TPCAP_DIR} (no ../shared)")
def test_on_every_tpcap_case_the_shortcut_paths_verify() -> None:
    for case in range(1, 21):
        sc = tpcap_scenario(TPCAP_DIR / f"Case{case}.csv", max_steer_deg=math.degrees(0.75))
        r = ParkingPlanner(sc, PlannerSettings(stop="early", max_steps=20_000, time_limit_s=10.0)).plan(0)
        if not r.success:
            continue  # a search that ran out is another test's subject
        check = verify_result(sc, r)
        assert check.ok, (case, check.violations)
        assert verify_trajectory(sc, r.trajectory).ok, case


def test_settings_refuse_a_radius_below_the_cars_and_name_the_field() -> None:
    with pytest.raises(ValueError, match="radius_scale"):
        ShortcutSettings(radius_scale=0.9)
    with pytest.raises(ValueError, match="entry_every"):
        ShortcutSettings(entry_every=0)
    with pytest.raises(ValueError, match="time_weight"):
        CostSettings(time_weight=-1.0)


def test_the_cli_says_what_the_shortcut_did_and_can_leave_it_out() -> None:
    runner = CliRunner()
    on = runner.invoke(main, ["plan", "perpendicular", "--no-trajectory"])
    off = runner.invoke(main, ["plan", "perpendicular", "--no-trajectory", "--no-shortcut"])
    assert on.exit_code == 0 and off.exit_code == 0, (on.output, off.output)
    assert "shortcut   from the start into the target tree" in on.output
    assert "shortcut" not in off.output and "verifier   passed" in off.output


def _result_like(planner: ParkingPlanner, path: Path):
    """A success result holding ``path`` (goal frame) for verify_result against ``planner.local``."""
    return PlanResult(Status.SUCCESS, path, PlanStats(method="model"))


@pytest.mark.parametrize("name", LOTS)
def test_anytime_returns_the_cheapest_of_its_connections_never_dearer_than_the_paper_rule(name) -> None:
    sc = builtin_scenario(name)
    anytime = PlannerSettings(stop="anytime", max_steps=6000, time_limit_s=math.inf)
    a, b = ParkingPlanner(sc, anytime).plan(5), ParkingPlanner(sc, anytime).plan(5)
    paper = ParkingPlanner(sc).plan(5)  # its one batch is the anytime search's first
    assert a.success and verify_result(sc, a).ok and verify_trajectory(sc, a.trajectory).ok
    assert a.stats.rrt_steps == 6000 and a.stats.connections >= 2
    assert f"cheapest of {a.stats.connections} connections" in a.stats.stop_reason
    assert a.stats.path_cost <= paper.stats.path_cost + 1e-9
    np.testing.assert_array_equal(a.path.poses, b.path.poses)  # a step budget: the same path again


def test_anytime_stops_at_its_time_budget_and_fails_only_without_any_connection() -> None:
    sc = builtin_scenario("perpendicular")
    r = ParkingPlanner(sc, PlannerSettings(stop="anytime", time_limit_s=0.2)).plan(0)
    assert r.success and r.stats.connections >= 1
    assert r.stats.plan_time_s + r.stats.smooth_time_s < 0.2 + 1.5  # it stops: one batch and path past it
    few = ParkingPlanner(sc, PlannerSettings(stop="anytime", max_steps=20, time_limit_s=5.0,
                                             shortcut=NO_SHORTCUT)).plan(0)
    assert few.status is Status.STEP_BUDGET_EXHAUSTED and few.stats.connections == 0


def test_timed_radii_keep_the_quickest_and_only_where_asked() -> None:
    # The same seed grows the same RRT; the shortcut at the default radius is one of the candidates
    # the timed radii are compared with, so their trajectory is never slower.
    if TPCAP_DIR.is_dir():
        sc = tpcap_scenario(TPCAP_DIR / "Case17.csv", max_steer_deg=math.degrees(0.75))
    else:
        sc = builtin_scenario("perpendicular")
    one = PlannerSettings(shortcut=ShortcutSettings(timed_scales=()))
    early = PlannerSettings(stop="early")
    faster = 0
    for seed in range(4):
        timed, alone = ParkingPlanner(sc).plan(seed), ParkingPlanner(sc, one).plan(seed)
        assert timed.success and alone.success and verify_result(sc, timed).ok
        assert timed.trajectory.duration <= alone.trajectory.duration + 1e-9
        faster += timed.trajectory.duration < alone.trajectory.duration - 0.1
        assert verify_trajectory(sc, timed.trajectory).ok
        # the early rule (the fastest answer) tries the default radius alone
        a = ParkingPlanner(sc, early).plan(seed)
        b = ParkingPlanner(sc, replace(early, shortcut=ShortcutSettings(timed_scales=()))).plan(seed)
        np.testing.assert_array_equal(a.path.poses, b.path.poses)
    if TPCAP_DIR.is_dir():
        assert faster >= 1  # case 17: the least radius's word is seconds quicker
    # with the stage off nothing times the candidates: the default radius alone
    off = TrajectorySettings(enabled=False)
    a = ParkingPlanner(sc, PlannerSettings(trajectory=off)).plan(0)
    b = ParkingPlanner(sc, replace(one, trajectory=off)).plan(0)
    np.testing.assert_array_equal(a.path.poses, b.path.poses)


@pytest.mark.parametrize("bad", [(0.9,), (1.0, -2.0), (float("nan"),)])
def test_timed_scales_below_one_are_refused_by_name(bad) -> None:
    with pytest.raises(ValueError, match="timed_scales"):
        ShortcutSettings(timed_scales=bad)


@pytest.mark.parametrize("lot", [76, 82])
def test_an_expansions_rrt_branch_is_smoothed(lot: int) -> None:
    # Generated parallel lots whose plan joins the target tree by a Reeds-Shepp expansion: the RRT
    # branch before the word shuffled through the aisle (30-52 direction changes as grown); smoothed
    # and given a word of its own, the path keeps a fraction of them.
    sc = parkplan.random_lots("parallel", lot + 1, seed=0)[lot]
    smoothed = ParkingPlanner(sc).plan(0)
    raw = ParkingPlanner(sc, PlannerSettings(smooth=False)).plan(0)
    for r in (smoothed, raw):
        assert r.success and "expansion" in r.stats.stop_reason and verify_result(sc, r).ok
    assert smoothed.path.cusps * 2 < raw.path.cusps
    assert verify_trajectory(sc, smoothed.trajectory).ok
