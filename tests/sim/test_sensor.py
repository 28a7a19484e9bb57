"""The range sensor (sim/sensor.py): exact ranges to known walls, range_m where nothing is hit, the
field of view and ray count kept, the same generator the same scan."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from parkplan.geometry.vehicle import Vehicle
from parkplan.sim.sensor import RangeSensor, SensorSettings, cast, edges_of
from parkplan.world.aisles import aisle_lot

WALL = np.array([[4.0, -20.0], [4.3, -20.0], [4.3, 20.0], [4.0, 20.0]])


def test_a_ray_meets_a_known_wall_at_its_distance_within_the_noise() -> None:
    exact = RangeSensor([WALL], SensorSettings(noise_sd=0.0), mount=0.0)
    scan = exact.scan(np.array([1.0, 0.0, 0.0]), np.random.default_rng(0))
    ahead = np.argmin(np.abs(scan.angles))
    assert scan.hit[ahead] and scan.ranges[ahead] == pytest.approx(3.0, abs=1e-12)
    hit = scan.hit & (np.abs(scan.angles) < 1.0)
    np.testing.assert_allclose(scan.ranges[hit], 3.0 / np.cos(scan.angles[hit]), rtol=1e-12)
    noisy = RangeSensor([WALL], SensorSettings(noise_sd=0.02), mount=0.0).scan(
        np.array([1.0, 0.0, 0.0]), np.random.default_rng(1))  # fmt: skip
    err = noisy.ranges[hit] - scan.ranges[hit]
    assert np.abs(err).max() < 5 * 0.02 and 0.01 < err.std() < 0.03


def test_the_sensor_sits_at_the_body_centre() -> None:
    v = Vehicle()
    sensor = RangeSensor([WALL], SensorSettings(noise_sd=0.0), vehicle=v)
    scan = sensor.scan(np.zeros(3), np.random.default_rng(0))
    np.testing.assert_allclose(scan.origin, [v.center_offset, 0.0])
    assert scan.ranges[np.argmin(np.abs(scan.angles))] == pytest.approx(4.0 - v.center_offset)


def test_nothing_to_hit_gives_range_m_and_no_hit() -> None:
    sensor = RangeSensor([WALL], SensorSettings(range_m=2.0))
    scan = sensor.scan(np.array([-5.0, 0.0, 0.3]), np.random.default_rng(0))
    assert not scan.hit.any() and np.all(scan.ranges == 2.0) and len(scan.points()) == 0
    empty = RangeSensor([]).scan(np.zeros(3), np.random.default_rng(0))
    assert not empty.hit.any() and np.all(empty.ranges == 12.0)


def test_field_of_view_and_ray_count_are_kept() -> None:
    s = SensorSettings(fov_rad=math.pi / 2, rays=31)
    scan = RangeSensor([WALL], s).scan(np.array([0.0, 0.0, 1.0]), np.random.default_rng(0))
    assert len(scan.angles) == 31 and scan.angles.min() == pytest.approx(1.0 - math.pi / 4)
    assert scan.angles.max() == pytest.approx(1.0 + math.pi / 4)
    full = SensorSettings(rays=360).offsets()
    assert len(full) == 360 and np.allclose(np.diff(full), 2 * math.pi / 360)
    with pytest.raises(ValueError, match="sensor.fov_rad"):
        SensorSettings(fov_rad=7.0)
    with pytest.raises(ValueError, match="sensor.rays"):
        SensorSettings(rays=0)


def test_the_same_generator_gives_the_same_scan_and_moving_obstacles_count() -> None:
    sc = aisle_lot("perpendicular", np.random.default_rng(0))
    sensor = RangeSensor(sc.obstacles, vehicle=sc.vehicle)
    a, b = (sensor.scan(sc.start, np.random.default_rng(9)) for _ in range(2))
    np.testing.assert_array_equal(a.ranges, b.ranges)
    c = sensor.scan(sc.start, np.random.default_rng(10))
    assert not np.array_equal(a.ranges[a.hit], c.ranges[c.hit])
    ahead = np.argmin(np.abs(a.angles - sc.start[2]))
    other = a.origin + np.array([[3.0, -1.0], [4.0, -1.0], [4.0, 1.0], [3.0, 1.0]])
    moving = sensor.scan(sc.start, np.random.default_rng(9), moving=[other])
    assert moving.hit[ahead] and moving.ranges[ahead] == pytest.approx(3.0, abs=0.1)


@pytest.mark.parametrize("seed", range(5))
def test_the_first_hit_agrees_with_shapely(seed) -> None:
    rng = np.random.default_rng(seed)
    polys = [np.array([[x, y], [x + 2, y], [x + 2, y + 1], [x, y + 1]])
             for x, y in rng.uniform(-8, 8, size=(10, 2))]  # fmt: skip
    origin, angles = np.zeros(2), rng.uniform(-math.pi, math.pi, size=50)
    got = cast(origin, angles, edges_of(polys), 30.0, chunk=37)  # tiny chunks: the loop is covered
    shapes = shapely.union_all([shapely.Polygon(p) for p in polys])
    for a, r in zip(angles, got, strict=True):
        ray = shapely.LineString([origin, 30.0 * np.array([math.cos(a), math.sin(a)])])
        if shapes.contains(shapely.Point(origin)):
            continue
        meet = ray.intersection(shapes.boundary)
        want = 30.0 if meet.is_empty else shapely.Point(origin).distance(meet)
        assert r == pytest.approx(want, abs=1e-9)
