"""Batch throughput: one process, the local engine and the Dask engine on the same generated problems.

Runs :func:`parkplan.evaluation.batch.run_batch` three times on ``--problems`` generated lots
(``generate:KIND:N``, early stop, one seed, the model-based planner), each into a fresh dataset:

* one process (``--engine local --workers 1``: planning in the driver itself);
* ``--engine local`` with ``--workers`` processes;
* ``--engine dask`` with a ``LocalCluster`` of ``--workers`` single-threaded worker processes
  (the cluster's start-up counted in its wall time).

Each run is a process of its own, so that its peak RSS is its own. Printed per run: problems
per second (problems / wall time, as ``parkplan batch`` prints it), the ratio to one process and
of Dask to local, the scheduling overhead per task as a fraction of the task's time (idle time
between consecutive tasks of a worker over the time inside the tasks,
:func:`parkplan.evaluation.engines.engine_stats`), and the peak RSS of the driver and of the
largest worker after 1,000 problems and at the end. The CPU share (CPU time the tasks got over
their wall time) says how much of a core each worker had: on a machine shared with other work it
is below 1, and problems/s over the CPU share estimates the throughput with the cores to itself.
``--json FILE`` writes the figures; ``--table FILE.json`` prints the table of such a file again.

Run: ``python benchmarks/batch_throughput.py [--problems 10000] [--kind perpendicular] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from parkplan.evaluation.batch import BatchReport, BatchSettings, resolve_inputs, run_batch
from parkplan.evaluation.bench import machine_info
from parkplan.evaluation.engines import EngineSettings


def measure(name: str, problems: list, engine: EngineSettings, scratch: Path) -> dict:
    """One run into a fresh dataset (deleted afterwards); its figures."""
    out = scratch / name
    report: BatchReport = run_batch(problems, out, BatchSettings(), engine, memory_every=1000)
    shutil.rmtree(out)
    first = next((m for m in report.memory if m["rows"] == 1000), None)
    return {
        "run": name, "engine": report.engine, "problems": report.problems, "successes": report.successes,
        "errors": report.errors, "wall_s": report.wall_time_s, "problems_per_s": report.problems_per_s,
        "chunk_size": report.chunk_size, "overhead": report.overhead, "cpu_share": report.cpu_share,
        "loadavg_end": os.getloadavg()[0],
        "driver_rss_1k": first and first["driver_peak_rss"],
        "worker_rss_1k": first and first["worker_peak_rss"],
        "driver_rss_end": report.driver_peak_rss,
        "worker_rss_end": max(report.worker_peak_rss.values(), default=None),
    }  # fmt: skip


def _mib(value: int | None) -> str:
    return "-" if value is None else f"{value / 2**20:.0f}"


def table(rows: list[dict]) -> str:
    base = rows[0]["problems_per_s"]
    full = rows[0]["problems_per_s"] / rows[0]["cpu_share"]
    lines = ["| run | engine | problems | successes | wall [s] | problems/s | x one process | CPU share "
             "| problems/s / CPU share | x one process | chunk | overhead "
             "| driver RSS 1k / end [MiB] | worker RSS 1k / end [MiB] |",
             "|" + "---|" * 14]
    for r in rows:
        per_core = r["problems_per_s"] / r["cpu_share"]
        lines.append(
            f"| {r['run']} | {r['engine']} | {r['problems']} | {r['successes']} | {r['wall_s']:.1f} "
            f"| {r['problems_per_s']:.2f} | {r['problems_per_s'] / base:.2f} | {r['cpu_share']:.2f} "
            f"| {per_core:.2f} | {per_core / full:.2f} | {r['chunk_size']} "
            f"| {100 * r['overhead']:.2f} % "
            f"| {_mib(r['driver_rss_1k'])} / {_mib(r['driver_rss_end'])} "
            f"| {_mib(r['worker_rss_1k'])} / {_mib(r['worker_rss_end'])} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=10_000)
    ap.add_argument("--kind", default="perpendicular", choices=("perpendicular", "parallel", "echelon"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--single", type=int, default=None,
                    help="Problems of the one-process run (default: --problems).")
    ap.add_argument("--json", default=None, help="Write the figures here.")
    ap.add_argument("--table", default=None, help="Print the table of a --json file and stop.")
    ap.add_argument("--only", default=None, choices=("one process", "local", "dask"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.table:
        print(table(json.loads(Path(args.table).read_text())["runs"]))
        return
    if args.only:
        problems = resolve_inputs([f"generate:{args.kind}:{args.problems}:seed={args.seed}"])
        engines = {"one process": EngineSettings(workers=1), "local": EngineSettings(workers=args.workers),
                   "dask": EngineSettings(engine="dask", workers=args.workers)}  # fmt: skip
        with tempfile.TemporaryDirectory() as scratch:
            print(json.dumps(measure(args.only, problems, engines[args.only], Path(scratch))))
        return
    rows = []
    for name in ("one process", "local", "dask"):  # each in a process of its own: its own peak RSS
        n = args.single or args.problems if name == "one process" else args.problems
        cmd = [sys.executable, __file__, "--only", name, "--problems", str(n), "--kind", args.kind,
               "--seed", str(args.seed), "--workers", str(args.workers)]  # fmt: skip
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        rows.append(json.loads(out.strip().splitlines()[-1]))
        print(json.dumps(rows[-1]), flush=True)
    print(table(rows))
    one, local, dask = (r["problems_per_s"] for r in rows)
    print(f"dask / local throughput: {dask / local:.3f}; local / one process {local / one:.2f}, "
          f"dask / one process {dask / one:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "machine": machine_info(), "runs": rows},
                                              indent=1) + "\n")  # fmt: skip


if __name__ == "__main__":
    main()
