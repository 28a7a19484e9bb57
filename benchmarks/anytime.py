"""Anytime curve: the path cost the anytime rule reaches against its time budget.

For each built-in lot and TPCAP cases 7, 10 and 19 at 0.75 rad (when ``../shared/benchmarks/tpcap``
is beside the checkout), plan with ``stop="anytime"`` and each budget of ``--budgets`` (seconds),
``--seeds`` seeds each, a fresh planner per plan; report the median path cost
(:mod:`parkplan.planning.cost`), length and direction changes per budget beside the paper rule's
(one batch of 1000 steps) and the early rule's, and draw cost against budget, one panel per problem
(``--plot FILE``). Each budget is its own run (the anytime rule returns only its best path), so a
point is what a user asking for that budget gets. The trajectory stage is off: it does not change
the path.

Run: ``python benchmarks/anytime.py [--seeds 5] [--budgets 0.05,0.1,0.2,0.5,1,2] [--plot anytime.png]``.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

import parkplan

TPCAP_DIR = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "tpcap"
CASES = (7, 10, 19)
OFF = parkplan.TrajectorySettings(enabled=False)


def problems() -> dict[str, parkplan.Scenario]:
    out = {name: parkplan.builtin_scenario(name) for name in parkplan.BUILTIN_LOTS}
    if TPCAP_DIR.is_dir():
        for case in CASES:
            sc = parkplan.tpcap_scenario(TPCAP_DIR / f"Case{case}.csv")
            out[f"Case{case}"] = replace(sc, vehicle=replace(sc.vehicle, max_steer_deg=math.degrees(0.75)))
    return out


def point(scenario: parkplan.Scenario, settings: parkplan.PlannerSettings, seeds: int) -> dict:
    """Medians over the seeds of one rule: cost, length, direction changes, time; successes."""
    runs = [parkplan.plan(scenario, settings, seed=seed) for seed in range(seeds)]
    ok = [r for r in runs if r.success]

    def med(values: list[float]) -> float:
        return float(np.median(values)) if values else math.nan

    return {"ok": len(ok), "cost": med([r.stats.path_cost for r in ok]),
            "length": med([r.path.length for r in ok]), "cusps": med([r.path.cusps for r in ok]),
            "time": med([r.stats.total_time_s for r in ok])}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budgets", default="0.05,0.1,0.2,0.5,1,2", help="time budgets [s], comma separated")
    ap.add_argument("--plot", help="draw cost against budget to this picture")
    args = ap.parse_args()
    budgets = [float(b) for b in args.budgets.split(",")]
    parkplan.warm_up()
    curves = {}
    for label, sc in problems().items():
        rows = {"early": point(sc, parkplan.PlannerSettings(stop="early", trajectory=OFF), args.seeds),
                "paper": point(sc, parkplan.PlannerSettings(trajectory=OFF), args.seeds)}  # fmt: skip
        for b in budgets:
            anytime = parkplan.PlannerSettings(stop="anytime", time_limit_s=b, max_steps=10**7,
                                               trajectory=OFF)
            rows[f"{b:g} s"] = point(sc, anytime, args.seeds)
        curves[label] = rows
        print(f"\n{label} ({args.seeds} seeds; medians over the successes)\n")
        print("| rule | successes | cost | length [m] | direction changes | time [s] |")
        print("|---|---|---|---|---|---|")
        for name, r in rows.items():
            print(f"| {name} | {r['ok']}/{args.seeds} | {r['cost']:.0f} | {r['length']:.1f} "
                  f"| {r['cusps']:.0f} | {r['time']:.3f} |")  # fmt: skip
    if args.plot:
        draw(curves, budgets, args.plot)
        print(f"\npicture written to {args.plot}")


def draw(curves: dict, budgets: list[float], out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(curves)
    cols = min(n, 3)
    rows_n = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.3 * rows_n), squeeze=False)
    for ax, (label, rows) in zip(axes.flat, curves.items(), strict=False):
        ys = [rows[f"{b:g} s"]["cost"] for b in budgets]
        ax.plot(budgets, ys, "o-", color="tab:blue", label="anytime")
        for name, style in (("paper", "tab:green"), ("early", "tab:red")):
            r = rows[name]
            ax.plot([r["time"]], [r["cost"]], "s", color=style, label=f"{name} rule")
        ax.set_xscale("log")
        ax.set_title(label)
        ax.set_xlabel("time budget / time taken [s]")
        ax.set_ylabel("path cost (median)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.flat[n:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
