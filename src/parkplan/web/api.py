"""The planner's JSON API, apart from any server: parse a request, plan it, answer a plan file.

``POST /plan`` takes a JSON object::

    {"scenario": {...scenario file...}, "method": "model" | "rrt" | "hybrid-astar",
     "stop": "paper" | "early", "seed": 0, "time_limit_s": 2.0, "trees": true}

Only ``scenario`` is required. The answer is the plan file (:mod:`parkplan.world.planfile`) with
the verifier's verdict among its stats, exactly what ``parkplan plan --out`` writes. Bad input is
:class:`RequestError` with the same ``field: problem`` message the CLI prints; the server answers
it as HTTP 400. The time budget of every plan is capped by the server (``max_time_limit_s``), so
no request keeps a worker long.
"""

from __future__ import annotations

import json
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

from parkplan.checks import flag, in_range, integer, one_of, setting, validate
from parkplan.world.scenario import Scenario, ScenarioError, scenario_from_dict

METHODS = ("model", "rrt", "hybrid-astar")
STOPS = ("paper", "early")
_FIELDS = ("scenario", "method", "stop", "seed", "time_limit_s", "trees")


class RequestError(ValueError):
    """A request that cannot be planned: the message names the field and the problem."""


@dataclass(frozen=True)
class PlanOptions:
    """How one request is planned (the request's fields but its scenario)."""

    method: str = setting("model", one_of(*METHODS))
    stop: str = setting("paper", one_of(*STOPS))
    seed: int = setting(0, integer(0, 2**32 - 1))
    time_limit_s: float = setting(2.0, in_range(0.0, 60.0, open_low=True))
    trees: bool = setting(True, flag)

    def __post_init__(self) -> None:
        validate(self)


def parse_request(body: bytes | str, max_time_limit_s: float = 10.0) -> tuple[Scenario, PlanOptions]:
    """The scenario and options of a ``POST /plan`` body; :class:`RequestError` when bad."""
    try:
        data = json.loads(body)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise RequestError(f"body: not JSON ({err})") from None
    except RecursionError:
        raise RequestError("body: nested too deeply") from None
    if not isinstance(data, dict):
        raise RequestError("body: must be a JSON object with a scenario")
    unknown = sorted(set(data) - set(_FIELDS), key=str)
    if unknown:
        raise RequestError(f"{unknown[0]}: unknown field (fields: {', '.join(_FIELDS)})")
    if "scenario" not in data:
        raise RequestError("scenario: missing")
    if not isinstance(data["scenario"], dict):
        raise RequestError("scenario: must be an object (a scenario file's content)")
    try:
        scenario = scenario_from_dict(data["scenario"], name=_name(data["scenario"]))
    except ScenarioError as err:
        text = str(err)
        raise RequestError(text if text.startswith("scenario:") else f"scenario.{text}") from None
    except RecursionError:
        raise RequestError("scenario: nested too deeply") from None
    options = {k: data[k] for k in _FIELDS[1:] if k in data}
    try:
        opts = PlanOptions(**options)
    except ValueError as err:
        raise RequestError(str(err)) from None
    if opts.time_limit_s > max_time_limit_s:
        raise RequestError(
            f"time_limit_s: at most {max_time_limit_s:g} on this server, got {opts.time_limit_s:g}"
        )
    return scenario, opts


def _name(data: Any) -> str:
    return str(data.get("name", "request")) if isinstance(data, dict) else "request"


def plan_request(scenario: Scenario, opts: PlanOptions) -> dict:
    """Plan, verify and answer the plan document (module docstring).

    The path's and the trajectory's verifications run side by side (a thread for the path's):
    both spend most of their time in shapely, which releases the GIL, so on a free core the
    answer comes sooner."""
    from concurrent.futures import ThreadPoolExecutor

    from parkplan.verify import verify_result, verify_trajectory
    from parkplan.world.planfile import plan_document

    result, tol, verdict = _run(scenario, opts)
    verdict["seed"] = opts.seed
    with ThreadPoolExecutor(1) as side:
        path_check = side.submit(verify_result, scenario, result, **tol) if result.path is not None else None
        if result.trajectory is not None:
            verdict["trajectory_verified"] = verify_trajectory(scenario, result.trajectory, **tol).ok
        if path_check is not None:
            check = path_check.result()
            verdict.update(verified=check.ok, min_clearance_m=check.min_clearance,
                           violations=list(check.violations)[:5])  # fmt: skip
    return plan_document(scenario, result, verdict, trees=opts.trees)


def _run(scenario: Scenario, opts: PlanOptions):
    from parkplan.planning.planner import PlannerSettings

    try:
        if opts.method == "hybrid-astar":
            from parkplan.baselines.hybrid_astar import HybridAStarSettings, plan_hybrid_astar

            hs, ps = HybridAStarSettings(time_limit_s=opts.time_limit_s), PlannerSettings()
            return plan_hybrid_astar(scenario, hs), {"goal_tolerance_xy": ps.goal_tolerance_xy,
                                                      "goal_tolerance_yaw": ps.goal_tolerance_yaw,
                                                      "margin": hs.safety_margin}, {}  # fmt: skip
        ps = PlannerSettings(method=opts.method, stop=opts.stop, time_limit_s=opts.time_limit_s)
        tol = {"goal_tolerance_xy": ps.goal_tolerance_xy, "goal_tolerance_yaw": ps.goal_tolerance_yaw,
               "margin": ps.safety_margin}  # fmt: skip
        result, again = _planned(scenario, ps, opts.seed)
        return result, tol, {"prepared_again": again}
    except (ScenarioError, ValueError) as err:  # the planner's own input checks (a start off the lot, ...)
        raise RequestError(str(err)) from None


#: Planners prepared in this process, by lot and settings (the start left out), the latest last:
#: a drag of the start in the page plans again in the same lot, and the collision model, target
#: tree and driver's exit it needs are those of the last request (``ParkingPlanner.move_start``).
_PREPARED: OrderedDict = OrderedDict()
#: How many prepared planners a process keeps.
KEEP_PREPARED = 8


def _planned(scenario: Scenario, ps, seed: int):
    """The plan of ``scenario`` as :func:`parkplan.plan` gives it (``total_time_s`` counts the
    preparation), by a prepared planner of the same lot where this process has one (then
    ``prepare_time_s`` is the time to move its start); and whether it was prepared again."""
    from parkplan.planning.planner import ParkingPlanner

    started = time.perf_counter()
    key = (ps, json.dumps({k: v for k, v in scenario.to_dict().items() if k != "start"}, sort_keys=True))
    planner = _PREPARED.pop(key, None)
    again = planner is None
    if again:
        planner = ParkingPlanner(scenario, ps)
    else:
        planner.move_start(scenario.start)
    _PREPARED[key] = planner
    while len(_PREPARED) > KEEP_PREPARED:
        _PREPARED.popitem(last=False)
    result = planner.plan(seed)
    st = result.stats
    st.total_time_s = time.perf_counter() - started - st.trajectory_time_s  # as plan() counts it
    return result, again


def handle(body: bytes, max_time_limit_s: float = 10.0) -> tuple[int, dict]:
    """One request, start to end: (HTTP status, JSON answer)."""
    try:
        scenario, opts = parse_request(body, max_time_limit_s)
        return 200, plan_request(scenario, opts)
    except RequestError as err:
        return 400, {"error": str(err)}


def handle_text(body: bytes, max_time_limit_s: float = 10.0) -> tuple[int, str]:
    """:func:`handle` with the answer as strict JSON text: what a worker process sends back (a
    string crosses processes far faster than a plan's nested lists, and the server's event loop
    does not spend its time writing JSON)."""
    from parkplan.world.jsonio import dumps

    status, answer = handle(body, max_time_limit_s)
    return status, dumps(answer)
