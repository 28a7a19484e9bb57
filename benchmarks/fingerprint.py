"""Fingerprints of plans, to show that a change leaves every path bit for bit as it was.

For each problem, planned fresh (collision model and target tree built anew): a hash of the path
(poses, directions, steering, source), of the raw path, of the target tree's lines, the status and
the RRT steps. Problems: the three built-in lots x 40 seeds x both stopping rules, basic RRT (5
seeds each), Hybrid A* on each lot, and the 20 TPCAP cases at 0.75 rad x 2 seeds (when
``../shared/benchmarks/tpcap`` is beside the checkout). About two minutes on 2 cores.

Run ``python benchmarks/fingerprint.py --out before.json`` on the old code, then
``python benchmarks/fingerprint.py --compare before.json`` on the new: it prints how many problems
differ and exits 1 if any does. ``--no-shortcut`` plans with the Reeds-Shepp shortcuts and
expansions off (:mod:`parkplan.planning.shortcut`): the paper's pipeline alone, to compare with
fingerprints of code that had none.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

import parkplan
from parkplan.world.tpcap import find_cases

TPCAP_DIR = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "tpcap"
FIELDS = ("status", "steps", "path", "raw", "tree")


def _hash(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def fingerprint(result: parkplan.PlanResult) -> dict:
    """The fields of :data:`FIELDS` for one result."""
    out = {"status": result.status.value, "steps": result.stats.rrt_steps}
    if result.path is not None:
        p = result.path
        out["path"] = _hash(p.poses, p.directions, p.steering, p.source)
    if result.unsmoothed is not None:
        out["raw"] = _hash(result.unsmoothed.poses, result.unsmoothed.directions)
    tree = result.target_tree
    if tree is not None and tree.lines:
        out["tree"] = _hash(*[line.poses for line in tree.lines])
    return out


def problems(seeds: int = 40, shortcut: bool = True):
    """(label, callable giving a PlanResult) of every fingerprinted problem."""
    sc_off = {} if shortcut else {"shortcut": parkplan.ShortcutSettings(enabled=False)}
    for name in parkplan.BUILTIN_LOTS:
        sc = parkplan.builtin_scenario(name)
        for stop in ("paper", "early"):
            for seed in range(seeds):
                yield f"{name}/{stop}/{seed}", lambda sc=sc, stop=stop, seed=seed: parkplan.plan(
                    sc, parkplan.PlannerSettings(stop=stop, **sc_off), seed=seed)
        for seed in range(5):
            yield f"{name}/rrt/{seed}", lambda sc=sc, seed=seed: parkplan.plan(
                sc, parkplan.PlannerSettings(method="rrt", stop="early", **sc_off), seed=seed)
        yield f"{name}/hybrid-astar", lambda sc=sc: parkplan.plan_hybrid_astar(sc)
    if not TPCAP_DIR.is_dir():
        print(f"no TPCAP cases at {TPCAP_DIR}: built-in lots only", file=sys.stderr)
        return
    for path in find_cases(TPCAP_DIR):
        sc = parkplan.tpcap_scenario(path)
        sc = replace(sc, vehicle=replace(sc.vehicle, max_steer_deg=math.degrees(0.75)))
        for seed in range(2):
            yield f"{path.stem}/paper/{seed}", lambda sc=sc, seed=seed: parkplan.plan(
                sc, parkplan.PlannerSettings(**sc_off), seed=seed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the fingerprints (JSON) here")
    ap.add_argument("--compare", help="compare with fingerprints written before")
    ap.add_argument("--seeds", type=int, default=40, help="seeds per built-in lot and stopping rule")
    ap.add_argument("--no-shortcut", action="store_true", help="the paper's pipeline alone")
    args = ap.parse_args()
    got = {label: fingerprint(run()) for label, run in problems(args.seeds, not args.no_shortcut)}
    if args.out:
        Path(args.out).write_text(json.dumps(got, indent=0, sort_keys=True))
    print(f"{len(got)} problems fingerprinted")
    if args.compare:
        before = json.loads(Path(args.compare).read_text())
        differ = [k for k in got if k not in before or any(got[k].get(f) != before[k].get(f) for f in FIELDS)]
        print(f"{len(differ)} of {len(got)} differ from {args.compare}" + (f": {', '.join(differ[:10])}"
                                                                          if differ else ""))  # fmt: skip
        sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
