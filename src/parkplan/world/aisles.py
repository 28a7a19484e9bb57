"""Generated lots to explore: one straight aisle beside a long row of stalls, some of them taken.

Where :mod:`parkplan.world.generate` draws one slot with a few neighbours to plan into, these lots
are for a car that has to *find* its slot (issue 21): it enters the aisle at the left end heading
+x, sees the row with a sensor (:mod:`parkplan.sim.sensor`) and picks a free stall
(:mod:`parkplan.sim.slots`). Each lot is drawn from :class:`AisleRanges`:

* one straight aisle along +x, known to be free (``meta["aisle"]``), a wall (or kerb) along its far
  side and a wall (the kerb, for parallel parking) behind the row;
* a row of 20-40 stalls on the right of the aisle (``side = -1``): perpendicular stalls below
  y = 0; echelon stalls at 45-75 deg, nose in for a car driving +x; for parallel parking a kerb
  split into bays of 1.05-1.6 car lengths, so that a free bay alone may be too short for our car
  while two free bays side by side are not;
* a drawn share (10-90 %) of the stalls taken by parked cars of random size (3.8-5.2 m by
  1.6-2.0 m), each turned and moved a little but kept inside its stall, so that what a stall holds
  is decided by its own car only;
* at least one free stall our car fits (a parallel bay of at least ``parallel_fit`` car lengths):
  the draw is repeated until there is one. The first such stall is the scenario's ``goal`` (a
  :class:`~parkplan.world.scenario.Scenario` needs one); an explorer picks its own from ``meta``.

The metadata (plain JSON lists, kept through ``Scenario.save`` / ``load_scenario``)::

    meta["aisle"] = {"polygon": [[x, y], ...4], "centreline": [[x0, y0], [x1, y1]], "width": w}
    meta["rows"] = [{"kind": kind, "side": -1,
                     "stalls": [{"polygon": [[x, y], ...4], "pose": [x, y, yaw], "taken": bool,
                                 "fits": bool}, ...]}]
    meta["slot_polygon"] = the goal stall's polygon; meta["generated"] = "aisle-" + kind
    meta["taken_share"] = the drawn share; meta["goal_stall"] = index of the goal in the row

``pose`` is the rear-axle pose of our car parked in the stall the way the built-in lots park it
(:mod:`parkplan.world.lots`): perpendicular reversed in (nose to the aisle), echelon nose in,
parallel facing +x in the middle of the bay. ``fits`` says whether our car fits the stall alone
(its body inside the stall; a parallel bay at least ``parallel_fit`` car lengths long).

Lot ``i`` of ``aisle_lots(kind, n, seed)`` is drawn from ``default_rng([seed, i])`` whatever ``n``;
:func:`save_aisle_lots` writes them as scenario files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from parkplan.checks import fraction, non_negative, positive, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.world.lots import WALL, _aabb, _axle_from_centre, _box
from parkplan.world.scenario import Scenario

KINDS = ("perpendicular", "parallel", "echelon")

_RANGES = ("stalls", "taken", "slot_width", "depth_spare", "aisle_width", "echelon_aisle",
           "echelon_angle_deg", "bay_cars", "lane_spare", "road_width", "car_length",
           "car_width")  # fmt: skip


@dataclass(frozen=True)
class AisleRanges:
    """The ranges aisle lots are drawn from (lengths in metres, ``bay_cars`` in our car's lengths).

    ``stalls`` is the number of stalls in the row (integers, both ends included); ``taken`` the
    share of them taken (``(0.3, 0.3)`` for exactly 30 %). Stall and aisle sizes are those of
    :class:`~parkplan.world.generate.LotRanges`. Parked cars are ``car_length`` x ``car_width``
    (shortened to fit a stall when needed), turned by up to ``car_turn_deg`` and moved by up to
    ``car_shift`` inside their stall. ``lead_in`` and ``lead_out`` are the aisle before the first
    and after the last stall; ``parallel_fit`` the length of a bay our car fits [car lengths]: 1.4,
    where the planner parks in three moves (PERFORMANCE.md, "Tight parallel slots"; see
    :mod:`parkplan.sim.slots`).
    """

    stalls: tuple[int, int] = (20, 40)
    taken: tuple[float, float] = (0.1, 0.9)
    slot_width: tuple[float, float] = (2.5, 3.0)
    depth_spare: tuple[float, float] = (0.4, 2.0)
    aisle_width: tuple[float, float] = (5.0, 7.5)
    echelon_aisle: tuple[float, float] = (4.5, 6.0)
    echelon_angle_deg: tuple[float, float] = (45.0, 75.0)
    bay_cars: tuple[float, float] = (1.05, 1.6)
    lane_spare: tuple[float, float] = (0.2, 0.6)
    road_width: tuple[float, float] = (4.5, 6.5)
    car_length: tuple[float, float] = (3.8, 5.2)
    car_width: tuple[float, float] = (1.6, 2.0)
    car_turn_deg: float = setting(3.0, non_negative)
    car_shift: float = setting(0.2, non_negative)
    lead_in: float = setting(12.0, positive)
    lead_out: float = setting(8.0, positive)
    parallel_fit: float = setting(1.4, positive)

    def __post_init__(self) -> None:
        validate(self, "aisle.")
        for name in _RANGES:
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise ValueError(f"aisle.{name}: must be (low, high) with 0 <= low <= high, got {(lo, hi)!r}")
        lo, hi = self.stalls
        if not (isinstance(lo, int) and isinstance(hi, int) and lo >= 2):
            raise ValueError(f"aisle.stalls: must be two integers of at least 2, got {self.stalls!r}")
        if fraction(self.taken[1]) is not None:
            raise ValueError(f"aisle.taken: must lie in [0, 1], got {self.taken!r}")
        if self.echelon_angle_deg[0] <= 20.0 or self.echelon_angle_deg[1] >= 90.0:
            raise ValueError(f"aisle.echelon_angle_deg: must lie in (20, 90), got {self.echelon_angle_deg!r}")


@dataclass(frozen=True)
class _Row:
    """A drawn row before it becomes a scenario: stall outlines and parked poses of our car."""

    polygons: list[np.ndarray]
    poses: list[np.ndarray]
    fits: list[bool]
    back: float  # y of the row's back line (the wall's or kerb's face)
    mouth: float  # y where the known-free aisle begins
    far: float  # y of the wall across the aisle
    x_end: float  # x of the row's right end


def aisle_lot(kind: str, rng: np.random.Generator, ranges: AisleRanges | None = None,
              vehicle: Vehicle | None = None, name: str | None = None) -> Scenario:  # fmt: skip
    """One aisle lot of ``kind`` drawn from ``rng`` (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> sc = aisle_lot("perpendicular", np.random.default_rng(0))
    >>> row = sc.meta["rows"][0]
    >>> 20 <= len(row["stalls"]) <= 40, any(s["fits"] and not s["taken"] for s in row["stalls"])
    (True, True)
    """
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    v, r = vehicle or Vehicle(), ranges or AisleRanges()
    if r.slot_width[0] <= v.width and kind != "parallel":
        raise ValueError(f"aisle.slot_width: {r.slot_width[0]:g} m leaves no room for the "
                         f"{v.width:g} m wide car")
    for _ in range(100):
        sc = _draw(kind, rng, r, v, name or f"aisle-{kind}")
        if sc is not None:
            return sc
    raise RuntimeError("no free stall our car fits in 100 draws: widen AisleRanges.taken or the stall sizes")


def aisle_lots(kind: str, n: int, seed: int = 0, ranges: AisleRanges | None = None,
               vehicle: Vehicle | None = None) -> list[Scenario]:  # fmt: skip
    """``n`` aisle lots of ``kind``; lot ``i`` is drawn from ``default_rng([seed, i])``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"n: must be a non-negative integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be a non-negative integer, got {seed!r}")
    return [aisle_lot(kind, np.random.default_rng([seed, i]), ranges, vehicle, f"aisle-{kind}-{seed}-{i}")
            for i in range(n)]  # fmt: skip


def save_aisle_lots(folder: str | Path, kind: str, n: int, seed: int = 0, ranges: AisleRanges | None = None,
                    vehicle: Vehicle | None = None) -> list[Path]:  # fmt: skip
    """Write :func:`aisle_lots` as scenario files ``<folder>/aisle-<kind>-<seed>-<i>.json``."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for sc in aisle_lots(kind, n, seed, ranges, vehicle):
        path = out / f"{sc.name}.json"
        sc.save(path)
        paths.append(path)
    return paths


def _draw(kind: str, rng: np.random.Generator, r: AisleRanges, v: Vehicle, name: str) -> Scenario | None:
    """One draw; None when no free stall our car fits."""
    n = int(rng.integers(r.stalls[0], r.stalls[1] + 1))
    share = float(rng.uniform(*r.taken))
    taken = np.zeros(n, dtype=bool)
    taken[rng.choice(n, size=min(round(share * n), n), replace=False)] = True
    row = {"perpendicular": _perpendicular, "parallel": _parallel, "echelon": _echelon}[kind](n, rng, r, v)
    free_fits = [i for i in range(n) if row.fits[i] and not taken[i]]
    if not free_fits:
        return None
    cars = [_parked_car(kind, row.polygons[i], row.poses[i], rng, r, v) for i in range(n) if taken[i]]
    goal = free_fits[0]
    x0, x1 = -r.lead_in, row.x_end + r.lead_out
    walls = (_aabb(x0, row.back - WALL, x1, row.back), _aabb(x0, row.far, x1, row.far + WALL))
    y_mid = 0.5 * (row.mouth + row.far)
    stalls = [{"polygon": row.polygons[i].tolist(), "pose": [float(c) for c in row.poses[i]],
               "taken": bool(taken[i]), "fits": bool(row.fits[i])} for i in range(n)]  # fmt: skip
    meta = {
        "slot_polygon": row.polygons[goal].tolist(),
        "generated": f"aisle-{kind}",
        "taken_share": share,
        "goal_stall": goal,
        "aisle": {"polygon": _aabb(x0, row.mouth, x1, row.far).tolist(),
                  "centreline": [[x0, y_mid], [x1, y_mid]], "width": row.far - row.mouth},  # fmt: skip
        "rows": [{"kind": kind, "side": -1, "stalls": stalls}],
    }
    return Scenario(
        start=np.array([x0 + v.rear_overhang + 1.0, y_mid, 0.0]),
        goal=row.poses[goal],
        obstacles=(*cars, *walls),
        vehicle=v,
        slot=kind,
        bounds=(x0, x1, row.back, row.far),
        name=name,
        either_facing=kind == "parallel",
        meta=meta,
    )


def _perpendicular(n: int, rng: np.random.Generator, r: AisleRanges, v: Vehicle) -> _Row:
    """Stalls side by side below y = 0 from x = 0; our car reversed in, centred in the stall."""
    w, d = float(rng.uniform(*r.slot_width)), v.length + float(rng.uniform(*r.depth_spare))
    aisle = float(rng.uniform(*r.aisle_width))
    polys = [_aabb(k * w, -d, (k + 1) * w, 0.0) for k in range(n)]
    poses = [_axle_from_centre((k + 0.5) * w, -0.5 * d, math.pi / 2, v) for k in range(n)]
    return _Row(polys, poses, [True] * n, back=-d, mouth=0.0, far=aisle, x_end=n * w)


def _echelon(n: int, rng: np.random.Generator, r: AisleRanges, v: Vehicle) -> _Row:
    """Stalls at ``alpha`` to the aisle, mouths' centres on y = 0; our car nose in, centred."""
    w, d = float(rng.uniform(*r.slot_width)), v.length + float(rng.uniform(*r.depth_spare))
    alpha = math.radians(float(rng.uniform(*r.echelon_angle_deg)))
    aisle = float(rng.uniform(*r.echelon_aisle))
    yaw = -alpha
    ux, uy = math.cos(yaw), math.sin(yaw)
    pitch = w / math.sin(alpha)
    first = 0.5 * w * math.sin(alpha) + 0.5  # the first stall's corner 0.5 m after x = 0
    mouths = [first + k * pitch for k in range(n)]
    polys = [_box(m + 0.5 * d * ux, 0.5 * d * uy, yaw, d, w) for m in mouths]
    poses = [_axle_from_centre(m + 0.5 * d * ux, 0.5 * d * uy, yaw, v) for m in mouths]
    back = -(d * math.sin(alpha) + 0.5 * w * math.cos(alpha))
    mouth = 0.5 * w * math.cos(alpha)  # the stalls' corners on the aisle side
    x_end = mouths[-1] + d * ux + 0.5 * w * math.sin(alpha)
    return _Row(polys, poses, [True] * n, back=back, mouth=mouth, far=mouth + aisle, x_end=x_end)


def _parallel(n: int, rng: np.random.Generator, r: AisleRanges, v: Vehicle) -> _Row:
    """Bays one after another along the kerb at y = 0; our car faces +x in the middle of a bay."""
    lane = max(v.width, r.car_width[1]) + float(rng.uniform(*r.lane_spare))
    road = float(rng.uniform(*r.road_width))
    lengths = v.length * rng.uniform(*r.bay_cars, size=n)
    edges = np.concatenate(([0.0], np.cumsum(lengths)))
    polys = [_aabb(edges[k], 0.0, edges[k + 1], lane) for k in range(n)]
    poses = [_axle_from_centre(0.5 * (edges[k] + edges[k + 1]), 0.5 * lane, 0.0, v) for k in range(n)]
    fits = [bool(length >= r.parallel_fit * v.length) for length in lengths]
    return _Row(polys, poses, fits, back=0.0, mouth=lane, far=lane + road, x_end=float(edges[-1]))


def _parked_car(kind: str, stall: np.ndarray, pose: np.ndarray, rng: np.random.Generator,
                r: AisleRanges, v: Vehicle) -> np.ndarray:  # fmt: skip
    """A car of random size in ``stall`` (either facing), moved and turned a little, kept inside
    the stall shrunk by 5 cm (else placed in its middle, square)."""
    yaw = float(pose[2])
    centre = np.asarray(pose[:2]) + v.center_offset * np.array([math.cos(yaw), math.sin(yaw)])
    inside = shapely.Polygon(stall).buffer(-0.05, join_style="mitre")
    along = _stall_length(stall) - 0.15
    length = min(float(rng.uniform(*r.car_length)), along)
    width = float(rng.uniform(*r.car_width))
    if rng.random() < 0.5:
        yaw += math.pi
    turn = math.radians(float(rng.uniform(-r.car_turn_deg, r.car_turn_deg)))
    shift = rng.uniform(-r.car_shift, r.car_shift, size=2)
    if kind == "parallel":  # along the bay anywhere, across near the kerb
        slack = max(0.0, 0.5 * (along - length))
        shift[0] = rng.uniform(-slack, slack)
    car = _box(centre[0] + shift[0], centre[1] + shift[1], yaw + turn, length, width)
    if shapely.Polygon(car).within(inside):
        return car
    return _box(centre[0], centre[1], yaw, length, width)


def _stall_length(stall: np.ndarray) -> float:
    """Length of a stall along the parked car's axis (the longer side of the rectangle)."""
    sides = np.linalg.norm(np.diff(np.vstack((stall, stall[:1])), axis=0), axis=1)
    return float(sides.max())
