"""The pages in a real browser (headless Chromium): no console errors, the car where the plan is,
scrubbing moves it, and a drag on the planner page brings a new verified plan drawn on screen."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from parkplan.planning.planner import PlannerSettings, plan
from parkplan.viz.pages import write_viewer
from parkplan.world.lots import perpendicular_lot
from parkplan.world.planfile import plan_document

BLUE = np.array([0x1F, 0x77, 0xB4])


@pytest.fixture(scope="module")
def viewer_file(tmp_path_factory):
    sc = perpendicular_lot()
    result = plan(sc, PlannerSettings(stop="early"), seed=2)
    out = tmp_path_factory.mktemp("viewer") / "plan.html"
    write_viewer(out, plan_document(sc, result, {"verified": True}))
    return out, sc, result


def _pixel(page, world_xy) -> np.ndarray:
    """The colour the page shows at a point of the world."""
    sx, sy = page.evaluate("([x, y]) => window.parkplan.toScreen(x, y)", list(world_xy))
    box = page.locator("#world").bounding_box()
    shot = Image.open(io.BytesIO(page.screenshot())).convert("RGB")
    return np.asarray(shot)[int(round(box["y"] + sy)), int(round(box["x"] + sx))].astype(int)


def _car_centre(vehicle, pose) -> np.ndarray:
    mid = vehicle.length / 2 - vehicle.rear_overhang
    return pose[:2] + mid * np.array([np.cos(pose[2]), np.sin(pose[2])])


def _car_side(vehicle, pose) -> np.ndarray:
    """A point of the body a quarter width off its axis (the path runs along the axis)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return _car_centre(vehicle, pose) + 0.25 * vehicle.width * np.array([-s, c])


def test_viewer_plays_the_plan(page, viewer_file):
    path, sc, result = viewer_file
    page.goto(path.as_uri())
    page.wait_for_selector("body[data-ready='1']")
    v = sc.vehicle
    car = np.array(page.evaluate("window.parkplan.seek(0)"))
    np.testing.assert_allclose(car, v.footprint(sc.start), atol=1e-6)
    # the car is drawn there: its fill (blue over white, 55 %) at its centre
    colour = _pixel(page, _car_side(v, sc.start))
    assert np.all(np.abs(colour - (0.55 * BLUE + 0.45 * 252)) < 25), colour
    duration = page.evaluate("window.parkplan.state.duration")
    assert duration == pytest.approx(result.trajectory.duration, abs=1e-6)
    end = np.array(page.evaluate(f"window.parkplan.seek({duration})"))
    assert np.max(np.abs(end - v.footprint(sc.goal))) < 0.1
    assert page.errors == []


def test_slider_and_plots_scrub(page, viewer_file):
    path, sc, _ = viewer_file
    page.goto(path.as_uri())
    page.wait_for_selector("body[data-ready='1']")
    box = page.locator("#slider").bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    state = page.evaluate("window.parkplan.state")
    assert 0.3 * state["duration"] < state["t"] < 0.7 * state["duration"]
    mid = np.array(state["car"])
    assert np.max(np.abs(mid - sc.vehicle.footprint(sc.start))) > 0.5
    plots = page.locator("#plots").bounding_box()
    page.mouse.click(plots["x"] + plots["width"] - 15, plots["y"] + plots["height"] / 2)
    assert page.evaluate("window.parkplan.state.t") > 0.9 * state["duration"]
    before = page.screenshot()
    page.check("#show-target")
    assert page.screenshot() != before  # the target tree drawn
    assert page.errors == []


def test_play_runs_the_clock(page, viewer_file):
    path, _, _ = viewer_file
    page.goto(path.as_uri())
    page.wait_for_selector("body[data-ready='1']")
    page.click("#play")
    page.wait_for_function("window.parkplan.state.t > 0.3")
    assert page.evaluate("window.parkplan.state.playing")
    page.click("#play")
    t = page.evaluate("window.parkplan.state.t")
    page.wait_for_timeout(300)
    assert page.evaluate("window.parkplan.state.t") == t  # paused
    assert page.errors == []


def _drag(page, world_from, world_to, steps=10) -> None:
    box = page.locator("#world").bounding_box()
    a = page.evaluate("([x, y]) => window.parkplan.toScreen(x, y)", list(world_from))
    b = page.evaluate("([x, y]) => window.parkplan.toScreen(x, y)", list(world_to))
    page.mouse.move(box["x"] + a[0], box["y"] + a[1])
    page.mouse.down()
    page.mouse.move(box["x"] + b[0], box["y"] + b[1], steps=steps)
    page.mouse.up()


def test_drag_the_start_brings_a_new_verified_plan(page, server):
    page.goto(server)
    page.wait_for_function(
        "window.parkplan && window.parkplan.state.plans >= 1 && !window.parkplan.state.pending"
    )
    sc = perpendicular_lot()
    first = page.evaluate("window.parkplan.state.plan.poses[0]")
    np.testing.assert_allclose(first, sc.start, atol=1e-9)
    centre = _car_centre(sc.vehicle, sc.start)
    _drag(page, centre, centre + [3.0, -0.4])
    page.wait_for_function("window.parkplan.state.plans >= 2 && !window.parkplan.state.pending")
    start = page.evaluate("window.parkplan.scenario().start")
    moved = np.array([start["x"], start["y"], start["yaw"]])
    np.testing.assert_allclose(moved[:2], sc.start[:2] + [3.0, -0.4], atol=0.1)
    new = page.evaluate("window.parkplan.state.plan")
    assert new["status"] == "success" and new["stats"]["verified"] is True
    np.testing.assert_allclose(new["poses"][0], moved, atol=1e-9)
    car = np.array(page.evaluate("window.parkplan.seek(0)"))  # the car drawn at the new start
    np.testing.assert_allclose(car, sc.vehicle.footprint(moved), atol=1e-6)
    colour = _pixel(page, _car_side(sc.vehicle, moved))
    assert np.all(np.abs(colour - (0.55 * BLUE + 0.45 * 252)) < 25), colour
    assert page.errors == []


def test_turn_handle_and_obstacles(page, server):
    page.goto(server)
    page.wait_for_function(
        "window.parkplan && window.parkplan.state.plans >= 1 && !window.parkplan.state.pending"
    )
    head = np.array(page.evaluate("window.parkplan.headPoint('start')"))
    sc = perpendicular_lot()
    _drag(page, head, sc.start[:2] + 5.0 * np.array([np.cos(0.3), np.sin(0.3)]))
    page.wait_for_function("window.parkplan.state.plans >= 2 && !window.parkplan.state.pending")
    yaw = page.evaluate("window.parkplan.scenario().start.yaw")
    assert yaw == pytest.approx(0.3, abs=0.05)
    plan_doc = page.evaluate("window.parkplan.state.plan")
    assert plan_doc["poses"][0][2] == pytest.approx(yaw) and plan_doc["stats"]["verified"] is True
    n = page.evaluate("window.parkplan.scenario().obstacles.length")
    page.click("#add")
    page.wait_for_function("window.parkplan.state.plans >= 3 && !window.parkplan.state.pending")
    assert page.evaluate("window.parkplan.scenario().obstacles.length") == n + 1
    page.click("#delete")
    page.wait_for_function("window.parkplan.state.plans >= 4 && !window.parkplan.state.pending")
    assert page.evaluate("window.parkplan.scenario().obstacles.length") == n
    assert page.errors == []
