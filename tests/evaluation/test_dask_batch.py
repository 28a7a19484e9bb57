"""Batches on a real ``dask.distributed`` cluster (a scheduler and two single-threaded workers
started here as processes on localhost): every row once, every path verified from the dataset's
own columns, the same results as the local engine; a worker killed mid-batch loses nothing."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
from collections import Counter

import pytest

pytest.importorskip("pyarrow", reason="the batch dataset needs pyarrow (pip install -e '.[dask]')")
distributed = pytest.importorskip("distributed", reason="the Dask engine needs dask: pip install '.[dask]'")

from parkplan.evaluation.batch import BatchSettings, resolve_inputs, run_batch  # noqa: E402
from parkplan.evaluation.engines import EngineSettings  # noqa: E402
from tests.evaluation.test_batch import BIN, read_rows, verify_row, wait_for  # noqa: E402

#: A few hundred problems of two kinds, early stop: about 10 s of planning on two workers.
INPUTS = ["generate:perpendicular:160:seed=11", "generate:echelon:60:seed=11"]
#: The fields a seed decides (times and the machine do not).
SAME = ("status", "success", "verified", "steps", "path_steps", "path_length_m", "cusps", "path_x", "path_y",
        "path_yaw", "path_steer", "path_direction", "duration_s", "problem")  # fmt: skip


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker --nworkers 1 --nthreads 1`` processes; the address."""
    folder = tmp_path_factory.mktemp("cluster")
    file = folder / "scheduler.json"
    common = {"cwd": folder, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([BIN / "dask", "scheduler", "--port", "0", "--no-dashboard",
                               "--scheduler-file", file], **common)]  # fmt: skip
    try:
        wait_for(file.exists, 30, "the scheduler did not start")
        address = json.loads(file.read_text())["address"]
        procs += [subprocess.Popen([BIN / "dask", "worker", address, "--nworkers", "1", "--nthreads", "1",
                                    "--no-dashboard"], **common) for _ in range(2)]  # fmt: skip
        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        _stop(procs, file)


def _stop(procs: list[subprocess.Popen], file) -> None:
    """Shut the cluster down through its scheduler (the quickest way), else terminate the processes."""
    with contextlib.suppress(Exception), distributed.Client(json.loads(file.read_text())["address"],
                                                            timeout=5) as client:  # fmt: skip
        client.shutdown()
    for p in procs[::-1]:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.terminate()
            p.wait(timeout=10)


@pytest.fixture(scope="module")
def on_dask(cluster, tmp_path_factory):
    out = tmp_path_factory.mktemp("dask") / "ds"
    report = run_batch(resolve_inputs(INPUTS), out, BatchSettings(), EngineSettings(engine="dask",
                                                                                    scheduler=cluster))
    return out, report


def _keys(rows: list[dict]) -> Counter:
    return Counter((r["problem_id"], r["method"], r["seed"]) for r in rows)


def test_every_problem_once_and_every_path_verified_from_the_dataset(on_dask) -> None:
    out, report = on_dask
    rows = read_rows(out)
    keys = _keys(rows)
    assert set(keys) == {(p.id, "model", 0) for p in resolve_inputs(INPUTS)}
    assert set(keys.values()) == {1} and len(rows) == report.planned == 220
    assert report.workers == 2 and "scheduler" in report.engine
    assert len({r["problem_id"] for r in rows}) == report.problems == 220
    assert report.successes >= 0.9 * len(rows)  # generated lots nobody tuned: most, not all, succeed
    assert len(report.worker_peak_rss) == 2  # both workers ran tasks
    for r in rows:
        if r["path_steps"] is not None:
            assert verify_row(r) == r["verified"]
        assert r["success"] == (r["status"] == "success" and r["verified"] and bool(r["trajectory_verified"]))


def test_the_same_results_as_the_local_engine(on_dask, tmp_path) -> None:
    problems = resolve_inputs(INPUTS)[::4]  # a quarter of them: the seeds decide, not the engine
    local = run_batch(problems, tmp_path / "local", BatchSettings(), EngineSettings(workers=2))
    assert local.planned == len(problems)
    by_key = {(r["problem_id"], r["seed"]): r for r in read_rows(on_dask[0])}
    for r in read_rows(tmp_path / "local"):
        d = by_key[(r["problem_id"], r["seed"])]
        assert {k: r[k] for k in SAME} == {k: d[k] for k in SAME}, r["problem_id"]


def _worker_pids(address: str) -> dict[str, int]:
    with distributed.Client(address, timeout=30) as client:
        client.wait_for_workers(2, timeout=60)
        return client.run(os.getpid)


def test_a_worker_killed_mid_batch_loses_no_problem(cluster, tmp_path) -> None:
    victim = next(iter(_worker_pids(cluster).values()))
    killed = []

    def kill_once(row: dict) -> None:
        if not killed and row is not None:
            os.kill(victim, signal.SIGKILL)  # the worker process itself; its nanny starts a new one
            killed.append(victim)

    problems = resolve_inputs(["generate:perpendicular:80:seed=23"])
    report = run_batch(problems, tmp_path / "ds", BatchSettings(),
                       EngineSettings(engine="dask", scheduler=cluster, chunk_size=4), on_row=kill_once)
    assert killed
    rows = read_rows(tmp_path / "ds")
    assert _keys(rows) == Counter({(p.id, "model", 0): 1 for p in problems})
    assert report.planned == 80 and "error" not in report.statuses  # the lost tasks ran again elsewhere


def test_bench_runs_on_the_cluster_with_the_records_of_the_local_engine(cluster) -> None:
    from parkplan.evaluation.bench import TIME_FIELDS, BenchSettings, resolve_scenarios, run_bench

    scenarios = resolve_scenarios(["perpendicular", "random:echelon:3:2"])
    s = BenchSettings(trials=3, stop="early", workers=2)
    on_dask = run_bench(scenarios, ["model"], s, engine=EngineSettings(engine="dask", scheduler=cluster))
    local = run_bench(scenarios, ["model"], s)
    assert "scheduler" in on_dask.summary["engine"] and on_dask.summary["settings"]["workers"] == 2

    def untimed(records: list[dict]) -> list[dict]:
        return [{k: v for k, v in r.items() if k not in TIME_FIELDS} for r in records]

    assert len(on_dask.records) == 12 and untimed(on_dask.records) == untimed(local.records)


def test_an_unreachable_scheduler_is_a_clear_error_after_the_timeout() -> None:
    import time

    from parkplan.evaluation.engines import EngineError, open_engine

    t0 = time.perf_counter()
    with pytest.raises(EngineError, match=r"^scheduler tcp://127.0.0.1:9: cannot reach it within 1 s"):
        open_engine(EngineSettings(engine="dask", scheduler="tcp://127.0.0.1:9", connect_timeout_s=1.0))
    assert time.perf_counter() - t0 < 10
