"""Scale limits (issue 23): time and peak memory of one plan at the limits parkplan enforces.

Each case runs in a fresh process (so its peak RSS is its own) and plans once with a time limit:
the perpendicular lot with (a) obstacles up to ``MAX_OBSTACLES`` (small boxes spread over the
lot's surroundings), (b) one obstacle of about ``MAX_VERTICES`` vertices, (c) geometry and bounds
reaching ``MAX_EXTENT`` from the goal, and the lot itself for reference. It prints the wall time of
the plan (preparation included), its status and the process's peak RSS.

    python benchmarks/scale.py [--time-limit 5]
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np

CASES = ("lot", "obstacles", "vertices", "extent", "extent+bounds")


def _scenario(case: str):
    from parkplan.world.lots import perpendicular_lot
    from parkplan.world.scenario import MAX_EXTENT, MAX_OBSTACLES, MAX_VERTICES

    lot = perpendicular_lot()
    square = np.array([[0.0, 0.0], [0.4, 0.0], [0.4, 0.4], [0.0, 0.4]])
    if case == "lot":
        return lot
    if case == "obstacles":  # boxes on a grid beyond the lot's bounds box, up to the limit in all
        n = MAX_OBSTACLES - len(lot.obstacles)
        side = int(math.ceil(math.sqrt(n)))
        xs, ys = np.meshgrid(np.arange(side), np.arange(side))
        pts = np.column_stack((xs.ravel(), ys.ravel()))[:n] * 1.0 + [20.0, 10.0]
        boxes = tuple(square + p for p in pts)
        return replace(lot, obstacles=(*lot.obstacles, *boxes), bounds=None, meta={})
    if case == "vertices":  # one ring of the remaining vertices, in the aisle's far side
        n = MAX_VERTICES - sum(len(p) for p in lot.obstacles)
        t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        ring = np.column_stack((9.0 + 1.5 * np.cos(t), 3.0 + 1.5 * np.sin(t)))
        return replace(lot, obstacles=(*lot.obstacles, ring), meta={})
    far = square + [MAX_EXTENT - 1.0, 0.0]
    if case == "extent":  # one box at the limit, no bounds
        return replace(lot, obstacles=(*lot.obstacles, far), bounds=None, meta={})
    g = lot.goal
    bounds = (g[0] - MAX_EXTENT, g[0] + MAX_EXTENT, g[1] - MAX_EXTENT, g[1] + MAX_EXTENT)
    return replace(lot, obstacles=(*lot.obstacles, far), bounds=bounds, meta={})


def _one(case: str, limit: float) -> dict:
    from parkplan.planning.planner import PlannerSettings, plan, warm_up
    from parkplan.verify import verify_result

    warm_up()
    sc = _scenario(case)
    t0 = time.perf_counter()
    result = plan(sc, PlannerSettings(time_limit_s=limit), seed=0)
    wall = time.perf_counter() - t0
    ok = result.path is not None and verify_result(sc, result).ok
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"case": case, "obstacles": len(sc.obstacles), "vertices": int(sum(len(p) for p in sc.obstacles)),
            "wall_s": wall, "status": result.status.value, "verified": ok, "peak_rss_mb": rss}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--case", default=None, help=argparse.SUPPRESS)  # one case, in the child process
    args = ap.parse_args()
    if args.case:
        print(json.dumps(_one(args.case, args.time_limit)))
        return
    print(f"{'case':14s} {'obstacles':>9s} {'vertices':>9s} {'plan s':>7s} {'peak MB':>8s}  status")
    for case in CASES:
        out = subprocess.run([sys.executable, __file__, "--case", case, "--time-limit", str(args.time_limit)],
                             capture_output=True, text=True, check=False)  # fmt: skip
        if out.returncode != 0:
            print(f"{case:14s} failed: {out.stderr.strip().splitlines()[-1:]}")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        verdict = "verified" if r["verified"] else "not verified"
        print(f"{case:14s} {r['obstacles']:9d} {r['vertices']:9d} {r['wall_s']:7.2f} "
              f"{r['peak_rss_mb']:8.0f}  {r['status']} ({verdict})")


if __name__ == "__main__":
    main()
