"""Planning in the goal frame (:mod:`parkplan.world.frames`, :mod:`parkplan.planning.region`): any
frame plans alike."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely

from parkplan.geometry.collision import CollisionChecker
from parkplan.planning.planner import ParkingPlanner, PlannerSettings, plan
from parkplan.planning.region import RegionSettings, sampling_region
from parkplan.verify import verify_result
from parkplan.world.frames import express_in, mirror, move, path_to_frame, points_from, points_to, poses_from
from parkplan.world.lots import echelon_lot, parallel_lot, perpendicular_lot
from parkplan.world.result import Status
from parkplan.world.scenario import Scenario
from tests.shared import NO_SHORTCUT

LOTS = {"perpendicular": perpendicular_lot, "parallel": parallel_lot, "echelon": echelon_lot}
EARLY = PlannerSettings(stop="early", shortcut=NO_SHORTCUT)
FAR = np.array([1.0e9, -2.0e9, 2.1])  # far from the origin and rotated


def test_goal_maps_to_exactly_zero_and_far_points_keep_their_digits() -> None:
    sc = move(perpendicular_lot(), FAR)
    local = express_in(sc, sc.goal)
    assert local.goal.tolist() == [0.0, 0.0, 0.0]
    # Subtracting first: a point 1.5 m ahead of a goal 2e9 m out comes back 1.5 m ahead (to 1e-6).
    ahead = sc.goal[:2] + 1.5 * np.array([math.cos(sc.goal[2]), math.sin(sc.goal[2])])
    np.testing.assert_allclose(points_to(sc.goal, ahead), [[1.5, 0.0]], atol=1e-6)
    pts = np.array([[3.0, -4.0], [0.25, 7.5]])
    frame = np.array([12.0, -3.0, 0.7])
    np.testing.assert_allclose(points_from(frame, points_to(frame, pts)), pts, atol=1e-12)


def test_the_local_problem_does_not_depend_on_the_frame() -> None:
    base = express_in(echelon_lot(), echelon_lot().goal)
    moved = move(echelon_lot(), FAR)
    local = express_in(moved, moved.goal)
    np.testing.assert_allclose(local.start, base.start, atol=1e-6)
    assert len(local.obstacles) == len(base.obstacles)
    for a, b in zip(local.obstacles, base.obstacles, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_rotated_bounds_become_walls_and_still_bound_the_car() -> None:
    lot = perpendicular_lot()
    moved = move(lot, np.array([5.0, 2.0, 0.4]))
    assert moved.bounds is None and len(moved.obstacles) == len(lot.obstacles) + 4
    box = np.array(moved.meta["bounds_box"])
    np.testing.assert_allclose(box, points_from(np.array([5.0, 2.0, 0.4]), np.array(lot.meta.get(
        "bounds_box", [[lot.bounds[0], lot.bounds[2]], [lot.bounds[1], lot.bounds[2]],
                       [lot.bounds[1], lot.bounds[3]], [lot.bounds[0], lot.bounds[3]]]))), atol=1e-9)
    region = sampling_region(moved, express_in(moved, moved.goal))
    w, h = lot.bounds[1] - lot.bounds[0], lot.bounds[3] - lot.bounds[2]
    assert region.is_bounds and region.area == pytest.approx(w * h)
    # A start wholly outside the box (beyond the walls) is refused, as with bounds.
    outside = dataclasses.replace(lot, start=np.array([0.0, 30.0, 0.0]))
    assert plan(outside).status is Status.INVALID_START
    assert plan(move(outside, np.array([5.0, 2.0, 0.4]))).status is Status.INVALID_START
    translated = move(lot, np.array([5.0, 2.0, 0.0]))  # no rotation: bounds kept
    assert translated.bounds == pytest.approx((lot.bounds[0] + 5, lot.bounds[1] + 5, lot.bounds[2] + 2,
                                               lot.bounds[3] + 2))  # fmt: skip


@pytest.mark.parametrize("name", list(LOTS))
def test_far_and_rotated_lot_plans_the_same_path(name: str) -> None:
    lot = LOTS[name]()
    moved = move(lot, FAR)
    for seed in (0, 3):
        a = plan(lot, EARLY, seed=seed)
        b = plan(moved, EARLY, seed=seed)
        assert a.success and b.success
        assert b.stats.rrt_steps == a.stats.rrt_steps
        np.testing.assert_array_equal(b.path.directions, a.path.directions)
        np.testing.assert_allclose(b.path.steering, a.path.steering, atol=1e-9)
        expected = poses_from(FAR, a.path.poses)
        np.testing.assert_allclose(b.path.poses[:, :2], expected[:, :2], rtol=0, atol=2e-6)
        yaw_err = np.abs(np.remainder(b.path.poses[:, 2] - expected[:, 2] + math.pi, 2 * math.pi) - math.pi)
        assert yaw_err.max() < 1e-9
        np.testing.assert_array_equal(b.path.poses[0], moved.start)


@pytest.mark.parametrize("name", list(LOTS))
def test_moved_and_mirrored_lots_verify_in_their_own_frame(name: str) -> None:
    lot = LOTS[name]()
    for sc in (move(lot, np.array([3.0e3, -1.0e3, -1.2])), mirror(lot, (1.0, 2.0), 0.3)):
        r = plan(sc, EARLY, seed=1)
        assert r.success, r.stats.stop_reason
        check = verify_result(sc, r)
        assert check.ok, check.violations
        assert r.stats.slot.kind == name


def test_derived_region_is_bounded_and_moves_with_the_problem() -> None:
    lot = dataclasses.replace(perpendicular_lot(), bounds=None, slot=None)
    s = RegionSettings()
    region = sampling_region(lot, express_in(lot, lot.goal), s)
    local = express_in(lot, lot.goal)
    assert region.origin is None and not region.is_bounds
    for p in (local.start[:2], local.goal[:2]):
        assert np.all(region.lo <= p) and np.all(p <= region.hi)
    pad = s.pad_lengths * lot.vehicle.length + s.pad_fraction * math.dist(lot.start[:2], lot.goal[:2])
    ends = np.vstack((local.start[:2], local.goal[:2]))
    assert np.all(region.lo >= ends.min(axis=0) - pad - 1e-9)
    assert np.all(region.hi <= ends.max(axis=0) + pad + 1e-9)
    moved = move(lot, FAR)
    again = sampling_region(moved, express_in(moved, moved.goal), s)
    np.testing.assert_allclose(again.lo, region.lo, atol=1e-6)
    np.testing.assert_allclose(again.hi, region.hi, atol=1e-6)
    # No obstacles: the start-goal box grown by the pad, then by at most a car length.
    empty = Scenario(start=[-10.0, 4.0, 0.0], goal=[0.0, 0.0, 0.0], obstacles=())
    box = sampling_region(empty, express_in(empty, empty.goal), s)
    assert box.area == pytest.approx((10.0 + 2 * (s.pad_lengths * 4.7 + s.pad_fraction * math.hypot(10, 4)))
                                     * (4.0 + 2 * (s.pad_lengths * 4.7 + s.pad_fraction * math.hypot(10, 4))))


def test_path_back_keeps_directions_and_steering() -> None:
    planner = ParkingPlanner(echelon_lot(), EARLY)
    local = planner.plan_local(2)
    world = planner.to_world(local)
    np.testing.assert_array_equal(world.path.directions, local.path.directions)
    np.testing.assert_array_equal(world.path.steering, local.path.steering)
    back = path_to_frame(local.path, planner.frame)
    np.testing.assert_allclose(back.poses, world.path.poses, atol=1e-12)
    assert verify_result(planner.local, local).ok and verify_result(echelon_lot(), world).ok
    assert world.target_tree.goal == pytest.approx(echelon_lot().goal)
    assert world.search_tree.nodes[0] == pytest.approx(echelon_lot().start)


def test_checker_reuse_only_when_it_fits() -> None:
    lot = echelon_lot()  # rotated goal: the goal frame is not the lot's
    first = ParkingPlanner(lot, EARLY)
    again = ParkingPlanner(lot, EARLY, checker=first.checker)
    assert again.checker is first.checker
    world = CollisionChecker(lot.obstacles, lot.vehicle, lot.bounds)
    other = ParkingPlanner(lot, EARLY, checker=world)
    assert other.checker is not world
    np.testing.assert_array_equal(other.plan(4).path.poses, first.plan(4).path.poses)


def test_samples_stay_in_the_hull_of_the_obstacles() -> None:
    # An L of two walls: the hull cuts the box's empty corner, and samples avoid it.
    walls = (np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 1.0], [0.0, 1.0]]),
             np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 30.0], [0.0, 30.0]]))  # fmt: skip
    sc = Scenario(start=[25.0, 5.0, 0.0], goal=[5.0, 25.0, math.pi / 2], obstacles=walls)
    planner = ParkingPlanner(sc, PlannerSettings(method="rrt"))
    region = planner.region
    assert region.hull is not None and region.area < 0.8 * float(np.prod(region.hi - region.lo))
    samples = region.draw(np.random.default_rng(0), (2000, 4)).reshape(-1, 3)
    assert np.all((samples[:, :2] >= region.lo) & (samples[:, :2] <= region.hi))
    inside = shapely.contains_xy(shapely.Polygon(region.hull), samples[:, 0], samples[:, 1])
    assert inside.mean() > 0.999
    again = region.draw(np.random.default_rng(0), (2000, 4)).reshape(-1, 3)
    np.testing.assert_array_equal(samples, again)  # the seed decides


@pytest.mark.parametrize("scale", [1.0, 30.0, 1.0e9])
def test_frame_maps_are_the_plain_formulas_bit_for_bit(scale: float) -> None:
    # The compiled maps compute "subtract, then rotate" (and back) exactly as the numpy formulas.
    from parkplan.geometry.poses import wrap_array
    from parkplan.world.frames import poses_to

    rng = np.random.default_rng(int(scale) % 97)
    for _ in range(20):
        f = np.array([rng.normal() * scale, rng.normal() * scale, rng.uniform(-4.0, 4.0)])
        p = np.column_stack((rng.normal(size=(200, 2)) * scale, rng.uniform(-7.0, 7.0, 200)))
        p[:4, 2] = [math.pi, -math.pi, 0.0, 3.0 * math.pi]
        c, s = math.cos(f[2]), math.sin(f[2])
        dx, dy = p[:, 0] - f[0], p[:, 1] - f[1]
        into = np.column_stack((c * dx + s * dy, -s * dx + c * dy))
        out = np.column_stack((f[0] + (c * p[:, 0] - s * p[:, 1]), f[1] + (s * p[:, 0] + c * p[:, 1])))
        np.testing.assert_array_equal(points_to(f, p[:, :2]), into)
        np.testing.assert_array_equal(points_from(f, p[:, :2]), out)
        np.testing.assert_array_equal(poses_to(f, p), np.column_stack((into, wrap_array(p[:, 2] - f[2]))))
        np.testing.assert_array_equal(poses_from(f, p), np.column_stack((out, wrap_array(p[:, 2] + f[2]))))


def test_pose_maps_refuse_rows_that_are_not_poses() -> None:
    from parkplan.world.frames import poses_to

    f = np.array([1.0, 2.0, 0.3])
    for bad in (np.ones((2, 4)), np.array([]), np.ones((2, 2))):
        with pytest.raises(ValueError, match="poses"):
            poses_to(f, bad)
    assert poses_to(f, np.zeros((0, 3))).shape == (0, 3)


def test_rigid_image_cleans_vertices_that_rounding_merged() -> None:
    # Polygons moved rigidly are taken unchecked, unless rounding (far out) merged two vertices.
    sc = echelon_lot()
    box = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])
    assert sc._rigid_image((box,)).obstacles[0] is box
    merged = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [4.0, 3.0], [0.0, 3.0]])
    np.testing.assert_array_equal(sc._rigid_image((merged,)).obstacles[0], box)
