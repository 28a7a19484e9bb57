"""The simulated car: the kinematic bicycle model with the actuators a real car has.

Each control tick (``1 / rate_hz`` seconds) the car gets a speed and a steering command. The
steering angle follows its command through a first-order lag (time constant ``steer_lag_s``),
limited to the vehicle's steering rate and angle; the speed follows its command through a
first-order lag (``speed_lag_s``) limited to the vehicle's acceleration and speed. Actuator noise
is a seeded Gaussian offset on the steering (``steer_noise``, redrawn every tick) and a relative
error on the speed (``speed_noise``). Between ticks the rear axle moves on the bicycle model
(``x' = v cos yaw``, ``y' = v sin yaw``, ``yaw' = v tan(steer) / wheelbase``), integrated exactly
on arcs over ``substeps`` pieces of the tick.

The measured pose is the true pose plus Gaussian noise (``pose_noise_xy`` per axis,
``pose_noise_yaw``); the measured speed and steering (wheel odometry) carry the actuators' noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from parkplan.checks import in_range, integer, non_negative, setting, validate
from parkplan.geometry.vehicle import Vehicle


@dataclass(frozen=True)
class CarSettings:
    """The simulated car's control rate, actuator lags and noise (module docstring).

    ``noise`` scales every noise figure at once: :meth:`scaled` (``--noise`` on the command line;
    1 gives 5 cm and 1 degree on the measured pose, 0 a perfect car and sensor).
    """

    rate_hz: float = setting(20.0, in_range(1.0, 1000.0))
    steer_lag_s: float = setting(0.1, non_negative)
    speed_lag_s: float = setting(0.15, non_negative)
    substeps: int = setting(4, integer(1, 100))
    pose_noise_xy: float = setting(0.05, non_negative)
    pose_noise_yaw: float = setting(math.radians(1.0), non_negative)
    steer_noise: float = setting(math.radians(0.3), non_negative)
    speed_noise: float = setting(0.02, non_negative)

    def __post_init__(self) -> None:
        validate(self, "car.")

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def scaled(self, noise: float) -> CarSettings:
        """The same car with every noise figure times ``noise``."""
        if not (math.isfinite(noise) and noise >= 0):
            raise ValueError(f"noise: must be a finite number of at least 0, got {noise}")
        return replace(
            self,
            pose_noise_xy=self.pose_noise_xy * noise,
            pose_noise_yaw=self.pose_noise_yaw * noise,
            steer_noise=self.steer_noise * noise,
            speed_noise=self.speed_noise * noise,
        )


@dataclass
class CarState:
    """The true state: rear-axle pose, signed speed [m/s] and steering angle [rad]."""

    x: float
    y: float
    yaw: float
    v: float = 0.0
    steer: float = 0.0

    @property
    def pose(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw])


@dataclass(frozen=True)
class Measurement:
    """What the car's sensors report: a noisy pose, and the wheels' speed and steering."""

    pose: np.ndarray
    v: float
    steer: float


def _lagged(value: float, command: float, lag: float, dt: float) -> float:
    """One tick of a first-order lag towards ``command``."""
    if lag <= 0:
        return command
    return value + (command - value) * (1.0 - math.exp(-dt / lag))


def _clamp(value: float, low: float, high: float) -> float:
    return min(max(value, low), high)


class Car:
    """The car of one run: its true state, stepped by commands (module docstring)."""

    def __init__(
        self,
        vehicle: Vehicle,
        start: np.ndarray,
        settings: CarSettings,
        rng: np.random.Generator,
        steer: float = 0.0,
    ) -> None:
        self.vehicle, self.s, self.rng = vehicle, settings, rng
        self.state = CarState(float(start[0]), float(start[1]), float(start[2]), 0.0, float(steer))
        self._speed_error = 0.0

    def measure(self) -> Measurement:
        """The noisy pose and the odometry (module docstring)."""
        s, st = self.s, self.state
        noise = self.rng.normal(0.0, 1.0, 3) * np.array([s.pose_noise_xy, s.pose_noise_xy, s.pose_noise_yaw])
        return Measurement(st.pose + noise, st.v, st.steer)

    def step(self, v_cmd: float, steer_cmd: float) -> np.ndarray:
        """Apply the commands for one tick; returns the true poses at the tick's substeps (the
        last is the new pose), for the collision test of the motion."""
        s, veh, st, dt = self.s, self.vehicle, self.state, self.s.dt
        target = _clamp(steer_cmd + self.rng.normal(0.0, s.steer_noise), -veh.max_steer, veh.max_steer)
        rate = veh.max_steer_rate * dt
        steer = _clamp(_lagged(st.steer, target, s.steer_lag_s, dt), st.steer - rate, st.steer + rate)
        self._speed_error = self.rng.normal(0.0, s.speed_noise)
        v_target = _clamp(v_cmd, -veh.max_speed, veh.max_speed) * (1.0 + self._speed_error)
        dv = veh.max_accel * dt
        v = _clamp(_lagged(st.v, v_target, s.speed_lag_s, dt), st.v - dv, st.v + dv)
        poses = self._move(0.5 * (st.v + v), 0.5 * (st.steer + steer), dt)
        st.x, st.y, st.yaw = (float(u) for u in poses[-1])
        st.v, st.steer = v, steer
        return poses

    def _move(self, v: float, steer: float, dt: float) -> np.ndarray:
        """Exact arcs of the bicycle model at speed ``v`` and steering ``steer`` over ``dt``."""
        n = self.s.substeps
        kappa = math.tan(steer) / self.vehicle.wheelbase
        ds = v * dt / n
        out = np.empty((n, 3))
        x, y, yaw = self.state.x, self.state.y, self.state.yaw
        for k in range(n):
            turn = kappa * ds
            if abs(turn) < 1e-9:
                x, y = x + ds * math.cos(yaw), y + ds * math.sin(yaw)
            else:
                x += (math.sin(yaw + turn) - math.sin(yaw)) / kappa
                y -= (math.cos(yaw + turn) - math.cos(yaw)) / kappa
            yaw = math.atan2(math.sin(yaw + turn), math.cos(yaw + turn))
            out[k] = (x, y, yaw)
        return out
