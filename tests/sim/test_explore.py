"""Exploring an unknown aisle: a free stall found and parked in; the failure modes named."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from parkplan.sim.explore import ExploreSettings, explore
from parkplan.sim.run import Appearance
from parkplan.sim.sensor import SensorSettings
from parkplan.verify import verify_motion
from parkplan.world.aisles import AisleRanges, aisle_lot
from parkplan.world.scenario import Scenario


def _lot(kind: str, seed: int) -> Scenario:
    return aisle_lot(kind, np.random.default_rng(seed), AisleRanges(stalls=(20, 24), taken=(0.5, 0.7)))


def _checked(run, lot: Scenario, extra=()) -> None:
    world = Scenario(start=lot.start, goal=lot.goal, obstacles=(*lot.obstacles, *extra), vehicle=lot.vehicle,
                     bounds=lot.bounds)
    assert verify_motion(world, run.states[:, :3]).ok


@pytest.mark.parametrize("kind", ["perpendicular", "parallel", "echelon"])
def test_finds_a_free_stall_and_parks(kind):
    lot = _lot(kind, 1)
    run = explore(lot, seed=1)
    assert run.outcome == "parked", run.reason
    slot = run.extra["slot"]
    stall = lot.meta["rows"][slot["row"]]["stalls"][slot["index"]]
    assert not stall["taken"]  # it parked where nobody was
    body = shapely.Polygon(lot.vehicle.footprint(run.states[-1, :3]))
    assert shapely.Polygon(stall["polygon"]).buffer(0.05).covers(body)
    _checked(run, lot)


def test_a_sensor_that_sees_nothing_gives_up_at_the_aisle_end():
    lot = _lot("perpendicular", 2)
    blind = ExploreSettings(sensor=SensorSettings(range_m=0.05))
    run = explore(lot, blind, seed=0)
    assert run.outcome == "gave_up" and run.reason == "no free stall it could use along the aisle"
    assert run.extra["slot"] is None
    (xa, _), (xb, _) = lot.meta["aisle"]["centreline"]
    assert run.states[-1, 0] > xb - 10.0  # it drove the aisle to its end
    _checked(run, lot)


def test_a_stall_taken_on_arrival_is_dropped_for_another():
    lot = _lot("perpendicular", 3)
    first = explore(lot, seed=0)
    assert first.outcome == "parked"
    slot = first.extra["slot"]
    seen = next(r.t for r in first.replans if r.reason.startswith("free stall"))
    stall = np.asarray(lot.meta["rows"][slot["row"]]["stalls"][slot["index"]]["polygon"])
    centre = stall.mean(axis=0)
    car = centre + 0.8 * (stall - centre)  # a car gets there first, while ours is on its way in
    run = explore(lot, seed=0, appearances=(Appearance(seen + 1.0, car),))
    assert run.outcome == "parked", run.reason
    assert [slot["row"], slot["index"]] in run.extra["dropped"]
    assert run.extra["slot"]["index"] != slot["index"]
    assert run.replans[-1].reason.startswith("free stall")  # planned again, into the next free stall
    _checked(run, lot, (car,))


def test_needs_an_aisle_lot():
    from parkplan.world.lots import perpendicular_lot

    with pytest.raises(ValueError, match="aisle lot"):
        explore(perpendicular_lot())
