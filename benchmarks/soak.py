"""Soak (issue 23): thousands of generated problems in one process; statuses, verified successes,
time per plan at the start against the end (drift), and memory at 1,000 and at the end.

Problem ``i`` is generated lot ``i`` (``world.generate.random_lot`` drawn from
``default_rng([seed, i])``) of the kind ``KINDS[i % 3]``, planned with seed ``i`` under a time limit;
every path and trajectory goes through the verifier. Drift compares the median plan time (the
planner's ``total_time_s``) of the first and the last 1,000 problems, which are alike in kind and
draw, and, without the draw's variance, of the first 1,000 planned again at the end. RSS is
read from /proc (current) and ``getrusage`` (peak).

    python benchmarks/soak.py [--n 10000] [--seed 23] [--time-limit 1] [--stop early]

Timings on a shared machine: say so, and compare medians rather than totals.
"""

from __future__ import annotations

import argparse
import collections
import resource
import time

import numpy as np

from parkplan.planning.planner import PlannerSettings, plan, warm_up
from parkplan.verify import verify_result, verify_trajectory
from parkplan.world.generate import KINDS, random_lot


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _problem(seed: int, i: int):
    kind = KINDS[i % len(KINDS)]
    return kind, random_lot(kind, np.random.default_rng([seed, i]), name=f"soak-{kind}-{i}")


def _plan_time(args: argparse.Namespace, settings: PlannerSettings, i: int) -> float:
    return plan(_problem(args.seed, i)[1], settings, seed=i).stats.total_time_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--time-limit", type=float, default=1.0)
    ap.add_argument("--stop", default="early", choices=("paper", "early", "anytime"))
    ap.add_argument("--window", type=int, default=1000, help="problems in the start and end windows")
    args = ap.parse_args()
    warm_up()
    settings = PlannerSettings(stop=args.stop, time_limit_s=args.time_limit)
    statuses: collections.Counter = collections.Counter()
    times = np.empty(args.n)
    unverified: list[tuple[int, str]] = []
    errors: list[tuple[int, str, str]] = []
    marks = {}
    t_all = time.perf_counter()
    for i in range(args.n):
        kind, sc = _problem(args.seed, i)
        t0 = time.perf_counter()
        try:
            result = plan(sc, settings, seed=i)
        except Exception as err:  # noqa: BLE001 - a soak counts what breaks, and goes on
            times[i] = time.perf_counter() - t0
            statuses["error"] += 1
            errors.append((i, kind, f"{type(err).__name__}: {err}"))
            print(f"problem {i} ({kind}) raised {type(err).__name__}: {err}", flush=True)
            result = None
        if result is not None:
            times[i] = result.stats.total_time_s
            statuses[result.status.value] += 1
        if result is not None and result.success:
            ok = verify_result(sc, result).ok
            ok = ok and (result.trajectory is None or verify_trajectory(sc, result.trajectory).ok)
            if not ok:
                unverified.append((i, kind))
        if i + 1 == args.n or (i + 1) % 1000 == 0:
            marks[i + 1] = (_rss_mb(), _peak_mb())
            done = times[: i + 1]
            print(f"{i + 1:6d} problems, {time.perf_counter() - t_all:7.0f} s: RSS {marks[i + 1][0]:.0f} MB "
                  f"(peak {marks[i + 1][1]:.0f} MB); median plan of the last 1000 "
                  f"{1e3 * np.median(done[-1000:]):.1f} ms; {statuses['success']} successes, "
                  f"{len(unverified)} unverified, {len(errors)} errors", flush=True)  # fmt: skip
    w = min(args.window, args.n // 2)
    first, last = np.median(times[:w]), np.median(times[-w:])
    # the first window planned again by the same process: the same problems and seeds, so the
    # difference is the process's own drift, not the draw of the problems
    again = np.array([_plan_time(args, settings, i) for i in range(w)])
    succ = statuses["success"]
    print(f"\n{args.n} problems (seed {args.seed}, stop {args.stop}, time limit {args.time_limit:g} s) in "
          f"{time.perf_counter() - t_all:.0f} s")
    print("statuses: " + ", ".join(f"{k} {v}" for k, v in statuses.most_common()))
    print(f"successes {succ}, verified (path and trajectory) {succ - len(unverified)}; unverified: "
          f"{unverified[:10] or 'none'}; errors: {errors[:10] or 'none'}")
    print(f"plan time median: first {w} {1e3 * first:.1f} ms, last {w} {1e3 * last:.1f} ms, "
          f"drift {100 * (last / first - 1):+.1f} %; p95 first {1e3 * np.percentile(times[:w], 95):.1f} ms, "
          f"last {1e3 * np.percentile(times[-w:], 95):.1f} ms; max {times.max():.2f} s")
    print(f"the first {w} planned again after all {args.n}: median {1e3 * np.median(again):.1f} ms against "
          f"{1e3 * first:.1f} ms the first time, drift {100 * (np.median(again) / first - 1):+.1f} %; "
          f"per problem, median ratio {np.median(again / times[:w]):.3f}")
    for k, (rss, peak) in sorted(marks.items()):
        if k in (1000, args.n):
            print(f"memory after {k}: RSS {rss:.0f} MB, peak {peak:.0f} MB")


if __name__ == "__main__":
    main()
