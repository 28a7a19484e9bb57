"""Scenarios: the world (obstacles, bounds), the car, and the query (start and goal poses).

The file form is JSON, in metres and radians, poses at the rear-axle midpoint::

    {"slot": "perpendicular" | "parallel" | "echelon" | "open",
     "vehicle": {"wheelbase", "length", "width", "rear_overhang", "max_steer_deg"},
     "start": {"x", "y", "yaw"}, "goal": {"x", "y", "yaw"},
     "obstacles": [{"polygon": [[x, y], ...]}, ...],
     "bounds": {"xmin", "xmax", "ymin", "ymax"}}

``vehicle``, ``bounds`` and ``slot`` are optional. Extra keys are kept in ``Scenario.meta`` and
written back (``bounds_box``, the corners of a rotated bounds box, is one: see
:mod:`parkplan.world.frames`).
Every problem found while reading is raised as :class:`ScenarioError` naming the field.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from parkplan.geometry.poses import wrap
from parkplan.geometry.vehicle import Vehicle
from parkplan.world.jsonio import dumps

SLOT_KINDS = ("perpendicular", "parallel", "echelon", "open")

#: Scale limits (README, "Scale limits"; measured by ``benchmarks/scale.py``). A scenario beyond
#: them is refused with a :class:`ScenarioError` naming the field, instead of running out of
#: memory or time, or losing the precision the verifier needs.
#: Largest |coordinate| [m]: float64 resolves 1.5e-5 m there, so the verifier's rounding allowance
#: stays under 0.5 mm (at 1e15 m it would be 4 m and hide wrong steps).
MAX_COORDINATE = 1e11
#: Farthest any start, vertex or bounds side may lie from the goal, along x or along y [m].
MAX_EXTENT = 10_000.0
#: Most obstacles, and most vertices over all obstacles.
MAX_OBSTACLES = 10_000
MAX_VERTICES = 100_000


class ScenarioError(ValueError):
    """A scenario is malformed; the message names the field and the problem."""


@dataclass(frozen=True)
class Scenario:
    """A parking problem.

    Parameters
    ----------
    start, goal : (3,) arrays
        Rear-axle poses ``(x, y, yaw)``; the goal is the parked pose.
    obstacles : tuple of (n_i, 2) arrays
        Simple polygons (convex or concave, either winding).
    vehicle : Vehicle
        The car.
    slot : str or None
        "perpendicular", "parallel", "echelon" or "open" (no enclosing slot); selects the target
        tree. None: the planner classifies the goal (:mod:`parkplan.world.classify`).
    bounds : (xmin, xmax, ymin, ymax) or None
        Box the car must stay in and the planner samples from.
    name : str
        Label for summaries and plots.
    either_facing : bool
        The car may end parked facing either way in the slot: the goal, or the goal turned by pi
        about the body centre (same footprint). The paper's parallel tree uses both facings.
    meta : dict
        Extra fields (for example the slot outline used by plots), passed through files.
    """

    start: np.ndarray
    goal: np.ndarray
    obstacles: tuple[np.ndarray, ...]
    vehicle: Vehicle = field(default_factory=Vehicle)
    slot: str | None = None
    bounds: tuple[float, float, float, float] | None = None
    name: str = "scenario"
    either_facing: bool = False
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _pose_array(self.start, "start"))
        object.__setattr__(self, "goal", _pose_array(self.goal, "goal"))
        _check_counts(self.obstacles)
        object.__setattr__(self, "obstacles", _polygons(self.obstacles))
        if self.slot is not None and self.slot not in SLOT_KINDS:
            raise ScenarioError(f"slot: must be one of {', '.join(SLOT_KINDS)}, got {self.slot!r}")
        if self.bounds is not None:
            object.__setattr__(self, "bounds", _bounds(self.bounds))
        _check_extent(self)

    def _rigid_image(self, obstacles: tuple[np.ndarray, ...], **changes: Any) -> Scenario:
        """A copy with ``changes`` (checked as usual) and ``obstacles`` taken as given, unchecked.

        For :mod:`parkplan.world.frames` only: the obstacles are this scenario's checked polygons under a
        rigid map (which keeps them simple, with area and distinct vertices) and wall rectangles;
        checking them again was most of the cost of moving a scenario.
        """
        out = replace(self, obstacles=(), **changes)
        moved = tuple(obstacles)
        if moved and _repeats(np.concatenate(moved), [len(p) for p in moved]).any():
            moved = _polygons(moved)  # rounding merged two vertices (far out): clean and check again
        object.__setattr__(out, "obstacles", moved)
        return out

    def with_start(self, start: Any) -> Scenario:
        """A copy that starts at ``start`` (checked as usual), the world as it is (its obstacles are
        checked already): for a planner that replans from where the car is."""
        return self._rigid_image(self.obstacles, start=start)

    def parked_poses(self) -> np.ndarray:
        """Every pose that counts as parked (k, 3): the goal, and its flip if ``either_facing``."""
        if not self.either_facing:
            return self.goal.reshape(1, 3)
        off = 2.0 * self.vehicle.center_offset
        x, y, yaw = self.goal
        return np.array([self.goal, [x + off * math.cos(yaw), y + off * math.sin(yaw), wrap(yaw + math.pi)]])

    def to_dict(self) -> dict:
        """The JSON-ready form (see module docstring)."""
        out: dict[str, Any] = dict(self.meta)
        out.update(
            {
                "name": self.name,
                "slot": self.slot,
                "vehicle": self.vehicle.to_dict(),
                "start": _pose_dict(self.start),
                "goal": _pose_dict(self.goal),
                "obstacles": [{"polygon": p.tolist()} for p in self.obstacles],
            }
        )
        if self.either_facing:
            out["either_facing"] = True
        if self.bounds is not None:
            out["bounds"] = dict(zip(("xmin", "xmax", "ymin", "ymax"), self.bounds, strict=True))
        return out

    def save(self, path: str | Path) -> None:
        """Write the scenario as strict JSON (a non-finite number in ``meta`` as ``null``)."""
        Path(path).write_text(dumps(self.to_dict(), indent=1) + "\n")


def _check_counts(obstacles: Any) -> None:
    """At most :data:`MAX_OBSTACLES` obstacles of :data:`MAX_VERTICES` vertices in all."""
    try:
        n = len(obstacles)
    except TypeError:
        raise ScenarioError("obstacles: must be a list of polygons") from None
    if n > MAX_OBSTACLES:
        raise ScenarioError(f"obstacles: {n} obstacles, more than parkplan accepts ({MAX_OBSTACLES}; "
                            "README: scale limits)")
    total = 0
    for i, p in enumerate(obstacles):
        total += len(p) if hasattr(p, "__len__") else 0
        if total > MAX_VERTICES:
            raise ScenarioError(f"obstacles[{i}].polygon: brings the vertices to more than parkplan "
                                f"accepts ({MAX_VERTICES} over all obstacles; README: scale limits)")


def _coordinate(value: float, where: str) -> float:
    """A coordinate within :data:`MAX_COORDINATE` of the origin."""
    if abs(value) > MAX_COORDINATE:
        raise ScenarioError(f"{where}: {value:g} m is farther out than parkplan accepts "
                            f"(|coordinate| <= {MAX_COORDINATE:g} m; README: scale limits)")
    return value


def _far_vertex(arr: np.ndarray, where: str) -> None:
    """Refuse the first vertex of ``arr`` beyond :data:`MAX_COORDINATE` (before shapely sees it)."""
    far = np.abs(arr) > MAX_COORDINATE
    if far.any():
        i, j = np.argwhere(far)[0]
        _coordinate(float(arr[i, j]), f"{where}[{i}][{j}]")


def _check_extent(sc: Scenario) -> None:
    """Every start, vertex and bounds side within :data:`MAX_EXTENT` of the goal along x and y."""
    gx, gy = float(sc.goal[0]), float(sc.goal[1])

    def refuse(where: str, dist: float) -> None:
        raise ScenarioError(f"{where}: lies {dist:.4g} m from the goal; parkplan plans within "
                            f"{MAX_EXTENT:g} m of it (README: scale limits)")

    d = max(abs(sc.start[0] - gx), abs(sc.start[1] - gy))
    if d > MAX_EXTENT:
        refuse("start", d)
    if sc.bounds is not None:
        for name, value, c in zip(("xmin", "xmax", "ymin", "ymax"), sc.bounds, (gx, gx, gy, gy), strict=True):
            if abs(value - c) > MAX_EXTENT:
                refuse(f"bounds.{name}", abs(value - c))
    if sc.obstacles:
        allv = np.concatenate(sc.obstacles)
        dist = np.maximum(np.abs(allv[:, 0] - gx), np.abs(allv[:, 1] - gy))
        if dist.max() > MAX_EXTENT:
            k = int(np.argmax(dist > MAX_EXTENT))
            ends = np.cumsum([len(p) for p in sc.obstacles])
            i = int(np.searchsorted(ends, k, side="right"))
            j = k - (int(ends[i - 1]) if i else 0)
            refuse(f"obstacles[{i}].polygon[{j}]", float(dist[k]))


def _number(value: Any, where: str) -> float:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: must be a number, got {value!r}")
    try:
        out = float(value)
    except OverflowError:
        raise ScenarioError(f"{where}: must be finite, got a number too large for a float") from None
    if not math.isfinite(out):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    return out


def _numbers(value: Any, count: int, where: str, form: str) -> list[float]:
    """A list/tuple/array of exactly ``count`` numbers."""
    if isinstance(value, np.ndarray):
        value = value.ravel().tolist()
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise ScenarioError(f"{where}: must be {form}, got {value!r}")
    return [_number(v, f"{where}[{i}]") for i, v in enumerate(value)]


def _pose_array(value: Any, where: str) -> np.ndarray:
    if isinstance(value, dict):
        for key in ("x", "y", "yaw"):
            if key not in value:
                raise ScenarioError(f"{where}.{key}: missing")
        extra = sorted(set(value) - {"x", "y", "yaw"})
        if extra:  # e.g. "yaw_deg" beside "yaw": refused rather than silently ignored
            raise ScenarioError(f"{where}.{extra[0]}: unknown field (a pose has x, y, yaw in m and rad)")
        vals = [_number(value[k], f"{where}.{k}") for k in ("x", "y", "yaw")]
    else:
        vals = _numbers(value, 3, where, "an object {x, y, yaw} or a list [x, y, yaw]")
    dict_form = isinstance(value, dict)
    for k in (0, 1):
        _coordinate(vals[k], f"{where}.{'xy'[k]}" if dict_form else f"{where}[{k}]")
    vals[2] = wrap(vals[2])
    return np.array(vals)


def _pose_dict(pose: np.ndarray) -> dict:
    return {"x": float(pose[0]), "y": float(pose[1]), "yaw": float(pose[2])}


def _polygon(value: Any, where: str) -> np.ndarray:
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        arr = value.astype(float)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ScenarioError(f"{where}: must be a list of [x, y] pairs")
        if not np.all(np.isfinite(arr)):
            raise ScenarioError(f"{where}: coordinates must be finite numbers")
    else:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{where}: must be a list of [x, y] pairs")
        arr = np.array([_numbers(p, 2, f"{where}[{i}]", "an [x, y] pair") for i, p in enumerate(value)],
                       dtype=float).reshape(-1, 2)
    _far_vertex(arr, where)
    # Repeated consecutive vertices (and a closing copy of the first) carry no shape.
    keep = np.any(arr != np.roll(arr, 1, axis=0), axis=1)
    arr = arr[keep] if keep.any() else arr[:1]
    if len(arr) < 3:
        raise ScenarioError(f"{where}: needs at least three distinct points, got {len(arr)}")
    ring = shapely.LinearRing(arr)
    if not ring.is_simple:
        raise ScenarioError(f"{where}: is self-intersecting")
    if shapely.Polygon(arr).area <= 0:
        raise ScenarioError(f"{where}: has zero area")
    return arr


def _polygons(values: Any) -> tuple[np.ndarray, ...]:
    """Every obstacle checked and cleaned as by :func:`_polygon`, for numeric arrays in a few
    whole-set calls (a fresh problem maps and re-checks all its obstacles); anything else, and any
    problem, goes one by one, which names the first bad polygon."""
    values = tuple(values)
    if not values or not all(
        isinstance(v, np.ndarray) and v.dtype.kind in "iuf" and v.ndim == 2 and v.shape[1] == 2 and len(v)
        for v in values
    ):
        return _one_by_one(values)
    arr = np.concatenate(values, axis=0, dtype=float)
    sizes = [len(v) for v in values]
    first = np.cumsum(sizes) - sizes
    keep = ~_repeats(arr, sizes)
    if not keep.all():
        sizes = np.add.reduceat(keep, first).tolist()
        arr = arr[keep]
    if not np.isfinite(arr).all() or min(sizes) < 3 or np.abs(arr).max() > MAX_COORDINATE:
        return _one_by_one(values)
    rings = shapely.linearrings(arr, indices=np.repeat(np.arange(len(sizes)), sizes))
    if not shapely.is_simple(rings).all() or not (shapely.area(shapely.polygons(rings)) > 0).all():
        return _one_by_one(values)
    return tuple(np.split(arr, np.cumsum(sizes)[:-1]))


def _repeats(arr: np.ndarray, sizes) -> np.ndarray:
    """Which vertices of rings laid one after another (``sizes`` each) equal the one before them
    in their ring (a ring's first vertex follows its last)."""
    ends = np.cumsum(sizes)
    prev = np.arange(len(arr)) - 1
    prev[ends - np.asarray(sizes)] = ends - 1
    return np.all(arr == arr[prev], axis=1)


def _one_by_one(values: tuple) -> tuple[np.ndarray, ...]:
    """Each obstacle through :func:`_polygon`, which names the first bad one."""
    return tuple(_polygon(p, f"obstacles[{i}].polygon") for i, p in enumerate(values))


def _bounds(value: Any) -> tuple[float, float, float, float]:
    if isinstance(value, dict):
        for key in ("xmin", "xmax", "ymin", "ymax"):
            if key not in value:
                raise ScenarioError(f"bounds.{key}: missing")
        vals = tuple(_number(value[k], f"bounds.{k}") for k in ("xmin", "xmax", "ymin", "ymax"))
    else:
        vals = tuple(_numbers(value, 4, "bounds", "an object {xmin, xmax, ymin, ymax} or a list of four"))
    for name, v in zip(("xmin", "xmax", "ymin", "ymax"), vals, strict=True):
        _coordinate(v, f"bounds.{name}")
    if not (vals[0] < vals[1] and vals[2] < vals[3]):
        raise ScenarioError(f"bounds: need xmin < xmax and ymin < ymax, got {vals}")
    return vals  # type: ignore[return-value]


def _vehicle(value: Any) -> Vehicle:
    if value is None:
        return Vehicle()
    if not isinstance(value, dict):
        raise ScenarioError("vehicle: must be an object")
    known = {f.name for f in fields(Vehicle)}
    unknown = set(value) - known
    if unknown:
        raise ScenarioError(
            f"vehicle.{sorted(unknown)[0]}: unknown field (known: {', '.join(sorted(known))})"
        )
    args = {k: None if k == "max_jerk" and v is None else _number(v, f"vehicle.{k}")
            for k, v in value.items()}  # fmt: skip
    try:
        return Vehicle(**args)
    except ValueError as err:
        raise ScenarioError(str(err)) from None


def scenario_from_dict(data: Any, name: str = "scenario") -> Scenario:
    """Build and validate a :class:`Scenario` from its JSON form."""
    if not isinstance(data, dict):
        raise ScenarioError("scenario: the file must hold a JSON object")
    for key in ("start", "goal", "obstacles"):
        if key not in data:
            raise ScenarioError(f"{key}: missing")
    obstacles = data["obstacles"]
    if not isinstance(obstacles, list):
        raise ScenarioError("obstacles: must be a list")
    if len(obstacles) > MAX_OBSTACLES:
        _check_counts(obstacles)
    polys = []
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, dict) or "polygon" not in ob:
            raise ScenarioError(f"obstacles[{i}].polygon: missing")
        polys.append(_polygon(ob["polygon"], f"obstacles[{i}].polygon"))
    slot = data.get("slot")
    if slot is not None and not isinstance(slot, str):
        raise ScenarioError(f"slot: must be a string, got {slot!r}")
    facing = data.get("either_facing", False)
    if not isinstance(facing, bool):
        raise ScenarioError(f"either_facing: must be true or false, got {facing!r}")
    known = {"slot", "vehicle", "start", "goal", "obstacles", "bounds", "name", "either_facing"}
    for key in sorted(set(data) - known, key=str):  # other fields pass through as meta, typos do not
        close = [k for k in sorted(known) if _near_miss(str(key), k)]
        if close:
            raise ScenarioError(f"{key}: unknown field (did you mean {close[0]}?)")
    goal, vehicle = _pose_array(data["goal"], "goal"), _vehicle(data.get("vehicle"))
    if "slot_polygon" in data:
        _check_slot_polygon(data["slot_polygon"], goal, vehicle)
    return Scenario(
        start=_pose_array(data["start"], "start"),
        goal=goal,
        obstacles=tuple(polys),
        vehicle=vehicle,
        slot=slot,
        bounds=None if data.get("bounds") is None else _bounds(data["bounds"]),
        name=str(data.get("name", name)),
        either_facing=facing,
        meta={k: v for k, v in data.items() if k not in known},
    )


def _near_miss(key: str, known: str) -> bool:
    """Is ``key`` a typo of ``known``: the same but for case, "-" for "_", a plural "s", or one letter
    added, dropped, changed or two swapped? (Fields like "vehicle_id" are left to pass through.)"""
    a, b = key.lower().replace("-", "_"), known
    if a == b or a + "s" == b or a == b + "s":
        return True
    if len(b) < 4 or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        return len(diff) == 1 or (len(diff) == 2 and diff[1] == diff[0] + 1 and a[diff[0]] == b[diff[1]]
                                  and a[diff[1]] == b[diff[0]])  # fmt: skip
    short, long_ = (a, b) if len(a) < len(b) else (b, a)
    return any(long_[:i] + long_[i + 1 :] == short for i in range(len(long_)))


def _check_slot_polygon(value: Any, goal: np.ndarray, vehicle: Vehicle) -> None:
    """The stall outline (plots, the bench's "cusps in slot") must hold the parked car's centre:
    one left behind when the goal was moved would draw, and count, the wrong stall."""
    poly = _polygon(value, "slot_polygon")
    c = goal[:2] + vehicle.center_offset * np.array([math.cos(goal[2]), math.sin(goal[2])])
    if not shapely.Polygon(poly).covers(shapely.Point(c)):
        raise ScenarioError(
            "slot_polygon: does not contain the parked car's centre (was the goal moved? move the "
            "outline with it, or delete slot_polygon)"
        )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario JSON file; raise :class:`ScenarioError` on any problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark is allowed, as in TPCAP CSVs
    except OSError as err:
        raise ScenarioError(f"{path}: cannot be read ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a UTF-8 text file") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ScenarioError(f"{path}: not valid JSON (line {err.lineno}: {err.msg})") from None
    except RecursionError:
        raise ScenarioError(f"{path}: nested too deeply to be a scenario file") from None
    return scenario_from_dict(data, name=path.stem)
