"""The one result type every planner returns: a status, the path or none, and statistics.

Failure is a status, never a different return type (as in OMPL's planner contract).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path as FilePath

import numpy as np

from parkplan.geometry.poses import wrap_array
from parkplan.world.jsonio import dumps
from parkplan.world.trajectory import Trajectory

#: Labels of ``Path.source``: which planner part produced each step.
SOURCE_RRT = 0
SOURCE_TREE = 1
SOURCE_SHORTCUT = 2
_SOURCE_NAMES = {SOURCE_RRT: "rrt", SOURCE_TREE: "tree", SOURCE_SHORTCUT: "shortcut"}


class Status(str, Enum):
    """Why a planner stopped."""

    SUCCESS = "success"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    EMPTY_TARGET_TREE = "empty_target_tree"
    STEP_BUDGET_EXHAUSTED = "step_budget_exhausted"
    TIME_BUDGET_EXHAUSTED = "time_budget_exhausted"


@dataclass(frozen=True)
class Path:
    """A drivable path: poses one motion apart and the motion between each pair.

    Attributes
    ----------
    poses : (N + 1, 3) array
        Rear-axle poses, start first.
    directions : (N,) int array
        +1 forward, -1 reverse, for each step.
    steering : (N,) array
        Front wheel angle of each step [rad].
    source : (N,) int array
        ``SOURCE_RRT``, ``SOURCE_TREE`` (a target-tree line, or a driver's exit,
        :mod:`parkplan.planning.slot_exit`) or ``SOURCE_SHORTCUT`` (a Reeds-Shepp shortcut,
        :mod:`parkplan.planning.shortcut`) for each step.
    """

    poses: np.ndarray
    directions: np.ndarray
    steering: np.ndarray
    source: np.ndarray

    @property
    def n_steps(self) -> int:
        return int(len(self.directions))

    @property
    def length(self) -> float:
        """Driven length [m]: the sum of the arc lengths of the steps."""
        d = np.diff(self.poses, axis=0)
        chord = np.hypot(d[:, 0], d[:, 1])
        half = 0.5 * np.abs(wrap_array(d[:, 2]))
        # Arc length from chord and turned angle: s = chord * (a / 2) / sin(a / 2).
        ratio = np.where(half > 1e-9, half / np.sin(np.maximum(half, 1e-12)), 1.0)
        return float(np.sum(chord * ratio))

    @property
    def cusps(self) -> int:
        """Number of direction changes (forward <-> reverse)."""
        return int(np.count_nonzero(np.diff(self.directions) != 0))

    @property
    def cusps_text(self) -> str:
        """The cusps for people: "1 cusp", "3 cusps"."""
        n = self.cusps
        return f"{n} cusp{'' if n == 1 else 's'}"

    @property
    def max_steer_change(self) -> float:
        """Largest change of steering angle between consecutive steps [rad]."""
        if self.n_steps < 2:
            return 0.0
        return float(np.max(np.abs(np.diff(self.steering))))

    def to_dict(self) -> dict:
        return {
            "poses": self.poses.tolist(),
            "directions": self.directions.astype(int).tolist(),
            "steering": self.steering.tolist(),
            "source": [_SOURCE_NAMES[int(s)] for s in self.source],
        }


@dataclass(frozen=True)
class SearchTree:
    """The tree a planner's search explored (for plots): node poses and each node's parent (-1 at
    the root). The RRT of the model-based planner and of basic RRT; Hybrid A*'s generated nodes."""

    nodes: np.ndarray
    parents: np.ndarray


@dataclass
class PlanStats:
    """What a plan did and what it cost: the figures every planner reports.

    Planners extend it with their own (:class:`~parkplan.planning.planner.PlannerStats`, Hybrid
    A*'s and OMPL's). Times are wall-clock seconds (``time.perf_counter``), taken by
    :meth:`timed` and :meth:`finish` only.

    Attributes
    ----------
    method : str
        The planner: "model", "rrt", "hybrid-astar", "ompl-<planner>".
    stop_reason : str
        Why the planner stopped, in words.
    rrt_steps : int or None
        Search steps: RRT steps, Hybrid A* expansions, OMPL iterations (None where OMPL counts none).
    tree_nodes : int
        Nodes of the explored tree.
    plan_time_s : float
        The search.
    trajectory_time_s : float
        The trajectory stage (:mod:`parkplan.trajectory`), where it ran.
    total_time_s : float
        The plan up to its path, from ``started`` (set when the plan's work began) to
        :meth:`finish`, less ``trajectory_time_s``: the time the paper's Table 1 measures, which
        the trajectory stage after it is not part of.
    """

    method: str
    stop_reason: str = ""
    rrt_steps: int | None = 0
    tree_nodes: int = 0
    plan_time_s: float = 0.0
    trajectory_time_s: float = 0.0
    total_time_s: float = 0.0
    started: float = field(default_factory=time.perf_counter, repr=False, compare=False)

    @contextmanager
    def timed(self, name: str) -> Iterator[None]:
        """Add the seconds the ``with`` block takes to the time field ``name``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            setattr(self, name, getattr(self, name) + time.perf_counter() - t0)

    def finish(self) -> None:
        """Set ``total_time_s``: the seconds since ``started``, less the trajectory stage's."""
        self.total_time_s = time.perf_counter() - self.started - self.trajectory_time_s

    def to_dict(self) -> dict:
        """The plan file's ``stats``: every field but ``started``, by name."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "started"}


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns.

    Attributes
    ----------
    status : Status
        ``SUCCESS`` or the reason for failure.
    path : Path or None
        The path, on success.
    stats : PlanStats
        Steps, nodes, times and the stop reason; each planner's own figures besides.
    search_tree : SearchTree or None
        The RRT tree, for plots.
    target_tree : object or None
        The target tree (:class:`parkplan.planning.target_tree.TargetTree`) used, if any.
    unsmoothed : Path or None
        The path before smoothing, if it was smoothed.
    trajectory : Trajectory or None
        The path timed within the car's limits (:mod:`parkplan.trajectory`), where it was made.
    """

    status: Status
    path: Path | None
    stats: PlanStats
    search_tree: SearchTree | None = None
    target_tree: object | None = None
    unsmoothed: Path | None = None
    trajectory: Trajectory | None = None

    @property
    def success(self) -> bool:
        return self.status is Status.SUCCESS

    def to_dict(self) -> dict:
        """The plan-file form: status, poses, directions, steering, source, the trajectory (or
        null) and stats."""
        out: dict = {"status": self.status.value}
        stats = self.stats.to_dict()
        if self.path is not None:
            out.update(self.path.to_dict())
            stats.update(path_length_m=self.path.length, cusps=self.path.cusps,
                         max_steer_change_rad=self.path.max_steer_change, n_steps=self.path.n_steps)
        else:
            out.update({"poses": [], "directions": [], "steering": [], "source": []})
        tr = self.trajectory
        out["trajectory"] = tr.to_dict() if tr is not None else None
        if tr is not None:
            stats.update(duration_s=tr.duration, gear_changes=tr.gear_changes, max_accel=tr.max_accel,
                         max_steer_rate=tr.max_steer_rate, tpcap_cost=tr.tpcap_cost)
        out["stats"] = stats
        return out

    def save(self, path: str | FilePath, **more_stats: object) -> None:
        """Write the plan as strict JSON, with ``more_stats`` (a verdict, say) among its stats:
        non-finite numbers (an angle or gap that does not exist, the clearance with no obstacle)
        as ``null``."""
        out = self.to_dict()
        out["stats"].update(more_stats)
        FilePath(path).write_text(dumps(out, indent=1) + "\n")


def finished(status: Status, stats: PlanStats, path: Path | None = None, **parts: object) -> PlanResult:
    """The result of a plan that ends here: ``stats`` finished (:meth:`PlanStats.finish`), and the
    parts (``search_tree``, ``target_tree``, ``unsmoothed``) given."""
    stats.finish()
    return PlanResult(status, path, stats, **parts)
