"""Closed-loop runs: parked with noise, and one test per failure mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

import parkplan
from parkplan.sim.car import Car, CarSettings
from parkplan.sim.controller import gear_runs
from parkplan.sim.run import Appearance, Mover, SimSettings, simulate
from parkplan.verify import verify_motion
from parkplan.world.lots import echelon_lot, parallel_lot, perpendicular_lot


def _box(cx: float, cy: float, lx: float, ly: float) -> np.ndarray:
    return np.array(
        [
            [cx - lx / 2, cy - ly / 2],
            [cx + lx / 2, cy - ly / 2],
            [cx + lx / 2, cy + ly / 2],
            [cx - lx / 2, cy + ly / 2],
        ]
    )


def _parked_and_checked(run, scenario) -> None:
    assert run.outcome == "parked", run.reason
    assert run.final_error_xy <= 0.1 and run.final_error_yaw <= math.radians(2.0)
    # the executed states, checked again from the record alone
    assert verify_motion(scenario, run.states[:, :3]).ok
    assert run.verified and run.min_clearance > 0


@pytest.mark.parametrize("lot", [perpendicular_lot, parallel_lot, echelon_lot])
@pytest.mark.parametrize("seed", [0, 1])
def test_parks_with_noise(lot, seed):
    sc = lot()
    run = simulate(sc, SimSettings(), seed=seed)
    _parked_and_checked(run, sc)
    assert run.replans[0].reason == "initial plan"


def test_same_seed_same_run():
    sc = echelon_lot()
    a, b = simulate(sc, seed=5), simulate(sc, seed=5)
    np.testing.assert_array_equal(a.states, b.states)
    c = simulate(sc, seed=6)
    assert not np.array_equal(a.states[: len(c.states)], c.states[: len(a.states)])


def test_car_model_follows_its_limits():
    v = parkplan.Vehicle()
    car = Car(v, np.zeros(3), CarSettings().scaled(0.0), np.random.default_rng(0))
    for _ in range(10):
        car.step(2.5, v.max_steer)
    assert car.state.steer == pytest.approx(min(10 * v.max_steer_rate / 20, v.max_steer))
    assert car.state.v <= 10 * v.max_accel / 20 + 1e-12


def test_gear_runs_split_at_stops():
    sc = parallel_lot()
    tr = parkplan.plan(sc, seed=0).trajectory
    runs = gear_runs(tr)
    assert len(runs) == tr.gear_changes + 1
    assert all(a.direction != b.direction for a, b in zip(runs, runs[1:], strict=False))
    # one stop between two runs
    assert all(np.allclose(a.poses[-1], b.poses[0]) for a, b in zip(runs, runs[1:], strict=False))


def test_car_that_starts_off_its_trajectory_replans():
    sc = perpendicular_lot()
    off = sc.start + np.array([0.6, 0.5, 0.15])
    run = simulate(sc, SimSettings(), seed=0, car_start=off)
    _parked_and_checked(run, sc)
    assert any("error" in r.reason for r in run.replans[1:]), [r.reason for r in run.replans]


def test_obstacle_appearing_on_the_path_makes_it_replan():
    sc = perpendicular_lot()
    first = parkplan.plan(sc, parkplan.PlannerSettings(safety_margin=0.05), seed=0)
    ahead = first.path.poses[len(first.path.poses) // 3]  # on the way, a cone where the car will be
    cone = _box(ahead[0], ahead[1], 0.4, 0.4)
    run = simulate(sc, SimSettings(), seed=0, appearances=(Appearance(1.0, cone),))
    assert run.replans[1].reason == "an obstacle appeared on the path"
    _parked_and_checked(run, sc)
    world = parkplan.Scenario(
        start=sc.start, goal=sc.goal, obstacles=(*sc.obstacles, cone), vehicle=sc.vehicle
    )
    assert verify_motion(world, run.states[:, :3]).ok


def test_a_taken_goal_is_given_up_with_the_reason():
    sc = perpendicular_lot()
    car = _box(sc.goal[0], sc.goal[1] + 1.0, 1.8, 4.5)  # a car parks in our slot
    run = simulate(sc, SimSettings(max_replans=2), seed=0, appearances=(Appearance(1.0, car),))
    assert run.outcome == "gave_up" and "replans" in run.reason
    assert {r.status for r in run.replans[1:]} == {"invalid_goal"}
    assert verify_motion(
        parkplan.Scenario(start=sc.start, goal=sc.goal, obstacles=(*sc.obstacles, car), vehicle=sc.vehicle),
        run.states[:, :3],
    ).ok


def test_a_pedestrian_crossing_makes_it_wait():
    sc = perpendicular_lot()
    alone = simulate(sc, SimSettings(), seed=0)
    ahead = alone.states[len(alone.states) // 4, :3]
    t_there = alone.t[len(alone.states) // 4]
    # 4 m from the car's way, walking at 0.6 m/s: on it a second before the car would pass
    walker = Mover(_box(ahead[0], ahead[1] + 4.0, 0.5, 0.5), (0.0, -0.6), t_there - 4.0 / 0.6 - 1.0, 16.0)
    run = simulate(sc, SimSettings(), seed=0, movers=(walker,))
    _parked_and_checked(run, sc)
    assert run.waits_s > 0.5
    assert "wait" in run.phases


def test_bench_closed_loop_writes_its_table(tmp_path):
    from click.testing import CliRunner

    from parkplan.cli import main

    out = tmp_path / "cl"
    args = ["bench", "--closed-loop", "--scenarios", "echelon,aisle:echelon:1", "--trials", "1",
            "--noise", "1", "--workers", "1", "--out", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    table = (out / "closed_loop.md").read_text()
    assert "| echelon | 1 | no | 1 | 1 (100.0 %) |" in table
    assert "| aisle echelon | 1 | yes | 1 |" in table
    bad = CliRunner().invoke(main, ["bench", "--closed-loop", "--noise", "x", "--out", str(out)])
    assert bad.exit_code == 2 and "--noise" in bad.output
