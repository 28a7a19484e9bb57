"""The smoother's two passes (:mod:`parkplan.planning.smoothing`): invariants on planned paths.

On this commit perpendicular seeds 8 and 12 (stop="early") turn the car round on the spot in the
aisle (about 40 direction changes raw); the invariants must hold on any seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from parkplan.geometry.collision import motion_free
from parkplan.geometry.poses import angle_diff
from parkplan.geometry.pursuit import pursue
from parkplan.geometry.vehicle import arc_step
from parkplan.planning.cusp_pass import _arrival, _next_arrival, path_for
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.smoothing import SmoothingSettings, smooth
from parkplan.verify import verify_result
from parkplan.world.lots import builtin_scenario
from parkplan.world.result import SOURCE_RRT, SOURCE_TREE
from tests.shared import NO_SHORTCUT

EARLY = PlannerSettings(stop="early", shortcut=NO_SHORTCUT)
CASES = [("perpendicular", (0, 2, 8, 12)), ("parallel", (0, 1)), ("echelon", (0, 3))]


@pytest.fixture(scope="module", params=CASES, ids=[c[0] for c in CASES])
def planned(request):
    name, seeds = request.param
    scenario = builtin_scenario(name)
    planner = ParkingPlanner(scenario, EARLY)
    return scenario, planner, {seed: planner.plan_local(seed) for seed in seeds}


def _kappa(path, wheelbase: float) -> np.ndarray:
    return np.tan(path.steering) / wheelbase


def test_every_motion_is_a_free_one_step_arc_within_the_steering_limit(planned):
    _, planner, results = planned
    v, model = planner.local.vehicle, planner.checker.model
    for r in results.values():
        p = r.path
        assert np.all(np.abs(p.steering) <= v.max_steer + 1e-9)
        assert set(np.unique(p.directions).tolist()) <= {-1, 1}
        for i, kappa in enumerate(_kappa(p, v.wheelbase)):
            s = p.directions[i] * v.step
            assert motion_free(model, *p.poses[i], kappa, s), i
            end = arc_step(*p.poses[i], kappa, s)
            assert np.hypot(end[0] - p.poses[i + 1, 0], end[1] - p.poses[i + 1, 1]) < 1e-9
            assert abs(angle_diff(end[2], p.poses[i + 1, 2])) < 1e-9


def test_verified_same_tree_part_no_more_cusps_bounded_length(planned):
    scenario, planner, results = planned
    for seed, r in results.items():
        world = planner.to_world(r)
        assert verify_result(scenario, world).ok, seed
        raw, p = r.unsmoothed, r.path
        n_tree = int(np.sum(raw.source == SOURCE_TREE))
        assert int(np.sum(p.source == SOURCE_TREE)) == n_tree
        assert np.all(p.source[: p.n_steps - n_tree] == SOURCE_RRT)
        # The target-tree part is replayed motion for motion.
        np.testing.assert_array_equal(p.directions[-n_tree:], raw.directions[-n_tree:])
        np.testing.assert_allclose(p.steering[-n_tree:], raw.steering[-n_tree:], atol=1e-12)
        assert p.cusps <= raw.cusps, seed
        # At most cusp_length (1 m by default) of extra path per direction change removed.
        assert p.length <= raw.length + 1.0 * (raw.cusps - p.cusps) + 1e-6, seed


def test_turning_round_on_the_spot_becomes_a_few_point_turn():
    # Greedy pursuit asked to turn the car round in the aisle shuffles back and forth on the spot
    # (as the RRT part does where it must turn round); the smoother must make that a few-point turn
    # ending where the shuffle ended, within tolerance.
    planner = ParkingPlanner(builtin_scenario("perpendicular"), EARLY)
    model, mo, v = planner.checker.model, planner.motions, planner.local.vehicle
    start, target = np.array([7.46, 1.81, -1.48]), np.array([6.39, 3.13, 1.04])
    _, poses, dirs, ks = pursue(model, mo, start, target, 300, np.zeros(3), target, 0.1, 0.035)
    assert np.count_nonzero(np.diff(dirs)) > 100
    tol_xy, tol_yaw = 0.1, math.radians(2.0)
    sp, sd, sk, n = smooth(model, mo, (poses, dirs, mo.kappa[ks]), len(dirs), poses[-1], (tol_xy, tol_yaw))
    assert n == len(sd) == len(sk) == len(sp) - 1
    assert np.count_nonzero(np.diff(sd)) <= 4
    assert len(sd) < len(dirs)
    assert np.hypot(*(sp[-1, :2] - poses[-1, :2])) <= tol_xy
    assert abs(angle_diff(sp[-1, 2], poses[-1, 2])) <= tol_yaw
    for i in range(len(sd)):
        assert abs(math.atan(sk[i] * v.wheelbase)) <= v.max_steer + 1e-9
        assert motion_free(model, *sp[i], sk[i], sd[i] * v.step)
        np.testing.assert_allclose(arc_step(*sp[i], sk[i], sd[i] * v.step), sp[i + 1], atol=1e-9)


def _smooth_raw(planner: ParkingPlanner, raw, **kw):
    s = planner.settings
    n_rrt = int(np.sum(raw.source == SOURCE_RRT))
    kap = _kappa(raw, planner.local.vehicle.wheelbase)
    return smooth(planner.checker.model, planner.motions, (raw.poses, raw.directions, kap), n_rrt,
                  planner.local.goal, (s.goal_tolerance_xy, s.goal_tolerance_yaw), SmoothingSettings(**kw))


def test_smooth_directly_ends_within_tolerance_and_the_cusp_pass_only_removes_cusps():
    planner = ParkingPlanner(builtin_scenario("perpendicular"), EARLY)
    s = planner.settings
    goal = planner.local.goal
    for seed in (2, 8):
        raw = planner.plan_local(seed).unsmoothed
        for kw in ({"cusps": False}, {}, {"cusp_length": 0.0}):
            poses, dirs, kap, n_head = _smooth_raw(planner, raw, **kw)
            assert np.hypot(*(poses[-1, :2] - goal[:2])) <= s.goal_tolerance_xy + 1e-9
            assert abs(angle_diff(poses[-1, 2], goal[2])) <= s.goal_tolerance_yaw + 1e-9
            assert len(dirs) == len(poses) - 1 == len(kap)
            assert len(dirs) - n_head == int(np.sum(raw.source == SOURCE_TREE))
            if kw.get("cusp_length") == 0.0:  # no extra length allowed: never longer than raw
                assert len(dirs) <= raw.n_steps
        off = _smooth_raw(planner, raw, cusps=False)[1]
        on = _smooth_raw(planner, raw)[1]
        assert np.count_nonzero(np.diff(on)) <= np.count_nonzero(np.diff(off))


def test_deterministic():
    scenario = builtin_scenario("perpendicular")
    a = ParkingPlanner(scenario, EARLY).plan(12)
    b = ParkingPlanner(scenario, EARLY).plan(12)
    np.testing.assert_array_equal(a.path.poses, b.path.poses)
    np.testing.assert_array_equal(a.path.directions, b.path.directions)
    assert math.isfinite(a.path.length)


def test_cusp_pass_arrival_search_matches_pose_by_pose_scan(planned):
    """The cusp pass looks for arrival poses block by block (``cusp_pass._next_arrival``); it must
    find the first pose the pose-by-pose test accepts, from near and far, on every planned path."""
    scenario, planner, runs = planned
    s = planner.settings
    rng = np.random.default_rng(3)
    found = 0
    for result in runs.values():
        raw = result.unsmoothed
        n_rrt = int(np.sum(raw.source == SOURCE_RRT))
        kap = _kappa(raw, scenario.vehicle.wheelbase)
        pa = path_for(raw.poses, raw.directions, kap, n_rrt, planner.local.goal, s.goal_tolerance_xy,
                      s.goal_tolerance_yaw)  # fmt: skip
        for _ in range(400):
            k = int(rng.integers(0, n_rrt + 1))
            scale = 10.0 ** rng.uniform(-3, 0.5)  # 1 mm to 3 m off the path
            x, y = raw.poses[k, :2] + rng.normal(0.0, scale, 2)
            yaw = math.remainder(raw.poses[k, 2] + rng.normal(0.0, 0.01), 2 * math.pi)
            q0 = int(rng.integers(0, n_rrt + 1))
            want = next((q for q in range(q0, n_rrt + 1) if _arrival(pa, x, y, yaw, q)), n_rrt + 1)
            assert _next_arrival(pa, x, y, yaw, q0) == want
            found += want <= n_rrt
    assert found > 50  # arrivals were there to be found, not only misses
