"""Random parking lots nobody tuned for: seeded variations of the three built-in lots.

Each lot is one of :mod:`parkplan.world.lots`'s lots with its dimensions drawn from the ranges of
:class:`LotRanges`, then made untidy as real lots are:

* every neighbouring car is turned about its centre by up to ``neighbour_turn_deg`` and moved by up
  to ``neighbour_shift`` along and across its stall (a car that would then touch the goal's body
  or a wall keeps its place), and each stall is empty with probability ``empty_stall``;
* the start is anywhere in the aisle (the road beside a parallel slot) at any heading: the rear
  axle drawn uniformly over the aisle and the heading over a full turn, redrawn until the body
  there is free of every obstacle and of the goal's body, and inside the bounds;
* the wall behind the row (or the kerb of a parallel slot) is as close as the drawn depth puts it.

Every lot is valid (the goal and the start are free and inside the bounds), but nothing promises
that it can be solved; lot ``i`` of ``lots(kind, n, seed)`` is the same whatever ``n`` is, so a
failure is easy to replay (:func:`random_lot` with ``np.random.default_rng([seed, i])``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import shapely

from parkplan.checks import fraction, non_negative, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.world.lots import echelon_lot, parallel_lot, perpendicular_lot
from parkplan.world.scenario import Scenario

KINDS = ("perpendicular", "parallel", "echelon")


@dataclass(frozen=True)
class LotRanges:
    """The ranges lots are drawn from (lengths in metres; ``*_cars`` in car lengths).

    The defaults span common stall and aisle sizes: stalls 2.5-3.0 m wide with 0.2-1.0 m to spare
    behind the car, aisles 5-7.5 m (echelon 4.5-6 m at 45-75 deg), parallel gaps 1.25-1.8 car
    lengths in a lane 0.2-0.6 m wider than the car beside a 4.5-6.5 m road.
    """

    slot_width: tuple[float, float] = (2.5, 3.0)
    depth_spare: tuple[float, float] = (0.4, 2.0)
    aisle_width: tuple[float, float] = (5.0, 7.5)
    echelon_aisle: tuple[float, float] = (4.5, 6.0)
    echelon_angle_deg: tuple[float, float] = (45.0, 75.0)
    parallel_cars: tuple[float, float] = (1.25, 1.8)
    lane_spare: tuple[float, float] = (0.2, 0.6)
    road_width: tuple[float, float] = (4.5, 6.5)
    neighbour_turn_deg: float = setting(4.0, non_negative)
    neighbour_shift: float = setting(0.2, non_negative)
    empty_stall: float = setting(0.15, fraction)

    def __post_init__(self) -> None:
        validate(self)
        for name in ("slot_width", "depth_spare", "aisle_width", "echelon_aisle", "echelon_angle_deg",
                     "parallel_cars", "lane_spare", "road_width"):  # fmt: skip
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise ValueError(f"{name}: must be (low, high) with 0 <= low <= high, got {(lo, hi)!r}")


def random_lot(kind: str, rng: np.random.Generator, vehicle: Vehicle | None = None,
               ranges: LotRanges | None = None, name: str | None = None) -> Scenario:  # fmt: skip
    """One random lot of ``kind`` (module docstring), drawn from ``rng``."""
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    v, r = vehicle or Vehicle(), ranges or LotRanges()

    def draw(bounds: tuple[float, float]) -> float:
        return float(rng.uniform(*bounds))

    if kind == "perpendicular":
        base = perpendicular_lot(v, slot_width=draw(r.slot_width), slot_depth=v.length + draw(r.depth_spare),
                                 aisle_width=draw(r.aisle_width), neighbours=3)  # fmt: skip
    elif kind == "parallel":
        base = parallel_lot(v, slot_length=v.length * draw(r.parallel_cars),
                            lane_width=v.width + draw(r.lane_spare), road_width=draw(r.road_width),
                            neighbours=2)  # fmt: skip
    else:
        base = echelon_lot(v, slot_angle_deg=draw(r.echelon_angle_deg), slot_width=draw(r.slot_width),
                           slot_depth=v.length + draw(r.depth_spare), aisle_width=draw(r.echelon_aisle),
                           neighbours=3)  # fmt: skip
    sc = _untidy(base, rng, r)
    lane = float(np.max(np.array(sc.meta["slot_polygon"])[:, 1]))  # the top of a parallel slot's lane
    aisle = (lane if kind == "parallel" else 0.0, sc.bounds[3])
    start = _free_start(sc, aisle, rng)
    return replace(sc, start=start, name=name or f"random-{kind}", meta={**sc.meta, "generated": kind})


def lots(kind: str, n: int, seed: int = 0, vehicle: Vehicle | None = None,
         ranges: LotRanges | None = None) -> list[Scenario]:  # fmt: skip
    """``n`` random lots of ``kind``; lot ``i`` is drawn from ``default_rng([seed, i])``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"n: must be a non-negative integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be a non-negative integer, got {seed!r}")
    return [random_lot(kind, np.random.default_rng([seed, i]), vehicle, ranges, f"random-{kind}-{seed}-{i}")
            for i in range(n)]  # fmt: skip


def _untidy(sc: Scenario, rng: np.random.Generator, r: LotRanges) -> Scenario:
    """The lot with its parked cars (every obstacle but the last two, the walls) turned, moved and
    some taken away; a car that would touch the goal's body or a wall keeps its place."""
    cars, walls = sc.obstacles[:-2], sc.obstacles[-2:]
    keep_clear = shapely.union_all([shapely.Polygon(sc.vehicle.footprint(p, 0.05)) for p in sc.parked_poses()]
                                   + [shapely.Polygon(w) for w in walls])  # fmt: skip
    out = []
    for car in cars:
        turn = math.radians(rng.uniform(-r.neighbour_turn_deg, r.neighbour_turn_deg))
        shift = rng.uniform(-r.neighbour_shift, r.neighbour_shift, size=2)
        empty = rng.random() < r.empty_stall
        if empty:
            continue
        centre = car.mean(axis=0)
        c, s = math.cos(turn), math.sin(turn)
        moved = (car - centre) @ np.array([[c, s], [-s, c]]) + centre + shift
        out.append(car if shapely.Polygon(moved).intersects(keep_clear) else moved)
    return replace(sc, obstacles=(*out, *walls))


def _free_start(sc: Scenario, aisle: tuple[float, float], rng: np.random.Generator,
                tries: int = 10_000) -> np.ndarray:  # fmt: skip
    """A start pose with its rear axle in the ``aisle`` (y from, to), at any heading, whose body is
    free and inside the bounds."""
    x0, x1, b0, b1 = sc.bounds
    y0, y1 = aisle
    room = shapely.box(x0, b0, x1, b1)
    blocked = shapely.union_all([shapely.Polygon(o) for o in sc.obstacles])
    parked = shapely.union_all([shapely.Polygon(sc.vehicle.footprint(p)) for p in sc.parked_poses()])
    for _ in range(tries):
        pose = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-math.pi, math.pi)])
        body = shapely.Polygon(sc.vehicle.footprint(pose, 0.05))
        if room.contains(body) and not body.intersects(blocked) and not body.intersects(parked):
            return pose
    raise RuntimeError(f"no free start found in {tries} tries (lot {sc.name})")  # a lot with no room at all
