"""Tests of the benchmark: records, failures counted, determinism, summaries, the ``bench`` command."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from parkplan.cli import main
from parkplan.evaluation.bench import (
    METHODS,
    PAPER_TABLE1,
    RECORD_FIELDS,
    TIME_FIELDS,
    BenchMethod,
    BenchSettings,
    cusps_in_slot,
    resolve_scenarios,
    rrt_steer_change,
    run_bench,
)
from parkplan.planning.planner import PlannerSettings, plan
from parkplan.world.lots import echelon_lot
from parkplan.world.result import SOURCE_RRT, SOURCE_TREE, Path, PlanResult, PlanStats, Status
from parkplan.world.scenario import Scenario
from tests.shared import TPCAP_DIR

# Echelon: the model-based planner connects within 1000 steps, basic RRT needs several thousand,
# so a 2000-step budget makes the RRT trials fail quickly.
SMALL = BenchSettings(trials=2, seed=3, max_steps=2000, workers=1)


@pytest.fixture(scope="module")
def bench_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    report = run_bench(resolve_scenarios(["echelon"]), ["rrt", "model"], SMALL, out, command="test")
    return out, report


def _untimed(records):
    return [{k: v for k, v in r.items() if k not in TIME_FIELDS} for r in records]


def test_runs_jsonl_has_every_trial_with_every_field(bench_dir):
    out, report = bench_dir
    lines = (out / "runs.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines]
    assert len(records) == 2 * SMALL.trials
    for r in records:
        assert set(RECORD_FIELDS) <= set(r)
        assert isinstance(r["verified"], bool)
        assert r["success"] == (r["status"] == "success" and r["verified"])
    # Sorted by scenario, method in the order given, then seed; seeds S + i for every method.
    assert [(r["method"], r["seed"]) for r in records] == [("rrt", 3), ("rrt", 4), ("model", 3), ("model", 4)]
    assert records == report.records


def test_failures_are_counted_not_dropped(bench_dir):
    out, _ = bench_dir
    summary = json.loads((out / "summary.json").read_text())
    cells = {(c["scenario"], c["method"]): c for c in summary["cells"]}
    assert set(cells) == {("echelon", "rrt"), ("echelon", "model")}
    for c in cells.values():
        assert c["successes"] + c["failures"] == c["trials"] == SMALL.trials
    rrt, model = cells["echelon", "rrt"], cells["echelon", "model"]
    assert rrt["failures"] == 2 and rrt["status_counts"] == {"step_budget_exhausted": 2}
    assert rrt["steps"]["avg"] is None and rrt["steps_all"]["avg"] == 2000
    assert model["successes"] == 2 and model["steps"]["avg"] == 1000
    t = model["time_s"]
    assert t["min"] <= t["median"] <= t["p95"] <= t["max"]
    assert model["paper"]["avg_time_s"] == PAPER_TABLE1["echelon", "model"].avg_time_s
    ratio = summary["ratios"][0]
    assert (ratio["method"], ratio["base"]) == ("rrt", "model")
    assert ratio["time_ratio"] is None  # no successful RRT trial to average
    assert ratio["steps_ratio_all"] == pytest.approx(2.0)
    assert ratio["paper_time_ratio"] == pytest.approx(5.28 / 0.18)


def test_quality_columns_of_successful_trials(bench_dir):
    _, report = bench_dir
    scenario = echelon_lot()
    model = [r for r in report.records if r["method"] == "model"]
    for r in model:
        assert r["verified"] and r["path_length_m"] > 0 and r["min_clearance_m"] > 0
        assert 0 <= r["cusps_in_slot"] <= r["cusps"]
        # Before smoothing comes from result.unsmoothed, after from result.path.
        result = plan(scenario, PlannerSettings(method="model", max_steps=SMALL.max_steps), seed=r["seed"])
        before = result.unsmoothed if result.unsmoothed is not None else result.path
        assert r["rrt_mean_abs_steer_change_before"] == pytest.approx(rrt_steer_change(before))
        assert r["rrt_mean_abs_steer_change_after"] == pytest.approx(rrt_steer_change(result.path))
        assert r["path_length_m"] == pytest.approx(result.path.length)
    q = next(c for c in report.summary["cells"] if c["method"] == "model")["quality"]
    assert sum(q["cusps_in_slot_counts"].values()) == 2
    # Trials whose RRT part a shortcut replaced whole have no "after" and are left out of the reduction.
    pairs = [(r["rrt_mean_abs_steer_change_before"], r["rrt_mean_abs_steer_change_after"]) for r in model
             if r["rrt_mean_abs_steer_change_before"] and r["rrt_mean_abs_steer_change_after"] is not None]
    if pairs:
        mean_before, mean_after = np.mean(pairs, axis=0)
        assert q["smoothing_reduction_pct"] == pytest.approx(100.0 * (1.0 - mean_after / mean_before))
    else:
        assert q["smoothing_reduction_pct"] is None


def test_summary_md_has_table1_with_paper_beside_ours(bench_dir):
    out, _ = bench_dir
    md = (out / "summary.md").read_text()
    assert "| scenario | method | success | max steps | min steps | avg steps |" in md
    assert "| echelon | rrt | 0/2 | 13000 / **–** |" in md
    assert "| echelon | model | 2/2 | 1000 / **1000** |" in md
    assert "Command: `test`" in md and "cores" in md


def test_same_seed_same_records_and_pool_matches_serial(bench_dir, tmp_path):
    _, first = bench_dir
    again = run_bench(resolve_scenarios(["echelon"]), ["rrt", "model"], SMALL)
    assert _untimed(again.records) == _untimed(first.records)
    pooled = run_bench(resolve_scenarios(["echelon"]), ["rrt", "model"], BenchSettings(
        trials=2, seed=3, max_steps=2000, workers=2), tmp_path)
    assert _untimed(pooled.records) == _untimed(first.records)
    assert len((tmp_path / "runs.jsonl").read_text().splitlines()) == 4


def _explode(scenario, seed, stop, max_steps, time_limit_s):
    raise RuntimeError(f"boom at seed {seed}")


def test_a_trial_that_raises_is_an_error_record(monkeypatch):
    monkeypatch.setitem(METHODS, "explode", BenchMethod(_explode, True, "raises"))
    report = run_bench(resolve_scenarios(["echelon"]), ["explode", "model"],
                       BenchSettings(trials=2, seed=5, workers=1))
    errors = [r for r in report.records if r["method"] == "explode"]
    assert [r["status"] for r in errors] == ["error", "error"]
    assert [r["error"] for r in errors] == ["RuntimeError: boom at seed 5", "RuntimeError: boom at seed 6"]
    assert not any(r["success"] for r in errors)
    cell = report.summary["cells"][0]
    assert (cell["trials"], cell["failures"], cell["errors"]) == (2, 2, 2)
    # The other method's trials are unaffected.
    assert report.summary["cells"][1]["successes"] == 2


def _teleport(scenario, seed, stop, max_steps, time_limit_s):
    """A 'planner' that claims success with a path jumping straight to the goal."""
    poses = np.vstack((scenario.start, scenario.goal))
    path = Path(poses, np.ones(1, dtype=np.int64), np.zeros(1), np.zeros(1, dtype=np.int64))
    return PlanResult(Status.SUCCESS, path, PlanStats("teleport", rrt_steps=1))


def test_a_registered_method_with_an_unverified_path_fails(monkeypatch):
    monkeypatch.setitem(METHODS, "teleport", BenchMethod(_teleport, False, "jumps"))
    report = run_bench(resolve_scenarios(["echelon"]), ["teleport"], BenchSettings(trials=2, workers=1))
    for r in report.records:
        assert r["status"] == "success" and not r["verified"] and not r["success"]
        assert r["violations"] and r["rrt_mean_abs_steer_change_before"] is None
    cell = report.summary["cells"][0]
    assert (cell["successes"], cell["failures"], cell["unverified"]) == (0, 2, 2)


def test_unknown_method_and_bad_settings_are_refused():
    with pytest.raises(ValueError, match="methods"):
        run_bench(resolve_scenarios(["echelon"]), ["nope"], SMALL)
    with pytest.raises(ValueError, match="trials"):
        BenchSettings(trials=0)
    with pytest.raises(ValueError, match="neither a built-in"):
        resolve_scenarios(["nowhere"])
    assert {"model", "rrt"} <= set(METHODS)


def _straight_path(xs: list[float], source: list[int] | None = None) -> Path:
    poses = np.column_stack((xs, np.zeros(len(xs)), np.zeros(len(xs))))
    dirs = np.sign(np.diff(xs)).astype(np.int64)
    src = np.array(source if source is not None else [SOURCE_RRT] * len(dirs), dtype=np.int64)
    return Path(poses, dirs, np.zeros(len(dirs)), src)


def test_cusps_in_slot_counts_only_cusps_touching_the_slot():
    path = _straight_path([0.0, 0.1, 0.2, 0.1, 0.0, 0.1])  # cusps at x = 0.2 and x = 0.0
    near = {"slot_polygon": [[3.8, -1.0], [6.0, -1.0], [6.0, 1.0], [3.8, 1.0]]}  # fronts at 3.9, 3.7
    far = {"slot_polygon": [[10.0, -1.0], [12.0, -1.0], [12.0, 1.0], [10.0, 1.0]]}
    base = dict(start=np.zeros(3), goal=np.array([20.0, 0.0, 0.0]), obstacles=())
    assert path.cusps == 2
    assert cusps_in_slot(Scenario(**base, meta=far), path) == 0
    assert cusps_in_slot(Scenario(**base, meta=near), path) == 1  # only the cusp at x = 0.2
    # Without a slot polygon: the goal footprint grown by 0.5 m (rear end at x = -1.5 + goal x).
    assert cusps_in_slot(Scenario(start=np.zeros(3), goal=np.array([5.0, 0.0, 0.0]), obstacles=()), path) == 2
    assert cusps_in_slot(Scenario(start=np.zeros(3), goal=np.array([6.0, 0.0, 0.0]), obstacles=()), path) == 0


def test_rrt_steer_change_uses_the_rrt_part_only():
    path = _straight_path([0.0, 0.1, 0.2, 0.3, 0.4], [SOURCE_RRT] * 3 + [SOURCE_TREE])
    path = Path(path.poses, path.directions, np.array([0.0, 0.1, 0.3, -0.5]), path.source)
    assert rrt_steer_change(path) == pytest.approx(0.15)
    assert rrt_steer_change(_straight_path([0.0, 0.1])) is None


def test_cli_bench_writes_the_files(tmp_path):
    out = tmp_path / "b"
    args = ["bench", "--scenarios", "echelon", "--methods", "model", "--trials", "2", "--workers", "1"]
    result = CliRunner().invoke(main, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    written = {p.name for p in out.iterdir()}
    assert written == {"runs.jsonl", "summary.json", "summary.md", "index.html", "viewers"}
    assert [p.name for p in (out / "viewers").iterdir()] == ["echelon-model.html"]
    assert "2 trials" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["command"].startswith("parkplan bench --scenarios echelon --methods model --trials 2")
    assert summary["cells"][0]["successes"] == 2


def test_cli_bench_without_viewers(tmp_path):
    out = tmp_path / "b"
    args = ["bench", "--scenarios", "echelon", "--methods", "model", "--trials", "1", "--workers", "1"]
    result = CliRunner().invoke(main, [*args, "--out", str(out), "--no-viewers"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == {"runs.jsonl", "summary.json", "summary.md"}


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--scenarios", "nowhere"], "--scenarios"),
        (["--methods", "model,nope"], "--methods"),
        (["--trials", "0"], "--trials"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_cli_bench_bad_options_exit_2_with_one_line(tmp_path, args, option):
    result = CliRunner().invoke(main, ["bench", *args, "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {option}:"), result.stderr
    assert not (tmp_path / "x").exists()


def test_cli_bench_names_the_ompl_extra_when_ompl_is_missing(tmp_path, monkeypatch):
    """Without OMPL the OMPL methods are not registered; asking for one says which extra to install."""
    from parkplan.evaluation import bench

    without = {k: v for k, v in bench.METHODS.items() if not k.startswith("ompl-")}
    monkeypatch.setattr(bench, "METHODS", without)
    args = ["bench", "--methods", "model,ompl-rrtconnect", "--out", str(tmp_path / "x")]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2
    assert "'ompl-rrtconnect'" in result.stderr and "parkplan[ompl]" in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_cli_bench_tpcap_folder(tmp_path):
    cases = tmp_path / "cases"
    cases.mkdir()
    empty = CliRunner().invoke(main, ["bench", "--tpcap", str(cases), "--out", str(tmp_path / "x")])
    assert empty.exit_code == 2 and empty.stderr.startswith("error: --tpcap:")
    # Start, goal, one square obstacle beside the straight drive (TPCAP CSV layout).
    (cases / "Case1.csv").write_text("0,0,0,8,0,0,1,4,4,3,5,3,5,4,4,4\n")
    out = tmp_path / "b"
    args = ["bench", "--tpcap", str(cases), "--methods", "rrt", "--trials", "1", "--workers", "1"]
    result = CliRunner().invoke(main, [*args, "--max-steps", "3000", "--out", str(out)])
    assert result.exit_code == 0, result.output
    (record,) = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert (record["scenario"], record["method"]) == ("Case1", "rrt")
    assert record["status"] != "error", record["error"]


def test_cli_bench_tpcap_cases_one_row_per_case(tmp_path):
    """Two shared TPCAP cases, one trial each at 0.75 rad: runs.jsonl, and a summary row per case."""
    if not (TPCAP_DIR / "Case3.csv").is_file():
        pytest.skip(f"TPCAP cases not found at {TPCAP_DIR}; they live in ../shared beside the checkout")
    cases = tmp_path / "cases"
    cases.mkdir()
    for name in ("Case1", "Case3"):
        shutil.copy(TPCAP_DIR / f"{name}.csv", cases)
    out = tmp_path / "b"
    steer = f"{math.degrees(0.75):.4f}"
    args = ["bench", "--tpcap", str(cases), "--methods", "model", "--trials", "1", "--workers", "1",
            "--stop", "early", "--max-steer-deg", steer, "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [(r["scenario"], r["seed"]) for r in records] == [("Case1", 0), ("Case3", 0)]
    assert all(r["success"] and r["verified"] for r in records), [r["stop_reason"] for r in records]
    summary = json.loads((out / "summary.json").read_text())
    assert f"--max-steer-deg {steer}" in summary["command"]
    rows = {r["case"]: r for r in summary["tpcap"]}
    assert {k: r["slot_class"] for k, r in rows.items()} == {"Case1": "parallel", "Case3": "echelon"}
    for rec in records:
        row = rows[rec["scenario"]]
        assert (row["method"], row["trials"], row["successes"], row["success_rate"]) == ("model", 1, 1, 1.0)
        assert (row["paths"], row["verified"], row["failures"]) == (1, 1, {})
        assert row["median_time_s"] == row["p95_time_s"] == pytest.approx(rec["total_time_s"])
        assert row["path_length_m"] == pytest.approx(rec["path_length_m"]) and row["cusps"] == rec["cusps"]
        assert row["min_clearance_m"] == pytest.approx(rec["min_clearance_m"]) and row["min_clearance_m"] > 0
    md = (out / "summary.md").read_text()
    assert ("| case | method | class | success | median time [s] | p95 time [s] | length [m] | cusps "
            "| min clearance [m] | verified (of paths) | duration [s] | lower bound [s] | best published [s] "
            "| failures |") in md
    for rec in records:  # the published durations beside ours (issue 18's list: case 1 10.8 s, case 3 14.1 s)
        row = rows[rec["scenario"]]
        assert row["published_duration_s"] == {"Case1": 10.8, "Case3": 14.1}[rec["scenario"]]
        assert row["duration_s"] == pytest.approx(rec["duration_s"])
        assert rec["duration_s"] >= rec["duration_lower_bound_s"] > 0
        assert rec["trajectory_verified"]
    assert "| Case1 | model | parallel | 1/1 (100 %) |" in md
    assert "| Case3 | model | echelon | 1/1 (100 %) |" in md
    assert md.index("## TPCAP cases") < md.index("## Table 1")


def test_bench_without_tpcap_cases_has_no_tpcap_rows(bench_dir):
    out, report = bench_dir
    assert "tpcap" not in report.summary and "## TPCAP cases" not in (out / "summary.md").read_text()
