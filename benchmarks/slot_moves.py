"""Moves against the slot length: how many gear runs a parallel slot takes, 1.05 to 1.5 car lengths.

The built-in parallel lot (`parkplan.parallel_lot`, default lane and road) with the gap between
the neighbours' bumpers set to each multiple of the car's length in ``--lengths``, planned with the
default settings (``--seeds`` seeds) for two cars: TPCAP's at 0.75 rad and the default car at
30 deg. Per slot: successes, the median number of moves (gear runs: direction changes + 1) and
length of the verified paths, and the median time. A driver needs about 3 moves in a slot of 1.5
car lengths and more as it shrinks; the table says how near the planner comes.

Run: ``python benchmarks/slot_moves.py [--seeds 3] [--lengths 1.05,1.1,...,1.5]``.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

import parkplan

CARS = {
    "TPCAP car, 0.75 rad": replace(parkplan.TPCAP_VEHICLE, max_steer_deg=math.degrees(0.75)),
    "default car, 30 deg": parkplan.Vehicle(),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--lengths", default="1.05,1.1,1.15,1.2,1.25,1.3,1.35,1.4,1.45,1.5",
                    help="slot lengths in car lengths, comma separated")  # fmt: skip
    ap.add_argument("--time-limit", type=float, default=30.0, help="time budget per plan [s]")
    args = ap.parse_args()
    parkplan.warm_up()
    factors = [float(f) for f in args.lengths.split(",")]
    off = parkplan.TrajectorySettings(enabled=False)
    settings = parkplan.PlannerSettings(time_limit_s=args.time_limit, trajectory=off)
    print("| car | slot [car lengths] | slot [m] | successes | moves (median) | length [m] | time [s] "
          "| failures |")
    print("|---|---|---|---|---|---|---|---|")
    for name, car in CARS.items():
        for f in factors:
            try:
                sc = parkplan.parallel_lot(car, slot_length=f * car.length)
            except ValueError as err:
                print(f"| {name} | {f:.2f} | {f * car.length:.2f} | – | – | – | – | {err} |")
                continue
            moves, lengths, times, fails = [], [], [], []
            for seed in range(args.seeds):
                t0 = time.perf_counter()
                r = parkplan.plan(sc, settings, seed=seed)
                times.append(time.perf_counter() - t0)
                if r.success and parkplan.verify_result(sc, r).ok:
                    moves.append(r.path.cusps + 1)
                    lengths.append(r.path.length)
                else:
                    fails.append(r.status.value)
            print(f"| {name} | {f:.2f} | {f * car.length:.2f} | {len(moves)}/{args.seeds} "
                  f"| {_median(moves, '.0f')} | {_median(lengths, '.1f')} | {_median(times, '.2f')} "
                  f"| {', '.join(sorted(set(fails))) or '–'} |")


def _median(values: list[float], spec: str) -> str:
    return format(float(np.median(values)), spec) if values else "–"


if __name__ == "__main__":
    main()
