"""What a user sees: strict JSON files, one-line errors before any work, seeds, wording, help."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from parkplan.cli import _ratio_line, _summary, main
from parkplan.evaluation import bench
from parkplan.planning.planner import PlannerSettings, PlannerStats, plan
from parkplan.verify import verify_result
from parkplan.world.lots import perpendicular_lot
from parkplan.world.result import PlanResult, PlanStats, Status
from parkplan.world.scenario import Scenario, load_scenario, scenario_from_dict
from tests.shared import NO_SHORTCUT


def _strict(text: str):
    """``json.loads`` that refuses NaN and Infinity, as strict parsers do."""

    def refuse(name: str):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def _one_error_line(result, option: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {option}: "), result.stderr


# ------------------------------------------------------------------------- strict JSON (item 1)


def test_plan_file_writes_non_finite_numbers_as_null(tmp_path) -> None:
    stats = {"nan": math.nan, "inf": np.float64(np.inf), "gaps": {"left": -math.inf, "right": 1.5},
             "n": np.int64(3), "ok": np.bool_(True), "kind": Status.SUCCESS}  # fmt: skip
    PlanResult(Status.STEP_BUDGET_EXHAUSTED, None, PlanStats("model")).save(tmp_path / "p.json", **stats)
    got = _strict((tmp_path / "p.json").read_text())["stats"]
    want = {"nan": None, "inf": None, "gaps": {"left": None, "right": 1.5}, "n": 3, "ok": True,
            "kind": "success"}
    assert {k: got[k] for k in stats} == want


def test_cli_plan_file_is_strict_json(tmp_path) -> None:
    out = tmp_path / "p.json"
    result = CliRunner().invoke(main, ["plan", "parallel", "--stop", "early", "--out", str(out)])
    assert result.exit_code == 0, result.output
    stats = _strict(out.read_text())["stats"]
    assert "slot_mouth_angle_deg" in stats and stats["slot_mouth_angle_deg"] is None  # was NaN


def test_scenario_meta_non_finite_round_trips_as_none(tmp_path) -> None:
    sc = perpendicular_lot()
    sc = Scenario(sc.start, sc.goal, sc.obstacles, sc.vehicle, sc.slot, sc.bounds, sc.name,
                  meta={"angle": math.nan, "gaps": [1.0, math.inf]})  # fmt: skip
    sc.save(tmp_path / "s.json")
    assert _strict((tmp_path / "s.json").read_text())["angle"] is None
    assert load_scenario(tmp_path / "s.json").meta == {"angle": None, "gaps": [1.0, None]}


def test_bench_files_are_strict_json_without_obstacles(tmp_path) -> None:
    """No obstacle: the verifier's clearance is infinite, written as null in every file."""
    sc = Scenario(np.array([-12.0, 0.0, 0.0]), np.zeros(3), (), name="empty")
    settings = bench.BenchSettings(trials=1, stop="early", workers=1)
    bench.run_bench({"empty": sc}, ["model"], settings, tmp_path)
    (rec,) = [_strict(line) for line in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert rec["success"] and rec["min_clearance_m"] is None
    summary = _strict((tmp_path / "summary.json").read_text())
    assert summary["cells"][0]["quality"]["min_clearance_m"] is None


# --------------------------------------------------------------- output paths up front (item 2)


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["plan", "perpendicular", "--out", "{tmp}/nowhere/plan.json"], "--out"),
        (["plan", "perpendicular", "--out", "{tmp}"], "--out"),
        (["plan", "perpendicular", "--plot", "{tmp}/nowhere/p.png"], "--plot"),
        (["plan", "perpendicular", "--plot", "{tmp}/plan.txt"], "--plot"),
        (["scenario", "perpendicular", "--out", "{tmp}/nowhere/x.json"], "--out"),
        (["bench", "--trials", "1", "--out", "{tmp}/a_file/sub"], "--out"),
    ],
)
def test_bad_output_paths_fail_before_planning(tmp_path, args, option) -> None:
    (tmp_path / "a_file").write_text("")
    result = CliRunner().invoke(main, [a.replace("{tmp}", str(tmp_path)) for a in args])
    _one_error_line(result, option)
    assert result.stdout == ""  # nothing planned, nothing summarised
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_plot_without_extension_names_the_file_written(tmp_path) -> None:
    args = ["plan", "echelon", "--stop", "early", "--plot", str(tmp_path / "plan")]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "plan.png").is_file() and not (tmp_path / "plan").exists()
    assert f"picture written to {tmp_path / 'plan.png'}" in result.stdout


# -------------------------------------------------------------------------------- seeds (item 3)


@pytest.mark.parametrize(("seed", "error"), [(-1, ValueError), (1.5, TypeError), (True, TypeError),
                                             ("3", TypeError)])  # fmt: skip
def test_plan_rejects_bad_seeds_by_name(seed, error) -> None:
    with pytest.raises(error, match="^seed: "):
        plan(perpendicular_lot(), PlannerSettings(stop="early"), seed=seed)


def test_plan_accepts_numpy_ints_and_generators_alike() -> None:
    s, sc = PlannerSettings(stop="early"), perpendicular_lot()
    a, b = plan(sc, s, seed=3), plan(sc, s, seed=np.int64(3))
    c = plan(sc, s, seed=np.random.default_rng(3))
    assert a.stats.rrt_steps == b.stats.rrt_steps == c.stats.rrt_steps
    assert np.array_equal(a.path.poses, b.path.poses) and np.array_equal(a.path.poses, c.path.poses)


def test_bench_settings_reject_a_negative_seed() -> None:
    with pytest.raises(ValueError, match="^seed: "):
        bench.BenchSettings(seed=-1)


@pytest.mark.parametrize("command", [["plan", "perpendicular"], ["bench", "--trials", "1"]])
def test_cli_negative_seed_names_the_option(tmp_path, command) -> None:
    result = CliRunner().invoke(main, [*command, "--seed", "-1", "--out", str(tmp_path / "x")])
    _one_error_line(result, "--seed")
    assert not (tmp_path / "x").exists()


def _broken(scenario, seed, stop, max_steps, time_limit_s):
    raise RuntimeError("broken on purpose")


def test_cli_bench_exits_1_when_every_trial_errors(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(bench.METHODS, "broken", bench.BenchMethod(_broken, False, "always raises"))
    args = ["bench", "--scenarios", "echelon", "--methods", "broken", "--trials", "2", "--workers", "1"]
    result = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "b")])
    assert result.exit_code == 1, result.output
    assert "every trial raised an error" in result.stderr and "broken on purpose" in result.stderr


# --------------------------------------------------------------------- click usage errors (item 4)


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["plan", "perpendicular", "--method", "astar"], "--method"),
        (["plan", "perpendicular", "--max-steer-deg", "0"], "--max-steer-deg"),
        (["plan", "perpendicular", "--max-steps", "0"], "--max-steps"),
        (["plan", "perpendicular", "--bogus"], "--bogus"),
        (["plan"], "TARGET"),
        (["scenario", "perpendicular"], "--out"),
        (["nosuch"], "command"),
    ],
)
def test_click_usage_errors_are_one_line(args, option) -> None:
    _one_error_line(CliRunner().invoke(main, args), option)


def test_help_still_works() -> None:
    for args in (["--help"], ["plan", "--help"], ["bench", "--help"]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0 and result.stdout.startswith("Usage:"), result.output


# ---------------------------------------------------------------------- basic RRT wording (item 5)


def test_basic_rrt_reaches_the_goal_rather_than_a_target_tree() -> None:
    sc = perpendicular_lot()

    def reason(**kw) -> str:
        return plan(sc, PlannerSettings(**kw), seed=0).stats.stop_reason

    assert reason(method="rrt", stop="early") == "reached the goal"
    assert reason(method="rrt", max_steps=10) == "goal not reached within 10 steps"
    assert reason(max_steps=10, shortcut=NO_SHORTCUT) == "no connection within 10 steps"
    assert reason(max_steps=10) == "connected to the target tree by a Reeds-Shepp expansion"
    assert reason(stop="early") == "connected to the target tree"


def test_cli_summary_of_basic_rrt_names_the_goal_point() -> None:
    result = CliRunner().invoke(main, ["plan", "perpendicular", "--method", "rrt", "--stop", "early"])
    assert result.exit_code == 0, result.output
    assert "status     success: reached the goal" in result.stdout
    (steps,) = [line for line in result.stdout.splitlines() if line.startswith("steps")]
    assert steps.endswith("goal point (basic RRT)") and "target tree" not in steps


# ------------------------------------------------------------------------- bench headline (item 7)


def _cell(method: str, successes: int) -> dict:
    return {"method": method, "successes": successes}


def test_ratio_line_leads_with_all_trials_and_says_when_there_is_no_success() -> None:
    r = {"scenario": "parallel", "method": "rrt", "base": "model", "time_ratio": 8.3, "time_ratio_all": 18.2,
         "steps_ratio": 30.4, "steps_ratio_all": 49.5, "paper_time_ratio": 4.6, "paper_steps_ratio": 3.0}
    line = _ratio_line(r, _cell("rrt", 5), _cell("model", 200))
    assert line.startswith("parallel: rrt/model average time 18.2 (paper 4.6), "
                           "average steps 49.5 (paper 3.0) over all trials")
    assert line.endswith("over successes only 8.3 and 30.4")
    none = _ratio_line({**r, "time_ratio": None, "steps_ratio": None}, _cell("rrt", 0), _cell("model", 3))
    assert "average time 18.2" in none and none.endswith("rrt succeeded in no trial")


def test_methods_without_a_step_count_show_a_dash() -> None:
    recs = []
    for seed in (0, 1):
        rec = bench._blank("perpendicular", "ompl-rrtconnect", seed)
        rec.update(status="success", success=True, verified=True, steps=None, total_time_s=0.03,
                   plan_time_s=0.02, smooth_time_s=None)  # fmt: skip
        recs.append(rec)
    cell = bench.summarise_cell("perpendicular", "ompl-rrtconnect", recs)
    assert cell["steps"]["avg"] is None
    (row,) = bench._table1([cell])[2:]
    assert row.split(" | ")[3:6] == ["**–**"] * 3


def test_ompl_without_iterations_reports_no_step_count() -> None:
    pytest.importorskip("ompl")
    from parkplan.baselines.ompl_baseline import plan_ompl

    result = plan_ompl(perpendicular_lot(), "rrtconnect", seed=1)
    assert result.success and result.stats.rrt_steps is None


# ------------------------------------------------------------------------------ help, hint (item 8)


def test_help_names_csv_targets_and_every_method() -> None:
    assert ".csv" in CliRunner().invoke(main, ["plan", "--help"]).stdout
    text = " ".join(CliRunner().invoke(main, ["bench", "--help"]).stdout.split())
    names = ("rrt", "model", "hybrid-astar", "ompl-rrtconnect", "ompl-rrtstar", "ompl-bitstar", "ompl-aorrtc")
    assert all(name in text for name in names), text


def test_compile_hint_only_after_a_slow_load(capsys) -> None:
    result = PlanResult(Status.STEP_BUDGET_EXHAUSTED, None, PlannerStats(method="model"))
    _summary(perpendicular_lot(), result, None, 0.2)
    fast = capsys.readouterr().out
    _summary(perpendicular_lot(), result, None, 6.0)
    slow = capsys.readouterr().out
    assert "200 ms" in fast and "compiles" not in fast
    assert "6000 ms" in slow and "the first run after installing compiles them" in slow



@pytest.mark.parametrize(
    ("key", "hint"), [("bound", "bounds"), ("obstacle", "obstacles"), ("vehicles", "vehicle")]
)
def test_a_field_that_looks_like_a_typo_is_refused(key, hint) -> None:
    data = perpendicular_lot().to_dict()
    data[key] = data[hint]
    with pytest.raises(ValueError, match=f"{key}: unknown field \\(did you mean {hint}\\?\\)"):
        scenario_from_dict(data)


def test_other_extra_fields_pass_through_as_meta() -> None:
    data = perpendicular_lot().to_dict()
    data["my_note"] = "kept"
    assert scenario_from_dict(data).meta["my_note"] == "kept"


def test_an_unknown_pose_field_is_refused() -> None:
    data = perpendicular_lot().to_dict()
    data["goal"]["yaw_deg"] = 90
    with pytest.raises(ValueError, match="goal.yaw_deg: unknown field"):
        scenario_from_dict(data)


def test_a_stall_outline_left_behind_by_a_moved_goal_is_refused() -> None:
    data = perpendicular_lot().to_dict()
    scenario_from_dict(data)  # the built-in outline holds the goal
    data["goal"]["x"] += 5.2  # two stalls along, the outline not moved
    with pytest.raises(ValueError, match="slot_polygon: does not contain the parked car's centre"):
        scenario_from_dict(data)


def test_plan_out_refuses_to_overwrite_the_scenario(tmp_path) -> None:
    lot = tmp_path / "lot.json"
    perpendicular_lot().save(lot)
    before = lot.read_text()
    result = CliRunner().invoke(main, ["plan", str(lot), "--out", str(lot)])
    _one_error_line(result, "--out")
    assert lot.read_text() == before


def test_plan_keeps_the_safety_margin_it_is_given(tmp_path) -> None:
    out = tmp_path / "plan.json"
    result = CliRunner().invoke(main, ["plan", "perpendicular", "--stop", "early", "--safety-margin", "0.2",
                                       "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    stats = _strict(out.read_text())["stats"]
    assert stats["verified"] and stats["min_clearance_m"] >= 0.2


@pytest.mark.parametrize("method", ["model", "rrt"])
def test_a_start_already_parked_gives_a_path_of_no_motion(method, tmp_path) -> None:
    lot = perpendicular_lot()
    near = replace(lot, start=lot.goal + np.array([0.03, -0.02, 0.01]))  # within 0.1 m and 2 deg
    r = plan(near, PlannerSettings(method=method), seed=0)
    assert r.success and r.path.n_steps == 0 and r.stats.rrt_steps == 0
    assert "already parked" in r.stats.stop_reason
    assert verify_result(near, r).ok
    away = replace(lot, start=lot.goal + np.array([0.0, 0.3, 0.0]))  # 0.3 m out: a real plan
    assert plan(away, PlannerSettings(method=method, stop="early"), seed=0).path.n_steps > 0
    path = tmp_path / "parked.json"
    near.save(path)
    out = CliRunner().invoke(main, ["plan", str(path), "--method", method, "--plot", str(tmp_path / "p.png")])
    assert out.exit_code == 0 and (tmp_path / "p.png").stat().st_size > 0, out.output


def test_the_seed_is_checked_even_when_no_search_runs() -> None:
    lot = perpendicular_lot()
    parked = replace(lot, start=lot.goal.copy())
    with pytest.raises(ValueError, match="seed"):
        plan(parked, seed=-1)
