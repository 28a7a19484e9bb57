"""The trajectory stage (:mod:`parkplan.trajectory`): the contract of issue 18 over many plans, and
what the profile, the steering-rate pass and the files do on cases built by hand."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import parkplan
from parkplan.trajectory.profile import caps, knot_speeds, phases, pieces
from parkplan.trajectory.stage import (
    Arrival,
    TrajectorySettings,
    make_trajectory,
    refine,
    step_lengths,
    time_path,
)
from parkplan.verify import verify_path, verify_trajectory
from parkplan.world.result import Path
from parkplan.world.trajectory import (
    COLUMNS,
    duration_lower_bound,
    gear_runs_of,
    tpcap_cost,
    write_tpcap_csv,
)
from tests.shared import NO_SHORTCUT, TPCAP_DIR

LOTS = ("perpendicular", "parallel", "echelon")


@pytest.fixture(scope="module", params=LOTS)
def plans(request):
    """A prepared planner of each built-in lot and twelve of its plans (default settings)."""
    sc = parkplan.builtin_scenario(request.param)
    planner = parkplan.ParkingPlanner(sc)
    return sc, [planner.plan(seed) for seed in range(12)]


def test_every_plan_has_a_verified_trajectory_within_the_limits(plans) -> None:
    sc, results = plans
    v = sc.vehicle
    for r in results:
        tr = r.trajectory
        assert r.success and tr is not None
        check = verify_trajectory(sc, tr)
        assert check.ok, check.violations
        dt = np.diff(tr.t)
        assert np.all(dt > 0) and dt.max() <= 0.1 + 1e-12
        # The contract, checked here without the verifier: held controls, limits, rest.
        np.testing.assert_allclose(tr.v[1:], tr.v[:-1] + tr.a[:-1] * dt, atol=1e-9)
        np.testing.assert_allclose(tr.steer[1:], tr.steer[:-1] + tr.steer_rate[:-1] * dt, atol=1e-9)
        assert np.abs(tr.v).max() <= v.max_speed + 1e-9 and np.abs(tr.a).max() <= v.max_accel + 1e-9
        assert np.abs(tr.steer_rate).max() <= v.max_steer_rate + 1e-9
        assert np.abs(tr.steer).max() <= v.max_steer + 1e-9
        assert tr.v[0] == 0.0 and tr.v[-1] == 0.0
        assert np.all(tr.v[:-1] * tr.v[1:] >= 0)  # a direction change only through a sample at rest
        np.testing.assert_array_equal(tr.poses[0], sc.start)
        assert tr.gear_changes == r.path.cusps


def test_durations_are_near_their_lower_bound(plans) -> None:
    """The median over the lot's plans within 1.35 of the v/a lower bound of the geometry each
    drives (issue 18's target is 1.25 over all three lots, measured by benchmarks/trajectory.py);
    never below it. The driven gear runs are the path's, a little shorter or longer where the
    steering pass smoothed it."""
    sc, results = plans
    ratios = []
    for r in results:
        tr = r.trajectory
        assert tr.duration >= tr.lower_bound - 1e-9
        np.testing.assert_allclose(tr.gear_runs(), gear_runs_of(r.path), rtol=0.05)
        ratios.append(tr.duration / tr.lower_bound)
    assert np.median(ratios) <= 1.35


def test_a_trajectory_measures_the_gear_runs_it_drives() -> None:
    for length in (1.0, 6.25, 20.0):
        n = int(round(length / 0.1))
        poses = np.column_stack((np.linspace(0.0, length, n + 1), np.zeros(n + 1), np.zeros(n + 1)))
        back = poses[::-1][1:]
        gears = np.r_[np.ones(n), -np.ones(n)].astype(np.int64)
        path = Path(np.vstack((poses, back)), gears, np.zeros(2 * n), np.zeros(2 * n, dtype=np.int64))
        sc = parkplan.Scenario(start=path.poses[0], goal=path.poses[-1], obstacles=())
        tr = time_path(path, parkplan.ParkingPlanner(sc).checker.model, sc.vehicle, TrajectorySettings())
        np.testing.assert_allclose(tr.gear_runs(), [length, length], rtol=1e-9)
        assert tr.lower_bound == pytest.approx(2 * duration_lower_bound(np.array([length]), 2.5, 1.0))


def test_a_straight_run_takes_its_lower_bound_exactly() -> None:
    for length in (1.0, 6.25, 20.0):
        n = int(round(length / 0.1))
        poses = np.column_stack((np.linspace(0.0, length, n + 1), np.zeros(n + 1), np.zeros(n + 1)))
        path = Path(poses, np.ones(n, dtype=np.int64), np.zeros(n), np.zeros(n, dtype=np.int64))
        sc = parkplan.Scenario(start=poses[0], goal=poses[-1], obstacles=())
        checker = parkplan.ParkingPlanner(sc).checker
        tr = time_path(path, checker.model, sc.vehicle, TrajectorySettings())
        assert tr.duration == pytest.approx(duration_lower_bound(np.array([length]), 2.5, 1.0), abs=1e-9)
        assert verify_trajectory(sc, tr).ok


def test_a_steering_jump_is_a_stop_with_the_wheels_turned_at_rest() -> None:
    """Two 1 m arcs with 0.5 rad between their steering, more than the stage ramps while moving
    (`ramp_max_steer` 0.3 here): the car stops at the junction and turns the wheels in place at
    the full rate (0.5 rad / 0.5 rad/s = 1 s)."""
    v = parkplan.Vehicle()
    k = np.tan(np.r_[np.zeros(10), np.full(10, 0.5)]) / v.wheelbase
    poses = [np.zeros(3)]
    for kappa in k:
        x, y, yaw = poses[-1]
        poses.append(np.array(parkplan.geometry.vehicle.arc_step(x, y, yaw, kappa, 0.1)))
    path = Path(np.array(poses), np.ones(20, dtype=np.int64), np.arctan(k * v.wheelbase),
                np.zeros(20, dtype=np.int64))  # fmt: skip
    sc = parkplan.Scenario(start=path.poses[0], goal=path.poses[-1], obstacles=())
    settings = TrajectorySettings(steer_pass=False, ramp_max_steer=0.3)
    tr = time_path(path, parkplan.ParkingPlanner(sc).checker.model, v, settings)
    rest = (tr.v[:-1] == 0) & (tr.v[1:] == 0)
    assert np.diff(tr.t)[rest].sum() == pytest.approx(1.0)
    assert np.all(np.abs(tr.steer_rate[:-1][rest]) == pytest.approx(0.5))
    assert tr.duration == pytest.approx(1.0 + 2 * 2.0 * math.sqrt(1.0))  # two 1 m runs rest to rest, 1 s turn
    assert verify_trajectory(sc, tr).ok


def test_profile_speeds_never_exceed_caps_and_start_and_end_at_rest() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(2, 40))
        s = rng.choice((-1.0, 1.0)) * rng.uniform(0.02, 0.1, n)
        kappa = rng.uniform(-0.2, 0.2, n)
        ramped = rng.random(n - 1) < 0.7
        length, k0, k1, dirs, stop = pieces(s, kappa, ramped)
        assert length.sum() == pytest.approx(np.abs(s).sum())
        assert stop[-1] and stop.sum() == 1 + np.count_nonzero(~ramped)
        cap = caps(length, k0, k1, 2.5, 0.5, 2.6)
        knots = knot_speeds(length, cap, stop, 1.0)
        assert knots[0] == 0.0 and knots[-1] == 0.0
        assert np.all(knots[1:] <= cap + 1e-12) and np.all(knots[:-1] <= cap + 1e-12)
        piece, u0, v0, acc, dur = phases(length, cap, knots, 1.0)
        assert np.all(dur >= 0) and np.all(v0 <= cap[piece] + 1e-9)
        # Each piece's phases cover it exactly.
        covered = np.zeros(len(length))
        np.add.at(covered, piece, v0 * dur + 0.5 * acc * dur**2)
        np.testing.assert_allclose(covered, length, atol=1e-9)


def test_the_steering_pass_keeps_run_ends_and_gives_a_path_the_verifier_accepts() -> None:
    sc = parkplan.builtin_scenario("parallel")
    planner = parkplan.ParkingPlanner(sc, parkplan.PlannerSettings(shortcut=NO_SHORTCUT))
    settings = TrajectorySettings()

    def jumps(p: Path) -> int:  # steering changes within a gear too large to ramp: stops
        same = p.directions[1:] == p.directions[:-1]
        return int(np.count_nonzero(same & (np.abs(np.diff(p.steering)) > settings.ramp_max_steer)))

    before = after = 0
    for seed in range(6):
        path = planner.plan_local(seed).path
        new = refine(path, planner.checker.model, sc.vehicle, settings)
        if new is None:
            continue
        def ends(p: Path) -> np.ndarray:  # the poses where a gear run starts or ends
            return p.poses[np.r_[0, np.flatnonzero(np.diff(p.directions)) + 1, p.n_steps]]

        np.testing.assert_allclose(ends(new), ends(path), atol=1e-8)
        assert verify_path(planner.local, new.poses, new.directions, new.steering).ok
        assert jumps(new) <= jumps(path)
        before, after = before + jumps(path), after + jumps(new)
    assert after < before


def test_the_stage_is_deterministic_and_keeps_the_faster_of_with_and_without_the_pass() -> None:
    sc = parkplan.builtin_scenario("perpendicular")
    planner = parkplan.ParkingPlanner(sc)
    path = planner.plan_local(2).path
    model, v = planner.checker.model, sc.vehicle
    a = make_trajectory(path, model, v)
    b = make_trajectory(path, model, v)
    for name in COLUMNS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    without = make_trajectory(path, model, v, TrajectorySettings(steer_pass=False))
    assert a.duration <= without.duration


def test_comfort_profile_uses_a_share_of_the_limits() -> None:
    sc = parkplan.builtin_scenario("echelon")
    r = parkplan.plan(sc, parkplan.PlannerSettings(trajectory=TrajectorySettings(profile="comfort")), seed=0)
    tr = r.trajectory
    assert tr.max_speed <= 0.6 * 2.5 + 1e-9 and tr.max_accel <= 0.6 + 1e-9 and tr.max_steer_rate <= 0.3 + 1e-9
    assert verify_trajectory(sc, tr).ok


def test_baselines_get_verified_trajectories_too() -> None:
    sc = parkplan.builtin_scenario("perpendicular")
    r = parkplan.plan_hybrid_astar(sc)
    assert r.success and r.trajectory is not None and r.stats.trajectory_time_s > 0
    assert verify_trajectory(sc, r.trajectory).ok


def test_no_stage_when_turned_off_and_a_jerk_limit_is_refused() -> None:
    sc = parkplan.builtin_scenario("echelon")
    off = parkplan.plan(sc, parkplan.PlannerSettings(trajectory=TrajectorySettings(enabled=False)), seed=0)
    assert off.trajectory is None
    jerky = replace(sc, vehicle=replace(sc.vehicle, max_jerk=2.0))
    with pytest.raises(ValueError, match="vehicle.max_jerk"):
        parkplan.plan(jerky, seed=0)


def test_the_trajectory_is_in_the_scenario_frame_far_from_the_origin() -> None:
    """TPCAP case 13 lies about 4.5e9 m from the origin; its trajectory is planned in the goal's
    frame and mapped back: it starts exactly at the start and verifies there."""
    if not TPCAP_DIR.is_dir():
        pytest.skip(f"the TPCAP cases are not at {TPCAP_DIR} (../shared beside the checkout)")
    sc = parkplan.tpcap_scenario(TPCAP_DIR / "Case13.csv")
    sc = replace(sc, vehicle=replace(sc.vehicle, max_steer_deg=math.degrees(0.75)))
    r = parkplan.plan(sc, seed=0)
    assert r.success
    np.testing.assert_array_equal(r.trajectory.poses[0], sc.start)
    check = verify_trajectory(sc, r.trajectory)
    assert check.ok, check.violations


def test_tpcap_csv_files(tmp_path) -> None:
    r = parkplan.plan(parkplan.builtin_scenario("echelon"), seed=1)
    short, full = write_tpcap_csv(r.trajectory, tmp_path / "traj.csv")
    rows = np.loadtxt(short, delimiter=",")
    assert rows.shape == (len(r.trajectory.t), 4)
    np.testing.assert_allclose(rows[:, 0], r.trajectory.t, rtol=1e-8, atol=1e-8)
    header = full.read_text().splitlines()[0]
    assert header == ",".join(COLUMNS)
    cols = np.loadtxt(full, delimiter=",", skiprows=1)
    np.testing.assert_allclose(cols[:, 4], r.trajectory.v, atol=1e-8)


def test_tpcap_cost_terms() -> None:
    """Constant speed 2 m/s for 3 s with the wheels at 0.1 rad: 100 tf + 10 phi^2 tf."""
    t = np.array([0.0, 1.5, 3.0])
    z = np.zeros(3)
    tr = parkplan.world.trajectory.Trajectory(t, z, z, z, np.full(3, 2.0), z, np.full(3, 0.1), z)
    assert tpcap_cost(tr) == pytest.approx(100 * 3.0 + 10 * 0.01 * 3.0)


def test_a_trajectory_drifting_out_of_a_tight_goal_is_landed_on_the_path_end() -> None:
    """Ramps drift the trajectory about 0.1 mm from the path's arcs; with a goal tolerance of
    2 micrometres about the path's end, the stage refits the last run so that it lands there."""
    sc = parkplan.builtin_scenario("parallel")
    planner = parkplan.ParkingPlanner(sc)
    path = planner.plan_local(1).path
    model, v = planner.checker.model, sc.vehicle
    loose = make_trajectory(path, model, v)
    end = np.array([loose.x[-1], loose.y[-1], loose.yaw[-1]])
    arrival = Arrival(path.poses[-1:].copy(), 2e-6, 2e-6)
    assert not arrival.reached(*end)  # the drift is larger than this goal
    tight = make_trajectory(path, model, v, arrival=arrival)
    assert arrival.reached(tight.x[-1], tight.y[-1], tight.yaw[-1])
    local = parkplan.Scenario(start=path.poses[0], goal=path.poses[-1], obstacles=planner.local.obstacles,
                              bounds=planner.local.bounds, vehicle=v)  # fmt: skip
    assert verify_trajectory(local, tight, goal_tolerance_xy=2e-6, goal_tolerance_yaw=2e-6).ok


def test_turns_of_a_few_nanoradians_at_rest_keep_the_steering_rate_limit_exactly() -> None:
    """The rate of a sliver turn is a difference of nearly equal angles over a sliver of time,
    which rounds by 1e-8 of itself; the stage clips it to the limit (the verifier allows none)."""
    v = parkplan.Vehicle()
    settings = TrajectorySettings(steer_pass=False, ramp_max_steer=1e-12)
    for change in np.linspace(1e-8, 5e-8, 25):
        steer = np.r_[np.full(10, v.max_steer), np.full(10, v.max_steer - change)]
        k = np.tan(steer) / v.wheelbase
        poses = [np.zeros(3)]
        for kappa in k:
            poses.append(np.array(parkplan.geometry.vehicle.arc_step(*poses[-1], kappa, 0.1)))
        path = Path(np.array(poses), np.ones(20, dtype=np.int64), steer, np.zeros(20, dtype=np.int64))
        sc = parkplan.Scenario(start=path.poses[0], goal=path.poses[-1], obstacles=())
        tr = time_path(path, parkplan.ParkingPlanner(sc).checker.model, v, settings)
        assert np.abs(tr.steer_rate).max() <= v.max_steer_rate
        assert verify_trajectory(sc, tr).ok


def test_a_path_with_a_micrometre_step_is_timed_without_the_pass_and_verifies() -> None:
    # Paths rebuilt from OMPL's states can hold a step of a micrometre (TPCAP case 14, AORRTC seed 0);
    # the steering pass divides by the step lengths, so such a path is timed as it is.
    sc = parkplan.builtin_scenario("echelon")
    path = parkplan.plan(sc, seed=0).path
    i = path.n_steps // 2
    kappa = np.tan(path.steering[i]) / sc.vehicle.wheelbase
    ds = np.hypot(*(path.poses[i + 1, :2] - path.poses[i, :2]))  # about 0.1 m, turned by little
    x, y, yaw = path.poses[i]
    tiny = 1e-6 * path.directions[i]
    if abs(kappa) > 1e-12:
        mid = (x + (math.sin(yaw + kappa * tiny) - math.sin(yaw)) / kappa,
               y - (math.cos(yaw + kappa * tiny) - math.cos(yaw)) / kappa, yaw + kappa * tiny)
    else:
        mid = (x + tiny * math.cos(yaw), y + tiny * math.sin(yaw), yaw)
    assert ds > 0.05
    split = Path(np.insert(path.poses, i + 1, mid, axis=0), np.insert(path.directions, i, path.directions[i]),
                 np.insert(path.steering, i, path.steering[i]), np.insert(path.source, i, path.source[i]))
    tr = parkplan.trajectory_of(sc, split)
    assert verify_trajectory(sc, tr).ok


def test_a_plan_with_a_step_of_a_fraction_of_a_millimetre_gets_the_steering_pass_and_verifies() -> None:
    # Generated lot 54 of seed 0: a Reeds-Shepp word leaves a 0.3 mm step, which the pass's fit
    # (it divides by squared step lengths) cannot take; merged into its neighbour it can.
    from parkplan.world.generate import lots

    sc = lots("perpendicular", 55, seed=0)[54]
    planner = parkplan.ParkingPlanner(sc)
    r = planner.plan(0)
    assert np.abs(step_lengths(r.path)).min() < 1e-3
    local = planner.plan_local(0).path
    assert refine(local, planner.checker.model, sc.vehicle, TrajectorySettings()) is not None
    assert verify_trajectory(sc, r.trajectory).ok and r.trajectory.duration < 1.25 * r.trajectory.lower_bound


@pytest.mark.parametrize("lengths", [[0.1, 0.004], [0.1, 0.1, 0.004], [-0.1, 0.1, 0.1, 0.003]])
def test_a_short_last_step_of_a_run_joins_the_step_before(lengths) -> None:
    """Issue 23 (found by benchmarks/soak.py): ``groups[-2] += groups.pop()`` took its target before
    the pop, so two groups raised IndexError and three or more lost one."""
    from parkplan.trajectory.stage import _merge_short

    s = np.array(lengths)
    poses = np.column_stack((np.cumsum(np.r_[0.0, np.abs(s)]), np.zeros(len(s) + 1), np.zeros(len(s) + 1)))
    merged_poses, merged_s, merged_k = _merge_short(poses, s, np.zeros(len(s)))
    assert len(merged_s) == len(s) - 1
    assert np.isclose(merged_s.sum(), s.sum()) and np.isclose(merged_s[-1], s[-2] + s[-1])
    assert np.array_equal(merged_poses[-1], poses[-1]) and len(merged_poses) == len(merged_s) + 1
