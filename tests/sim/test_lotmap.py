"""The lot map (sim/lotmap.py): stalls read right after a drive along the aisle, unseen stalls
unknown, obstacles valid polygons that cover every occupied cell."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from parkplan.sim.lotmap import OCCUPIED, LotMap, MapSettings, occupied_boxes
from parkplan.world.aisles import KINDS
from parkplan.world.scenario import Scenario
from tests.sim.mapping import explored


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(3))
def test_after_a_drive_along_the_aisle_the_stalls_read_right(kind, seed) -> None:
    sc, lot_map = explored(kind, seed)
    stalls = sc.meta["rows"][0]["stalls"]
    read = [lot_map.stall_state(s["polygon"]) for s in stalls]
    taken = [r for r, s in zip(read, stalls, strict=True) if s["taken"]]
    free = [r for r, s in zip(read, stalls, strict=True) if not s["taken"]]
    assert "free" not in taken and taken.count("taken") == len(taken)  # never a taken stall free
    assert free.count("free") >= 0.9 * len(free) and "taken" not in free


def test_stalls_out_of_sight_are_unknown() -> None:
    sc, lot_map = explored("perpendicular", 0, upto=0.0)  # scans from the entrance only
    reach = 0.0 + sc.vehicle.center_offset + 12.0  # the last sensor position and its range
    far = [s for s in sc.meta["rows"][0]["stalls"] if min(p[0] for p in s["polygon"]) > reach]
    assert far and all(lot_map.stall_state(s["polygon"]) == "unknown" for s in far)
    assert lot_map.stall_state(np.array([[500.0, 0.0], [503.0, 0.0], [503.0, 3.0]])) == "unknown"


@pytest.mark.parametrize("kind", KINDS)
def test_obstacles_are_valid_boxes_covering_every_occupied_cell(kind) -> None:
    sc, lot_map = explored(kind, 1)
    boxes = lot_map.obstacles()
    assert boxes and all(b.shape == (4, 2) and shapely.Polygon(b).area > 0 for b in boxes)
    mapped = Scenario(start=sc.start, goal=sc.goal, obstacles=boxes, vehicle=sc.vehicle, bounds=sc.bounds)
    assert len(mapped.obstacles) == len(boxes)
    c = lot_map.settings.cell
    j, i = np.nonzero(lot_map.state() == OCCUPIED)
    centres = np.column_stack((lot_map.x0 + (i + 0.5) * c, lot_map.y0 + (j + 0.5) * c))
    assert shapely.union_all([shapely.Polygon(b) for b in boxes]).contains(shapely.points(centres)).all()
    truth = shapely.union_all([shapely.Polygon(o) for o in sc.obstacles])
    assert not shapely.Polygon(sc.vehicle.footprint(sc.start)).intersects(shapely.union_all(
        [shapely.Polygon(b) for b in boxes])) and not truth.is_empty  # fmt: skip
    grown = LotMap(sc.bounds, MapSettings(inflate=0.1))
    grown.hits[:], grown.passes[:] = lot_map.hits, lot_map.passes
    grown.scans = lot_map.scans
    big = grown.obstacles()
    assert len(big) == len(boxes) and shapely.Polygon(big[0]).area > shapely.Polygon(boxes[0]).area


@pytest.mark.parametrize("seed", range(20))
def test_the_boxes_cover_exactly_the_true_cells(seed) -> None:
    mask = np.random.default_rng(seed).random((13, 17)) < 0.4
    cover = np.zeros_like(mask, dtype=int)
    for j0, j1, i0, i1 in occupied_boxes(mask):
        cover[j0:j1, i0:i1] += 1
    np.testing.assert_array_equal(cover, mask.astype(int))  # every cell once, nothing more


def test_free_evidence_along_rays_and_settings_checked() -> None:
    _, lot_map = explored("echelon", 0, upto=0.0)
    assert lot_map.free_fraction(np.array([[-8.0, 1.5], [-4.0, 1.5], [-4.0, 2.5], [-8.0, 2.5]])) == 1.0
    with pytest.raises(ValueError, match="map.cell"):
        MapSettings(cell=0.0)
    with pytest.raises(ValueError, match="bounds"):
        LotMap((1.0, 0.0, 0.0, 1.0))


def test_unknown_cells_can_be_obstacles_too() -> None:
    sc, lot_map = explored("perpendicular", 0, upto=0.0)
    seen, cautious = lot_map.obstacles(), lot_map.obstacles(unknown=True)
    assert len(cautious) > len(seen)
    blocked = shapely.union_all([shapely.Polygon(b) for b in cautious])
    far = np.array([sc.bounds[1] - 1.0, 0.5 * (sc.bounds[2] + sc.bounds[3])])
    assert blocked.contains(shapely.Point(far))  # out of sight
    assert not blocked.intersects(shapely.Polygon(sc.vehicle.footprint(sc.start)))  # seen free
    x0, x1, y0, y1 = sc.bounds
    added = blocked.difference(shapely.union_all([shapely.Polygon(b) for b in seen]))
    assert shapely.box(x0, y0, x1, y1).buffer(1e-9).contains(added)  # the pad beyond the bounds left out
