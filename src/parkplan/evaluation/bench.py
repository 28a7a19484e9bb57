"""Benchmark: seeded trials per scenario and method, and the paper's Table 1 beside ours.

:func:`run_bench` runs ``trials`` trials of every method on every scenario. Trial ``i`` uses the
seed ``seed + i`` for every method, so the methods see the same random streams. Each trial runs
on an engine (:mod:`parkplan.evaluation.engines`: worker processes on this machine by default,
``workers=1`` in this process, or a Dask cluster), in chunks of trials per task, which plans, runs
the independent verifier (:mod:`parkplan.verify`) and turns
the result into one flat record (:func:`run_trial`, fields in :data:`RECORD_FIELDS`). A trial that
raises becomes a record with status ``"error"`` and the message; nothing is dropped. A trial
counts as a success only when the planner reports success *and* the verifier accepts the path.

Outputs in ``out_dir``:

* ``runs.jsonl``: one record per line, appended in completion order while the run goes (so an
  interrupted run keeps what it finished) and rewritten at the end sorted by scenario, method
  (both in the order given) and seed. Non-finite numbers are written as ``null``.
* ``summary.json`` and ``summary.md``: per (scenario, method) cell the success rate, steps and
  times (Table 1's max / min / average plus median and 95th percentile), the quality columns and
  the paper's values; per scenario the ratio of every method's average time and steps to the
  model-based planner's; the machine, the command line and the wall time. With TPCAP cases
  among the scenarios (``meta["source"] == "tpcap"``), also one row per case and method
  (``summary["tpcap"]``, section "TPCAP cases"): slot class, success rate, median and 95th
  percentile time, path length, cusps, minimum clearance and verified paths.

Choices where the issue is silent:

* "Time" is the planner's ``total_time_s`` (target tree, search and smoothing; not the
  trajectory stage, whose time is ``trajectory_time_s``, nor the verifier). Each worker process
  runs every method briefly on the first scenario of each slot kind it gets, before that trial
  (:func:`warm_once`), so that compiling or loading the kernels does not land in any trial's time. Trials run
  concurrently on ``workers`` processes, so on a machine with fewer free cores than workers (or
  other load) the times grow.
* Steps and times are summarised over the successful trials (as Table 1 does, which reports
  no failures) and also over all trials, where a failed trial counts with what it spent before
  its budget ran out; with failures the latter is a lower bound of the true average.
* Percentiles are NumPy's linear interpolation.
* ``cusps_in_slot`` counts direction changes at poses where the body (no margin) intersects
  ``scenario.meta["slot_polygon"]``, or without one the goal footprint grown by 0.5 m.
* The smoothing effect is the mean absolute change of the steering angle between consecutive
  steps of the RRT part (steps with ``source == SOURCE_RRT``), before (``result.unsmoothed``)
  and after smoothing; a path the planner did not smooth counts as unchanged. Methods that do
  not smooth (``BenchMethod.smooths`` false) report no smoothing effect.

Methods plug in through :data:`METHODS` (see :func:`register_method`): ``"model"`` and
``"rrt"`` are :func:`parkplan.planning.planner.plan`; ``"hybrid-astar"`` is
:func:`parkplan.baselines.hybrid_astar.plan_hybrid_astar` when that module imports (it is deterministic and
ignores the seed and the stopping rule). An OMPL method would be one more entry.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path as FilePath

import numpy as np
import shapely

from parkplan.checks import (
    integer,
    non_negative,
    one_of,
    optional,
    positive,
    positive_or_inf,
    setting,
    validate,
)
from parkplan.evaluation.engines import EngineSettings, chunk_size, chunked, open_engine
from parkplan.world.jsonio import dumps, jsonable
from parkplan.world.result import SOURCE_RRT, Path, PlanResult
from parkplan.world.scenario import Scenario
from parkplan.world.sources import load_source
from parkplan.world.trajectory import TPCAP_PUBLISHED_DURATIONS

#: Every field of a ``runs.jsonl`` record, in the order written.
RECORD_FIELDS = (
    "scenario", "method", "seed", "status", "success", "verified", "error", "stop_reason",
    "steps", "tree_nodes", "tree_time_s", "plan_time_s", "smooth_time_s", "total_time_s", "wall_time_s",
    "path_steps", "path_length_m", "cusps", "cusps_in_slot", "min_clearance_m", "max_steer_change_rad",
    "end_error_xy_m", "end_error_yaw_rad", "violations",
    "rrt_mean_abs_steer_change_before", "rrt_mean_abs_steer_change_after", "repair", "repair_cusps",
    "shortcut_from", "shortcut_tightened", "shortcut_time_s", "path_cost",
    "trajectory_verified", "duration_s", "duration_lower_bound_s", "gear_changes", "tpcap_cost", "max_accel",
    "max_steer_rate", "trajectory_time_s", "trajectory_violations",
)  # fmt: skip

#: Record fields that vary from run to run of the same seed.
TIME_FIELDS = ("tree_time_s", "plan_time_s", "smooth_time_s", "total_time_s", "wall_time_s",
               "trajectory_time_s", "shortcut_time_s")

#: Grow the goal footprint by this much [m] when a scenario has no slot polygon.
SLOT_PAD_WITHOUT_POLYGON = 0.5


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's Table 1: steps and times [s] over its runs."""

    max_steps: int
    min_steps: int
    avg_steps: float
    max_time_s: float
    min_time_s: float
    avg_time_s: float


#: Table 1 of Feng et al. (C++ implementation, hundreds of runs per row); "target point" is basic RRT.
PAPER_TABLE1: dict[tuple[str, str], PaperRow] = {
    ("perpendicular", "rrt"): PaperRow(9000, 4000, 6250, 4.85, 1.46, 2.54),
    ("perpendicular", "model"): PaperRow(1000, 1000, 1000, 0.20, 0.12, 0.17),
    ("parallel", "rrt"): PaperRow(5000, 2000, 3000, 2.28, 0.13, 0.92),
    ("parallel", "model"): PaperRow(1000, 1000, 1000, 0.23, 0.17, 0.20),
    ("echelon", "rrt"): PaperRow(13000, 6000, 8750, 10.30, 2.98, 5.28),
    ("echelon", "model"): PaperRow(1000, 1000, 1000, 0.20, 0.17, 0.18),
}


# ----------------------------------------------------------------------------------- methods

#: ``run(scenario, seed, stop, max_steps, time_limit_s) -> PlanResult``; ``None`` budgets mean
#: the method's own defaults.
RunFn = Callable[[Scenario, int, str, "int | None", "float | None"], PlanResult]


@dataclass(frozen=True)
class BenchMethod:
    """A planner as the benchmark calls it.

    Attributes
    ----------
    run : callable
        ``run(scenario, seed, stop, max_steps, time_limit_s) -> PlanResult``. Must be picklable
        (a module-level function or a ``functools.partial`` of one) to run in worker processes.
    smooths : bool
        Whether the method smooths an RRT part (and so reports a smoothing effect).
    description : str
        One line for reports.
    """

    run: RunFn
    smooths: bool
    description: str


def _run_planner(method: str, scenario: Scenario, seed: int, stop: str,
                 max_steps: int | None, time_limit_s: float | None) -> PlanResult:
    from parkplan.planning.planner import PlannerSettings, plan

    budgets = {"max_steps": max_steps, "time_limit_s": time_limit_s}
    kw = {k: v for k, v in budgets.items() if v is not None}
    return plan(scenario, PlannerSettings(method=method, stop=stop, **kw), seed=seed)


def _run_hybrid_astar(scenario: Scenario, seed: int, stop: str,
                      max_steps: int | None, time_limit_s: float | None) -> PlanResult:
    from parkplan.baselines.hybrid_astar import HybridAStarSettings, plan_hybrid_astar

    budgets = {"max_expansions": max_steps, "time_limit_s": time_limit_s}
    kw = {k: v for k, v in budgets.items() if v is not None}
    return plan_hybrid_astar(scenario, HybridAStarSettings(**kw))


#: The registry: method name -> :class:`BenchMethod`.
METHODS: dict[str, BenchMethod] = {}


def register_method(name: str, method: BenchMethod) -> None:
    """Add (or replace) a benchmark method under ``name``."""
    METHODS[name] = method


def _register_builtin_methods() -> None:
    from parkplan.planning.planner import PlannerSettings

    d = PlannerSettings()
    budgets = f"default budget {d.max_steps} steps, {d.time_limit_s:g} s"
    register_method("model", BenchMethod(partial(_run_planner, "model"), True,
                                         f"model-based planner (target tree, paper Algorithm 5; {budgets})"))
    register_method("rrt", BenchMethod(partial(_run_planner, "rrt"), True,
                                       f"basic RRT to the goal point (paper Algorithm 2; {budgets})"))
    from parkplan.baselines import ompl_baseline
    from parkplan.baselines.hybrid_astar import HybridAStarSettings

    h = HybridAStarSettings()
    register_method("hybrid-astar", BenchMethod(_run_hybrid_astar, False, (
        f"Hybrid A* (Dolgov et al. 2010; steps are expansions; default budget {h.max_expansions} "
        f"expansions, {h.time_limit_s:g} s)")))
    if ompl_baseline.available():  # the optional extra: pip install parkplan[ompl]
        for name in ompl_baseline.PLANNERS:
            register_method(f"ompl-{name}", BenchMethod(partial(ompl_baseline.bench_run, name), False,
                            f"OMPL {name}, Reeds-Shepp space, first solution, simplified (default 10 s)"))


_register_builtin_methods()


# --------------------------------------------------------------------------------- scenarios


def resolve_scenarios(targets: Iterable[str], tpcap_dir: str | None = None) -> dict[str, Scenario]:
    """Scenarios by label: built-in names keep their name, files are labelled by their path as
    given, TPCAP cases from ``tpcap_dir`` (every ``CaseN.csv``) by their case name, and
    ``random:KIND:N[:SEED]`` gives N generated lots (:func:`generated_lots`) labelled by their name.

    Raises
    ------
    ValueError
        If a target cannot be loaded, ``tpcap_dir`` holds no case, or two labels coincide.
    """
    pairs = []
    for t in targets:
        made = generated_lots(t) if t.startswith("random:") else None
        pairs += [(sc.name, sc) for sc in made] if made is not None else [(t, load_source(t))]
    if tpcap_dir is not None:
        from parkplan.world.tpcap import find_cases, tpcap_scenario

        cases = find_cases(tpcap_dir)
        if not cases:
            raise ValueError(f"{tpcap_dir}: holds no CaseN.csv file")
        pairs += [(p.stem, tpcap_scenario(p)) for p in cases]
    out: dict[str, Scenario] = {}
    for label, scenario in pairs:
        if label in out:
            raise ValueError(f"{label!r} is given twice")
        out[label] = scenario
    if not out:
        raise ValueError("no scenario given")
    return out


def generated_lots(spec: str) -> list[Scenario]:
    """The lots of a ``random:KIND:N[:SEED]`` spec (:func:`parkplan.world.generate.lots`; seed 0
    unless given), named ``random-KIND-SEED-i``."""
    from parkplan.world.generate import KINDS, lots

    parts = spec.split(":")
    kind = parts[1] if len(parts) > 1 else ""
    if len(parts) not in (3, 4) or kind not in KINDS or not all(p.isdigit() for p in parts[2:]):
        raise ValueError(f"{spec}: a generated set is random:KIND:N or random:KIND:N:SEED, KIND one of "
                         f"{', '.join(KINDS)}, N and SEED non-negative integers")  # fmt: skip
    return lots(kind, int(parts[2]), int(parts[3]) if len(parts) == 4 else 0)


def generated_rows(records: Sequence[dict], methods: Sequence[str]) -> list[dict]:
    """One row per generated kind (labels ``random-KIND-...``) and method: lots, successes,
    failures by status, and medians of time, length and direction changes over the successes."""
    kinds = sorted({r["scenario"].split("-")[1] for r in records if r["scenario"].startswith("random-")})
    rows = []
    for kind in kinds:
        for m in methods:
            recs = [r for r in records if r["scenario"].startswith(f"random-{kind}-") and r["method"] == m]
            ok = [r for r in recs if r["success"]]
            rows.append({
                "kind": kind, "method": m, "trials": len(recs), "lots": len({r["scenario"] for r in recs}),
                "successes": len(ok), "failures": dict(Counter(_why(r) for r in recs if not r["success"])),
                "median_time_s": _median(_column(ok, "total_time_s")),
                "path_length_m": _median(_column(ok, "path_length_m")),
                "cusps": _median(_column(ok, "cusps")),
            })  # fmt: skip
    return rows


def _why(record: dict) -> str:
    """A failed trial's status; "unverified" when the planner reported success."""
    return "unverified" if record["status"] == "success" else str(record["status"])


def _generated_section(summary: dict) -> list[str]:
    rows = summary.get("generated")
    if not rows:
        return []
    lines = ["## Generated lots", "",
             "Lots of parkplan.world.generate, summed up per kind; time (total, target tree included), "
             "length and direction changes are medians over the successes.", "",
             "| kind | method | lots | success | median time [s] | length [m] | cusps | failures |",
             "|" + "---|" * 8]  # fmt: skip
    for r in rows:
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items())) or "–"
        rate = 100 * r["successes"] / r["trials"] if r["trials"] else 0.0
        lines.append(f"| {r['kind']} | {r['method']} | {r['lots']} | {r['successes']}/{r['trials']} "
                     f"({rate:.1f} %) | {_f(r['median_time_s'], '.3f')} | {_f(r['path_length_m'], '.1f')} "
                     f"| {_f(r['cusps'], '.0f')} | {fails} |")  # fmt: skip
    return [*lines, ""]


# ------------------------------------------------------------------------------------ trials


@dataclass(frozen=True)
class BenchSettings:
    """Parameters of :func:`run_bench`.

    Attributes
    ----------
    trials : int
        Trials per scenario and method; trial ``i`` has the seed ``seed + i``.
    seed : int
        Seed of the first trial.
    stop : str
        The planner's stopping rule, ``"paper"``, ``"early"`` or ``"anytime"`` (Hybrid A* and OMPL
        plan once, to their first solution, whatever the rule).
    max_steps, time_limit_s : int or float, optional
        Budgets passed to every method; ``None`` keeps each method's default.
    workers : int, optional
        Worker processes; ``None`` means ``os.cpu_count()``; 1 runs in this process.
    goal_tolerance_xy, goal_tolerance_yaw : float
        The verifier's goal tolerance [m, rad]; the planner's defaults.
    margin : float
        The verifier's safety margin [m].
    """

    trials: int = setting(200, integer(1))
    seed: int = setting(0, integer(0))
    stop: str = setting("paper", one_of("paper", "early", "anytime"))
    max_steps: int | None = setting(None, optional(integer(1)))
    time_limit_s: float | None = setting(None, optional(positive_or_inf))
    workers: int | None = setting(None, optional(integer(1)))
    goal_tolerance_xy: float = setting(0.1, positive)
    goal_tolerance_yaw: float = setting(math.radians(2.0), positive)
    margin: float = setting(0.0, non_negative)

    def __post_init__(self) -> None:
        validate(self)

    @property
    def n_workers(self) -> int:
        return int(self.workers or os.cpu_count() or 1)


def slot_region(scenario: Scenario) -> shapely.Polygon:
    """The region whose overlap with the body makes a cusp a cusp in the slot (module docstring)."""
    poly = scenario.meta.get("slot_polygon") if scenario.meta else None
    if poly is not None:
        return shapely.Polygon(np.asarray(poly, dtype=float))
    return shapely.Polygon(scenario.vehicle.footprint(scenario.goal, margin=SLOT_PAD_WITHOUT_POLYGON))


def cusps_in_slot(scenario: Scenario, path: Path) -> int:
    """Direction changes at poses where the body intersects the slot (:func:`slot_region`)."""
    at = np.flatnonzero(np.diff(path.directions) != 0) + 1  # the pose where the gear changes
    if at.size == 0:
        return 0
    bodies = shapely.polygons(np.array([scenario.vehicle.footprint(p) for p in path.poses[at]]))
    return int(np.count_nonzero(shapely.intersects(bodies, slot_region(scenario))))


def rrt_steer_change(path: Path) -> float | None:
    """Mean absolute steering change between consecutive RRT-part steps [rad]; None below 2 steps."""
    steer = path.steering[path.source == SOURCE_RRT]
    return float(np.mean(np.abs(np.diff(steer)))) if steer.size >= 2 else None


def _blank(label: str, method: str, seed: int) -> dict:
    rec = dict.fromkeys(RECORD_FIELDS)
    rec.update({"scenario": label, "method": method, "seed": seed, "success": False, "verified": False})
    return rec


def _fill_result(rec: dict, scenario: Scenario, result: PlanResult, smooths: bool, s: BenchSettings) -> None:
    from parkplan.verify import verify_result

    st = result.stats.to_dict()  # a planner's own figures are absent where it has none
    rec.update({
        "status": result.status.value, "stop_reason": st.get("stop_reason"),
        "steps": st.get("rrt_steps"), "tree_nodes": st.get("tree_nodes"),
        **{k: st.get(k) for k in ("tree_time_s", "plan_time_s", "smooth_time_s", "total_time_s")},
        "repair": st.get("repair"), "repair_cusps": st.get("repair_cusps"),  # cusp_repair.py; None: not run
        **{k: st.get(k) for k in ("shortcut_from", "shortcut_tightened", "shortcut_time_s", "path_cost")},
    })  # fmt: skip
    if result.path is None:
        return
    p = result.path
    check = verify_result(scenario, result, goal_tolerance_xy=s.goal_tolerance_xy,
                          goal_tolerance_yaw=s.goal_tolerance_yaw, margin=s.margin)
    rec.update({
        "verified": check.ok, "success": result.success and check.ok,
        "violations": list(check.violations[:5]),
        "min_clearance_m": check.min_clearance, "end_error_xy_m": check.end_error_xy,
        "end_error_yaw_rad": check.end_error_yaw, "path_steps": p.n_steps, "path_length_m": p.length,
        "cusps": p.cusps, "cusps_in_slot": cusps_in_slot(scenario, p),
        "max_steer_change_rad": p.max_steer_change,
    })  # fmt: skip
    if smooths:
        before = result.unsmoothed if result.unsmoothed is not None else p
        rec["rrt_mean_abs_steer_change_before"] = rrt_steer_change(before)
        rec["rrt_mean_abs_steer_change_after"] = rrt_steer_change(p)
    if result.trajectory is not None:
        _fill_trajectory(rec, scenario, result, s)


def _fill_trajectory(rec: dict, scenario: Scenario, result: PlanResult, s: BenchSettings) -> None:
    """The trajectory's figures and the verifier's verdict on it; a trial whose trajectory the
    verifier refuses is not a success."""
    from parkplan.verify import verify_trajectory
    tr = result.trajectory
    check = verify_trajectory(scenario, tr, goal_tolerance_xy=s.goal_tolerance_xy,
                              goal_tolerance_yaw=s.goal_tolerance_yaw, margin=s.margin)  # fmt: skip
    rec.update({
        "trajectory_verified": check.ok, "trajectory_violations": list(check.violations[:5]),
        "success": rec["success"] and check.ok, "duration_s": tr.duration,
        "duration_lower_bound_s": tr.lower_bound,
        "gear_changes": tr.gear_changes, "tpcap_cost": tr.tpcap_cost, "max_accel": tr.max_accel,
        "max_steer_rate": tr.max_steer_rate, "trajectory_time_s": result.stats.trajectory_time_s,
    })  # fmt: skip


def run_trial(label: str, scenario: Scenario, name: str, method: BenchMethod, seed: int,
              settings: BenchSettings) -> dict:
    """Plan, verify and describe one trial as a record; an exception becomes status ``"error"``."""
    return plan_trial(label, scenario, name, method, seed, settings)[0]


def plan_trial(label: str, scenario: Scenario, name: str, method: BenchMethod, seed: int,
               settings: BenchSettings) -> tuple[dict, PlanResult | None]:
    """:func:`run_trial`'s record and the planner's result (None when the trial raised)."""
    rec = _blank(label, name, seed)
    result = None
    t0 = time.perf_counter()
    try:
        result = method.run(scenario, seed, settings.stop, settings.max_steps, settings.time_limit_s)
        _fill_result(rec, scenario, result, method.smooths, settings)
    except Exception as err:  # every failure must become a record
        rec.update({"status": "error", "success": False, "verified": False,
                    "error": f"{type(err).__name__}: {err}"})
    rec["wall_time_s"] = time.perf_counter() - t0
    return jsonable(rec), result


#: The (method, kind) pairs this process has warmed up (:func:`warm_once`).
_WARMED: set[tuple[str, str | None]] = set()


def warm_once(label: str, scenario: Scenario, name: str, method: BenchMethod) -> None:
    """Warm ``method`` up on ``scenario`` unless this process already did for its kind: once per
    worker process and kind, before the first trial, so loading kernels stays out of every
    trial's times. The kind is the slot kind, since the target trees differ by kind; a TPCAP case
    is a kind of its own, as its target tree may need the shuffle or search kernels."""
    key = (name, label if scenario.meta.get("source") == "tpcap" else scenario.slot)
    if key not in _WARMED:
        _warm_up([(method, scenario)])
        _WARMED.add(key)


def _warm_up(jobs: Sequence[tuple[BenchMethod, Scenario]]) -> None:
    """Run each method briefly on each scenario."""
    for method, scenario in jobs:
        # A method that fails here fails (and is recorded) in its trials too.
        with contextlib.suppress(Exception):
            method.run(scenario, 0, "early", 1000, 5.0)


def _bench_item(task: tuple) -> dict:
    """One bench trial as a worker runs it: warm up once per kind, then :func:`run_trial`."""
    label, scenario, name, method, _, _ = task
    warm_once(label, scenario, name, method)
    return run_trial(*task)


# ----------------------------------------------------------------------------------- summary


def _stats(values: Sequence[float], full: bool = False) -> dict:
    """max / min / avg (and median / p95 when ``full``) of ``values``; None entries when empty."""
    keys = ("max", "min", "avg") + (("median", "p95") if full else ())
    if len(values) == 0:
        return dict.fromkeys(keys)
    a = np.asarray(values, dtype=float)
    out = {"max": a.max(), "min": a.min(), "avg": a.mean()}
    if full:
        out.update({"median": np.median(a), "p95": np.percentile(a, 95)})
    return {k: float(v) for k, v in out.items()}


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _column(records: Sequence[dict], key: str) -> list:
    return [r[key] for r in records if r.get(key) is not None]


def _quality(ok: Sequence[dict]) -> dict:
    # Before and after over the same trials: those with a measurable RRT part both times.
    kb, ka = "rrt_mean_abs_steer_change_before", "rrt_mean_abs_steer_change_after"
    pairs = [(r[kb], r[ka]) for r in ok if r.get(kb) and r.get(ka) is not None]
    b, a = _mean([x for x, _ in pairs]), _mean([y for _, y in pairs])
    in_slot = Counter(int(c) for c in _column(ok, "cusps_in_slot"))
    return {
        "path_length_m": _mean(_column(ok, "path_length_m")),
        "cusps": _mean(_column(ok, "cusps")),
        "cusps_in_slot": _mean(_column(ok, "cusps_in_slot")),
        "cusps_in_slot_counts": {str(k): in_slot[k] for k in sorted(in_slot)},
        "min_clearance_m": min(_column(ok, "min_clearance_m"), default=None),
        "mean_min_clearance_m": _mean(_column(ok, "min_clearance_m")),
        "max_steer_change_rad": max(_column(ok, "max_steer_change_rad"), default=None),
        "mean_max_steer_change_rad": _mean(_column(ok, "max_steer_change_rad")),
        "rrt_steer_change_before_rad": b,
        "rrt_steer_change_after_rad": a,
        "smoothing_reduction_pct": 100.0 * (1.0 - a / b) if b and a is not None else None,
        "smoothing_reduction_median_pct": (
            float(np.median([100.0 * (1.0 - y / x) for x, y in pairs])) if pairs else None
        ),
    }


def summarise_cell(label: str, method: str, records: Sequence[dict]) -> dict:
    """The summary of one (scenario, method) cell (module docstring)."""
    ok = [r for r in records if r["success"]]
    n = len(records)
    paper = PAPER_TABLE1.get((label, method))
    return {
        "scenario": label,
        "method": method,
        "trials": n,
        "successes": len(ok),
        "failures": n - len(ok),
        "errors": sum(r["status"] == "error" for r in records),
        "unverified": sum(r["status"] == "success" and not r["verified"] for r in records),
        "success_rate": len(ok) / n if n else None,
        "status_counts": dict(Counter(r["status"] for r in records)),
        "steps": _stats(_column(ok, "steps")),
        "steps_all": _stats(_column(records, "steps")),
        "time_s": _stats(_column(ok, "total_time_s"), full=True),
        "time_s_all": _stats(_column(records, "total_time_s"), full=True),
        "search_smooth_s": _stats(_search_smooth(ok), full=True),
        "quality": _quality(ok),
        "trajectory": _trajectory_summary(ok),
        "paper": asdict(paper) if paper else None,
    }


def _trajectory_summary(ok: Sequence[dict]) -> dict:
    """Medians over the successful trials with a trajectory: duration, its ratio to the path's
    lower bound, TPCAP cost, largest |a| and steering rate, and the stage's time."""
    timed = [r for r in ok if r.get("duration_s") is not None]
    ratio = [r["duration_s"] / r["duration_lower_bound_s"] for r in timed if r["duration_lower_bound_s"]]
    return {
        "trials": len(timed),
        "duration_s": _median(_column(timed, "duration_s")),
        "ratio_to_lower_bound": _median(ratio),
        "tpcap_cost": _median(_column(timed, "tpcap_cost")),
        "max_accel": max(_column(timed, "max_accel"), default=None),
        "max_steer_rate": max(_column(timed, "max_steer_rate"), default=None),
        "stage_time_s": _median(_column(timed, "trajectory_time_s")),
    }


def _search_smooth(records: Sequence[dict]) -> list[float]:
    """Search plus smoothing time of each trial (the total without the one-off preparation)."""
    return [r["plan_time_s"] + (r.get("smooth_time_s") or 0.0)
            for r in records if r.get("plan_time_s") is not None]  # fmt: skip


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def ratios(cells: Sequence[dict], base: str = "model") -> list[dict]:
    """Per scenario, every other method's average time and steps over ``base``'s: ``time_ratio`` and
    ``steps_ratio`` over the successful trials of both, ``time_ratio_all`` and ``steps_ratio_all``
    over all trials (None where a side has no value, e.g. no success or no step count)."""
    by = {(c["scenario"], c["method"]): c for c in cells}
    out = []
    for c in cells:
        b = by.get((c["scenario"], base))
        if c["method"] == base or b is None:
            continue
        pa, pb = c["paper"], b["paper"]
        out.append({
            "scenario": c["scenario"], "method": c["method"], "base": base,
            "time_ratio": _ratio(c["time_s"]["avg"], b["time_s"]["avg"]),
            "time_ratio_all": _ratio(c["time_s_all"]["avg"], b["time_s_all"]["avg"]),
            "steps_ratio": _ratio(c["steps"]["avg"], b["steps"]["avg"]),
            "steps_ratio_all": _ratio(c["steps_all"]["avg"], b["steps_all"]["avg"]),
            "paper_time_ratio": pa["avg_time_s"] / pb["avg_time_s"] if pa and pb else None,
            "paper_steps_ratio": pa["avg_steps"] / pb["avg_steps"] if pa and pb else None,
        })  # fmt: skip
    return out


def machine_info() -> dict:
    """Platform, CPU model (from /proc/cpuinfo where there is one), cores and Python version."""
    cpu = platform.processor() or "unknown"
    try:
        for line in FilePath("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version()}


# ------------------------------------------------------------------------------------ TPCAP


def tpcap_classes(scenarios: Mapping[str, Scenario]) -> dict[str, str]:
    """The slot kind of every TPCAP case among ``scenarios``, by label: the kind the model-based
    planner builds its target tree for (:func:`parkplan.world.classify.classify`, as the planner calls it)."""
    from parkplan.world.classify import classify

    return {lab: classify(sc).kind for lab, sc in scenarios.items() if sc.meta.get("source") == "tpcap"}


def _median(values: Sequence[float]) -> float | None:
    return float(np.median(values)) if len(values) else None


def tpcap_rows(records: Sequence[dict], classes: Mapping[str, str], methods: Sequence[str]) -> list[dict]:
    """One row per TPCAP case and method: class, success, median and p95 time, median length and
    cusps, minimum clearance (over the successful trials) and how many returned paths verified."""
    rows = []
    for lab, kind in classes.items():
        for m in methods:
            recs = [r for r in records if r["scenario"] == lab and r["method"] == m]
            ok = [r for r in recs if r["success"]]
            paths = [r for r in recs if r["path_steps"] is not None]
            times = _column(ok, "total_time_s")
            rows.append({
                "case": lab, "method": m, "slot_class": kind, "trials": len(recs), "successes": len(ok),
                "success_rate": len(ok) / len(recs) if recs else None,
                "median_time_s": _median(times),
                "p95_time_s": float(np.percentile(times, 95)) if times else None,
                "path_length_m": _median(_column(ok, "path_length_m")),
                "cusps": _median(_column(ok, "cusps")),
                "min_clearance_m": min(_column(ok, "min_clearance_m"), default=None),
                "paths": len(paths), "verified": sum(bool(r["verified"]) for r in paths),
                "failures": dict(Counter(r["status"] for r in recs if not r["success"])),
                "duration_s": _median(_column(ok, "duration_s")),
                "duration_lower_bound_s": _median(_column(ok, "duration_lower_bound_s")),
                "published_duration_s": TPCAP_PUBLISHED_DURATIONS.get(_case_number(lab)),
            })  # fmt: skip
    return rows


def _case_number(label: str) -> int | None:
    digits = "".join(ch for ch in label if ch.isdigit())
    return int(digits) if label.lower().startswith("case") and digits else None


def _tpcap_table(rows: Sequence[dict]) -> list[str]:
    lines = ["| case | method | class | success | median time [s] | p95 time [s] | length [m] | cusps "
             "| min clearance [m] | verified (of paths) | duration [s] | lower bound [s] "
             "| best published [s] "
             "| failures |", "|" + "---|" * 14]
    for r in rows:
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items())) or "–"
        lines.append(
            f"| {r['case']} | {r['method']} | {r['slot_class']} | {r['successes']}/{r['trials']} "
            f"({100 * r['success_rate']:.0f} %) | {_f(r['median_time_s'])} | {_f(r['p95_time_s'])} "
            f"| {_f(r['path_length_m'], '.1f')} | {_f(r['cusps'], '.0f')} "
            f"| {_f(r['min_clearance_m'], '.3f')} | {r['verified']}/{r['paths']} "
            f"| {_f(r.get('duration_s'), '.1f')} | {_f(r.get('duration_lower_bound_s'), '.1f')} "
            f"| {_f(r.get('published_duration_s'), '.1f')} | {fails} |"
        )
    return lines


def _tpcap_section(summary: dict) -> list[str]:
    rows = summary.get("tpcap")
    if not rows:
        return []
    return [
        "## TPCAP cases", "",
        "One row per case and method. Class: the slot kind the model-based planner classified. Times "
        "(the planner's total, target tree included), length and cusps are medians over the successful "
        "trials, min clearance their minimum; verified counts the returned paths the verifier accepted.",
        "", *_tpcap_table(rows), "",
    ]  # fmt: skip


# ------------------------------------------------------------------------------------ report


def _f(value: float | None, spec: str = ".2f") -> str:
    return "–" if value is None else format(value, spec)


def _pair(paper: float | None, ours: float | None, spec: str) -> str:
    return f"{_f(paper, spec)} / **{_f(ours, spec)}**" if paper is not None else f"**{_f(ours, spec)}**"


def _table1(cells: Sequence[dict]) -> list[str]:
    head = ("| scenario | method | success | max steps | min steps | avg steps | max time [s] | min time [s] "
            "| avg time [s] | median [s] | p95 [s] | search + smoothing: median / p95 [ms] |")
    lines = [head, "|" + "---|" * 12]
    for c in cells:
        p = c["paper"] or {}
        st, tm = c["steps"], c["time_s"]
        cols = [_pair(p.get(f"{k}_steps"), st[k], ".0f") for k in ("max", "min", "avg")]
        cols += [_pair(p.get(f"{k}_time_s"), tm[k], ".2f") for k in ("max", "min", "avg")]
        cols += [_f(tm["median"]), _f(tm["p95"])]
        ss = c.get("search_smooth_s") or {}
        ms = [None if ss.get(k) is None else 1e3 * ss[k] for k in ("median", "p95")]
        cols.append(f"{_f(ms[0], '.1f')} / {_f(ms[1], '.1f')}")
        head = f"| {c['scenario']} | {c['method']} | {c['successes']}/{c['trials']} | "
        lines.append(head + " | ".join(cols) + " |")
    return lines


def _failures(cells: Sequence[dict]) -> list[str]:
    lines = ["| scenario | method | failures | statuses | avg steps, all trials | avg time, all trials [s] |",
             "|---|---|---|---|---|---|"]
    for c in cells:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(c["status_counts"].items()))
        if c["unverified"]:
            counts += f" (of which unverified {c['unverified']})"
        lines.append(f"| {c['scenario']} | {c['method']} | {c['failures']} | {counts} "
                     f"| {_f(c['steps_all']['avg'], '.0f')} | {_f(c['time_s_all']['avg'])} |")
    return lines


def _quality_table(cells: Sequence[dict]) -> list[str]:
    lines = ["| scenario | method | length [m] | cusps | cusps in slot (mean; counts) | min clearance [m] "
             "| max steer change [rad] (mean; max) | RRT steer change per step [rad] before → after "
             "| reduction (of means; median) |", "|" + "---|" * 9]
    for c in cells:
        q = c["quality"]
        counts = ", ".join(f"{k}: {v}" for k, v in q["cusps_in_slot_counts"].items()) or "–"
        lines.append(
            f"| {c['scenario']} | {c['method']} | {_f(q['path_length_m'])} | {_f(q['cusps'])} "
            f"| {_f(q['cusps_in_slot'])}; {{{counts}}} | {_f(q['min_clearance_m'], '.3f')} "
            f"| {_f(q['mean_max_steer_change_rad'], '.3f')}; {_f(q['max_steer_change_rad'], '.3f')} "
            f"| {_f(q['rrt_steer_change_before_rad'], '.4f')} → {_f(q['rrt_steer_change_after_rad'], '.4f')} "
            f"| {_f(q['smoothing_reduction_pct'], '.1f')} %; "
            f"{_f(q['smoothing_reduction_median_pct'], '.1f')} % |"
        )
    return lines


def _trajectory_table(cells: Sequence[dict]) -> list[str]:
    lines = ["| scenario | method | trajectories | median duration [s] | duration / lower bound (median) "
             r"| median TPCAP cost | max \|a\| [m/s^2] | max \|steer rate\| [rad/s] | stage, median [ms] |",
             "|" + "---|" * 9]  # fmt: skip
    for c in cells:
        t = c["trajectory"]
        ms = None if t["stage_time_s"] is None else 1e3 * t["stage_time_s"]
        lines.append(f"| {c['scenario']} | {c['method']} | {t['trials']} | {_f(t['duration_s'], '.1f')} "
                     f"| {_f(t['ratio_to_lower_bound'])} | {_f(t['tpcap_cost'], '.0f')} "
                     f"| {_f(t['max_accel'])} "
                     f"| {_f(t['max_steer_rate'])} | {_f(ms, '.2f')} |")  # fmt: skip
    return lines


def _ratio_table(rows: Sequence[dict]) -> list[str]:
    lines = ["| scenario | ratio | avg time: paper | ours (successes) | ours (all trials) "
             "| avg steps: paper | ours (successes) | ours (all trials) |", "|" + "---|" * 8]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['method']} / {r['base']} | {_f(r['paper_time_ratio'], '.1f')} "
            f"| **{_f(r['time_ratio'], '.1f')}** | {_f(r['time_ratio_all'], '.1f')} "
            f"| {_f(r['paper_steps_ratio'], '.1f')} | **{_f(r['steps_ratio'], '.1f')}** "
            f"| {_f(r['steps_ratio_all'], '.1f')} |"
        )
    return lines


def render_markdown(summary: dict) -> str:
    """``summary.md`` from the ``summary.json`` content."""
    s, m = summary["settings"], summary["machine"]
    limit = f"{s['time_limit_s']:g} s" if s["time_limit_s"] else "method default"
    budgets = f"max steps {s['max_steps'] or 'method default'}, time limit {limit}"
    methods = "; ".join(f"{k}: {v}" for k, v in summary["methods"].items())
    seeds = f"seeds {s['seed']}..{s['seed'] + s['trials'] - 1}"
    lines = [
        "# parkplan benchmark", "",
        f"Command: `{summary['command']}`", "",
        f"{summary['n_records']} trials ({s['trials']} per cell, {seeds}), stop rule {s['stop']}, "
        f"{budgets}, {s['workers']} worker(s); wall time {summary['wall_time_s']:.1f} s.",
        f"Machine: {m['platform']}, {m['cpu']}, {m['cores']} cores, Python {m['python']}.", "",
        f"Methods: {methods}.", "",
        "A trial succeeds when the planner reports success and the independent verifier accepts the path. "
        "Steps and times are over the successful trials; cells show **ours**, or paper / **ours** where the "
        "paper (Feng et al., Table 1, C++) has the row. Time is the planner's total time per trial "
        "(collision model and target tree included); the last column leaves out that one-off set-up.", "",
        *_tpcap_section(summary),
        *_generated_section(summary),
        "## Table 1: steps and time", "", *_table1(summary["cells"]), "",
        "## Failures", "", *_failures(summary["cells"]), "",
        "## Ratios to the model-based planner", "",
        "\"all trials\" counts failed trials with what they spent before their budget ran out "
        "(a lower bound when there are failures).", "", *_ratio_table(summary["ratios"]), "",
        "## Path quality (successful trials)", "", *_quality_table(summary["cells"]), "",
        "Cusps in slot: direction changes while the body overlaps the goal stall. RRT steer change: mean "
        "|change of the front wheel angle| between consecutive steps of the RRT part, before and after "
        "smoothing.", "",
        "## Trajectories (successful trials)", "", *_trajectory_table(summary["cells"]), "",
        "The trajectory stage times every method's path within the car's limits; a trial counts as a "
        "success only when the verifier also accepts its trajectory. Lower bound: each gear run of the "
        "path driven rest to rest at the speed and acceleration limits and nothing else.", "",
    ]  # fmt: skip
    return "\n".join(lines)


# -------------------------------------------------------------------------------------- run


@dataclass
class BenchReport:
    """What :func:`run_bench` returns: the sorted records, the summary and the files written."""

    records: list[dict]
    summary: dict
    files: dict[str, FilePath] = field(default_factory=dict)


def _tasks(scenarios: Mapping[str, Scenario], methods: Sequence[str], s: BenchSettings) -> list[tuple]:
    return [(label, sc, name, METHODS[name], s.seed + i, s)
            for label, sc in scenarios.items() for name in methods for i in range(s.trials)]


def _execute(tasks: list[tuple], engine: EngineSettings, sink: Callable[[dict], None]) -> tuple[str, int]:
    """Run every task on the engine, handing each record to ``sink``; a chunk the engine lost (its
    worker died every time) still yields a record per task. Returns the engine's description and
    its workers."""
    with open_engine(engine, len(tasks)) as eng:
        size = chunk_size(len(tasks), eng.workers, engine.chunk_size)
        for _, chunk, out in eng.map(_bench_item, chunked(tasks, size)):
            if isinstance(out, BaseException):
                for label, _, name, _, seed, _ in chunk:
                    rec = _blank(label, name, seed)
                    rec.update({"status": "error", "error": f"{type(out).__name__}: {out}"})
                    sink(rec)
            else:
                for rec in out.results:
                    sink(rec)
        return eng.description, eng.workers


def run_bench(
    scenarios: Mapping[str, Scenario],
    methods: Sequence[str],
    settings: BenchSettings | None = None,
    out_dir: str | FilePath | None = None,
    progress: bool = False,
    command: str | None = None,
    engine: EngineSettings | None = None,
) -> BenchReport:
    """Run the benchmark and (with ``out_dir``) write ``runs.jsonl``, ``summary.json``, ``summary.md``.

    Parameters
    ----------
    scenarios : mapping of str to Scenario
        Scenarios by label (see :func:`resolve_scenarios`); labels that are the paper's scenario
        names get the paper's Table 1 values beside ours.
    methods : sequence of str
        Names in :data:`METHODS`.
    settings : BenchSettings, optional
        Trials, seeds, stopping rule, budgets, workers.
    out_dir : str or Path, optional
        Folder for the outputs (created).
    progress : bool
        Show a progress bar on stderr.
    command : str, optional
        The command line, for the report.
    engine : EngineSettings, optional
        Where the trials run (:mod:`parkplan.evaluation.engines`); by default local processes,
        ``settings.workers`` of them.

    Returns
    -------
    BenchReport
        Records sorted by scenario, method (in the order given) and seed.

    Raises
    ------
    ValueError
        If a method is unknown or no scenario is given.
    """
    from tqdm import tqdm

    s = settings or BenchSettings()
    methods = list(dict.fromkeys(methods))  # a name given twice runs once
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise ValueError(f"methods: unknown {', '.join(map(repr, unknown)) or 'none given'} "
                         f"(choose {', '.join(METHODS)})")
    if not scenarios:
        raise ValueError("scenarios: none given")
    tasks = _tasks(scenarios, methods, s)
    engine = engine or EngineSettings(workers=s.workers)
    out = FilePath(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    records: list[dict] = []
    failed = 0
    t0 = time.perf_counter()
    bar = tqdm(total=len(tasks), desc="bench", unit="trial", file=sys.stderr, disable=not progress)
    with bar, (open(out / "runs.jsonl", "w") if out is not None else _NullFile()) as log:

        def sink(rec: dict) -> None:
            nonlocal failed
            failed += not rec["success"]
            records.append(rec)
            log.write(dumps(rec) + "\n")
            log.flush()
            bar.update()
            bar.set_postfix(failed=failed, refresh=False)

        where, workers = _execute(tasks, engine, sink)
    wall = time.perf_counter() - t0
    order = {(lab, m): k for k, (lab, m) in enumerate((lab, m) for lab in scenarios for m in methods)}
    records.sort(key=lambda r: (order[(r["scenario"], r["method"])], r["seed"]))
    summary = build_summary(records, scenarios, methods, s, workers, wall, command, tpcap_classes(scenarios))
    summary["engine"] = where
    report = BenchReport(records, summary)
    if out is not None:
        report.files = write_outputs(out, records, summary)
    return report


class _NullFile:
    """A writable that discards, so the run loop is the same with and without an output folder."""

    def __enter__(self) -> _NullFile:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        return None


def build_summary(records: Sequence[dict], scenarios: Iterable[str], methods: Sequence[str],
                  settings: BenchSettings, workers: int, wall_time_s: float, command: str | None,
                  tpcap: Mapping[str, str] | None = None) -> dict:
    """The ``summary.json`` content: settings, machine, every cell, the ratios, and with ``tpcap``
    (case label -> slot class) one row per TPCAP case and method (:func:`tpcap_rows`)."""
    cells = [summarise_cell(lab, m, [r for r in records if r["scenario"] == lab and r["method"] == m])
             for lab in scenarios for m in methods]
    conf = asdict(settings)
    conf["workers"] = workers
    return jsonable({
        "command": command or "run_bench(...)",
        "settings": conf,
        "methods": {m: METHODS[m].description for m in methods},
        "machine": machine_info(),
        "wall_time_s": wall_time_s,
        "n_records": len(records),
        "cells": cells,
        "ratios": ratios(cells),
        **({"tpcap": tpcap_rows(records, tpcap, methods)} if tpcap else {}),
        **({"generated": generated_rows(records, methods)}
           if any(r["scenario"].startswith("random-") for r in records) else {}),
    })  # fmt: skip


def write_outputs(out: FilePath, records: Sequence[dict], summary: dict) -> dict[str, FilePath]:
    """Rewrite ``runs.jsonl`` sorted and write the two summaries; returns the paths by name."""
    names = {"runs": "runs.jsonl", "summary_json": "summary.json", "summary_md": "summary.md"}
    files = {k: out / v for k, v in names.items()}
    tmp = out / "runs.jsonl.tmp"
    tmp.write_text("".join(dumps(r) + "\n" for r in records))
    os.replace(tmp, files["runs"])
    files["summary_json"].write_text(dumps(summary, indent=1) + "\n")
    files["summary_md"].write_text(render_markdown(summary))
    return files
