"""Tracking a timed trajectory, forward and in reverse: rear-axle feedback steering and a speed loop.

The trajectory is split into its gear runs (samples between two stops). Each run is tracked
*in space*: the controller projects the estimated rear axle onto the run's polyline, nearest
point within a window ahead of the last one (so it never jumps to another part of the run), and
reads the reference pose, steering and speed there.

Steering is the rear-wheel feedback law of Samson (1992) as given for path tracking by Paden et
al. (2016, section V.B.3): with the lateral error ``e`` (to the left of the reference), the
heading error ``th`` and the reference curvature ``k``, the yaw rate per metre travelled is
``k cos(th) / (1 - k e) - k_heading th - k_lateral e sin(th) / th``, and the steering angle is
``atan(wheelbase * that)``. The errors then decay per metre driven, not per second, which suits
parking: the car corrects as much over a slow metre as over a fast one. Reverse runs are tracked
as a forward run of the mirrored car (heading turned by pi, which negates the lateral error, the
curvature and the steering). Chosen over pure pursuit, whose look-ahead cuts the corners of the
short, sharp runs parking is made of, and over an MPC, whose solver would cost more per tick than
the plan.

The reference curvature is read a little ahead (the travel of ``steer_lag_s``), so that wheels
that lag their command turn in time; and when the wheels are behind their command by more than
``slow_steer_error`` (the steering rate is limited), the speed is cut, to ``min_speed_share`` at
``slow_span`` more, so that the car turns as far per metre as the plan asks (velocity limits from
the steering rate, as production stacks' velocity smoothers apply them).

Speed is the reference speed at the projection, at least ``creep_speed`` (the reference is 0 at a
run's first sample), at most what stops the car at the run's end with ``brake_share`` of the
acceleration limit after the speed lag, but never under ``final_speed`` until the end. At the end
of a run (within ``stop_tolerance``, or past it) the controller commands a stop; once the car
stands, it turns the wheels to the next run's first steering angle (the plan turns them at the
stop too) and drives on. The last run's stop is the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parkplan.checks import non_negative, positive, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.world.trajectory import Trajectory


@dataclass(frozen=True)
class ControllerSettings:
    """Gains and thresholds of the tracking controller (module docstring)."""

    k_lateral: float = setting(1.5, positive)
    k_heading: float = setting(2.4, positive)
    creep_speed: float = setting(0.25, positive)
    final_speed: float = setting(0.08, positive)
    brake_share: float = setting(0.7, positive)
    stop_tolerance: float = setting(0.02, non_negative)
    steer_ready: float = setting(0.03, positive)
    standstill: float = setting(0.01, positive)
    window: int = setting(40, positive)
    steer_lag_s: float = setting(0.1, non_negative)
    slow_steer_error: float = setting(0.03, non_negative)
    slow_span: float = setting(0.15, positive)
    min_speed_share: float = setting(0.2, positive)

    def __post_init__(self) -> None:
        validate(self, "controller.")


@dataclass(frozen=True)
class Run:
    """One gear run of a trajectory: its samples' poses, arc length, reference speed and steering."""

    poses: np.ndarray
    s: np.ndarray
    speed: np.ndarray
    steer: np.ndarray
    direction: int

    @property
    def length(self) -> float:
        return float(self.s[-1])


def gear_runs(tr: Trajectory) -> list[Run]:
    """The trajectory's gear runs, each from the stop before it to the stop after it."""
    sign = np.sign(tr.v).astype(int)
    runs, i, n = [], 0, len(tr.t)
    while i < n:
        if sign[i] == 0:
            i += 1
            continue
        d, j = sign[i], i
        while j < n and sign[j] == d:
            j += 1
        lo, hi = max(i - 1, 0), min(j, n - 1)
        poses = tr.poses[lo : hi + 1]
        seg = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
        runs.append(
            Run(
                poses,
                np.concatenate(([0.0], np.cumsum(seg))),
                np.abs(tr.v[lo : hi + 1]),
                tr.steer[lo : hi + 1].copy(),
                int(d),
            )
        )
        i = j
    return runs


@dataclass(frozen=True)
class Errors:
    """Where the car is against its run: lateral and heading error, arc length done and left."""

    lateral: float
    heading: float
    s: float
    remaining: float
    index: int


@dataclass(frozen=True)
class Command:
    """One tick's command, and what the controller is doing: ``"align"`` (turning the wheels at a
    stop), ``"drive"``, ``"stop"`` (stopping at a run's end) or ``"done"``."""

    v: float
    steer: float
    phase: str


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class Tracker:
    """Follows one trajectory's gear runs in turn (module docstring)."""

    def __init__(
        self,
        trajectory: Trajectory,
        vehicle: Vehicle,
        settings: ControllerSettings | None = None,
        lag_s: float = 0.0,
    ) -> None:
        self.s = settings or ControllerSettings()
        self.vehicle, self.lag = vehicle, lag_s
        self.runs = gear_runs(trajectory)
        self.run, self.index, self.phase = 0, 0, "align"
        self.errors: Errors | None = None
        if not self.runs:
            self.phase = "done"

    @property
    def done(self) -> bool:
        return self.phase == "done"

    def remaining_poses(self) -> np.ndarray:
        """The reference poses still ahead: the rest of this run and every later run."""
        if self.done:
            return np.zeros((0, 3))
        parts = [self.runs[self.run].poses[self.index :]] + [r.poses for r in self.runs[self.run + 1 :]]
        return np.vstack(parts)

    def project(self, pose: np.ndarray) -> Errors:
        """The car at ``pose`` against the current run (module docstring)."""
        run = self.runs[self.run]
        lo, hi = self.index, min(self.index + self.s.window, len(run.poses) - 1)
        d2 = (run.poses[lo : hi + 1, 0] - pose[0]) ** 2 + (run.poses[lo : hi + 1, 1] - pose[1]) ** 2
        i = lo + int(np.argmin(d2))
        self.index = i
        j = min(i, len(run.poses) - 2)
        a, b = run.poses[j], run.poses[j + 1]
        seg = b[:2] - a[:2]
        length = float(np.hypot(*seg))
        f = 0.0 if length < 1e-12 else float(np.clip(np.dot(pose[:2] - a[:2], seg) / length**2, 0.0, 1.0))
        ref_yaw = a[2] + f * _wrap(b[2] - a[2])
        ref = a[:2] + f * seg
        normal = np.array([-math.sin(ref_yaw), math.cos(ref_yaw)])
        lateral = float(np.dot(pose[:2] - ref, normal))
        s_here = run.s[j] + f * length
        if j == len(run.poses) - 2 and f >= 1.0:  # past the end: how far, along the run's heading
            s_here += float(np.dot(pose[:2] - b[:2], [math.cos(b[2]), math.sin(b[2])])) * run.direction
        self.errors = Errors(lateral, _wrap(pose[2] - ref_yaw), s_here, run.length - s_here, j)
        return self.errors

    def _ahead(self, run: Run, e: Errors, v_now: float) -> int:
        """The sample the steering lag will have reached: ``steer_lag_s`` of travel ahead."""
        s_ahead = e.s + abs(v_now) * self.s.steer_lag_s
        return int(min(np.searchsorted(run.s, s_ahead), len(run.s) - 1))

    def _steer(self, run: Run, e: Errors, v_now: float = 0.0) -> float:
        """Rear-wheel feedback (module docstring), for the mirrored car in reverse, with the
        reference curvature read ``steer_lag_s`` ahead so the lagging wheels turn in time."""
        d, veh = run.direction, self.vehicle
        kappa = math.tan(run.steer[max(e.index, self._ahead(run, e, v_now))]) / veh.wheelbase * d
        lateral = e.lateral * d
        th = e.heading
        sinc = math.sin(th) / th if abs(th) > 1e-6 else 1.0
        per_m = kappa * math.cos(th) / max(1.0 - kappa * lateral, 0.2) - self.s.k_heading * th
        per_m -= self.s.k_lateral * lateral * sinc
        steer = math.atan(veh.wheelbase * per_m) * d
        return min(max(steer, -veh.max_steer), veh.max_steer)

    def _speed(self, run: Run, e: Errors, v_now: float) -> float:
        a = self.s.brake_share * self.vehicle.max_accel
        left = e.remaining - abs(v_now) * self.lag - self.s.stop_tolerance
        brake = max(math.sqrt(2.0 * a * max(left, 0.0)), self.s.final_speed)  # reach the end, slowly
        ref = max(float(run.speed[e.index]), self.s.creep_speed)
        return min(ref, brake, self.vehicle.max_speed) * run.direction

    def brake(self, pose: np.ndarray, v_meas: float, steer_meas: float, phase: str = "stop") -> Command:
        """Stop where the car is, still steering along the run while it rolls to a stand: a car
        braking on a curve that froze its wheels would leave the path it was cleared to drive."""
        if self.phase != "drive" or self.done or abs(v_meas) <= self.s.standstill:
            return Command(0.0, steer_meas, phase)
        run = self.runs[self.run]
        return Command(0.0, self._steer(run, self.project(pose), v_meas), phase)

    def path_ahead(self, pose: np.ndarray, distance: float) -> np.ndarray | None:
        """Where the car will be over the next ``distance`` of its run if its present lateral and
        heading errors stay as they are: the run's poses ahead, each moved sideways by the lateral
        error and turned by the heading error; ``None`` while not driving a run."""
        if self.phase != "drive" or self.done:
            return None
        run, e = self.runs[self.run], self.project(pose)
        hi = int(min(np.searchsorted(run.s, e.s + distance, side="right") + 1, len(run.s)))
        ref = run.poses[e.index : hi]
        normal = np.column_stack((-np.sin(ref[:, 2]), np.cos(ref[:, 2])))
        out = np.column_stack((ref[:, :2] + e.lateral * normal, ref[:, 2] + e.heading))
        return np.vstack((pose[None], out))

    def step(self, pose: np.ndarray, v_meas: float, steer_meas: float) -> Command:
        """The command for this tick from the estimated pose and the measured speed and steering."""
        if self.done:
            return Command(0.0, steer_meas, "done")
        run = self.runs[self.run]
        if self.phase == "align":
            if abs(steer_meas - run.steer[0]) > self.s.steer_ready:
                return Command(0.0, float(run.steer[0]), "align")
            self.phase = "drive"
        e = self.project(pose)
        if self.phase == "drive" and e.remaining <= self.s.stop_tolerance + abs(v_meas) * self.lag:
            self.phase = "stop"
        if self.phase == "stop":
            if abs(v_meas) > self.s.standstill:
                return Command(0.0, steer_meas, "stop")
            self.run, self.index = self.run + 1, 0
            if self.run >= len(self.runs):
                self.phase = "done"
                return Command(0.0, steer_meas, "done")
            self.phase = "align"
            return Command(0.0, float(self.runs[self.run].steer[0]), "align")
        steer = self._steer(run, e, v_meas)
        # wheels behind their command: slow down, so the car turns as far per metre as asked
        behind = max(abs(steer - steer_meas) - self.s.slow_steer_error, 0.0) / self.s.slow_span
        share = max(1.0 - behind, self.s.min_speed_share)
        return Command(self._speed(run, e, v_meas) * share, steer, "drive")
