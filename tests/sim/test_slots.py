"""Free-slot detection (sim/slots.py): on a lot with every stall seen the candidates are the free
stalls (parallel: collision-free gaps long enough), the nearest ahead is chosen, and a plan to it
on the map's obstacles is collision-free in the true lot."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely

import parkplan
from parkplan.sim.slots import Candidate, SlotSettings, aisle_axis, choose, free_slots
from tests.sim.mapping import explored


@pytest.mark.parametrize("kind", ["perpendicular", "echelon"])
@pytest.mark.parametrize("seed", range(3))
def test_with_every_stall_seen_the_candidates_are_the_free_stalls(kind, seed) -> None:
    sc, lot_map = explored(kind, seed)
    stalls = sc.meta["rows"][0]["stalls"]
    found = free_slots(lot_map, sc.meta["rows"], sc.vehicle)
    got = {c.index for c in found}
    truth = {i for i, s in enumerate(stalls) if not s["taken"]}
    assert got <= truth and len(got) >= 0.9 * len(truth)
    assert all(np.allclose(c.pose, stalls[c.index]["pose"]) and c.row == 0 and c.kind == kind for c in found)


@pytest.mark.parametrize("seed", range(3))
def test_parallel_gaps_are_free_in_the_true_lot_and_long_enough(seed) -> None:
    sc, lot_map = explored("parallel", seed)
    found = free_slots(lot_map, sc.meta["rows"], sc.vehicle)
    cars = shapely.union_all([shapely.Polygon(o) for o in sc.obstacles])
    assert found
    for c in found:
        gap = shapely.Polygon(c.polygon)
        assert not gap.buffer(-0.01).intersects(cars)
        assert gap.covers(shapely.Polygon(sc.vehicle.footprint(c.pose)))
        assert np.ptp(c.polygon[:, 0]) >= 1.4 * sc.vehicle.length and c.pose[2] == 0.0
    goal = sc.meta["rows"][0]["stalls"][sc.meta["goal_stall"]]  # a free bay of >= 1.4 car lengths
    assert any(shapely.Polygon(c.polygon).contains(shapely.Point(goal["pose"][:2])) for c in found)
    shorter = free_slots(lot_map, sc.meta["rows"], sc.vehicle, SlotSettings(parallel_fit=1.1))
    assert len(shorter) >= len(found)


def test_choose_takes_the_nearest_ahead_else_the_nearest_behind() -> None:
    sc, lot_map = explored("perpendicular", 2)
    found = free_slots(lot_map, sc.meta["rows"], sc.vehicle)
    axis = aisle_axis(sc.meta)
    first = choose(found, sc.start, sc.vehicle, axis)
    assert first is found[0]  # from the entrance every stall is ahead, the first along +x wins
    mid = found[len(found) // 2]
    car = np.array([mid.centre(sc.vehicle)[0] - sc.vehicle.center_offset - 0.5, sc.start[1], 0.0])
    assert choose(found, car, sc.vehicle, axis) is mid
    past = np.array([1e3, sc.start[1], 0.0])
    assert choose(found, past, sc.vehicle, axis) is found[-1]
    back = np.array([mid.centre(sc.vehicle)[0] + sc.vehicle.center_offset + 0.5, sc.start[1], np.pi])
    assert choose(found, back, sc.vehicle) is mid  # no axis: ahead is along the heading, here -x
    assert choose([], sc.start, sc.vehicle) is None
    assert isinstance(first, Candidate)


@pytest.mark.parametrize("kind", ["perpendicular", "echelon", "parallel"])
def test_a_plan_on_the_map_to_the_chosen_slot_is_free_in_the_true_lot(kind) -> None:
    sc, lot_map = explored(kind, 1)
    slot = choose(free_slots(lot_map, sc.meta["rows"], sc.vehicle), sc.start, sc.vehicle, aisle_axis(sc.meta))
    seen = replace(sc, goal=slot.pose, obstacles=lot_map.obstacles(),
                   meta={**sc.meta, "slot_polygon": slot.polygon.tolist()})  # fmt: skip
    result = parkplan.plan(seen, parkplan.PlannerSettings(stop="early"), seed=0)
    assert result.status is parkplan.Status.SUCCESS
    assert parkplan.verify_result(replace(seen, obstacles=sc.obstacles), result).ok


def test_a_plan_through_seen_space_only_after_a_short_look() -> None:
    sc, lot_map = explored("echelon", 1, upto=10.0)
    slot = choose(free_slots(lot_map, sc.meta["rows"], sc.vehicle), sc.start, sc.vehicle, aisle_axis(sc.meta))
    assert slot is not None and slot.centre(sc.vehicle)[0] < 10.0 + 12.0
    seen = replace(sc, goal=slot.pose, obstacles=lot_map.obstacles(unknown=True),
                   meta={**sc.meta, "slot_polygon": slot.polygon.tolist()})  # fmt: skip
    result = parkplan.plan(seen, parkplan.PlannerSettings(stop="early"), seed=0)
    assert result.status is parkplan.Status.SUCCESS
    assert parkplan.verify_result(replace(seen, obstacles=sc.obstacles), result).ok
