"""The car: a validated parameter set and its exact kinematics (paper Sec. III-A, Fig. 2).

The paper reduces Ackermann steering to one equivalent front wheel angle ``phi`` (the bicycle
model): the rear-axle midpoint moves on a circle of radius ``R = L / tan(phi)``. Eqs. (1)-(4) write
that arc for a car at (0, 0, pi/2); :func:`arc_step` is the general form for any pose, forward
(``direction = +1``) or reverse (``-1``). The paper gives no vehicle dimensions; the defaults are a
typical compact car (wheelbase 2.6 m, length 4.7 m, width 1.8 m, rear overhang 1.0 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from parkplan.checks import in_range, optional, positive, setting, validate
from parkplan.geometry.poses import wrap

#: Curvatures below this are propagated as straight lines (avoids 1/kappa blow-up).
STRAIGHT_KAPPA = 1e-9


@dataclass(frozen=True)
class Vehicle:
    """Car geometry and motion limits (the motion limits default to TPCAP's).

    Parameters
    ----------
    wheelbase : float
        Distance between the axles L [m], 0.01 to 20.
    length : float
        Overall body length [m], 0.01 to 30.
    width : float
        Overall body width [m], 0.01 to 10.
    rear_overhang : float
        Distance from the rear axle to the rear bumper [m], above 0 and at most 10.
    max_steer_deg : float
        Limit of the equivalent front wheel angle |phi| [deg], at least 0.1 and below 90; the paper
        uses 30.
    step : float
        Length of one motion [m], 0.01 to 5; the paper uses 0.1 (V = 0.1 m/s for 1 s).
    max_speed : float
        Limit of the speed |v| of a trajectory [m/s], 0.01 to 100.
    max_accel : float
        Limit of the acceleration |a| [m/s^2], 0.01 to 100.
    max_steer_rate : float
        Limit of the steering rate |d phi / dt| [rad/s], 0.01 to 100.
    max_jerk : float or None
        Limit of the jerk |da / dt| [m/s^3]; None: none. Trajectories do not use it yet: a value is
        accepted and written back, and the trajectory stage refuses to plan with it (it says so).
    """

    # Scale limits (issue 23), from a toy car (the verifier's tests use 2 cm ones) to a lorry: a
    # wheelbase of 1e-300 m made every curvature overflow (a division by zero, and a "success" the
    # verifier refused); a speed limit of 1e-300 m/s would need more trajectory samples than memory.
    wheelbase: float = setting(2.6, in_range(0.01, 20.0))
    length: float = setting(4.7, in_range(0.01, 30.0))
    width: float = setting(1.8, in_range(0.01, 10.0))
    rear_overhang: float = setting(1.0, in_range(0.0, 10.0, open_low=True))
    # below 0.1 deg (a turning radius over 1.5 km) 1e-300 overflowed an integer conversion
    max_steer_deg: float = setting(30.0, in_range(0.1, 90.0, open_high=True))
    # below 1 cm a 10 m target-tree line is over 1,000 motions (0.1 mm took 40 s in one kernel call)
    step: float = setting(0.1, in_range(0.01, 5.0))
    max_speed: float = setting(2.5, in_range(0.01, 100.0))
    max_accel: float = setting(1.0, in_range(0.01, 100.0))
    max_steer_rate: float = setting(0.5, in_range(0.01, 100.0))
    max_jerk: float | None = setting(None, optional(positive))

    def __post_init__(self) -> None:
        validate(self, "vehicle.")
        if self.rear_overhang + self.wheelbase > self.length:
            raise ValueError(
                "vehicle.length: must be at least wheelbase + rear_overhang "
                f"({self.wheelbase + self.rear_overhang:g} m), got {self.length:g} m"
            )

    @property
    def max_steer(self) -> float:
        """Steering limit in radians."""
        return math.radians(self.max_steer_deg)

    @property
    def max_curvature(self) -> float:
        """Largest path curvature of the rear axle, tan(max_steer) / L [1/m]."""
        return math.tan(self.max_steer) / self.wheelbase

    @property
    def min_turning_radius(self) -> float:
        """Smallest turning radius of the rear-axle midpoint [m]."""
        return 1.0 / self.max_curvature

    @property
    def front_overhang(self) -> float:
        """Distance from the front axle to the front bumper [m]."""
        return self.length - self.wheelbase - self.rear_overhang

    @property
    def center_offset(self) -> float:
        """Distance from the rear axle forward to the centre of the body rectangle [m]."""
        return 0.5 * self.length - self.rear_overhang

    def curvature(self, steer: np.ndarray | float) -> np.ndarray | float:
        """Rear-axle curvature for front wheel angle(s) ``steer`` [rad]."""
        return np.tan(steer) / self.wheelbase

    def steer(self, curvature: np.ndarray | float) -> np.ndarray | float:
        """Front wheel angle(s) [rad] that produce ``curvature``."""
        return np.arctan(np.asarray(curvature) * self.wheelbase)

    def to_dict(self) -> dict:
        """The scenario-file form of the vehicle."""
        return {
            "wheelbase": self.wheelbase,
            "length": self.length,
            "width": self.width,
            "rear_overhang": self.rear_overhang,
            "max_steer_deg": self.max_steer_deg,
            "step": self.step,
            "max_speed": self.max_speed,
            "max_accel": self.max_accel,
            "max_steer_rate": self.max_steer_rate,
            "max_jerk": self.max_jerk,
        }

    def footprint(self, pose: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Corners (4, 2) of the body rectangle at ``pose``, counter-clockwise.

        Parameters
        ----------
        pose : array_like
            ``(x, y, yaw)`` of the rear-axle midpoint.
        margin : float
            Grow the rectangle by this much on every side [m].
        """
        x, y, yaw = (float(v) for v in pose)
        front = self.length - self.rear_overhang + margin
        rear = -self.rear_overhang - margin
        half = 0.5 * self.width + margin
        local = np.array([[rear, -half], [front, -half], [front, half], [rear, half]])
        c, s = math.cos(yaw), math.sin(yaw)
        return np.column_stack((x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]))


#: Vehicle preset of the TPCAP benchmark (Li et al., IEEE T-IV 2023; organisers' demo code).
TPCAP_VEHICLE = Vehicle(wheelbase=2.8, length=4.689, width=1.942, rear_overhang=0.929)


@njit(cache=True)
def arc_step(x: float, y: float, yaw: float, kappa: float, s: float):
    """Move a pose along an exact circular arc.

    Parameters
    ----------
    x, y, yaw : float
        Rear-axle pose.
    kappa : float
        Signed curvature tan(phi) / L [1/m]; positive turns left when driving forward.
    s : float
        Signed arc length [m]; negative drives in reverse.

    Returns
    -------
    tuple of float
        The new pose. ``arc_step(*arc_step(p, k, s), k, -s)`` returns ``p``.
    """
    if abs(kappa) < STRAIGHT_KAPPA:
        return x + s * math.cos(yaw), y + s * math.sin(yaw), yaw
    dyaw = kappa * s
    nyaw = yaw + dyaw
    nx = x + (math.sin(nyaw) - math.sin(yaw)) / kappa
    ny = y - (math.cos(nyaw) - math.cos(yaw)) / kappa
    return nx, ny, wrap(nyaw)


@njit(cache=True)
def _propagate_many(poses: np.ndarray, kappas: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    out = np.empty_like(poses)
    for i in range(poses.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = arc_step(
            poses[i, 0], poses[i, 1], poses[i, 2], kappas[i], lengths[i]
        )
    return out


def propagate(
    poses: np.ndarray,
    steer: np.ndarray | float,
    direction: np.ndarray | float,
    vehicle: Vehicle,
    length: float | None = None,
) -> np.ndarray:
    """Propagate an array of poses by one motion each (vectorised :func:`arc_step`).

    Parameters
    ----------
    poses : (N, 3) array
        Start poses.
    steer : float or (N,) array
        Front wheel angles [rad]; broadcast against ``poses``.
    direction : float or (N,) array
        +1 forward, -1 reverse.
    vehicle : Vehicle
        Supplies the wheelbase and, unless ``length`` is given, the motion step.
    length : float, optional
        Arc length of the motion [m]; defaults to ``vehicle.step``.

    Returns
    -------
    (N, 3) array
        End poses.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    n = poses.shape[0]
    kappas = np.broadcast_to(np.tan(np.asarray(steer, dtype=float)) / vehicle.wheelbase, (n,))
    step = vehicle.step if length is None else float(length)
    lengths = np.broadcast_to(np.asarray(direction, dtype=float) * step, (n,))
    return _propagate_many(poses, np.ascontiguousarray(kappas), np.ascontiguousarray(lengths))
