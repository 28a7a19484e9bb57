"""Plan files: one JSON document that holds a plan and everything needed to show it again.

``parkplan plan --out PLAN.json``, ``parkplan serve``'s ``POST /plan`` and the viewers share this
form. It is the plan (:meth:`parkplan.world.result.PlanResult.to_dict`: ``status``, ``poses``,
``directions``, ``steering``, ``source``, ``trajectory``, ``stats`` with the verifier's verdict)
plus

* ``scenario``: the problem in the scenario-file form (:meth:`Scenario.to_dict`), so that a plan
  file is self-contained: ``parkplan animate`` and ``parkplan view`` need nothing else;
* ``trees`` (optional): ``{"target": [line, ...], "search": {"nodes": [...], "parents": [...]}}``,
  the target tree's lines as pose lists and the RRT tree (or Hybrid A*'s generated nodes), poses
  rounded to 1 mm and 1 mrad, so that the viewers can show them.

:func:`read_plan` validates what it reads and raises :class:`PlanFileError` naming the field.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from parkplan.world.jsonio import dumps
from parkplan.world.result import SOURCE_RRT, SOURCE_SHORTCUT, SOURCE_TREE, Path, PlanResult, SearchTree
from parkplan.world.scenario import Scenario, ScenarioError, scenario_from_dict
from parkplan.world.trajectory import COLUMNS, Trajectory

_SOURCES = {"rrt": SOURCE_RRT, "tree": SOURCE_TREE, "shortcut": SOURCE_SHORTCUT}


class PlanFileError(ScenarioError):
    """A plan file that cannot be read: the message names the field and the problem."""


@dataclass(frozen=True)
class PlanFile:
    """A plan read back from its file.

    Attributes
    ----------
    scenario : Scenario
        The problem planned.
    status : str
        The planner's status (``"success"``, ``"time_budget_exhausted"``, ...).
    path : Path or None
        The path, or none when the plan failed.
    trajectory : Trajectory or None
        The timed trajectory, where the trajectory stage ran.
    stats : dict
        The plan's figures and the verifier's verdict (``verified``, ``min_clearance_m``, ...).
    target_lines : list of (K, 3) arrays
        The target tree's lines (empty when the file has none).
    search_tree : SearchTree or None
        The RRT tree (or Hybrid A*'s nodes), when the file has one.
    """

    scenario: Scenario
    status: str
    path: Path | None
    trajectory: Trajectory | None
    stats: dict = field(default_factory=dict)
    target_lines: list[np.ndarray] = field(default_factory=list)
    search_tree: SearchTree | None = None


def _rounded(poses: np.ndarray) -> list:
    return np.round(np.asarray(poses, dtype=float), 3).tolist()


def trees_of(result: PlanResult) -> dict:
    """The ``trees`` object of a plan file: target-tree lines and the search tree, as far as the
    result has them."""
    out: dict[str, Any] = {}
    tree = result.target_tree
    if tree is not None and getattr(tree, "lines", None):
        out["target"] = [_rounded(line.poses) for line in tree.lines]
    search = result.search_tree
    if search is not None and len(search.nodes):
        out["search"] = {"nodes": _rounded(search.nodes), "parents": np.asarray(search.parents).tolist()}
    return out


#: Stats that are wall-clock readings: they differ between identical runs (all end in ``_time_s``).
TIMING_SUFFIX = "_time_s"


def plan_document(
    scenario: Scenario, result: PlanResult, verdict: dict | None = None, trees: bool = True,
    timing: bool = True,
) -> dict:  # fmt: skip
    """The plan-file form of ``result`` for ``scenario`` (module docstring), with ``verdict`` among
    its stats and, when ``trees``, the trees. Without ``timing`` the stats leave out the wall-clock
    figures (every ``*_time_s``), so that the same inputs and seed give the same document, byte
    for byte, in any process."""
    out = result.to_dict()
    out["stats"].update(verdict or {})
    if not timing:
        out["stats"] = {k: v for k, v in out["stats"].items() if not k.endswith(TIMING_SUFFIX)}
    out["scenario"] = scenario.to_dict()
    if trees:
        out["trees"] = trees_of(result)
    return out


def write_plan(target: str | FilePath, document: dict) -> None:
    """Write a plan document as strict JSON (non-finite numbers as ``null``)."""
    FilePath(target).write_text(dumps(document, indent=1) + "\n")


def _array(data: dict, key: str, shape_tail: tuple[int, ...] = ()) -> np.ndarray:
    try:
        arr = np.asarray(data[key], dtype=float)
    except (TypeError, ValueError, OverflowError):  # an int beyond any float, too
        raise PlanFileError(f"{key}: must be a list of numbers") from None
    if arr.size == 0:
        return arr.reshape((0, *shape_tail))
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail or not np.all(np.isfinite(arr)):
        form = "[x, y, yaw] triples" if shape_tail == (3,) else "finite numbers"
        raise PlanFileError(f"{key}: must be a list of {form}")
    return arr


def _path(data: dict) -> Path | None:
    for key in ("poses", "directions", "steering", "source"):
        if key not in data:
            raise PlanFileError(f"{key}: missing (is this a plan file? it is written by parkplan plan --out)")
    poses = _array(data, "poses", (3,))
    if len(poses) == 0:
        return None
    directions, steering = _array(data, "directions"), _array(data, "steering")
    source = data["source"]
    n = len(poses) - 1
    if len(directions) != n or len(steering) != n or not isinstance(source, list) or len(source) != n:
        raise PlanFileError(f"directions, steering, source: must have one entry per step ({n})")
    unknown = sorted({repr(s) for s in source if not isinstance(s, str) or s not in _SOURCES})
    if unknown:
        raise PlanFileError(f"source: unknown step source {unknown[0]} (one of {', '.join(_SOURCES)})")
    return Path(poses, directions.astype(np.int8), steering, np.array([_SOURCES[s] for s in source], np.int8))


def _trajectory(data: Any) -> Trajectory | None:
    if data is None:
        return None
    if not isinstance(data, dict):
        raise PlanFileError("trajectory: must be an object or null")
    arrays = []
    for name in COLUMNS:
        if name not in data:
            raise PlanFileError(f"trajectory.{name}: missing")
        arrays.append(_array(data, name))
    if len({len(a) for a in arrays}) != 1:
        raise PlanFileError("trajectory: its arrays must all have one length")
    limits = data.get("limits", {})
    return Trajectory(*arrays, limits=dict(limits) if isinstance(limits, dict) else {})


def _trees(data: Any) -> tuple[list[np.ndarray], SearchTree | None]:
    if data is None:
        return [], None
    if not isinstance(data, dict):
        raise PlanFileError("trees: must be an object")
    lines = []
    target = data.get("target", [])
    if not isinstance(target, list):
        raise PlanFileError("trees.target: must be a list of lines")
    for i, line in enumerate(target):
        lines.append(_array({f"trees.target[{i}]": line}, f"trees.target[{i}]", (3,)))
    search = None
    if "search" in data:
        s = data["search"]
        if not isinstance(s, dict) or "nodes" not in s or "parents" not in s:
            raise PlanFileError("trees.search: must hold nodes and parents")
        nodes = _array({"trees.search.nodes": s["nodes"]}, "trees.search.nodes", (3,))
        parents = _array({"trees.search.parents": s["parents"]}, "trees.search.parents").astype(int)
        if len(parents) != len(nodes) or (
            len(parents) and (parents.max() >= len(nodes) or parents.min() < -1)
        ):
            raise PlanFileError("trees.search.parents: one parent index (or -1) per node")
        search = SearchTree(nodes, parents)
    return lines, search


def plan_from_dict(data: Any) -> PlanFile:
    """Build a :class:`PlanFile` from the JSON form (module docstring), validating it."""
    if not isinstance(data, dict):
        raise PlanFileError("plan: the file must hold a JSON object")
    if "scenario" not in data:
        raise PlanFileError(
            "scenario: missing (plan files written by parkplan plan --out hold the problem; plan it again)"
        )
    try:
        scenario = scenario_from_dict(data["scenario"], name="plan")
    except ScenarioError as err:
        raise PlanFileError(f"scenario.{err}") from None
    stats = data.get("stats", {})
    if not isinstance(stats, dict):
        raise PlanFileError("stats: must be an object")
    lines, search = _trees(data.get("trees"))
    status = str(data.get("status", "unknown"))
    return PlanFile(scenario, status, _path(data), _trajectory(data.get("trajectory")), stats, lines, search)


def read_plan(source: str | FilePath) -> PlanFile:
    """Read and validate a plan file."""
    p = FilePath(source)
    if not p.is_file():
        raise PlanFileError(f"{source}: no such plan file")
    try:
        data = json.loads(p.read_text(encoding="utf-8-sig"))  # a byte-order mark is allowed, as in CSVs
    except OSError as err:
        raise PlanFileError(f"{source}: cannot be read ({err.strerror or err})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise PlanFileError(f"{source}: not JSON ({err})") from None
    except RecursionError:
        raise PlanFileError(f"{source}: nested too deeply to be a plan file") from None
    return plan_from_dict(data)
