"""Animations of a plan: the car's footprint moving along it, as GIF (Pillow) or MP4 (ffmpeg).

The frame shows the lot, the path coloured by gear, the car's footprint at the frame's time with
an arrow for the direction of travel, and beside it the speed and steering against time with a
cursor at the frame's time. Frames are ``1 / fps`` seconds of plan time apart times ``speedup``,
so ``speedup=1`` plays in real time. Plans without a trajectory play their path at a constant
speed (:mod:`parkplan.viz.timeline`).

MP4 needs an ffmpeg binary: the one on ``PATH``, or the one the ``imageio-ffmpeg`` wheel ships
(``pip install "parkplan[video]"``); without either, :class:`EncoderMissing` says so.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import FancyArrow  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from parkplan.checks import integer, positive, setting, validate  # noqa: E402
from parkplan.viz.plotting import FORWARD, REVERSE, draw_path, draw_scenario, draw_search_tree  # noqa: E402
from parkplan.viz.timeline import Timeline, timeline_of  # noqa: E402
from parkplan.world.planfile import PlanFile  # noqa: E402

FORMATS = (".gif", ".mp4")


class EncoderMissing(RuntimeError):  # noqa: N818 (names what is missing, as FileNotFoundError does)
    """No encoder for the asked format."""


@dataclass(frozen=True)
class AnimationSettings:
    """How an animation is drawn.

    Attributes
    ----------
    fps : int
        Frames per second of the file.
    speedup : float
        Plan seconds per second of animation (1 = real time).
    path_speed : float
        Speed [m/s] at which a plan without a trajectory is played.
    dpi : int
        Resolution of the frames (the figure is 9 x 5 inches).
    target_tree, search_tree : bool
        Draw the target tree's lines and the RRT tree (from the plan file's ``trees``).
    """

    fps: int = setting(10, integer(1, 60))
    speedup: float = setting(1.0, positive)
    path_speed: float = setting(1.0, positive)
    dpi: int = setting(90, integer(30, 300))
    target_tree: bool = False
    search_tree: bool = False

    def __post_init__(self) -> None:
        validate(self)


def ffmpeg_path() -> str | None:
    """An ffmpeg binary: on ``PATH``, else the ``imageio-ffmpeg`` wheel's, else none."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def _check_format(out: FilePath) -> None:
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{out}: the animation file must end in {' or '.join(FORMATS)}")
    if suffix == ".mp4" and ffmpeg_path() is None:
        raise EncoderMissing(
            'MP4 needs ffmpeg: install it (apt install ffmpeg) or pip install "parkplan[video]"; '
            "or write a .gif"
        )


def _write_gif(out: FilePath, frames: list, fps: int) -> None:
    from PIL import Image

    # One palette for every frame (the lot's colours do not change), so frames do not flicker.
    first = Image.fromarray(frames[0]).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    images = [first] + [
        Image.fromarray(f).quantize(palette=first, dither=Image.Dither.NONE) for f in frames[1:]
    ]
    images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0,
                   optimize=False)  # fmt: skip


def _write_mp4(out: FilePath, frames: list, fps: int) -> None:
    import subprocess

    h, w = frames[0].shape[:2]
    cmd = [ffmpeg_path(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", str(fps), "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
           "-pix_fmt", "yuv420p", str(out)]  # fmt: skip
    done = subprocess.run(cmd, input=b"".join(f.tobytes() for f in frames), capture_output=True, check=False)
    if done.returncode != 0:
        raise EncoderMissing(f"ffmpeg failed: {done.stderr.decode(errors='replace').strip()[:300]}")


def frame_times(timeline: Timeline, s: AnimationSettings) -> np.ndarray:
    """Plan times of the frames: every ``speedup / fps`` seconds, the end included, and one
    second of the parked car held at the end."""
    step = s.speedup / s.fps
    times = np.arange(0.0, timeline.duration, step)
    hold = np.full(max(1, s.fps), timeline.duration)
    return np.concatenate((times, hold))


class _Frame:
    """The artists that change from frame to frame, and how they change."""

    def __init__(self, fig, axes, plan: PlanFile, timeline: Timeline) -> None:
        self.timeline, self.vehicle = timeline, plan.scenario.vehicle
        ax, ax_v, ax_s = axes
        self.car = PolygonPatch(self.vehicle.footprint(timeline.poses[0]), closed=True, facecolor=FORWARD,
                                alpha=0.45, edgecolor="k", lw=1.0, zorder=8)  # fmt: skip
        ax.add_patch(self.car)
        self.ax, self.arrow = ax, None
        self.text = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", ha="left", fontsize=8,
                            family="monospace", bbox={"fc": "white", "alpha": 0.85, "lw": 0.5})  # fmt: skip
        self.cursors = [a.axvline(0.0, color="k", lw=0.8) for a in (ax_v, ax_s)]
        self.dots = [a.plot([], [], "o", color="k", ms=4)[0] for a in (ax_v, ax_s)]
        for artist in (self.car, self.text, *self.cursors, *self.dots):
            artist.set_animated(True)  # drawn per frame, not in the background

    def artists(self) -> list:
        """What changes per frame, in drawing order."""
        return [self.car, self.arrow, self.text, *self.cursors, *self.dots]

    def draw(self, time: float) -> None:
        tl = self.timeline
        i = tl.index_at(time)
        pose = tl.pose_at(time)
        v, steer = float(tl.v[i]), float(tl.steer[i])
        forward = v >= 0 if abs(v) > 1e-9 else (i == 0 or tl.v[max(i - 1, 0)] >= 0)
        self.car.set_xy(self.vehicle.footprint(pose))
        self.car.set_facecolor(FORWARD if forward else REVERSE)
        if self.arrow is not None:
            self.arrow.remove()
        sign = 1.0 if forward else -1.0
        reach = self.vehicle.wheelbase * 0.6 * sign
        base = pose[:2] + (self.vehicle.length / 2 - self.vehicle.rear_overhang) * np.array(
            [np.cos(pose[2]), np.sin(pose[2])]
        )
        dx, dy = reach * np.cos(pose[2]), reach * np.sin(pose[2])
        self.arrow = FancyArrow(base[0], base[1], dx, dy, width=0.08, head_width=0.4, head_length=0.35,
                                color="k", zorder=9)
        self.arrow.set_animated(True)
        self.ax.add_patch(self.arrow)
        gear = "D" if forward else "R"
        if abs(v) < 1e-9:
            gear += " (stopped)"
        self.text.set_text(f"t     {time:6.2f} s\nspeed {v:+6.2f} m/s\nsteer {np.degrees(steer):+6.1f} deg\n"
                           f"gear  {gear}")  # fmt: skip
        for cursor in self.cursors:
            cursor.set_xdata([time, time])
        self.dots[0].set_data([time], [v])
        self.dots[1].set_data([time], [np.degrees(steer)])


def _figure(plan: PlanFile, timeline: Timeline, s: AnimationSettings):
    fig = plt.figure(figsize=(9, 5), dpi=s.dpi)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.9, 1.0))
    ax = fig.add_subplot(grid[:, 0])
    ax_v = fig.add_subplot(grid[0, 1])
    ax_s = fig.add_subplot(grid[1, 1], sharex=ax_v)
    sc = plan.scenario
    draw_scenario(ax, sc)
    if s.search_tree and plan.search_tree is not None:
        draw_search_tree(ax, plan.search_tree)
    if s.target_tree:
        for line in plan.target_lines:
            ax.plot(line[:, 0], line[:, 1], color="tab:green", lw=0.5, alpha=0.6)
    if plan.path is not None:
        draw_path(ax, plan.path, sc, outlines=False, junction=False, lw=1.4)
    ax.set_aspect("equal")
    if sc.bounds is not None:
        x0, x1, y0, y1 = sc.bounds
        ax.set_xlim(x0 - 0.5, x1 + 0.5)
        ax.set_ylim(y0 - 0.5, y1 + 0.5)
    ax.set_xlabel("x [m]")
    ax.set_title(f"{sc.name}: {plan.status}", fontsize=9)
    kind = "trajectory" if timeline.timed else f"path at {s.path_speed:g} m/s"
    ax_v.plot(timeline.t, timeline.v, color="tab:blue", lw=1.0)
    ax_v.set_ylabel("speed [m/s]", fontsize=8)
    ax_v.set_title(kind, fontsize=8)
    ax_s.plot(timeline.t, np.degrees(timeline.steer), color="tab:blue", lw=1.0)
    ax_s.set_ylabel("steering [deg]", fontsize=8)
    ax_s.set_xlabel("time [s]", fontsize=8)
    for a in (ax_v, ax_s):
        a.grid(alpha=0.3)
        a.tick_params(labelsize=7)
    fig.tight_layout()
    return fig, (ax, ax_v, ax_s)


def animate_plan(
    plan: PlanFile,
    out: str | FilePath,
    settings: AnimationSettings | None = None,
    progress: Callable[[int, int], None] | None = None,
    timeline: Timeline | None = None,
) -> int:
    """Render ``plan`` to ``out`` (``.gif`` or ``.mp4``); returns the number of frames.

    The lot and the plots are drawn once; each frame restores that background and draws only
    the car, its arrow, the text and the cursors (matplotlib's blitting), which keeps a frame at
    a few milliseconds. ``progress(i, n)`` is called after each frame. Raises
    :class:`EncoderMissing` when the format has no encoder here, ``ValueError`` for a plan
    without a path or another file type. ``timeline`` replaces the plan's own (a simulated run's
    executed states, :mod:`parkplan.sim`).
    """
    s = settings or AnimationSettings()
    out = FilePath(out)
    _check_format(out)
    timeline = timeline or timeline_of(plan, s.path_speed)
    if timeline is None:
        raise ValueError(f"the plan has no path to animate (status {plan.status})")
    times = frame_times(timeline, s)
    fig, axes = _figure(plan, timeline, s)
    frame = _Frame(fig, axes, plan, timeline)
    try:
        frames = _render(fig, frame, times, progress)
    finally:
        plt.close(fig)
    (_write_gif if out.suffix.lower() == ".gif" else _write_mp4)(out, frames, s.fps)
    return len(times)


def _render(fig, frame: _Frame, times: np.ndarray, progress: Callable[[int, int], None] | None) -> list:
    canvas = fig.canvas
    canvas.draw()  # everything but the animated artists
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for k, time in enumerate(times):
        canvas.restore_region(background)
        frame.draw(float(time))
        for artist in frame.artists():
            artist.axes.draw_artist(artist)
        frames.append(np.asarray(canvas.buffer_rgba())[:, :, :3].copy())
        if progress is not None:
            progress(k + 1, len(times))
    return frames
