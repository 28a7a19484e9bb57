"""The cost by which the planner ranks the paths it finds: TPCAP's weights on the time a path needs.

TPCAP (Li et al., IEEE T-IV 2023) scores a parking trajectory with 100 per second of duration and
5 per gear change (beside comfort terms). A path has no time yet, so its time here is the least the
geometry allows: every gear run driven from rest to rest within ``|v| <= max_speed`` and ``|a| <=
max_accel`` (:func:`parkplan.world.trajectory.duration_lower_bound`)::

    cost = time_weight * time + gear_weight * gear changes
    time = sum over gear runs of T(L_run) + sum over gear changes of |phi_after - phi_before| / w
    T(L) = L / v + v / a  if L >= v^2 / a,  else 2 sqrt(L / a)

with ``w`` the steering-rate limit ``max_steer_rate``: at a direction change the car stands while
its wheels turn from the last motion's steering to the next one's, as the trajectory stage
(:mod:`parkplan.trajectory`) drives it at most direction changes. Each gear change so costs a stop,
a start (the bound's ``v / a`` per run) and its wheel turn beside its 5, and a path with fewer moves
wins over a slightly shorter one that shuffles. Steering changes within a run are left out: the
stage mostly drives them at speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from parkplan.checks import non_negative, setting, validate
from parkplan.geometry.vehicle import Vehicle
from parkplan.world.trajectory import arc_lengths


@dataclass(frozen=True)
class CostSettings:
    """Weights of :func:`path_cost` (TPCAP's by default).

    Parameters
    ----------
    time_weight : float
        Cost per second of the path's least rest-to-rest time [1/s].
    gear_weight : float
        Cost per gear change.
    turn_share : float
        Share of the wheel turn at a direction change counted as time at rest (1: all of it).
    """

    time_weight: float = setting(100.0, non_negative)
    gear_weight: float = setting(5.0, non_negative)
    turn_share: float = setting(1.0, non_negative)

    def __post_init__(self) -> None:
        validate(self)

    def turn_rate(self, vehicle: Vehicle) -> float:
        """The steering rate [rad/s] that prices a wheel turn at a direction change (inf: free)."""
        return vehicle.max_steer_rate / self.turn_share if self.turn_share > 0 else math.inf


@njit(cache=True)
def run_time(length: float, max_speed: float, max_accel: float) -> float:
    """Least time [s] to drive a gear run of ``length`` [m] from rest to rest (module docstring)."""
    if length >= max_speed * max_speed / max_accel:
        return length / max_speed + max_speed / max_accel
    return 2.0 * math.sqrt(max(length, 0.0) / max_accel)


def rates(vehicle: Vehicle, settings: CostSettings) -> np.ndarray:
    """Speed, acceleration and the steering rate that prices a wheel turn, for :func:`suffix_runs`."""
    return np.array([vehicle.max_speed, vehicle.max_accel, settings.turn_rate(vehicle)])


@njit(cache=True)
def suffix_runs(dirs: np.ndarray, lengths: np.ndarray, steer: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """For every pose i of a path of motions, the runs of motions i.. as the cost counts them:
    (first direction, 0 at the end; the first run's length; the least time of everything after the
    first run, the wheel turns at its direction changes included; gear changes; steering of motion i)."""
    n = dirs.shape[0]
    out = np.zeros((n + 1, 5))
    for i in range(n - 1, -1, -1):  # backwards: motion i and the rest after it
        out[i, 0], out[i, 4] = dirs[i], steer[i]
        if out[i + 1, 0] == 0 or out[i + 1, 0] == dirs[i]:
            out[i, 1] = out[i + 1, 1] + lengths[i]
            out[i, 2], out[i, 3] = out[i + 1, 2], out[i + 1, 3]
        else:
            out[i, 1] = lengths[i]
            turn = abs(out[i + 1, 4] - steer[i]) / limits[2]
            out[i, 2] = out[i + 1, 2] + run_time(out[i + 1, 1], limits[0], limits[1]) + turn
            out[i, 3] = out[i + 1, 3] + 1
    return out


def tail_cost(row: np.ndarray, limits: np.ndarray, settings: CostSettings) -> float:
    """The cost of the motions one row of :func:`suffix_runs` sums up."""
    time = run_time(row[1], limits[0], limits[1]) + row[2]
    return float(settings.time_weight * time + settings.gear_weight * row[3])


def path_cost(path, vehicle: Vehicle, settings: CostSettings) -> float:
    """The cost of a :class:`~parkplan.world.result.Path` (module docstring); 0 for no motion."""
    if path.n_steps == 0:
        return 0.0
    lim = rates(vehicle, settings)
    runs = suffix_runs(path.directions, arc_lengths(path.poses), path.steering, lim)
    return tail_cost(runs[0], lim, settings)
