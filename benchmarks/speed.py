"""Speed of the model-based planner and basic RRT per built-in scenario and stopping rule (issue 4).

For each scenario and rule: ``--trials`` seeded plans on one prepared problem
(:class:`parkplan.planning.planner.ParkingPlanner`: the collision model and target tree are built once, as
the imagination of the paper is, per parking problem), timing each ``plan(seed)`` call (search plus
smoothing, the trajectory stage turned off) in CPU time, and separately the one-off preparation;
then the same seeds with the trajectory stage on (the default settings): the planner's own
``stats.total_time_s`` (wall clock, everything but the final stage; it includes the shortcut's timed
turning radii, ``ShortcutSettings.timed_scales``, whose candidates the stage times) and the final
stage's ``stats.trajectory_time_s``, the last two columns. Prints medians and 95th percentiles in
milliseconds. Run:
``python benchmarks/speed.py [--trials 200] [--methods model,rrt] [--stops early] [--scenarios parallel]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from parkplan.planning.planner import ParkingPlanner, PlannerSettings, warm_up
from parkplan.trajectory.stage import TrajectorySettings
from parkplan.world.lots import builtin_scenario


def measure(name: str, method: str, stop: str, trials: int) -> dict:
    settings = PlannerSettings(method=method, stop=stop, trajectory=TrajectorySettings(enabled=False))
    t = time.process_time()
    planner = ParkingPlanner(builtin_scenario(name), settings)
    prepare = time.process_time() - t
    planner.plan(trials)  # compile / load caches outside the measurement (a seed not measured)
    times, steps, ok = [], [], 0
    for seed in range(trials):
        t = time.process_time()
        r = planner.plan(seed)
        times.append(time.process_time() - t)
        steps.append(r.stats.rrt_steps)
        ok += r.success
    timed = ParkingPlanner(builtin_scenario(name), PlannerSettings(method=method, stop=stop))
    stage, with_stage = [], []
    for seed in range(trials):
        r = timed.plan(seed)
        with_stage.append(r.stats.total_time_s)
        stage.append(r.stats.trajectory_time_s)
    return {"prepare_ms": 1e3 * prepare, "median_ms": 1e3 * float(np.median(times)),
            "stage_ms": 1e3 * float(np.median(stage)), "stage_p95_ms": 1e3 * float(np.percentile(stage, 95)),
            "p95_ms": 1e3 * float(np.percentile(times, 95)), "median_steps": float(np.median(steps)),
            "success": ok, "trials": trials, "with_stage_ms": 1e3 * float(np.median(with_stage)),
            "with_stage_p95_ms": 1e3 * float(np.percentile(with_stage, 95))}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--methods", default="model")
    ap.add_argument("--stops", default="paper,early", help="stopping rules, comma-separated")
    ap.add_argument("--scenarios", default="perpendicular,parallel,echelon", help="built-in lots")
    args = ap.parse_args()
    warm_up()  # load the kernels first, so that the first problem's preparation does not include it
    print("| scenario | method | stop | success | median steps | median [ms] | p95 [ms] | prepare [ms] "
          "| with the stage: total, wall, median (p95) [ms] | trajectory stage, median (p95) [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for method in args.methods.split(","):
        for stop in args.stops.split(","):
            for name in args.scenarios.split(","):
                m = measure(name, method, stop, args.trials)
                cells = (name, method, stop, f"{m['success']}/{m['trials']}", f"{m['median_steps']:.0f}",
                         f"{m['median_ms']:.1f}", f"{m['p95_ms']:.1f}", f"{m['prepare_ms']:.0f}",
                         f"{m['with_stage_ms']:.1f} ({m['with_stage_p95_ms']:.1f})",
                         f"{m['stage_ms']:.2f} ({m['stage_p95_ms']:.2f})")  # fmt: skip
                print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
