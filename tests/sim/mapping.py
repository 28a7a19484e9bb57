"""What the sim tests share: an aisle lot mapped by driving its centreline and scanning."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from parkplan.sim.lotmap import LotMap
from parkplan.sim.sensor import RangeSensor
from parkplan.world.aisles import aisle_lot
from parkplan.world.scenario import Scenario


@lru_cache(maxsize=32)
def explored(kind: str, seed: int, upto: float | None = None, step: float = 2.0) -> tuple[Scenario, LotMap]:
    """Lot ``default_rng([7, seed])`` of ``kind`` and its map after scans every ``step`` metres along
    the centreline from the start to ``upto`` (default: 3 m before the aisle's end)."""
    sc = aisle_lot(kind, np.random.default_rng([7, seed]))
    sensor = RangeSensor(sc.obstacles, vehicle=sc.vehicle)
    lot_map = LotMap(sc.bounds)
    rng = np.random.default_rng(seed)
    (_, y), (x1, _) = sc.meta["aisle"]["centreline"]
    for x in np.arange(sc.start[0], x1 - 3.0 if upto is None else upto, step):
        lot_map.add(sensor.scan(np.array([x, y, 0.0]), rng))
    return sc, lot_map
