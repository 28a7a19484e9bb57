"""Point pursuit (paper Algorithm 1) against brute force (:mod:`parkplan.geometry.pursuit`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from parkplan.geometry.collision import CollisionChecker, motion_free
from parkplan.geometry.poses import pose_distance
from parkplan.geometry.pursuit import first_free, motions, point_pursuit, pursue, steering_grid, within
from parkplan.geometry.vehicle import Vehicle, arc_step
from parkplan.world.lots import perpendicular_lot

VEHICLE = Vehicle()
KAPPAS = steering_grid(VEHICLE, math.radians(1.0))
MOTIONS = motions(VEHICLE, math.radians(1.0))


def _candidates(start: np.ndarray, target: np.ndarray, allow_reverse: bool = True):
    """Every (direction, k, end pose, distance) of Algorithm 1, forward first."""
    out = []
    for direction in (1, -1) if allow_reverse else (1,):
        for k, kappa in enumerate(KAPPAS):
            end = arc_step(*start, kappa, direction * VEHICLE.step)
            out.append((direction, k, end, pose_distance(*end, *target)))
    return out


def _expected(checker: CollisionChecker, start: np.ndarray, target: np.ndarray):
    """Brute-force Algorithm 1: (ok, direction, k) with the nearest free angle below/above the best."""
    cands = _candidates(start, target)
    direction, best, _, _ = min(cands, key=lambda c: c[3])
    model, s = checker.model, direction * VEHICLE.step

    def free(k: int) -> bool:
        return bool(motion_free(model, *start, KAPPAS[k], s))

    if free(best):
        return True, direction, best
    lo = next((k for k in range(best - 1, -1, -1) if free(k)), None)
    hi = next((k for k in range(best + 1, len(KAPPAS)) if free(k)), None)
    if lo is None and hi is None:
        return False, direction, best
    if lo is None or hi is None:
        return True, direction, lo if hi is None else hi

    def dist(k: int) -> float:
        return pose_distance(*arc_step(*start, KAPPAS[k], s), *target)

    return True, direction, lo if dist(lo) < dist(hi) else hi


def _random_query(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    start = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
    target = start + np.array([*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi)])
    target[2] = math.remainder(target[2], 2 * math.pi)
    return start, target


# --- steering grid ------------------------------------------------------------------------------


@pytest.mark.parametrize("resolution_deg", [0.5, 1.0, 2.0, 7.0, 13.0, 30.0])
def test_steering_grid_is_symmetric_with_zero_and_limits(resolution_deg: float) -> None:
    res = math.radians(resolution_deg)
    kappas = steering_grid(VEHICLE, res)
    assert len(kappas) % 2 == 1
    np.testing.assert_allclose(kappas, -kappas[::-1], rtol=0, atol=1e-15)
    assert kappas[len(kappas) // 2] == 0.0
    assert kappas[0] == pytest.approx(-VEHICLE.max_curvature, rel=1e-15)
    assert kappas[-1] == pytest.approx(VEHICLE.max_curvature, rel=1e-15)
    steer = np.arctan(kappas * VEHICLE.wheelbase)
    assert np.all(np.diff(steer) > 0) and np.all(np.diff(steer) <= res + 1e-12)


@pytest.mark.parametrize("resolution", [0.0, -0.1, float("nan")])
def test_steering_grid_rejects_bad_resolution(resolution: float) -> None:
    with pytest.raises(ValueError, match="steer_resolution"):
        steering_grid(VEHICLE, resolution)


# --- point pursuit ------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("allow_reverse", [True, False])
def test_free_space_pursuit_minimises_papers_distance(seed: int, allow_reverse: bool) -> None:
    rng = np.random.default_rng(seed)
    model = CollisionChecker([], VEHICLE).model
    for _ in range(10):
        start, target = _random_query(rng)
        ok, nx, ny, nyaw, direction, k = point_pursuit(
            model, MOTIONS, *start, *target, allow_reverse
        )
        assert ok
        assert direction in ((1, -1) if allow_reverse else (1,))
        best = min(c[3] for c in _candidates(start, target, allow_reverse))
        assert pose_distance(nx, ny, nyaw, *target) == pytest.approx(best, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(
            (nx, ny, nyaw), arc_step(*start, KAPPAS[k], direction * VEHICLE.step), atol=1e-12
        )


def _blocking_case(rng: np.random.Generator):
    """A query and a 4 mm square obstacle placed just inside a corner of the best motion's end body."""
    start, target = _random_query(rng)
    direction, best, end, _ = min(_candidates(start, target), key=lambda c: c[3])
    corners = VEHICLE.footprint(end)
    centre = corners.mean(axis=0)
    corner = corners[rng.integers(0, 4)]
    point = corner + (centre - corner) * rng.uniform(0.0, 0.01)
    square = point + 0.002 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    return start, target, CollisionChecker([square], VEHICLE), direction, best


@pytest.mark.parametrize("seed", range(10))
def test_blocked_pursuit_takes_nearest_free_angle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    outcomes = set()
    for _ in range(30):
        start, target, checker, direction, best = _blocking_case(rng)
        assert not checker.motion_free(start, math.atan(KAPPAS[best] * VEHICLE.wheelbase), direction)
        ok, nx, ny, nyaw, d, k = point_pursuit(checker.model, MOTIONS, *start, *target, True)
        want_ok, want_dir, want_k = _expected(checker, start, target)
        assert (ok, d, k) == (want_ok, want_dir, want_k)
        if ok:
            assert checker.motion_free(start, math.atan(KAPPAS[k] * VEHICLE.wheelbase), d)
            np.testing.assert_allclose(
                (nx, ny, nyaw), arc_step(*start, KAPPAS[k], d * VEHICLE.step), atol=1e-12
            )
            outcomes.add("below" if k < best else "above")
        else:
            np.testing.assert_array_equal((nx, ny, nyaw), start)
    assert outcomes == {"below", "above"}


def test_pursuit_fails_when_every_angle_in_best_direction_collides() -> None:
    # A wall 3 cm ahead of the front bumper (a 0.1 m motion reaches it; motion_free pads the
    # samples by ~1.7 cm, so closer would block reversing too). The target is ahead: forward is best.
    wall = np.array([[3.73, -3.0], [4.0, -3.0], [4.0, 3.0], [3.73, 3.0]])
    checker = CollisionChecker([wall], VEHICLE)
    start, target = np.array([0.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    ok, nx, ny, nyaw, d, _ = point_pursuit(checker.model, MOTIONS, *start, *target, True)
    assert not ok and d == 1
    assert (nx, ny, nyaw) == (0.0, 0.0, 0.0)
    assert not any(checker.motion_free(start, math.atan(kp * VEHICLE.wheelbase), 1) for kp in KAPPAS)
    assert checker.motion_free(start, 0.0, -1)  # reversing was free, but it is not the best direction


@pytest.mark.parametrize("target", [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)])
def test_pursue_arrives_one_metre_away(target: tuple[float, float, float]) -> None:
    model = CollisionChecker([], VEHICLE).model
    start, goal = np.array([0.0, 0.0, 0.0]), np.array(target)
    identity = np.zeros(3)
    reached, poses, dirs, ks = pursue(
        model, MOTIONS, start, goal, 50, identity, goal, 0.02, 0.02
    )
    assert reached
    assert len(poses) == len(dirs) + 1 == len(ks) + 1
    assert len(dirs) <= 12
    assert np.all(dirs == np.sign(target[0]))
    np.testing.assert_array_equal(poses[0], start)
    assert within(*poses[-1], *goal, 0.02, 0.02)
    for i in range(len(dirs)):
        np.testing.assert_allclose(
            poses[i + 1], arc_step(*poses[i], KAPPAS[ks[i]], dirs[i] * VEHICLE.step), atol=1e-12
        )


def test_pursue_stops_when_blocked() -> None:
    wall = np.array([[4.2, -3.0], [4.5, -3.0], [4.5, 3.0], [4.2, 3.0]])
    model = CollisionChecker([wall], VEHICLE).model
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0])
    reached, poses, dirs, _ = pursue(
        model, MOTIONS, start, goal, 100, np.zeros(3), goal, 0.02, 0.02
    )
    assert not reached
    assert 1 <= len(dirs) <= 10  # it drives up to the wall (0.5 m) and then finds no free motion ahead
    assert np.all(dirs == 1)
    assert CollisionChecker([wall], VEHICLE).pose_free(poses).all()


# --- the angle scan's block test ----------------------------------------------------------------


@njit
def _free_angles(model, kappas, x, y, yaw, s):
    """motion_free of every steering angle (compiled: boxing the model per call from Python is slow)."""
    out = np.empty(kappas.shape[0], dtype=np.bool_)
    for k in range(kappas.shape[0]):
        out[k] = motion_free(model, x, y, yaw, kappas[k], s)
    return out


@pytest.mark.parametrize(
    ("resolution_deg", "step", "margin"),
    [(1.0, 0.1, 0.0), (0.25, 0.1, 0.05), (3.0, 0.4, 0.0), (2.0, 2.5, 0.0)],
)
def test_first_free_matches_angle_by_angle_scan(resolution_deg: float, step: float, margin: float) -> None:
    """``first_free`` (which rules out blocks of angles with one rectangle test) gives the scan's
    answer, one angle after another, from poses pressed against the parked cars and the bounds of
    the built-in perpendicular lot, where long runs of angles collide."""
    vehicle = Vehicle(step=step)
    mo = motions(vehicle, math.radians(resolution_deg))
    sc = perpendicular_lot()
    model = CollisionChecker(sc.obstacles, vehicle, bounds=sc.bounds, margin=margin).model
    rng = np.random.default_rng(7)
    nk = len(mo.kappa)
    checked = long_runs = 0
    while checked < 1500:
        pose = np.array([rng.uniform(-12.0, 12.0), rng.uniform(-1.0, 6.5), rng.uniform(-np.pi, np.pi)])
        if not motion_free(model, *pose, 0.0, 1e-9):  # the start itself must be free
            continue
        s = step * rng.choice((-1, 1))
        free = list(_free_angles(model, mo.kappa, *pose, s))
        if all(free):
            continue
        k = int(rng.integers(0, nk))
        for stop in (-1, nk):
            inc = 1 if stop > k else -1
            want = next((q for q in range(k, stop, inc) if free[q]), -1)
            assert first_free(model, mo, *pose, s, k, stop) == want
            run = (want - k) * inc if want >= 0 else (stop - k) * inc
            long_runs += run >= 8
            checked += 1
    assert long_runs > 100  # the block test had whole blocks of colliding angles to rule out


def test_first_free_matches_the_scan_where_long_steps_shrink_the_block_test_to_nothing() -> None:
    """With 4 m steps and a 7 deg grid the ends of a block of angles differ by more than the body's
    half width, so the block test has no rectangle left to test; ``first_free`` must then test the
    angles one by one. A small post at or near the body's centre at one angle's end makes some
    angles collide."""
    vehicle = Vehicle(step=4.0)
    mo = motions(vehicle, math.radians(7.0))
    nk = len(mo.kappa)
    centre = 0.5 * vehicle.length - vehicle.rear_overhang  # ahead of the rear axle [m]
    rng = np.random.default_rng(11)
    mixed = 0
    for trial in range(300):
        yaw = rng.uniform(-np.pi, np.pi)
        s = 4.0 * rng.choice((-1, 1))
        k = int(rng.integers(0, nk))
        ex, ey, eyaw = arc_step(0.0, 0.0, yaw, mo.kappa[k], s)
        spread = 0.05 if trial % 2 else 1.5
        px, py = np.array([ex, ey]) + centre * np.array([math.cos(eyaw), math.sin(eyaw)])
        px, py = np.array([px, py]) + rng.uniform(-spread, spread, 2)
        h = rng.choice((0.02, 0.1))
        post = np.array([[px - h, py - h], [px + h, py - h], [px + h, py + h], [px - h, py + h]])
        model = CollisionChecker([post], vehicle, clearance=False).model
        free = list(_free_angles(model, mo.kappa, 0.0, 0.0, yaw, s))
        mixed += 0 < sum(free) < nk
        for start in range(nk):
            for stop in (-1, nk):
                inc = 1 if stop > start else -1
                want = next((q for q in range(start, stop, inc) if free[q]), -1)
                assert first_free(model, mo, 0.0, 0.0, yaw, s, start, stop) == want
    assert mixed > 50
