"""The closed loop measured: parking with noise on known lots, exploring unknown aisles, replan time.

* Known lots: the built-in lots (``--seeds`` seeds each) and ``--generated`` random lots per kind
  (:mod:`parkplan.world.generate`, seed 0), at every ``--noise`` level; every run's executed states
  checked by the verifier (:func:`parkplan.verify.verify_motion`).
* Exploring: ``--aisles`` aisle lots per kind (:mod:`parkplan.world.aisles`) with 50-90 % of the
  stalls taken (10-50 % free), at noise 1, against the time to park in the chosen stall with the
  lot fully known.
* Replanning: :meth:`ParkingPlanner.replan` from poses along each built-in plan (every 20th, moved
  by N(0, 0.15 m) and N(0, 0.05 rad)), prepared planner, wall and CPU time.

Run: ``python benchmarks/closed_loop.py [--seeds 20] [--generated 100] [--aisles 20] [--noise 0,1]
[--workers 2] [--out closed_loop.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time

import numpy as np
from tqdm import tqdm

import parkplan
from parkplan.evaluation.closed_loop import Trial, markdown, run_trials, summarise
from parkplan.world.aisles import AisleRanges, aisle_lots
from parkplan.world.generate import KINDS, lots


def trials(a) -> list[Trial]:
    out = []
    for noise in a.noise:
        for name in parkplan.BUILTIN_LOTS:
            sc = parkplan.builtin_scenario(name)
            out += [Trial(name, f"built-in {name}", sc, noise, s) for s in range(a.seeds)]
        for kind in KINDS:
            out += [
                Trial(f"{kind}-{i}", f"generated {kind}", sc, noise, i)
                for i, sc in enumerate(lots(kind, a.generated, 0))
            ]
    ranges = AisleRanges(taken=(0.5, 0.9))
    for kind in KINDS:
        out += [
            Trial(f"aisle-{kind}-{i}", f"aisle {kind}", sc, 1.0, i, explore=True)
            for i, sc in enumerate(aisle_lots(kind, a.aisles, 0, ranges))
        ]
    return out


def replan_times() -> list[str]:
    from parkplan.planning.planner import ParkingPlanner

    lines = [
        "| lot | replans | verified | rejoined by one word | wall median [ms] | CPU median [ms] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name in parkplan.BUILTIN_LOTS:
        sc = parkplan.builtin_scenario(name)
        planner = ParkingPlanner(sc)
        poses = planner.plan(0).path.poses
        rng = np.random.default_rng(0)
        wall, cpu, ok, rejoined = [], [], 0, 0
        for k, i in enumerate(range(5, len(poses) - 5, max(1, len(poses) // 20))):
            p = poses[i] + rng.normal(0.0, [0.15, 0.15, 0.05])
            c, t = time.process_time(), time.perf_counter()
            r = planner.replan(p, seed=k)
            wall.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            ok += r.success and parkplan.verify_result(planner.scenario, r).ok
            rejoined += "rejoined" in r.stats.stop_reason
        lines.append(
            f"| {name} | {len(wall)} | {ok} | {rejoined} | {1e3 * statistics.median(wall):.1f} | "
            f"{1e3 * statistics.median(cpu):.1f} |"
        )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--generated", type=int, default=100)
    ap.add_argument("--aisles", type=int, default=20)
    ap.add_argument("--noise", type=lambda s: [float(x) for x in s.split(",")], default=[0.0, 1.0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    print(f"# closed loop, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores\n")
    parkplan.warm_up()
    print("## Replanning from poses on the way (prepared planner)\n")
    print("\n".join(replan_times()) + "\n")
    todo = trials(a)
    t0 = time.perf_counter()
    with tqdm(total=len(todo), desc="runs", unit="run") as bar:
        records = run_trials(todo, a.workers, progress=lambda r: bar.update(1))
    print(f"## Runs ({len(records)} in {time.perf_counter() - t0:.0f} s, {a.workers} workers)\n")
    print(markdown(summarise(records)) + "\n")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(
                records,
                f,
                indent=1,
                default=lambda v: None if isinstance(v, float) and not math.isfinite(v) else v,
            )


if __name__ == "__main__":
    main()
