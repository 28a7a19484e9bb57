"""Cusp repair (:mod:`parkplan.planning.cusp_repair`): a Hybrid A* guide where the RRT part still shuffles.

The lot: the built-in perpendicular lot with a box in the aisle between the start and the slot, so
the car must back up before it can pass under the box. The RRT finds that by turning the car on the
spot (seven to nine direction changes after smoothing on most seeds); with the guide the path backs
up once and drives round (two).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner

from parkplan.cli import main
from parkplan.planning import cusp_repair
from parkplan.planning.cusp_repair import RepairReport, RepairSettings, needed, resampled
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.smoothing import SmoothingSettings
from parkplan.verify import verify_result
from parkplan.world.lots import builtin_scenario, perpendicular_lot
from tests.shared import NO_SHORTCUT

NO_REPAIR = RepairSettings(enabled=False)

BOX = np.array([[-3.0, 2.5], [-1.0, 2.5], [-1.0, 4.5], [-3.0, 4.5]])
SEEDS = range(4)


@pytest.fixture(scope="module")
def boxed():
    sc = perpendicular_lot(start=(-8.0, 3.25, 0.0))
    return dataclasses.replace(sc, obstacles=(*sc.obstacles, BOX))


def _plans(scenario, settings):
    planner = ParkingPlanner(scenario, settings)
    return [planner.plan(seed) for seed in SEEDS]


def test_the_guide_removes_the_shuffle_and_every_path_verifies(boxed):
    plain = _plans(boxed, PlannerSettings(stop="early", shortcut=NO_SHORTCUT, repair=NO_REPAIR))
    fixed = _plans(boxed, PlannerSettings(stop="early", shortcut=NO_SHORTCUT))
    for p, f in zip(plain, fixed, strict=True):
        assert p.success and f.success
        assert verify_result(boxed, f).ok
        assert f.path.cusps <= p.path.cusps
        if f.stats.repair is not None:
            before, after = f.stats.repair.cusps_before, f.stats.repair.cusps_after
            assert before == p.path.cusps and after == f.path.cusps
            assert f.stats.repair.outcome in ("guided", "kept", "no guide")
    shuffled = [p.path.cusps for p in plain]
    assert max(shuffled) >= 5  # the lot does make the RRT shuffle
    assert sum(f.path.cusps for f in fixed) < sum(shuffled)
    guided = [f for f in fixed if f.stats.repair is not None and f.stats.repair.outcome == "guided"]
    assert any(f.path.cusps <= 2 for f in guided)


def test_same_seed_same_repaired_path(boxed):
    a, b = (_plans(boxed, PlannerSettings(stop="early", shortcut=NO_SHORTCUT))[1] for _ in range(2))
    assert a.stats.repair == RepairReport("guided", 9, 2)
    np.testing.assert_array_equal(a.path.poses, b.path.poses)


def test_the_repaired_path_ends_on_the_unchanged_target_tree_part(boxed):
    r = _plans(boxed, PlannerSettings(stop="early", shortcut=NO_SHORTCUT))[1]
    plain = _plans(boxed, PlannerSettings(stop="early", shortcut=NO_SHORTCUT, repair=NO_REPAIR))[1]
    assert r.stats.repair.outcome == "guided"
    tree, tree0 = r.path.source != 0, plain.path.source != 0
    # The same target-tree motions (the line the RRT joined), only moved with the new RRT part.
    np.testing.assert_array_equal(r.path.directions[tree], plain.path.directions[tree0])
    np.testing.assert_allclose(r.path.steering[tree], plain.path.steering[tree0])
    np.testing.assert_allclose(r.path.poses[-1], plain.path.poses[-1], atol=0.2)  # both end at the goal
    tail = r.path.directions[tree]
    assert len(tail) > 0 and np.all(tail == tail[0])  # one movement into the slot


@pytest.mark.parametrize("name", ["perpendicular", "parallel", "echelon"])
def test_never_runs_on_the_built_in_lots(name):
    planner = ParkingPlanner(builtin_scenario(name), PlannerSettings(stop="early", shortcut=NO_SHORTCUT))
    assert all(planner.plan(seed).stats.repair is None for seed in range(5))


def test_only_the_model_based_method_is_repaired(monkeypatch):
    # Pretend every path shuffles: the model-based plan is then repaired, basic RRT's never.
    monkeypatch.setattr(cusp_repair, "needed", lambda *a: True)
    lot = perpendicular_lot()
    model = ParkingPlanner(lot, PlannerSettings(stop="early", shortcut=NO_SHORTCUT)).plan(0)
    assert model.success and model.stats.repair is not None
    rrt = ParkingPlanner(lot, PlannerSettings(method="rrt", stop="early", max_steps=20_000)).plan(0)
    assert rrt.success and rrt.stats.repair is None  # seed 0 reaches the goal in 8913 steps


def test_resampled_runs_end_at_their_ends_in_whole_steps():
    # Two runs: forward 0.55 m on an arc in pieces of 0.0917 m, then reverse 0.3 m straight.
    k, n = 0.2, 6
    ds = 0.55 / n
    poses = [np.zeros(3)]
    for _ in range(n):
        x, y, t = poses[-1]
        poses.append(np.array([x + ds * np.cos(t + k * ds / 2), y + ds * np.sin(t + k * ds / 2), t + k * ds]))
    for _ in range(3):
        x, y, t = poses[-1]
        poses.append(np.array([x - 0.1 * np.cos(t), y - 0.1 * np.sin(t), t]))
    poses = np.array(poses)
    dirs = np.array([1] * n + [-1] * 3)
    p, d = resampled(poses, dirs, 0.1)
    assert list(d) == [1] * 6 + [-1] * 3  # round(0.55 / 0.1) = 6 (5.5 rounds to even), 3
    np.testing.assert_allclose(p[5], poses[n], atol=1e-12)  # the first run ends at the cusp
    np.testing.assert_allclose(p[-1], poses[-1], atol=1e-12)
    gaps = np.hypot(*np.diff(np.vstack((poses[:1], p))[:, :2], axis=0).T)
    assert np.all(np.abs(gaps - 0.1) < 0.01)


def test_settings_name_the_bad_field_also_for_a_wrong_type():
    with pytest.raises(ValueError, match="repair.enabled"):
        RepairSettings(enabled="yes")
    with pytest.raises(ValueError, match="repair.max_expansions"):
        RepairSettings(max_expansions="many")
    with pytest.raises(ValueError, match="repair: must be a RepairSettings"):
        PlannerSettings(repair=None)


@pytest.mark.parametrize(
    ("field", "value"),
    [("min_short_runs", 0), ("start_expansions", 0), ("max_expansions", 0),
     ("time_limit_s", 0.0)],
)
def test_settings_name_the_bad_field(field, value):
    with pytest.raises(ValueError, match=f"repair.{field}"):
        RepairSettings(**{field: value})


def test_the_cli_summary_says_what_the_repair_did(boxed, tmp_path):
    path = tmp_path / "boxed.json"
    boxed.save(path)
    out = CliRunner().invoke(main, ["plan", str(path), "--stop", "early", "--seed", "1", "--no-shortcut"])
    assert out.exit_code == 0, out.output
    line = next(x for x in out.output.splitlines() if x.startswith("repair"))
    assert "following a Hybrid A* route" in line and "->" in line


def _dirs(runs: list[int]) -> np.ndarray:
    return np.concatenate([np.full(n, 1 if i % 2 == 0 else -1) for i, n in enumerate(runs)])


def test_it_runs_on_a_shuffle_not_on_a_many_point_turn():
    s, short = RepairSettings(), SmoothingSettings().short_run
    shuffle = _dirs([11, 1, 1, 1, 2, 1, 108, 60])  # the RRT part, then the tree line
    turn = _dirs([280, 31, 18, 14, 49, 32, 60])  # a long route's five-point turn
    assert needed(shuffle, 125, s, short)
    assert not needed(turn, 424, s, short)
    assert not needed(shuffle, 125, RepairSettings(enabled=False), short)
    assert not needed(_dirs([11, 1, 108, 60]), 120, s, short)  # one short run is not a shuffle


def test_the_cli_can_leave_the_repair_out(boxed, tmp_path):
    path = tmp_path / "boxed.json"
    boxed.save(path)
    args = ["plan", str(path), "--stop", "early", "--seed", "1", "--no-repair", "--no-shortcut"]
    out = CliRunner().invoke(main, args)
    assert out.exit_code == 0, out.output
    assert not any(x.startswith("repair") for x in out.output.splitlines())
