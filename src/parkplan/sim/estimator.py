"""The car's own idea of where it is: odometry fused with the noisy pose at a fixed gain.

Each tick the estimate moves by the wheel odometry (the measured speed and steering on the
bicycle model), then steps ``gain`` of the way towards the measured pose (yaw the short way): a
steady-state Kalman filter with a gain chosen, not computed. With independent pose noise of
standard deviation sigma per tick, the estimate's error is about sigma * sqrt(gain / (2 - gain))
(0.12 sigma at the default 0.03), while a slip of the odometry is corrected within about
1 / gain ticks (1.7 s at 20 Hz). At 0.1 (0.23 sigma) the built-in parallel slot, whose plans pass
5-10 cm from the cars, saw 5 collisions in 20 runs at the default noise; at 0.03, none
(2026-12-22, seeds 0-19). The controller steers on this estimate; the run's outcome is judged on the true
pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parkplan.checks import fraction, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.sim.car import Measurement


@dataclass(frozen=True)
class EstimatorSettings:
    """``gain``: the share of the gap to the measured pose closed each tick (1: trust the pose
    measurement alone)."""

    gain: float = setting(0.03, fraction)

    def __post_init__(self) -> None:
        validate(self, "estimator.")


class PoseEstimate:
    """The filtered pose (module docstring)."""

    def __init__(self, first: Measurement, vehicle: Vehicle, settings: EstimatorSettings | None = None,
                 start: np.ndarray | None = None) -> None:  # fmt: skip
        self.s = settings or EstimatorSettings()
        self.vehicle = vehicle
        self.pose = np.array(start if start is not None else first.pose, dtype=float)

    def update(self, m: Measurement, dt: float) -> np.ndarray:
        """Predict with the odometry of the last tick, correct with ``m``; returns the estimate."""
        x, y, yaw = self.pose
        ds = m.v * dt
        kappa = math.tan(m.steer) / self.vehicle.wheelbase
        mid = yaw + 0.5 * kappa * ds
        x, y, yaw = x + ds * math.cos(mid), y + ds * math.sin(mid), yaw + kappa * ds
        g = self.s.gain
        dyaw = math.atan2(math.sin(m.pose[2] - yaw), math.cos(m.pose[2] - yaw))
        x, y, yaw = x + g * (m.pose[0] - x), y + g * (m.pose[1] - y), yaw + g * dyaw
        self.pose = np.array([x, y, math.atan2(math.sin(yaw), math.cos(yaw))])
        return self.pose
