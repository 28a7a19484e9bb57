"""The closed-loop benchmark: seeds x noise levels x lots, driven by :mod:`parkplan.sim`.

Each trial is one run (:func:`parkplan.sim.run.simulate`, or :func:`parkplan.sim.explore.explore`
for aisle lots with ``explore``) turned into a flat record: outcome, reason, time to park, final
pose error, replans and their median planning time, waits, the executed motion's minimum
clearance and the verifier's verdict on it (:func:`parkplan.verify.verify_motion`, on the
executed states, not on the plan). An explored trial also records the time to park when the
same lot is fully known and the car is sent to the stall it chose (``known_time_s``), so the cost
of exploring can be read against it. Trials run in worker processes; a trial that raises becomes a
record with outcome ``"error"``.

:func:`summarise` groups the records by (lot kind, noise) and reports the share parked within the
goal tolerance, collisions, errors, and medians.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace

import numpy as np

from parkplan.world.scenario import Scenario


@dataclass(frozen=True)
class Trial:
    """One closed-loop trial: a labelled lot, its group, the noise level and the seed."""

    label: str
    group: str
    scenario: Scenario
    noise: float
    seed: int
    explore: bool = False


def _median(values: Sequence[float]) -> float | None:
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(statistics.median(values)) if values else None


def run_trial(trial: Trial) -> dict:
    """One trial as a record (module docstring)."""
    from parkplan.sim.car import CarSettings
    from parkplan.sim.run import SimSettings, simulate

    rec = {
        "label": trial.label,
        "group": trial.group,
        "noise": trial.noise,
        "seed": trial.seed,
        "explore": trial.explore,
    }
    sim = SimSettings(car=CarSettings().scaled(trial.noise))
    try:
        if trial.explore:
            from parkplan.sim.explore import ExploreSettings, explore

            run = explore(trial.scenario, ExploreSettings(sim=sim), seed=trial.seed)
        else:
            run = simulate(trial.scenario, sim, seed=trial.seed)
    except Exception as err:  # every trial becomes a record
        rec.update(outcome="error", reason=f"{type(err).__name__}: {err}")
        return rec
    again = run.replans[1:] if not trial.explore else run.replans
    rec.update(
        outcome=run.outcome,
        reason=run.reason,
        time_to_park_s=run.time_to_park_s,
        final_error_xy_m=run.final_error_xy,
        final_error_yaw_deg=math.degrees(run.final_error_yaw),
        replans=len(run.replans) - 1,
        replan_time_s=_median([r.time_s for r in again]),
        waits_s=run.waits_s,
        min_clearance_m=run.min_clearance,
        verified=run.verified,
        duration_s=float(run.t[-1]) if len(run.t) else 0.0,
    )
    if trial.explore and run.parked and run.extra.get("slot"):
        rec["known_time_s"] = _known_time(trial, run.extra["slot"], sim)
    return rec


def _known_time(trial: Trial, slot: dict, sim) -> float | None:
    """Time to park in the chosen stall with the lot fully known (the same car and seed)."""
    from parkplan.sim.run import simulate

    sc = trial.scenario
    stall = sc.meta["rows"][slot["row"]]["stalls"][slot["index"]]
    known = replace(
        sc,
        goal=np.asarray(slot["pose"], dtype=float),
        slot=slot["kind"],
        either_facing=slot["kind"] == "parallel",
        meta={"slot_polygon": stall["polygon"]},
    )
    run = simulate(known, sim, seed=trial.seed)
    return run.time_to_park_s


def run_trials(
    trials: Sequence[Trial], workers: int = 2, progress: Callable[[dict], None] | None = None
) -> list[dict]:
    """Every trial, in worker processes (``workers=1``: here), records in the trials' order."""
    out: list[dict | None] = [None] * len(trials)
    if workers <= 1:
        for k, t in enumerate(trials):
            out[k] = run_trial(t)
            if progress:
                progress(out[k])
        return out  # type: ignore[return-value]
    with ProcessPoolExecutor(workers, initializer=_warm) as ex:
        futures = {ex.submit(run_trial, t): k for k, t in enumerate(trials)}
        for f in as_completed(futures):
            out[futures[f]] = f.result()
            if progress:
                progress(out[futures[f]])
    return out  # type: ignore[return-value]


def _warm() -> None:
    from parkplan.planning.planner import warm_up

    warm_up()


def summarise(records: Sequence[dict]) -> list[dict]:
    """Per (group, noise, explore): trials, parked, collisions, errors, medians."""
    keys = sorted({(r["group"], r["noise"], r["explore"]) for r in records}, key=lambda k: (k[2], k[0], k[1]))
    rows = []
    for group, noise, explore in keys:
        rs = [r for r in records if (r["group"], r["noise"], r["explore"]) == (group, noise, explore)]
        parked = [r for r in rs if r["outcome"] == "parked"]
        row = {
            "group": group,
            "noise": noise,
            "explore": explore,
            "trials": len(rs),
            "parked": len(parked),
            "parked_share": len(parked) / len(rs),
            "collisions": sum(r["outcome"] == "collision" for r in rs),
            "errors": sum(r["outcome"] == "error" for r in rs),
            "unverified": sum(not r.get("verified", False) for r in rs if r["outcome"] != "error"),
            "median_replans": _median([r["replans"] for r in rs if "replans" in r]),
            "median_time_to_park_s": _median([r["time_to_park_s"] for r in parked]),
            "median_error_xy_m": _median([r["final_error_xy_m"] for r in parked]),
            "median_error_yaw_deg": _median([r["final_error_yaw_deg"] for r in parked]),
            "median_clearance_m": _median([r["min_clearance_m"] for r in rs if "min_clearance_m" in r]),
            "median_known_time_s": _median([r.get("known_time_s") for r in parked]),
            "reasons": sorted({r["reason"] for r in rs if r["outcome"] != "parked"})[:4],
        }
        rows.append(row)
    return rows


def markdown(rows: Sequence[dict]) -> str:
    """The summary as a Markdown table."""
    head = (
        "| lots | noise | explore | trials | parked | collisions | errors | exec. unverified "
        "| replans (median) | time to park [s] | known lot [s] | error [m / deg] | clearance [m] "
        "| not parked because |"
    )
    lines = [head, "|" + "---|" * 14]

    def f(v, spec):
        return "" if v is None else format(v, spec)

    for r in rows:
        err = f"{f(r['median_error_xy_m'], '.3f')} / {f(r['median_error_yaw_deg'], '.2f')}"
        lines.append(
            f"| {r['group']} | {r['noise']:g} | {'yes' if r['explore'] else 'no'} | {r['trials']} | "
            f"{r['parked']} ({100 * r['parked_share']:.1f} %) | {r['collisions']} | {r['errors']} | "
            f"{r['unverified']} | {f(r['median_replans'], '.0f')} | {f(r['median_time_to_park_s'], '.1f')} | "
            f"{f(r['median_known_time_s'], '.1f')} | {err} | {f(r['median_clearance_m'], '.3f')} | "
            f"{'; '.join(r['reasons'])} |"
        )
    return "\n".join(lines)
