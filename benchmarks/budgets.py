"""Time budgets on impossible problems: how far past ``--time-limit`` each planner runs (issue 23).

Every planner gets problems it cannot solve (a slot narrower than the car, a goal walled in, a
start boxed in, ...) and a time limit S; the figure is the wall time of the planner call (after the
kernels are loaded) against S. The target is at most 10 % + 50 ms over S on every problem; cheap
cases (a goal whose footprint collides) should end at once with a status that says so.

    python benchmarks/budgets.py [--limit 2] [--planners model,rrt,hybrid-astar,ompl-rrtconnect]

Timings are wall time on a shared machine: run it twice when reporting.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from parkplan.world.lots import parallel_lot, perpendicular_lot
from parkplan.world.scenario import Scenario


def _rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def _ngon(cx: float, cy: float, r: float, n: int) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack((cx + r * np.cos(t), cy + r * np.sin(t)))


def _ring(cx: float, cy: float, r: float, width: float = 0.3, n: int = 48) -> list[np.ndarray]:
    """A closed ring of two half annuli (a simple polygon cannot have a hole)."""
    out = []
    for a0 in (0.0, math.pi):
        t = np.linspace(a0, a0 + math.pi, n)
        outer = np.column_stack((cx + (r + width) * np.cos(t), cy + (r + width) * np.sin(t)))
        inner = np.column_stack((cx + r * np.cos(t[::-1]), cy + r * np.sin(t[::-1])))
        out.append(np.vstack((outer, inner)))
    return out


def _body_centre(sc: Scenario, pose: np.ndarray) -> tuple[float, float]:
    off = sc.vehicle.center_offset
    return pose[0] + off * math.cos(pose[2]), pose[1] + off * math.sin(pose[2])


def impossible_problems() -> dict[str, Scenario]:
    """Problems no planner can solve, by name (the issue's: slot narrower or shorter than the car,
    goal walled in, start boxed in, a car that can hardly steer)."""
    perp = perpendicular_lot()
    half_diag = math.hypot(0.5 * perp.vehicle.length, 0.5 * perp.vehicle.width)
    sx, sy = _body_centre(perp, perp.start)
    par = parallel_lot()
    px, py = _body_centre(par, par.goal)
    u_box = (_rect(-1.35, 0.0, -1.3, 2.5), _rect(1.3, 0.0, 1.35, 2.5), _rect(-1.35, 2.5, 1.35, 2.8))
    problems = {
        # a post inside the stall leaves 1.7 m for a 1.8 m car: the goal's footprint collides
        "slot narrower than the car": replace(
            perp, obstacles=(*perp.obstacles, _rect(-1.3, -5.3, -0.85, -2.0)), meta={}),
        "parallel slot shorter than the car": replace(
            par, obstacles=(*par.obstacles, _rect(px + 2.0, py - 0.9, px + 2.6, py + 0.9)), meta={}),
        "goal walled in (a bar 1 m out)": replace(
            perp, obstacles=(*perp.obstacles, _rect(-1.3, 1.0, 1.3, 1.3)), meta={}),
        "goal walled in (a wide bar 2 m out)": replace(
            perp, obstacles=(*perp.obstacles, _rect(-4.0, 2.0, 4.0, 2.3)), meta={}),
        "goal walled in (a box on the mouth)": replace(perp, obstacles=(*perp.obstacles, *u_box), meta={}),
        "goal walled in (a 16-gon in the mouth)": replace(
            perp, obstacles=(*perp.obstacles, _ngon(0.0, 3.0, 2.0, 16)), meta={}),
        "goal walled in (a 90,000-gon in the mouth)": replace(
            perp, obstacles=(*perp.obstacles, _ngon(0.0, 3.0, 2.0, 90_000)), meta={}),
        "start boxed in (a ring 0.05 m clear)": replace(
            perp, obstacles=(*perp.obstacles, *_ring(sx, sy, half_diag + 0.05)), meta={}),
        "start boxed in (a ring 1 m clear)": replace(
            perp, obstacles=(*perp.obstacles, *_ring(sx, sy, half_diag + 1.0)), meta={}),
        "open goal boxed in (a ring 0.5 m clear)": Scenario(
            start=np.array([-10.0, 0.0, 0.0]), goal=np.array([5.0, 0.0, 0.0]),
            obstacles=tuple(_ring(5.0 + perp.vehicle.center_offset, 0.0, half_diag + 0.5)), slot="open"),
        "steering limit 0.5 deg": replace(perp, vehicle=replace(perp.vehicle, max_steer_deg=0.5), meta={}),
    }
    return {k: v for k, v in problems.items() if v is not None}


def _runner(name: str, limit: float):
    """A function planning one scenario with ``name`` under ``limit`` seconds: (status, reason)."""
    if name in ("model", "rrt"):
        from parkplan.planning.planner import PlannerSettings, plan

        settings = PlannerSettings(method=name, time_limit_s=limit, max_steps=10**9)
        return lambda sc: plan(sc, settings, seed=0)
    if name == "hybrid-astar":
        from parkplan.baselines.hybrid_astar import HybridAStarSettings, plan_hybrid_astar

        hs = HybridAStarSettings(time_limit_s=limit, max_expansions=10**9)
        return lambda sc: plan_hybrid_astar(sc, hs)
    if name.startswith("ompl-"):
        from parkplan.baselines.ompl_baseline import plan_ompl

        return lambda sc: plan_ompl(sc, name[5:], seed=0, time_limit_s=limit)
    raise SystemExit(f"--planners: unknown planner {name!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--limit", type=float, default=2.0, help="time limit S [s]")
    ap.add_argument("--planners", default="model,rrt,hybrid-astar,ompl-rrtconnect")
    ap.add_argument("--only", default=None, help="run the problems whose name contains this")
    args = ap.parse_args()
    from parkplan.baselines import ompl_baseline
    from parkplan.baselines.hybrid_astar import load_kernels
    from parkplan.planning.planner import warm_up

    warm_up()
    load_kernels()
    names = [n.strip() for n in args.planners.split(",") if n.strip()]
    if not ompl_baseline.available():
        names = [n for n in names if not n.startswith("ompl-")]
    problems = impossible_problems()
    if args.only:
        problems = {k: v for k, v in problems.items() if args.only in k}
    allowed = 1.1 * args.limit + 0.05
    print(f"time limit S = {args.limit:g} s; allowed up to 1.1 S + 50 ms = {allowed:.3f} s")
    print(f"{'problem':44s} {'planner':16s} {'wall s':>7s} {'over S':>8s}  status: reason")
    worst, held, total = 0.0, 0, 0
    for pname, sc in problems.items():
        for name in names:
            run = _runner(name, args.limit)
            t0 = time.perf_counter()
            try:
                result = run(sc)
                status, reason = result.status.value, result.stats.stop_reason
            except Exception as err:  # noqa: BLE001 - a benchmark reports, it does not stop
                status, reason = "error", f"{type(err).__name__}: {err}"
            wall = time.perf_counter() - t0
            over = wall - args.limit
            worst = max(worst, over)
            ok = wall <= allowed
            held += ok
            total += 1
            flag = "" if ok else "  OVER"
            print(f"{pname:44s} {name:16s} {wall:7.3f} {over:+8.3f}  {status}: {reason}{flag}")
    print(f"held {held} of {total}; worst overshoot {worst:+.3f} s over S = {args.limit:g} s")


if __name__ == "__main__":
    main()
