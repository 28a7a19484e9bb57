"""Free-slot detection: the stalls of a lot's rows that the map shows free and our car fits.

The rows come from an aisle lot's ``meta["rows"]`` (:mod:`parkplan.world.aisles`): stall outlines
and the pose our car would park at in each. What the map says about them
(:class:`~parkplan.sim.lotmap.LotMap`) decides which are candidates:

* perpendicular and echelon rows: a stall is a candidate when :meth:`LotMap.stall_state` reads
  "free" and our car's body at the stall's pose (grown by ``fit_margin``) lies inside the stall
  outline. The stall's own outline is trusted for its size: stalls are painted, and what matters
  is whether something stands in this one.
* parallel rows: the bays of a kerb are not what decides; the gap between two parked cars is. The
  row's lane (the bays' union) is read column by column of cells, the lane shrunk across by
  ``band_margin``: a column is clear when it holds no occupied cell and at least the map's
  ``free_share`` of its cells are seen free. Each run of clear columns at least ``parallel_fit``
  car lengths long is one candidate, our car facing +x in its middle. The default, 1.4 car
  lengths, is where the planner parks the default car in three moves in hundredths of a second;
  at 1.25 it took 7 moves and 11.5 s, at 1.15 19 moves (PERFORMANCE.md, "Tight parallel slots").
  A driver who sees a shorter gap drives on, and so does this rule. The measured gap is short of
  the true one by up to a cell at each end (a column with any occupied cell is not clear), so it
  errs on the safe side. A gap never reaches past the row's first and last bay, where the lot
  says nothing of the lane.

:func:`choose` then takes the nearest candidate ahead along the aisle (its rule is in its
docstring). Rows are along +x, as an aisle lot lays them out; a lot turned some other way is to be
read in its own frame first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from parkplan.checks import non_negative, positive, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.sim.lotmap import FREE, OCCUPIED, LotMap


@dataclass(frozen=True)
class SlotSettings:
    """How slots are judged: body margin in a stall [m], the shortest parallel gap [car lengths],
    the lane's shrink across for parallel gaps [m]."""

    fit_margin: float = setting(0.05, non_negative)
    parallel_fit: float = setting(1.4, positive)
    band_margin: float = setting(0.15, non_negative)

    def __post_init__(self) -> None:
        validate(self, "slots.")


@dataclass(frozen=True)
class Candidate:
    """A free slot: row ``row`` of the lot's rows, stall ``index`` in it (for a parallel gap, the
    bay holding its middle), our car's parked rear-axle ``pose`` (3,) and the slot's ``polygon``."""

    row: int
    index: int
    pose: np.ndarray
    polygon: np.ndarray
    kind: str

    def centre(self, vehicle: Vehicle) -> np.ndarray:
        """The parked body's centre (2,)."""
        x, y, yaw = self.pose
        return np.array([x, y]) + vehicle.center_offset * np.array([math.cos(yaw), math.sin(yaw)])


def free_slots(lot_map: LotMap, rows: Sequence[dict], vehicle: Vehicle,
               settings: SlotSettings | None = None) -> list[Candidate]:  # fmt: skip
    """The candidates of every row (module docstring), row by row, along +x within a row.

    Examples
    --------
    >>> import numpy as np
    >>> from parkplan.sim.lotmap import LotMap
    >>> from parkplan.sim.sensor import RangeSensor
    >>> from parkplan.world.aisles import AisleRanges, aisle_lot
    >>> sc = aisle_lot("perpendicular", np.random.default_rng(1), AisleRanges(stalls=(20, 20)))
    >>> sensor, seen = RangeSensor(sc.obstacles, vehicle=sc.vehicle), LotMap(sc.bounds)
    >>> rng = np.random.default_rng(0)
    >>> for x in np.arange(sc.start[0], sc.bounds[1] - 3.0, 2.0):
    ...     seen.add(sensor.scan(np.array([x, sc.start[1], 0.0]), rng))
    >>> found = free_slots(seen, sc.meta["rows"], sc.vehicle)
    >>> [c.index for c in found] == [i for i, s in enumerate(sc.meta["rows"][0]["stalls"]) if not s["taken"]]
    True
    >>> choose(found, sc.start, sc.vehicle, aisle_axis(sc.meta)).index == sc.meta["goal_stall"]
    True
    """
    s = settings or SlotSettings()
    out: list[Candidate] = []
    for r, row in enumerate(rows):
        if row["kind"] == "parallel":
            out.extend(_parallel_gaps(lot_map, r, row, vehicle, s))
        else:
            out.extend(_free_stalls(lot_map, r, row, vehicle, s))
    return out


def _free_stalls(lot_map: LotMap, r: int, row: dict, vehicle: Vehicle, s: SlotSettings) -> list[Candidate]:
    out = []
    for i, stall in enumerate(row["stalls"]):
        poly = np.asarray(stall["polygon"], dtype=float)
        pose = np.asarray(stall["pose"], dtype=float)
        body = shapely.Polygon(vehicle.footprint(pose, s.fit_margin))
        if lot_map.stall_state(poly) == "free" and shapely.Polygon(poly).covers(body):
            out.append(Candidate(r, i, pose, poly, row["kind"]))
    return out


def _parallel_gaps(lot_map: LotMap, r: int, row: dict, vehicle: Vehicle, s: SlotSettings) -> list[Candidate]:
    bays = [np.asarray(b["polygon"], dtype=float) for b in row["stalls"]]
    x0, y0, x1, y1 = shapely.union_all([shapely.Polygon(b) for b in bays]).bounds
    c = lot_map.settings.cell
    i = np.arange(math.ceil((x0 - lot_map.x0) / c - 0.5), math.floor((x1 - lot_map.x0) / c - 0.5) + 1)
    j = np.arange(math.ceil((y0 + s.band_margin - lot_map.y0) / c - 0.5),
                  math.floor((y1 - s.band_margin - lot_map.y0) / c - 0.5) + 1)  # fmt: skip
    i, j = i[(i >= 0) & (i < lot_map.nx)], j[(j >= 0) & (j < lot_map.ny)]
    if not len(i) or not len(j):
        return []
    block = lot_map.state()[np.ix_(j, i)]  # cells whose centres lie in the band
    clear = ~(block == OCCUPIED).any(axis=0) & ((block == FREE).mean(axis=0) >= lot_map.settings.free_share)
    out = []
    edges = np.diff(np.concatenate(([0], clear.astype(np.int8), [0])))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        xa = max(x0, lot_map.x0 + i[a] * c)
        xb = min(x1, lot_map.x0 + (i[b - 1] + 1) * c)
        if xb - xa < s.parallel_fit * vehicle.length:
            continue
        mid = 0.5 * (xa + xb)
        pose = np.array([mid - vehicle.center_offset, 0.5 * (y0 + y1), 0.0])
        index = next((k for k, bay in enumerate(bays) if bay[:, 0].min() <= mid <= bay[:, 0].max()), 0)
        polygon = np.array([[xa, y0], [xb, y0], [xb, y1], [xa, y1]])
        out.append(Candidate(r, index, pose, polygon, "parallel"))
    return out


def choose(candidates: Sequence[Candidate], pose: np.ndarray, vehicle: Vehicle | None = None,
           axis: np.ndarray | None = None) -> Candidate | None:  # fmt: skip
    """The nearest candidate ahead along the aisle, else the nearest behind; None if none.

    Each candidate is placed by its parked body's centre along ``axis`` (the aisle's direction, a
    unit (2,) vector: from ``meta["aisle"]["centreline"]``; default, the heading of ``pose``),
    measured from the car's body centre. Ahead means at or past the car's centre. Among those ahead, the
    least distance along the aisle wins (the first one the car reaches, whatever the side); if none
    is ahead the one least far behind wins, the car has to turn or reverse to reach it.
    ``vehicle`` (default :class:`~parkplan.geometry.vehicle.Vehicle`) places the body centres.
    """
    if not candidates:
        return None
    vehicle = vehicle or Vehicle()
    x, y, yaw = (float(v) for v in pose)
    u = np.array([math.cos(yaw), math.sin(yaw)]) if axis is None else np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    me = np.array([x, y]) + vehicle.center_offset * np.array([math.cos(yaw), math.sin(yaw)])
    along = np.array([float((cand.centre(vehicle) - me) @ u) for cand in candidates])
    ahead = np.flatnonzero(along >= 0.0)
    pick = ahead[np.argmin(along[ahead])] if len(ahead) else int(np.argmax(along))
    return candidates[int(pick)]


def aisle_axis(meta: dict) -> np.ndarray:
    """The unit direction (2,) of an aisle lot's centreline."""
    (xa, ya), (xb, yb) = meta["aisle"]["centreline"]
    d = np.array([xb - xa, yb - ya], dtype=float)
    return d / np.linalg.norm(d)
