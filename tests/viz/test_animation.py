"""Animations: frames in real time or sped up, the car where the plan is, clear encoder errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from parkplan.planning.planner import PlannerSettings, plan
from parkplan.trajectory.stage import TrajectorySettings
from parkplan.viz import animation
from parkplan.viz.animation import AnimationSettings, EncoderMissing, animate_plan, frame_times
from parkplan.viz.timeline import timeline_of
from parkplan.world.lots import echelon_lot
from parkplan.world.planfile import plan_document, plan_from_dict


@pytest.fixture(scope="module")
def plan_file():
    sc = echelon_lot()
    return plan_from_dict(
        json.loads(json.dumps(plan_document(sc, plan(sc, PlannerSettings(stop="early"), seed=1))))
    )


@pytest.fixture(scope="module")
def path_only():
    sc = echelon_lot()
    s = PlannerSettings(stop="early", trajectory=TrajectorySettings(enabled=False))
    return plan_from_dict(json.loads(json.dumps(plan_document(sc, plan(sc, s, seed=1)))))


def test_timeline_of_a_trajectory_is_its_samples(plan_file):
    tl = timeline_of(plan_file)
    assert tl.timed
    np.testing.assert_allclose(tl.poses, plan_file.trajectory.poses)
    assert tl.duration == pytest.approx(plan_file.trajectory.duration)


def test_path_without_trajectory_plays_at_constant_speed(path_only):
    tl = timeline_of(path_only, path_speed=2.0)
    assert not tl.timed
    assert tl.duration == pytest.approx(path_only.path.length / 2.0, rel=1e-6)
    assert set(np.unique(np.abs(tl.v[:-1]))) == {2.0}
    np.testing.assert_allclose(tl.pose_at(tl.duration), path_only.path.poses[-1])


def test_frames_follow_the_speedup(plan_file):
    tl = timeline_of(plan_file)
    real = frame_times(tl, AnimationSettings(fps=10))
    fast = frame_times(tl, AnimationSettings(fps=10, speedup=4))
    assert np.all(np.diff(real) >= 0) and real[-1] == pytest.approx(tl.duration)
    moving = int(np.ceil(tl.duration / 0.1 - 1e-9))
    assert len(real) == moving + 10  # and a second of the parked car
    assert len(fast) == int(np.ceil(tl.duration / 0.4 - 1e-9)) + 10


def _car_pixels(frame: np.ndarray) -> int:
    """Pixels of the car's fill (forward blue or reverse orange, at 55 % over white)."""
    r, g, b = (frame[:, :, k].astype(int) for k in range(3))
    blue = (abs(r - 128) < 30) & (abs(g - 172) < 30) & (b > 190)
    orange = (r > 230) & (abs(g - 180) < 30) & (b < 150)
    return int(np.count_nonzero(blue | orange))


def test_gif_shows_the_car_moving(plan_file, tmp_path):
    out = tmp_path / "plan.gif"
    seen = []
    n = animate_plan(
        plan_file, out, AnimationSettings(fps=5, speedup=2, dpi=60), progress=lambda i, m: seen.append(i)
    )
    assert seen == list(range(1, n + 1))
    gif = Image.open(out)
    assert gif.n_frames >= 5
    frames = []
    for k in (0, gif.n_frames - 1):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")))
    assert _car_pixels(frames[0]) > 50 and _car_pixels(frames[1]) > 50
    moved = np.any(frames[0] != frames[1], axis=2)
    assert np.count_nonzero(moved) > 200  # the car is elsewhere at the end


def test_other_formats_are_refused(plan_file, tmp_path):
    with pytest.raises(ValueError, match="must end in .gif or .mp4"):
        animate_plan(plan_file, tmp_path / "plan.avi")


def test_mp4_without_ffmpeg_says_how_to_get_it(plan_file, tmp_path, monkeypatch):
    monkeypatch.setattr(animation, "ffmpeg_path", lambda: None)
    with pytest.raises(EncoderMissing, match="parkplan\\[video\\]"):
        animate_plan(plan_file, tmp_path / "plan.mp4")


def test_mp4_where_ffmpeg_is(plan_file, tmp_path):
    if animation.ffmpeg_path() is None:
        pytest.skip("no ffmpeg here (pip install 'parkplan[video]' ships one)")
    out = tmp_path / "plan.mp4"
    animate_plan(plan_file, out, AnimationSettings(fps=5, speedup=4, dpi=50))
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp" and out.stat().st_size > 5_000


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="fps: must be an integer from 1 to 60"):
        AnimationSettings(fps=0)
    with pytest.raises(ValueError, match="speedup: must be positive"):
        AnimationSettings(speedup=-1.0)
