"""Tests of batch planning: inputs, the engines (a local worker killed), the Parquet dataset read
back and verified from its own columns, resume, overwrite and the command's errors. The Dask tests
(test_dask_batch.py) run a real cluster."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from parkplan.cli import main
from parkplan.evaluation.bench import METHODS, BenchMethod, register_method
from parkplan.evaluation.engines import ChunkOutcome, EngineSettings, LocalEngine, chunked, engine_stats
from parkplan.world.scenario import scenario_from_dict
from tests.shared import TPCAP_DIR

pytest.importorskip("pyarrow", reason="the batch dataset needs pyarrow (pip install -e '.[batch]')")

from parkplan.evaluation.batch import (  # noqa: E402
    BatchSettings,
    DatasetError,
    generated_problems,
    resolve_inputs,
    run_batch,
)

ONE = EngineSettings(workers=1)
BIN = Path(sys.executable).parent


def wait_for(predicate, timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > end:
            raise TimeoutError(f"{what} within {timeout_s:g} s")
        time.sleep(0.2)


def read_rows(path: Path) -> list[dict]:
    import pyarrow.dataset as pads

    return pads.dataset(str(path)).to_table().to_pylist()


def verify_row(row: dict) -> bool:
    """The row's path verified again from the row alone: its problem and its path columns."""
    from parkplan.verify import verify_path

    scenario = scenario_from_dict(json.loads(row["problem"]))
    poses = np.column_stack((row["path_x"], row["path_y"], row["path_yaw"]))
    return verify_path(scenario, poses, np.array(row["path_direction"]), np.array(row["path_steer"])).ok


# ------------------------------------------------------------------------------------ inputs


def test_generated_ids_are_stable_whatever_n_and_spell_the_bench_names() -> None:
    few = generated_problems("generate:echelon:2:seed=5")
    many = generated_problems("generate:echelon:4:seed=5")
    assert [p.id for p in few] == [p.id for p in many[:2]] == ["random-echelon-5-0", "random-echelon-5-1"]
    assert [p.id for p in generated_problems("random:echelon:2:5")] == [p.id for p in few]
    from parkplan.world.generate import lots

    assert few[1].load().to_dict() == lots("echelon", 2, 5)[1].to_dict()


@pytest.mark.parametrize("spec", ["generate:foo:10", "generate:perpendicular", "generate:parallel:x",
                                  "generate:parallel:3:seed=-1", "random:parallel:3:seed=1"])
def test_bad_generator_spec_is_a_one_line_error(spec: str, tmp_path) -> None:
    result = CliRunner().invoke(main, ["batch", spec, "--out", str(tmp_path / "d")])
    assert result.exit_code == 2
    assert result.output.startswith(f"error: INPUTS: {spec}: a generated set is ")
    assert len(result.output.strip().splitlines()) == 1


def test_a_folder_gives_its_scenario_files_with_their_paths_as_ids(tmp_path) -> None:
    from parkplan.world.lots import builtin_scenario

    for name in ("parallel", "echelon"):
        builtin_scenario(name).save(tmp_path / f"{name}.json")
    problems = resolve_inputs([str(tmp_path), "perpendicular"])
    assert [p.id for p in problems] == [str(tmp_path / "echelon.json"), str(tmp_path / "parallel.json"),
                                        "perpendicular"]  # fmt: skip
    assert problems[0].load().to_dict() == builtin_scenario("echelon").to_dict() | {"name": "echelon"}
    with pytest.raises(ValueError, match="perpendicular: problem given twice"):
        resolve_inputs(["perpendicular", "perpendicular"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="folder holds no scenario"):
        resolve_inputs([str(tmp_path / "empty")])


@pytest.mark.skipif(not TPCAP_DIR.is_dir(), reason="the TPCAP cases (../shared/benchmarks/tpcap) are absent")
def test_a_tpcap_folder_gives_its_cases_in_number_order_and_nothing_else() -> None:
    problems = resolve_inputs([str(TPCAP_DIR)])  # the folder also holds cases_summary.csv
    assert [p.id for p in problems] == [str(TPCAP_DIR / f"Case{i}.csv") for i in range(1, 21)]
    assert problems[0].load().meta.get("source") == "tpcap"


@pytest.mark.parametrize(("args", "message"), [
    (["nope.json"], "error: INPUTS: 'nope.json' is neither a built-in scenario"),
    (["perpendicular", "--chunk-size", "0"], "error: --chunk-size: must be at least 1, got 0"),
    (["perpendicular", "--trials", "0"], "error: --trials: must be at least 1, got 0"),
    (["perpendicular", "--methods", "foo"], "error: --methods: unknown 'foo'"),
    (["perpendicular", "--scheduler", "tcp://127.0.0.1:1"], "error: --scheduler: needs --engine dask"),
    (["perpendicular", "--resume", "--overwrite"], "error: --overwrite: cannot be given with --resume"),
])  # fmt: skip
def test_bad_options_are_one_line_errors_before_any_work(args, message, tmp_path) -> None:
    result = CliRunner().invoke(main, ["batch", *args, "--out", str(tmp_path / "d")])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(message) and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "d" / "_meta.json").exists()


def test_dask_engine_without_dask_is_a_clear_error(tmp_path, monkeypatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed"
                        else real(name, *a))  # fmt: skip
    result = CliRunner().invoke(main, ["batch", "perpendicular", "--engine", "dask", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert result.output.strip() == ("error: --engine: dask needs Dask, which is not installed: "
                                     "pip install 'parkplan[dask]'")  # fmt: skip


# ----------------------------------------------------------------------------------- engines


def _double_or_die_once(item: tuple[int, str]) -> int:
    """Doubles ``item[0]``; the worker running item 3 dies the first time (a marker file says so)."""
    value, marker = item
    if value == 3 and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)  # the process dies as a segfault would: no exception, no result
    return 2 * value


def _always_die_on_5(item: int) -> int:
    if item == 5:
        os._exit(1)
    return item


def test_local_engine_reruns_the_chunks_of_a_dead_worker(tmp_path) -> None:
    marker = str(tmp_path / "died")
    items = [(i, marker) for i in range(12)]
    with LocalEngine(2) as engine:
        done = list(engine.map(_double_or_die_once, chunked(items, 2)))
    assert os.path.exists(marker)  # a worker did die
    assert all(isinstance(out, ChunkOutcome) for _, _, out in done)
    results = sorted(r for _, _, out in done for r in out.results)
    assert results == [2 * i for i in range(12)]  # each once


def test_local_engine_gives_a_chunk_up_after_its_retries_and_finishes_the_rest() -> None:
    with LocalEngine(2, retries=1) as engine:
        done = list(engine.map(_always_die_on_5, chunked(range(10), 1)))
    lost = [chunk for _, chunk, out in done if isinstance(out, BaseException)]
    assert [5] in lost
    kept = sorted(r for _, _, out in done if isinstance(out, ChunkOutcome) for r in out.results)
    assert set(kept) | {i for c in lost for i in c} == set(range(10))
    assert len(kept) + sum(map(len, lost)) == 10


def test_engine_stats_count_the_gaps_between_a_workers_tasks() -> None:
    runs = [ChunkOutcome(0, [], "a", 0.0, 1.0, 10), ChunkOutcome(1, [], "a", 1.5, 2.5, 30),
            ChunkOutcome(2, [], "b", 5.0, 7.0, 20)]  # fmt: skip
    st = engine_stats(runs)
    assert (st.tasks, st.task_s, st.gap_s) == (3, 4.0, 0.5)
    assert st.overhead == pytest.approx(0.125)
    assert st.worker_peak_rss == {"a": 30, "b": 20}


# ----------------------------------------------------------------------------------- dataset


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """Two seeds of 6 generated lots, in this process."""
    out = tmp_path_factory.mktemp("batch") / "ds"
    problems = resolve_inputs(["generate:perpendicular:4", "generate:echelon:2:seed=1"])
    settings = BatchSettings(trials=2, seed=7)
    report = run_batch(problems, out, settings, ONE)
    return out, problems, settings, report


def test_every_row_is_there_once_self_contained_and_verified_again_from_its_columns(small) -> None:
    out, problems, settings, report = small
    rows = read_rows(out)
    keys = [(r["problem_id"], r["method"], r["seed"]) for r in rows]
    assert sorted(keys) == sorted((p.id, "model", s) for p in problems for s in (7, 8))
    assert report.planned == len(rows) == 12 and report.problems == 6
    assert report.successes == sum(r["success"] for r in rows) > 0
    for r in rows:
        assert r["success"] == (r["status"] == "success" and r["verified"] and r["trajectory_verified"])
        if r["path_steps"] is not None:
            assert len(r["path_x"]) == len(r["path_yaw"]) == r["path_steps"] + 1 == len(r["path_steer"]) + 1
            assert verify_row(r) == r["verified"]
        if r["duration_s"] is not None:
            assert r["traj_t"][-1] == pytest.approx(r["duration_s"])
        problem = scenario_from_dict(json.loads(r["problem"]))
        assert problem.to_dict() == next(p for p in problems if p.id == r["problem_id"]).load().to_dict()


def test_the_dataset_loads_in_one_line_with_one_schema(small) -> None:
    import pyarrow.dataset as pads
    import pyarrow.parquet as pq

    out = small[0]
    parts = sorted(out.glob("part-*.parquet"))
    assert len(parts) == small[3].parts >= 2
    schemas = {pq.read_schema(p) for p in parts}
    assert len(schemas) == 1
    assert pads.dataset(str(out)).to_table().num_rows == 12  # _meta.json is skipped
    meta = json.loads((out / "_meta.json").read_text())
    assert meta["complete"] and meta["settings"]["stop"] == "early" and meta["summary"]["planned"] == 12


def test_resume_plans_only_what_is_missing_and_refuses_other_settings(small, tmp_path) -> None:
    out, problems, settings, _ = small
    import shutil

    copy = tmp_path / "ds"
    shutil.copytree(out, copy)
    parts = sorted(copy.glob("part-*.parquet"))
    lost = read_rows(parts[-1])
    parts[-1].unlink()  # as if the batch had died before its last chunk
    report = run_batch(problems, copy, settings, ONE, resume=True)
    assert report.planned == len(lost) and report.skipped == 12 - len(lost)
    keys = [(r["problem_id"], r["method"], r["seed"]) for r in read_rows(copy)]
    assert len(keys) == len(set(keys)) == 12
    again = run_batch(problems, copy, settings, ONE, resume=True)
    assert again.planned == 0 and again.skipped == 12
    with pytest.raises(DatasetError, match="planned with stop 'early', not 'paper'"):
        run_batch(problems, copy, BatchSettings(trials=2, seed=7, stop="paper"), ONE, resume=True)
    with pytest.raises(DatasetError, match="already holds a dataset"):
        run_batch(problems, copy, settings, ONE)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="not a parkplan dataset"):
        run_batch(problems, tmp_path / "other", settings, ONE, overwrite=True)
    assert (tmp_path / "other" / "notes.txt").exists()


def _raises(scenario, seed, stop, max_steps, time_limit_s):
    raise RuntimeError(f"broken on seed {seed}")


def test_a_trial_that_raises_is_an_error_row_and_the_command_exits_1(tmp_path) -> None:
    register_method("raises", BenchMethod(_raises, False, "raises"))
    try:
        args = ["batch", "generate:perpendicular:2", "--methods", "raises,model", "--workers", "1",
                "--out", str(tmp_path / "d")]  # fmt: skip
        result = CliRunner().invoke(main, args)
    finally:
        METHODS.pop("raises")
    assert result.exit_code == 1, result.output
    rows = read_rows(tmp_path / "d")
    errors = [r for r in rows if r["method"] == "raises"]
    assert len(rows) == 4 and len(errors) == 2
    assert all(r["status"] == "error" for r in errors)
    assert all(r["error"] == f"RuntimeError: broken on seed {r['seed']}" for r in errors)
    assert "2 trials ended in an error" in result.output
    assert "runs of 2 problems: 2 succeeded, 2 failed (error 2)" in result.output


def test_overwrite_replaces_and_the_summary_says_what_was_done(tmp_path) -> None:
    out = str(tmp_path / "d")
    args = ["batch", "generate:perpendicular:2", "--workers", "1", "--out", out]
    first = CliRunner().invoke(main, args)
    assert first.exit_code == 0, first.output
    assert "2 runs of 2 problems: 2 succeeded, 0 failed; verified 2 of 2 paths" in first.output
    assert "problems/s" in first.output and "peak RSS driver" in first.output
    refused = CliRunner().invoke(main, args)
    assert refused.exit_code == 2
    assert "add --resume to finish it or --overwrite to replace it" in refused.output
    again = CliRunner().invoke(main, [*args, "--overwrite"])
    assert again.exit_code == 0 and len(read_rows(Path(out))) == 2
    done = CliRunner().invoke(main, [*args, "--resume"])
    assert done.exit_code == 0 and "nothing to plan: every run is already in" in done.output


def _keys(rows: list[dict]) -> Counter:
    return Counter((r["problem_id"], r["method"], r["seed"]) for r in rows)


def test_ctrl_c_leaves_a_readable_dataset_that_resume_finishes(tmp_path) -> None:
    out = tmp_path / "ds"
    cmd = [BIN / "parkplan", "batch", "generate:perpendicular:120:seed=5", "--workers", "2",
           "--chunk-size", "2", "--out", out]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(list(out.glob("part-*.parquet"))) >= 3, 120, "no part file was written")
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "run the same command with --resume to finish it" in err
    rows = read_rows(out)
    assert 3 * 2 <= len(rows) < 120 and set(_keys(rows).values()) == {1}
    done = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{len(rows)} already there" in done.stdout
    keys = _keys(read_rows(out))
    assert len(keys) == 120 and set(keys.values()) == {1}
    assert json.loads((out / "_meta.json").read_text())["complete"]


def test_a_trial_out_of_time_is_a_row_with_its_status(tmp_path) -> None:
    problems = resolve_inputs(["echelon", "generate:echelon:1"])  # basic RRT needs thousands of steps here
    report = run_batch(problems, tmp_path / "d", BatchSettings(methods=("rrt",), time_limit_s=0.01), ONE)
    rows = read_rows(tmp_path / "d")
    assert report.planned == len(rows) == 2
    assert {r["status"] for r in rows} == {"time_budget_exhausted"}
    assert not any(r["success"] for r in rows) and report.statuses == {"time_budget_exhausted": 2}
