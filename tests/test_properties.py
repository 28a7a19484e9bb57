"""Property tests (issue 23): generated scenario files, TPCAP CSVs and requests, valid and not.

Each input comes from a valid lot (the built-in three and generated ones) with at most a few
mutations: a field dropped, a type changed, a number made huge, tiny, negative or non-finite,
polygons with repeated, collinear, nearly coincident or self-touching vertices, rings of 2 to
100,000 vertices, thousands of obstacles, unknown or deeply nested fields, the lot moved far out.
Whatever comes in, the outcome is one of:

* a plan, and every success passes the verifier (path and trajectory);
* a refusal in one line ``field: problem`` (the CLI: ``error: field: problem``, exit status 2; the
  Python API: :class:`~parkplan.world.scenario.ScenarioError`; the serve API: HTTP 400);

never a traceback, another exception, a hang (every plan has a time limit and a wall-time bound
far above it) or a success the verifier rejects.

Profiles (``tests/conftest.py``): ``ci`` by default (a few hundred examples over these tests);
``PARKPLAN_HYPOTHESIS=long`` for ``benchmarks/fuzz.py``.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import time
from pathlib import Path

import numpy as np
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from parkplan.cli import main
from parkplan.world.generate import lots as generated_lots
from parkplan.world.lots import echelon_lot, parallel_lot, perpendicular_lot
from parkplan.world.scenario import Scenario, ScenarioError, scenario_from_dict
from parkplan.world.tpcap import TpcapError, tpcap_scenario

LONG = os.environ.get("PARKPLAN_HYPOTHESIS") == "long"


def _examples(ci: int, long: int) -> settings:
    """Examples of one test in the profile in force (parsing is cheap, planning is not)."""
    return settings(max_examples=long if LONG else ci)


_LOTS: list[Scenario] = [perpendicular_lot(), parallel_lot(), echelon_lot()]
_LOTS += [sc for kind in ("perpendicular", "parallel", "echelon") for sc in generated_lots(kind, 3, seed=23)]
BASES = [sc.to_dict() for sc in _LOTS]

#: One line ``field: problem``: a field (no spaces before its colon), then the problem.
ONE_LINE = re.compile(r"^[^\s:][^\n]*?: \S[^\n]*$")

_ODD_NUMBERS = [1e308, -1e308, 1e200, -1e200, 1e15, 1.2e11, 1e11, 1e10, 1e-300, 5e-324, 0.0, -0.0, -1.0,
                math.nan, math.inf, -math.inf, 10**400, -(10**30), 2**63]  # fmt: skip
_ODD_VALUES = [None, True, False, "", "1.0", "perpendicular", [], [1.0], {}, {"x": 1.0}, [[0, 0]] * 2]


def _paths(doc, prefix=()):
    """Every (path, value) inside ``doc`` (dict keys and list indices)."""
    out = [(prefix, doc)]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:8]):  # the first vertices and obstacles are enough
            out += _paths(v, (*prefix, i))
    return out


def _set(doc, path, value):
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value


def _drop(doc, path):
    target = doc
    for key in path[:-1]:
        target = target[key]
    del target[path[-1]]


def _ring(draw, n: int) -> list:
    cx, cy = draw(st.floats(-20, 20)), draw(st.floats(-20, 20))
    r = draw(st.floats(0.01, 5.0))
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack((cx + r * np.cos(t), cy + r * np.sin(t))).tolist()


@st.composite
def polygons(draw) -> list:
    """Polygons good and bad: boxes, rings of 2 to 100,000 vertices, repeated, collinear, nearly
    coincident, self-touching and crossing vertices."""
    kind = draw(st.sampled_from(["box", "ring", "big ring", "repeated", "collinear", "near", "touching",
                                 "bow-tie", "two", "one", "empty", "odd pair"]))  # fmt: skip
    x, y = draw(st.floats(-15, 15)), draw(st.floats(-15, 15))
    box = [[x, y], [x + 1, y], [x + 1, y + 1], [x, y + 1]]
    if kind == "box":
        return box
    if kind == "ring":
        return _ring(draw, draw(st.integers(3, 300)))
    if kind == "big ring":
        return _ring(draw, draw(st.sampled_from([1000, 20_000, 100_000] if LONG else [1000, 5000])))
    if kind == "repeated":
        k = draw(st.integers(0, 3))
        return box[: k + 1] + [box[k]] * draw(st.integers(1, 4)) + box[k + 1 :] + [box[0]]
    if kind == "collinear":
        return [[x, y], [x + 0.5, y], [x + 1, y], [x + 1, y + 1], [x + 0.5, y + 1 - 1e-15], [x, y + 1]]
    if kind == "near":
        eps = draw(st.sampled_from([1e-15, 1e-12, 1e-9, 1e-6]))
        return [[x, y], [x + eps, y], [x + 1, y], [x + 1, y + 1], [x, y + 1], [x, y + eps]]
    if kind == "touching":  # a vertex on another edge
        return [[x, y], [x + 2, y], [x + 2, y + 2], [x + 1, y], [x, y + 2]]
    if kind == "bow-tie":
        return [[x, y], [x + 1, y + 1], [x + 1, y], [x, y + 1]]
    if kind == "two":
        return box[:2]
    if kind == "one":
        return box[:1]
    if kind == "empty":
        return []
    return [[x, y], [x, "1"], [x + 1]]


def _many_boxes(draw, n: int, doc: dict) -> list:
    goal = doc.get("goal")
    near = isinstance(goal, dict) and all(isinstance(goal.get(k), float) for k in "xy")
    gx, gy = (goal["x"], goal["y"]) if near else (0.0, 0.0)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    centres = rng.uniform(-40, 40, size=(n, 2)) + [gx, gy]
    square = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.3], [0.0, 0.3]]
    return [{"polygon": [[cx + u, cy + v] for u, v in square]} for cx, cy in centres]


@st.composite
def scenario_texts(draw, planning: bool = False) -> tuple[str, str]:
    """(JSON text, what was done) of a scenario file: valid, or a valid one mutated."""
    doc = copy.deepcopy(draw(st.sampled_from(BASES)))
    done = []
    for _ in range(draw(st.integers(0, 3))):
        how = draw(st.sampled_from(["drop", "retype", "number", "number", "polygon", "polygon", "obstacles",
                                    "field", "move", "vehicle"]))  # fmt: skip
        paths = [p for p, _ in _paths(doc) if p]
        if how == "drop" and paths:
            path = draw(st.sampled_from(paths))
            _drop(doc, path)
        elif how == "retype" and paths:
            path = draw(st.sampled_from(paths))
            _set(doc, path, copy.deepcopy(draw(st.sampled_from(_ODD_VALUES))))
        elif how == "number":
            numeric = [p for p, v in _paths(doc) if isinstance(v, float) and p]
            if not numeric:
                continue
            path = draw(st.sampled_from(numeric))
            _set(doc, path, draw(st.sampled_from(_ODD_NUMBERS)))
        elif how == "polygon" and isinstance(doc.get("obstacles"), list):
            i = draw(st.integers(0, len(doc["obstacles"])))
            doc["obstacles"][i:i + 1] = [{"polygon": draw(polygons())}]
        elif how == "obstacles" and isinstance(doc.get("obstacles"), list):
            n = draw(st.sampled_from([0, 50, 500, 3000] if planning and not LONG else [0, 50, 1000, 10_001]))
            doc["obstacles"] += _many_boxes(draw, n, doc)
        elif how == "field":
            key = draw(st.sampled_from(["extra", "bound", "obstacle", "Start", "note", "vehicle_id"]))
            depth = draw(st.sampled_from([1, 10, 500]))
            doc[key] = "@DEEP@" if depth > 1 else draw(st.sampled_from(_ODD_VALUES))
            done.append(f"{how} {key} depth {depth}")
            text = json.dumps(doc)
            return text.replace('"@DEEP@"', "[" * depth + "]" * depth), "; ".join(done)
        elif how == "move":
            dx = draw(st.sampled_from([1e3, 1e6, 1e9, 1e10, 1e12, 1e15, -1e16]))
            doc = _moved(doc, dx)
        elif how == "vehicle":
            names = ["wheelbase", "length", "width", "max_steer_deg", "step", "max_speed"]
            field = draw(st.sampled_from(names))
            values = _ODD_NUMBERS[:12] + [0.01, 0.05, 0.5, 2.0]  # toy cars are valid from 0.01 m
            if not isinstance(doc.get("vehicle"), dict):  # dropped or retyped before
                doc["vehicle"] = {}
            doc["vehicle"][field] = draw(st.sampled_from(values))
        done.append(how)
    return json.dumps(doc), "; ".join(done) or "valid"


def _moved(doc: dict, dx: float) -> dict:
    """``doc`` moved by ``dx`` along x where its fields are where they should be."""
    doc = copy.deepcopy(doc)
    doc.pop("slot_polygon", None)
    for key in ("start", "goal"):
        if isinstance(doc.get(key), dict) and isinstance(doc[key].get("x"), float):
            doc[key]["x"] += dx
    for ob in doc.get("obstacles", []) if isinstance(doc.get("obstacles"), list) else []:
        if isinstance(ob, dict) and isinstance(ob.get("polygon"), list):
            ob["polygon"] = [[p[0] + dx, *p[1:]] if isinstance(p, list) and p and isinstance(p[0], float)
                             else p for p in ob["polygon"]]  # fmt: skip
    b = doc.get("bounds")
    if isinstance(b, dict):
        for k in ("xmin", "xmax"):
            if isinstance(b.get(k), float):
                b[k] += dx
    return doc


def _refusal(message: str) -> None:
    assert "\n" not in message.strip() and ONE_LINE.match(message.strip()), repr(message)
    assert "Traceback" not in message


# --- the Python API -----------------------------------------------------------------------------------


@given(scenario_texts())
@_examples(150, 8000)
def test_api_scenario_is_valid_or_refused_naming_the_field(case) -> None:
    text, _ = case
    try:
        data = json.loads(text)
    except RecursionError:
        return  # json's own limit; the file readers turn it into one line (test_hostile)
    try:
        sc = scenario_from_dict(data)
    except ScenarioError as err:
        _refusal(str(err))
        return
    assert isinstance(sc, Scenario) and np.isfinite(sc.start).all() and np.isfinite(sc.goal).all()


# --- the CLI -------------------------------------------------------------------------------------------


def _check_cli(result, started: float) -> None:
    wall = time.perf_counter() - started
    assert wall < 60.0, f"took {wall:.1f} s"
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code in (0, 1, 2), result.output
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
        _refusal(lines[0].removeprefix("error: "))
        return
    out = result.stdout
    if "status     success" in out:  # every success is verified, path and trajectory
        assert "FAILED" not in out and result.exit_code == 0, out
        assert "verifier   passed" in out
    else:
        assert result.exit_code == 1, out


@given(scenario_texts(planning=True), st.integers(0, 3))
@_examples(25, 2000)
def test_cli_plan_plans_verified_or_refuses_in_one_line(tmp_path_factory, case, seed) -> None:
    text, _ = case
    path = tmp_path_factory.mktemp("fuzz") / "lot.json"
    path.write_text(text)
    t0 = time.perf_counter()
    result = CliRunner().invoke(main, ["plan", str(path), "--seed", str(seed), "--time-limit", "0.5",
                                       "--stop", "early"])  # fmt: skip
    _check_cli(result, t0)


# --- TPCAP CSVs ----------------------------------------------------------------------------------------


def _csv_items(sc: Scenario) -> list[str]:
    items = [*map(repr, sc.start.tolist()), *map(repr, sc.goal.tolist()), str(len(sc.obstacles))]
    items += [str(len(p)) for p in sc.obstacles]
    items += [repr(float(v)) for p in sc.obstacles for v in p.ravel()]
    return items


_TOKENS = ["abc", "1_000", "\u0661\u0662", "\uff11", "nan", "inf", "-inf", "1e400", "-0", "1e308", "0x10",
           " ", "", "3.", ".5", "+2", "1e-400", "-1e11", "1e15", "7", "1,5"]  # fmt: skip


@st.composite
def csv_texts(draw) -> str:
    sc = draw(st.sampled_from(_LOTS))
    items = _csv_items(sc)
    for _ in range(draw(st.integers(0, 3))):
        how = draw(st.sampled_from(["replace", "delete", "insert", "count"]))
        i = draw(st.integers(0, len(items) - 1))
        if how == "replace":
            items[i] = draw(st.sampled_from(_TOKENS))
        elif how == "delete":
            del items[i]
        elif how == "insert":
            items.insert(i, draw(st.sampled_from(_TOKENS)))
        else:  # a count off by a little or a lot
            j = draw(st.integers(6, min(len(items) - 1, 7 + len(sc.obstacles))))
            items[j] = str(draw(st.sampled_from([0, 1, 2, 3, 10**6, -1])))
    sep = draw(st.sampled_from([",", ", ", ",\n", ",\r\n"]))
    bom = "\ufeff" if draw(st.booleans()) else ""
    return bom + sep.join(items) + draw(st.sampled_from(["", "\n", ",\n", "\r\n\r\n"]))


@given(csv_texts())
@_examples(120, 8000)
def test_tpcap_csv_reads_or_is_refused_in_one_line(tmp_path_factory, text) -> None:
    path = tmp_path_factory.mktemp("csv") / "Case7.csv"
    path.write_text(text, encoding="utf-8")
    try:
        sc = tpcap_scenario(path)
    except TpcapError as err:
        assert str(err).startswith("Case7"), str(err)
        _refusal(str(err))
        return
    assert isinstance(sc, Scenario)


@given(csv_texts(), st.sampled_from(["plan", "scenario"]))
@_examples(15, 1000)
def test_cli_reads_tpcap_csvs_or_refuses_in_one_line(tmp_path_factory, text, command) -> None:
    folder = tmp_path_factory.mktemp("csvcli")
    path = folder / "Case7.csv"
    path.write_text(text, encoding="utf-8")
    args = ["plan", str(path), "--time-limit", "0.5", "--stop", "early"] if command == "plan" else [
        "scenario", str(path), "--out", str(folder / "case.json")]  # fmt: skip
    t0 = time.perf_counter()
    result = CliRunner().invoke(main, args)
    if command == "plan":
        _check_cli(result, t0)
    else:
        assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
        assert result.exit_code in (0, 2), result.output
        if result.exit_code == 2:
            _refusal(result.stderr.strip().removeprefix("error: "))
        else:
            assert Path(folder / "case.json").is_file()


# --- the serve API ------------------------------------------------------------------------------------


@given(scenario_texts(planning=True), st.sampled_from(["model", "rrt", "hybrid-astar", "bogus"]))
@_examples(15, 1000)
def test_serve_api_answers_a_verified_plan_or_400(case, method) -> None:
    from parkplan.web.api import handle

    text, _ = case
    body = ('{"scenario": ' + text + f', "method": "{method}", "time_limit_s": 0.5}}').encode()
    t0 = time.perf_counter()
    status, answer = handle(body)
    assert time.perf_counter() - t0 < 60.0
    assert status in (200, 400)
    if status == 400:
        _refusal(answer["error"])
        return
    if answer["status"] == "success":
        assert answer["stats"]["verified"] is True, answer["stats"].get("violations")
        assert answer["stats"].get("trajectory_verified", True) is True


# --- plan files (view, animate) ---------------------------------------------------------------------


_PLAN = None


def _plan_doc() -> dict:
    global _PLAN
    if _PLAN is None:
        from parkplan.planning.planner import PlannerSettings, plan
        from parkplan.world.planfile import plan_document

        sc = perpendicular_lot()
        _PLAN = json.loads(json.dumps(plan_document(sc, plan(sc, PlannerSettings(stop="early"), seed=1), {})))
    return _PLAN


@given(st.data())
@_examples(60, 2000)
def test_plan_files_read_or_are_refused_in_one_line(data) -> None:
    from parkplan.world.planfile import PlanFileError, plan_from_dict

    doc = copy.deepcopy(_plan_doc())
    for _ in range(data.draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(doc) if p]
        path = data.draw(st.sampled_from(paths))
        if data.draw(st.booleans()):
            _drop(doc, path)
        else:
            _set(doc, path, copy.deepcopy(data.draw(st.sampled_from(_ODD_VALUES + _ODD_NUMBERS))))
    try:
        plan_from_dict(doc)
    except PlanFileError as err:
        _refusal(str(err))
