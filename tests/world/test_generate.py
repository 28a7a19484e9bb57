"""Random lots (world/generate.py): valid, reproducible lot by lot, untidy as documented, and usable
in the bench as ``random:KIND:N[:SEED]``."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from parkplan.evaluation.bench import generated_lots, generated_rows, resolve_scenarios
from parkplan.geometry.collision import CollisionChecker
from parkplan.planning.planner import ParkingPlanner
from parkplan.verify import verify_result
from parkplan.world.generate import KINDS, LotRanges, lots, random_lot
from parkplan.world.lots import builtin_scenario


@pytest.mark.parametrize("kind", KINDS)
def test_every_lot_is_valid_and_lot_i_does_not_depend_on_how_many(kind) -> None:
    few, more = lots(kind, 3, seed=7), lots(kind, 12, seed=7)
    for a, b in zip(few, more, strict=False):
        np.testing.assert_array_equal(a.start, b.start)
        assert all(np.array_equal(p, q) for p, q in zip(a.obstacles, b.obstacles, strict=True))
    for sc in more:
        checker = CollisionChecker(sc.obstacles, sc.vehicle, sc.bounds)
        assert checker.pose_free(sc.start[None])[0] and all(checker.pose_free(sc.parked_poses()))
        x0, x1, y0, y1 = sc.bounds
        assert shapely.box(x0, y0, x1, y1).contains(shapely.Polygon(sc.vehicle.footprint(sc.start)))
        assert sc.slot == kind and sc.meta["generated"] == kind
    headings = np.array([sc.start[2] for sc in lots(kind, 40, seed=1)])
    assert np.ptp(headings) > math.pi  # any heading, not only along the aisle


def test_the_neighbours_are_turned_moved_and_sometimes_gone() -> None:
    base = builtin_scenario("perpendicular").obstacles[0]
    turned = 0
    for sc in lots("perpendicular", 10, seed=3):
        for car in sc.obstacles[:-2]:
            edge = car[1] - car[0]
            turned += abs(abs(math.atan2(edge[1], edge[0])) - math.pi / 2) > 1e-6
    assert turned > 10 and base.shape == (4, 2)
    counts = {len(sc.obstacles) for sc in lots("perpendicular", 30, seed=3)}
    assert len(counts) > 1  # some stalls are empty
    tidy = random_lot("perpendicular", np.random.default_rng(0),
                      ranges=LotRanges(neighbour_turn_deg=0.0, neighbour_shift=0.0, empty_stall=0.0))
    assert len(tidy.obstacles) == 8  # three cars each side and the two walls


def test_bad_ranges_and_kinds_name_the_field() -> None:
    with pytest.raises(ValueError, match="aisle_width"):
        LotRanges(aisle_width=(7.0, 5.0))
    with pytest.raises(ValueError, match="empty_stall"):
        LotRanges(empty_stall=1.5)
    with pytest.raises(ValueError, match="kind"):
        random_lot("diagonal", np.random.default_rng(0))
    with pytest.raises(ValueError, match="random:KIND:N"):
        generated_lots("random:perpendicular:many")


def test_the_bench_takes_a_generated_set_and_sums_it_up_per_kind() -> None:
    chosen = resolve_scenarios(["random:echelon:2:5", "parallel"])
    assert list(chosen) == ["random-echelon-5-0", "random-echelon-5-1", "parallel"]
    records = []
    for label in ("random-echelon-5-0", "random-echelon-5-1"):
        r = ParkingPlanner(chosen[label]).plan(0)
        ok = r.success and verify_result(chosen[label], r).ok
        records.append({"scenario": label, "method": "model", "success": ok, "status": r.status.value,
                        "total_time_s": r.stats.total_time_s, "path_length_m": r.path.length if ok else None,
                        "cusps": r.path.cusps if ok else None})  # fmt: skip
    (row,) = generated_rows(records, ["model"])
    assert row["kind"] == "echelon" and row["lots"] == 2
    assert row["successes"] == sum(r["success"] for r in records)
