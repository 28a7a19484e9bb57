"""Parking planning (paper Algorithm 5) and basic RRT (Algorithm 2) behind one entry point.

:func:`plan` builds the collision model, checks the start and goal, builds the target tree
(``method="model"``: the imagined tree of the scenario's slot kind; ``method="rrt"``: the goal
alone), grows the RRT in batches, backtracks, smooths the RRT part (Algorithm 4) and appends the
target-tree part. Two stopping rules:

* ``stop="paper"``: check for a connection after every batch of ``batch_steps`` (1000) steps, as
  the paper does, so the step count is a multiple of 1000; among the connections found in the
  batch the one with the shortest path is used;
* ``stop="early"``: stop at the first connection;
* ``stop="anytime"``: go on with batches until ``time_limit_s`` (or ``max_steps``) runs out, build
  the path of every batch's connection (smoothing and shortcut included) and return the cheapest by
  :mod:`parkplan.planning.cost`; the search fails only if it never connected.

Every run is bounded by ``max_steps`` and ``time_limit_s`` and reports why it stopped. The time
limit is one deadline over the whole plan (:mod:`parkplan.budget`): :func:`plan` counts the target
tree and its fall-back searches in it, the RRT kernel reads the clock every 64 steps, and a
connection found with the deadline passed keeps its path unsmoothed (no smoothing, repair or
shortcut starts after the deadline; the trajectory stage always runs). A start from which no
single motion is free (boxed in) is ``invalid_start`` at once, a goal from which none is
``invalid_goal``. Randomness comes only from the ``seed`` (an int or a ``numpy.random.Generator``):
the same seed gives the same path.

Any parking problem. The planner works in the goal's own frame (goal at the origin, yaw 0; see
:mod:`parkplan.world.frames`): the scenario is mapped there rigidly, planned, and the path mapped
back (poses rigidly, directions and steering unchanged), so a problem far from the origin or
rotated plans exactly as it would at the origin. The slot kind comes from the scenario's ``slot``
or, without one, from :func:`parkplan.world.classify.classify` ("open" when no slot encloses the
goal), and the stats report it (``slot``: kind, source "file" or "classifier", and the gaps).

Choices where the paper is silent (all in :class:`PlannerSettings`): goal tolerance 0.1 m and
2 deg; point pursuit's steering grid 1 deg; swept-footprint resolution 0.05 m; free-space samples
uniform over the scenario bounds (or, without bounds, the region of
:mod:`parkplan.planning.region`), rejected while in collision (at most ``sample_tries`` tries).

Beyond the paper: a step whose nearest node cannot move towards the sample tries the next nearest
node (``nearest_alternates``; 0 is the paper's step, which is skipped; :mod:`parkplan.planning.rrt`).
The default (None) gives the model-based method one retry and leaves basic RRT the paper's
Algorithm 2 step for step, the baseline as the paper ran it. In the built-in lots the model-based
planner's nearest node is never stuck that way (same paths with or without); on long routes the
retry saves most of the steps.

Beyond the paper, for the model-based method only: a tracking join
(:mod:`parkplan.planning.tracking`, ``track_motions``, ``track_lead``; 0 motions turns it off).
Where a new RRT node is within the tolerance of a target-tree pose but the line's rest, moved
rigidly onto it, collides, the kernel drives from the node along the line with point pursuit in
the line's direction until a rigid rest from there fits; the tracked motions join the RRT part
(and are smoothed with it). A rigid connection always wins, so the tree and every run whose first
connection is rigid are as without it; with ``stop="paper"`` only batches with no rigid
connection change. ``track_basin_xy`` / ``track_basin_yaw`` (default None: off) also track from
nodes that are only that near a connection candidate.

Beyond the paper, for the model-based method only: where the smoothed RRT part still shuffles
(short runs forward and back), :mod:`parkplan.planning.cusp_repair` gives the smoother's cusp pass
a Hybrid A* route to follow (``settings.repair``); it never runs on the three built-in lots.

Beyond the paper, for the model-based method only: where the target tree needed a multi-move
fallback or has no complete line (a tight slot), :mod:`parkplan.planning.slot_exit` searches for a
driver's exit, few moves each as long as the space allows (``settings.exit``). After smoothing, a
Reeds-Shepp word from the path into the exit replaces the path's end where that trajectory is the
quicker to drive; where the tree has no complete line, the Reeds-Shepp expansions may end in it
too; where the tree has no line at all, one word from the start is tried first and then the RRT is
drawn towards the exit's outer end, joined only by those exact expansions. In a parallel slot the
tree's own search (:func:`~parkplan.planning.target_tree.tree_by_search`) is built only where no
exit is found.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from parkplan import budget
from parkplan.checks import (
    flag,
    fraction,
    in_range,
    instance_of,
    integer,
    non_negative,
    one_of,
    optional,
    positive,
    positive_or_inf,
    setting,
    validate,
)
from parkplan.geometry.collision import CollisionChecker, arcs_free
from parkplan.geometry.poses import compose, mover
from parkplan.geometry.pursuit import motions, within
from parkplan.geometry.replay import replay
from parkplan.geometry.vehicle import Vehicle
from parkplan.planning import cusp_repair, shortcut
from parkplan.planning.connection import Found, no_connection
from parkplan.planning.cost import CostSettings, path_cost
from parkplan.planning.cusp_repair import RepairReport, RepairSettings
from parkplan.planning.region import RegionSettings, SamplingRegion, sampling_region
from parkplan.planning.rrt import Draws, GrowthParams, RRTArrays, grow
from parkplan.planning.shortcut import ShortcutSettings
from parkplan.planning.slot_exit import ExitLine, ExitSettings, exit_model, find_exit, still_free
from parkplan.planning.smoothing import SmoothingSettings, smooth
from parkplan.planning.target_tree import TargetTree, TreeSettings, build_tree, handover, point_tree
from parkplan.trajectory.stage import Arrival, TrajectorySettings, check_trajectory_limits, timed_trajectory
from parkplan.world.classify import ClassifySettings, SlotClass, classify
from parkplan.world.frames import express_in, path_to_frame, poses_from, poses_to
from parkplan.world.result import SOURCE_RRT, SOURCE_TREE, Path, PlanResult, PlanStats, SearchTree, Status
from parkplan.world.scenario import Scenario
from parkplan.world.trajectory import Trajectory, duration_lower_bound, gear_runs_of

METHODS = ("model", "rrt")
STOP_RULES = ("paper", "early", "anytime")
#: The figures of the connection whose path a plan returns (copied from the cheapest, anytime).
_CONNECTION_FIGURES = ("track_motions", "connected_line", "connected_index", "repair", "shortcut_from",
                       "exit_used", "shortcut_tightened")


@dataclass(frozen=True)
class PlannerSettings:
    """Parameters of :func:`plan` (see module docstring). Angles in radians.

    Parameters
    ----------
    method : {"model", "rrt"}
        The model-based planner (Algorithm 5) or basic RRT to the goal point (Algorithm 2).
    stop : {"paper", "early", "anytime"}
        Check for a connection after every batch of ``batch_steps`` (the paper's rule), stop at
        the first, or keep the cheapest path until the time budget runs out.
    batch_steps, max_steps : int
        Steps per batch, and the step budget.
    time_limit_s : float
        Time budget of a plan [s]: of :func:`plan`, preparation included; of
        :meth:`ParkingPlanner.plan`, the search and what follows (the constructor's preparation has a
        budget of its own, the same number).
    target_bias : float
        Probability that a step's sample is the next target-tree node (Algorithm 3; 0.5).
    goal_tolerance_xy, goal_tolerance_yaw : float
        How near the parked pose a path must end [m, rad].
    steer_resolution : float
        Point pursuit's steering grid [rad].
    collision_resolution : float
        Travel between the swept footprint's samples [m].
    safety_margin : float
        Clearance the body keeps from every obstacle [m].
    soft_margin : float
        Further clearance [m] the Reeds-Shepp shortcuts keep where any of them can: words are
        tested with the body grown by it first, and only where none of them is free with the hard
        ``safety_margin`` alone (the RRT part and the target tree keep only the hard margin).
    sample_tries : int
        Free-space samples drawn per step until one is collision-free.
    nearest_alternates : int or None
        Next-nearest nodes a step tries when the nearest cannot move (None: 1 for the model-based
        method, 0, the paper's step, for basic RRT).
    track_motions, track_lead : int
        The tracking join's motion budget (0: off) and how far ahead on the line it aims.
    track_basin_xy, track_basin_yaw : float or None
        Also track from nodes only this near a connection candidate [m, rad] (None: off).
    smooth : bool
        Smooth the RRT part (Algorithm 4 and the cusp pass).
    smoothing, classify, tree, region, repair : settings
        The cusp pass, the slot classifier, target trees, the sampling region and the cusp repair.
    shortcut : ShortcutSettings
        Reeds-Shepp shortcuts into the target tree after smoothing (model-based method;
        :mod:`parkplan.planning.shortcut`).
    exit : ExitSettings
        The driver's exit from a tight slot, offered to the shortcuts (model-based method;
        :mod:`parkplan.planning.slot_exit`).
    cost : CostSettings
        The path cost that ranks shortcuts (:mod:`parkplan.planning.cost`).
    trajectory : TrajectorySettings
        The trajectory stage after smoothing (:mod:`parkplan.trajectory.stage`).
    """

    method: str = setting("model", one_of(*METHODS))
    stop: str = setting("paper", one_of(*STOP_RULES))
    batch_steps: int = setting(1000, integer(1))
    max_steps: int = setting(50_000, integer(1))
    time_limit_s: float = setting(30.0, positive_or_inf)
    target_bias: float = setting(0.5, fraction)
    goal_tolerance_xy: float = setting(0.1, positive)
    goal_tolerance_yaw: float = setting(math.radians(2.0), positive)
    steer_resolution: float = setting(math.radians(1.0), positive)
    collision_resolution: float = setting(0.05, positive)
    # a margin beyond 10 m leaves no lot to plan in (1e20 ran the tree builder for minutes)
    safety_margin: float = setting(0.0, in_range(0.0, 10.0))
    soft_margin: float = setting(0.2, in_range(0.0, 10.0))
    sample_tries: int = setting(8, integer(1))
    nearest_alternates: int | None = setting(None, optional(integer(0)))
    # 0.1 m motions: 1000 is 100 m of tracking
    track_motions: int = setting(60, integer(0, 1000))
    track_lead: int = setting(8, integer(1, 100))
    track_basin_xy: float | None = setting(None, optional(non_negative))
    track_basin_yaw: float | None = setting(None, optional(in_range(0.0, math.pi)))
    smooth: bool = setting(True, flag)
    smoothing: SmoothingSettings = setting(rule=instance_of(SmoothingSettings), factory=SmoothingSettings)
    classify: ClassifySettings = setting(rule=instance_of(ClassifySettings), factory=ClassifySettings)
    tree: TreeSettings = setting(rule=instance_of(TreeSettings), factory=TreeSettings)
    region: RegionSettings = setting(rule=instance_of(RegionSettings), factory=RegionSettings)
    repair: RepairSettings = setting(rule=instance_of(RepairSettings), factory=RepairSettings)
    shortcut: ShortcutSettings = setting(rule=instance_of(ShortcutSettings), factory=ShortcutSettings)
    exit: ExitSettings = setting(rule=instance_of(ExitSettings), factory=ExitSettings)
    cost: CostSettings = setting(rule=instance_of(CostSettings), factory=CostSettings)
    trajectory: TrajectorySettings = setting(rule=instance_of(TrajectorySettings), factory=TrajectorySettings)

    def __post_init__(self) -> None:
        validate(self)
        if (self.track_basin_xy is None) != (self.track_basin_yaw is None):
            raise ValueError("track_basin_xy, track_basin_yaw: give both or neither")


@dataclass
class PlannerStats(PlanStats):
    """:class:`~parkplan.world.result.PlanStats` of the model-based planner and basic RRT.

    Attributes
    ----------
    stop : str
        The stopping rule.
    slot : SlotClass or None
        The slot kind used and the measurements behind it (model method).
    region_area_m2 : float
        Area of the sampling region.
    prepare_time_s, tree_time_s : float
        The collision model and target tree (the one-time cost of a :class:`ParkingPlanner`), and
        of that the target tree; counted in ``total_time_s`` by :func:`plan`, not by
        :meth:`ParkingPlanner.plan`.
    target_lines, target_nodes, target_lines_dropped : int
        The target tree's lines, nodes, and strategy lines that could not be made free.
    target_strategy : str
        "single", "shuffle-k" or "search-k" (:class:`~parkplan.planning.target_tree.TargetTree`).
    smooth_time_s : float
        Smoothing, the join and the cusp repair.
    track_motions : int
        Motions of a tracking join (0: a rigid connection).
    connected_line, connected_index : int or None
        The target line joined and the pose its rest starts from (line ``-1 - k``: the driver's
        exit ``k``, joined by a Reeds-Shepp word).
    repair : RepairReport or None
        What the cusp repair did, where it ran; ``repair_time_s`` its time (in ``smooth_time_s``).
    shortcut_from : int or None
        The pose of the smoothed path from which a Reeds-Shepp shortcut replaced the rest (0: the
        start; None: none was cheaper); ``shortcut_time_s`` the search's time (in ``smooth_time_s``),
        with the trajectory-stage runs that compare the timed turning radii
        (:class:`~parkplan.planning.shortcut.ShortcutSettings`).
    shortcut_tightened : int
        Stretches of the path then replaced by cheaper words (:func:`parkplan.planning.shortcut.tighten`).
    path_cost : float or None
        The returned path's cost (:mod:`parkplan.planning.cost`).
    connections : int
        Connections whose paths were built and compared (``stop="anytime"``; 0 otherwise).
    exit_moves : int or None
        Moves of the driver's exit (:mod:`parkplan.planning.slot_exit`) inside the slot, where one
        was found; ``exit_time_s`` the search's time (in ``tree_time_s``); ``exit_used``: the
        path ends with it.
    """

    stop: str = "paper"
    slot: SlotClass | None = None
    region_area_m2: float = 0.0
    prepare_time_s: float = 0.0
    tree_time_s: float = 0.0
    target_lines: int = 0
    target_nodes: int = 0
    target_lines_dropped: int = 0
    target_strategy: str = ""
    smooth_time_s: float = 0.0
    track_motions: int = 0
    connected_line: int | None = None
    connected_index: int | None = None
    repair: RepairReport | None = None
    repair_time_s: float = 0.0
    shortcut_from: int | None = None
    shortcut_tightened: int = 0
    connections: int = 0
    shortcut_time_s: float = 0.0
    path_cost: float | None = None
    exit_moves: int | None = None
    exit_time_s: float = 0.0
    exit_used: bool = False

    def to_dict(self) -> dict:
        """The plan file's ``stats``: the slot's and the repair's figures flattened (``slot_class``,
        ``slot_source``, ..., ``repair``, ``repair_cusps``)."""
        out = super().to_dict()
        slot, repair = out.pop("slot"), out.pop("repair")
        if slot is not None:
            out.update(slot.to_dict())
        out.update(repair.to_dict() if repair is not None else {"repair": None, "repair_cusps": None})
        return out


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    """The generator of ``seed``: a non-negative int, a Generator (used as is) or None (fresh entropy)."""
    if seed is None or isinstance(seed, np.random.Generator):
        return np.random.default_rng(seed)  # a Generator comes back unaltered
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed: must be a non-negative integer, a numpy Generator or None, got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed: must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(seed)


class ParkingPlanner:
    """A prepared parking problem: collision model and target tree, built once, planned many times.

    Building the target tree (the imagination of Algorithm 5) depends only on the scenario and the
    settings, so a user who plans the same problem with many seeds (benchmarks, data generation)
    builds it once here and calls :meth:`plan` per seed.

    The work happens in the goal frame (module docstring): ``local`` is the scenario there,
    ``checker``, ``target`` and ``region`` are in that frame, ``target_world`` is the target tree
    mapped back; results are returned in the scenario's frame.

    Parameters
    ----------
    scenario : Scenario
        World, car, start and goal. Without ``scenario.slot`` the model-based method classifies
        the goal (:func:`parkplan.world.classify.classify`).
    settings : PlannerSettings, optional
        Method, stopping rule, budgets and tolerances.
    checker : CollisionChecker, optional
        Reuse a checker: one built for ``scenario`` (it is used when the goal frame is the
        scenario's own, i.e. the goal is at the origin with yaw 0) or the ``checker`` of an earlier
        planner of the same scenario; any other checker is ignored and a new one built.

    Examples
    --------
    >>> from parkplan.world.lots import echelon_lot
    >>> planner = ParkingPlanner(echelon_lot())
    >>> [planner.plan(seed).status.value for seed in range(2)]
    ['success', 'success']
    """

    def __init__(
        self,
        scenario: Scenario,
        settings: PlannerSettings | None = None,
        checker: CollisionChecker | None = None,
        _deadline: float | None = None,
    ) -> None:
        s = self.settings = settings or PlannerSettings()
        check_trajectory_limits(scenario.vehicle, s.trajectory)
        self.stats = PlannerStats(method=s.method, stop=s.stop)  # what every plan of it starts from
        deadline = budget.deadline_in(s.time_limit_s) if _deadline is None else _deadline
        with self.stats.timed("prepare_time_s"), budget.until(deadline):
            self._prepare(scenario, checker)

    def replan(self, pose: np.ndarray, obstacles: tuple | list | None = None,
               seed: int | np.random.Generator | None = None) -> PlanResult:  # fmt: skip
        """Plan again from ``pose`` (scenario frame), reusing what is still valid.

        The goal is unchanged, so the target tree is kept. With ``obstacles`` (the world's
        polygons, scenario frame, replacing the scenario's) the collision model is built for them
        and each target-tree line is cut back to the part next to the goal that is still free:
        a new obstacle that blocks the outer end of a line leaves its inner nodes usable. The
        planner then holds the new start (and obstacles): the next :meth:`plan` or ``replan``
        starts from there. ``stats.prepare_time_s`` of the result is this update's time.

        Examples
        --------
        >>> from parkplan.world.lots import echelon_lot
        >>> planner = ParkingPlanner(echelon_lot(), PlannerSettings(stop="early"))
        >>> first = planner.plan(0)
        >>> planner.replan(first.path.poses[30], seed=0).status.value
        'success'
        """
        started = time.perf_counter()
        pose = np.asarray(pose, dtype=float).reshape(3)
        old = self.scenario
        changed = obstacles is not None and not _same_polygons(obstacles, old.obstacles)
        self.stats = replace(self.stats, prepare_time_s=0.0)
        with self.stats.timed("prepare_time_s"), budget.until(started + self.settings.time_limit_s):
            if changed or self.target is None:
                moved = replace(old, start=pose, obstacles=tuple(obstacles) if changed else old.obstacles)
                self._prepare(moved, None, reuse=self.target)
            else:
                self._move_start(old.with_start(pose))
        rejoined = self._rejoin(started)
        return rejoined if rejoined is not None else self._plan(seed, started)

    def move_start(self, start: np.ndarray) -> None:
        """Start from ``start`` (scenario frame) in the unchanged world: the collision model, the
        target tree and the driver's exit are kept, and :meth:`plan` then gives the plan that a
        planner prepared for the scenario with this start would (the same seed, the same path).
        ``stats.prepare_time_s`` becomes this update's time.

        Examples
        --------
        >>> from parkplan.world.lots import echelon_lot
        >>> planner = ParkingPlanner(echelon_lot())
        >>> planner.move_start(echelon_lot().start + [0.5, 0.0, 0.0])
        >>> planner.plan(0).status.value
        'success'
        """
        started = time.perf_counter()
        scenario = self.scenario.with_start(start)
        self.stats = replace(self.stats, prepare_time_s=0.0)
        with self.stats.timed("prepare_time_s"), budget.until(started + self.settings.time_limit_s):
            if self.target is None:  # the last start was refused before the tree was built
                self._prepare(scenario, self.checker)
            else:
                self._move_start(scenario)

    def _move_start(self, scenario: Scenario) -> None:
        """The new start of :meth:`replan` in an unchanged world: only what depends on the start,
        checked as :meth:`_prepare` checks it."""
        self.scenario = scenario
        self.local = self.local.with_start(poses_to(self.frame, scenario.start)[0])
        if not self.region.is_bounds:  # a region drawn around start and goal moves with the start
            self.region = sampling_region(scenario, self.local, self.settings.region)
        refusal = self._refusal()
        if refusal is not None:
            self.invalid = refusal
        elif self.invalid is not None and self.invalid[0] is Status.INVALID_START:
            self.invalid = None  # the tree was built (or the start was the only problem)

    def _rejoin(self, started: float) -> PlanResult | None:
        """A replan's quick answer: one Reeds-Shepp word from the start into the target tree, then
        that line's rest (the analytic expansion of :func:`parkplan.planning.shortcut.expand`); none
        if no word is free, or the method or settings do not use the target tree's words."""
        s = self.settings
        if self.invalid is not None or s.method != "model" or not s.shortcut.enabled or s.stop == "anytime":
            return None
        if self._parked_at_start():
            return None
        found = self._one_word(started, "rejoined the target tree by one Reeds-Shepp word (replan)")
        if found is None:
            return None
        result = self.to_world(found)
        result.stats.finish()
        return result

    def _one_word(self, started: float, reason: str) -> PlanResult | None:
        """A plan of one Reeds-Shepp word from the start to an entry (of the target tree or the
        driver's exit) and that entry's way in (goal frame); None if no word is free."""
        s, v = self.settings, self.local.vehicle
        start = self.local.start
        found = shortcut.expand(start[None], self.entries, self._margins(), v, s.shortcut, s.cost)
        if found is None:
            return None
        stats = replace(self.stats, started=started, rrt_steps=0, tree_nodes=1)
        none_i, none_f = np.zeros(0, dtype=np.int64), np.zeros(0)
        path = shortcut.apply(Path(start[None].copy(), none_i, none_f, none_i), found[1], self.entries, v)
        stats.shortcut_from, stats.exit_used = 0, bool(self.entries.line[found[1].entry] < 0)
        stats.path_cost = path_cost(path, v, s.cost)
        stats.stop_reason = reason
        search = SearchTree(start[None].copy(), np.array([-1], dtype=np.int64))
        return PlanResult(Status.SUCCESS, path, stats, search, self.target, None, self._timed(path, stats))

    def _prepare(self, scenario: Scenario, checker: CollisionChecker | None,
                 reuse: TargetTree | None = None) -> None:  # fmt: skip
        """Collision model, sampling region, slot kind, validity and target tree of ``scenario``;
        the tree is ``reuse`` cut to the free part when given (:meth:`replan`), else built."""
        s = self.settings
        self.scenario = scenario
        self.frame = scenario.goal.copy()
        local = self.local = express_in(scenario, self.frame)
        self.region: SamplingRegion = sampling_region(scenario, local, s.region)
        if reuse is None or s.method != "model":  # a replan keeps the goal, and so its slot
            self.slot: SlotClass | None = classify(local, s.classify) if s.method == "model" else None
        self.checker = checker if _fits(checker, local, s) else CollisionChecker(
            local.obstacles, scenario.vehicle, local.bounds, s.safety_margin, s.collision_resolution,
            field_box=local.meta.get("bounds_box"),
        )  # fmt: skip
        self.invalid: tuple[Status, str] | None = None
        self.target: TargetTree | None = None
        if reuse is None:  # a replan keeps the tree it cuts, and so whether its search was left out
            self.search_skipped = False
        # the tree with its search, where built (_searched_again): (planner state, stats figures)
        self._with_search: tuple[dict, dict] | None = None
        self.exit_entries = self.motions = None
        if reuse is None:
            self.exit: ExitLine | None = None
        self.target_world: TargetTree | None = None
        self.stats.slot = self.slot
        self.stats.region_area_m2 = self.region.area
        self.invalid = self._refusal()
        if self.invalid is None:
            with self.stats.timed("tree_time_s"):
                try:
                    self._prepare_tree(local.parked_poses(), reuse)
                except budget.OutOfTimeError as err:
                    self.target = point_tree(self.local.goal)
                    self.target_world = _tree_to_frame(self.target, self.frame)
                    reason = f"time limit {s.time_limit_s:g} s reached in {err.stage}"
                    self.invalid = (Status.TIME_BUDGET_EXHAUSTED, reason)

    def _refusal(self) -> tuple[Status, str] | None:
        """Why no plan can start (goal frame): the start or the goal in collision or outside the
        bounds, or no motion free from it; None if both are fine."""
        start, parked = self.local.start[None], self.local.parked_poses()
        moving = not self._parked_at_start()
        if not (self.checker.pose_free(start)[0] and self._inside(start)):
            return Status.INVALID_START, "the start pose is in collision or outside the bounds"
        if not (all(self.checker.pose_free(parked)) and self._inside(parked)):
            return Status.INVALID_GOAL, "the goal pose is in collision or outside the bounds"
        if moving and not self._can_move(start):
            return Status.INVALID_START, "the start is boxed in: no motion from it is free"
        if moving and not any(self._can_move(p[None]) for p in parked):
            return Status.INVALID_GOAL, "the goal is walled in: no motion from it is free"
        return None

    def _can_move(self, poses: np.ndarray) -> bool:
        """Is one motion (either gear, any of 9 steering angles) collision-free from each pose? A
        cheap early test: where none is, no planner of motions this long can leave the pose."""
        v = self.local.vehicle
        kappa = np.tan(np.linspace(-v.max_steer, v.max_steer, 9)) / v.wheelbase
        k = np.tile(kappa, 2)
        step = np.repeat([v.step, -v.step], len(kappa))
        for p in poses:
            at = np.ascontiguousarray(np.tile(p, (len(k), 1)), dtype=float)
            if not arcs_free(self.checker.model, at, k, step).any():
                return False
        return True

    def _inside(self, poses: np.ndarray) -> bool:
        """Are the bodies at ``poses`` (goal frame) inside a bounds box (walls do not say so)?"""
        return not self.region.is_bounds or all(self.region.holds(self.local.vehicle, p) for p in poses)

    def _prepare_tree(self, parked: np.ndarray, reuse: TargetTree | None = None,
                      search: bool = False) -> None:  # fmt: skip
        """The target tree and what the search joins (entries, the driver's exit), or why there is
        nothing to join; ``search``: the tree's own search even where a driver's exit stands in for
        it (:meth:`_searched_again`)."""
        s, v = self.settings, self.local.vehicle
        tree, exit_line, searched = None, None, False
        if reuse is not None:
            tree = _cut_tree(reuse, self.checker)
        elif self.slot is not None:
            tree, exit_line, searched = self._built_tree(parked, search)
            will_search = s.tree.search_max_nodes > 0 and s.tree.search_max_exits > 0
            self.search_skipped = searched and exit_line is not None and not search and will_search
        self.target = tree or point_tree(self.local.goal)
        self.target_world = _tree_to_frame(self.target, self.frame)
        st = self.stats
        st.target_lines, st.target_nodes = len(self.target.lines), self.target.n_nodes
        st.target_lines_dropped, st.target_strategy = self.target.dropped, self.target.strategy
        self.packed, self.lure = None, False
        if self.target.n_nodes > 0:
            self.packed = handover(self.target.packed(), v, s.tree.handover_gap)
        self.entries = self.tree_entries = shortcut.entries(self.packed, v.step, v, s.cost)
        self.exit = exit_line if searched else self._driver_exit(self.target, parked, reuse)
        if self.exit is not None:
            none = shortcut.entries(None, v.step, v, s.cost)
            self.exit_entries = shortcut.with_exit(none, self.exit, v, s.cost)
            if not any(line.complete for line in self.target.lines):  # the expansions may end in it too
                self.entries = shortcut.with_exit(self.entries, self.exit, v, s.cost)
            st.exit_moves = self.exit.moves
        if self.packed is None and self.exit is not None and s.shortcut.enabled:
            # No line, but a driver's exit: the RRT is drawn towards the exit's outer end (a point it
            # cannot join, the tolerance being nil); only the Reeds-Shepp expansions join, exactly.
            self.packed, self.lure = point_tree(self.exit.path.poses[0]).packed(), True
        if self.packed is None:
            reason = "no drive-out line of the target tree is collision-free"
            self.invalid = (Status.EMPTY_TARGET_TREE, reason)
        else:
            self.motions = motions(v, s.steer_resolution)

    def _built_tree(self, parked: np.ndarray, search: bool) -> tuple[TargetTree, ExitLine | None, bool]:
        """The slot's target tree, the driver's exit, and whether that was searched for here. In a
        parallel or echelon slot where the one-move strategy and the shuffle give no complete line,
        the exit comes first, and only where there is none (or ``search``: :meth:`_searched_again`)
        the tree's search too. Perpendicular and open slots keep their search, whose turn-round
        lines and escapes away from the slot the exit does not look for (TPCAP case 19); an
        echelon search turns round too, and where an exit is found those lines are not built (the
        first 200 generated echelon lots of seed 0 plan no slower for it)."""
        s, v, kind = self.settings, self.local.vehicle, self.slot.kind
        model, exits = self.checker.model, self.slot.exits
        if kind not in ("parallel", "echelon"):
            return build_tree(kind, model, v, parked, s.tree, exits=exits, shuffle=True), None, False
        # There the tree's search leaves the slot as the exit does, in whole 0.1 m motions, and
        # where the aisle blocks every fixed-angle run (a narrow one) it fills its whole budget.
        tree = build_tree(kind, model, v, parked, s.tree, exits=exits, shuffle=True, search=False)
        if any(line.complete for line in tree.lines):
            return tree, None, False
        exit_line = self.exit if search and self.exit is not None else self._driver_exit(tree, parked, None)
        if exit_line is None or search:
            tree = build_tree(kind, model, v, parked, s.tree, exits=exits, shuffle=True)
        return tree, exit_line, True

    def _driver_exit(self, tree: TargetTree, parked: np.ndarray, reuse: TargetTree | None) -> ExitLine | None:
        """A driver's exit from the first parked pose (:mod:`parkplan.planning.slot_exit`), where
        the slot's target ``tree`` needed a multi-move fallback or has no complete line; else None.
        A replan keeps the last exit while its motions are still free."""
        s, v = self.settings, self.local.vehicle
        tight = tree.strategy != "single" or not any(line.complete for line in tree.lines)
        slot = self.slot is not None and self.slot.kind != "open"  # an open goal has no slot to leave
        if not slot or s.method != "model" or not s.exit.enabled or not tight:
            return None
        with self.stats.timed("exit_time_s"):
            model = exit_model(self.local, s.safety_margin, s.exit)
            old = self.exit
            if reuse is not None and old is not None and still_free(old, model, v):
                return old
            return find_exit(model, v, np.asarray(parked)[0], s.exit)

    def plan(self, seed: int | np.random.Generator | None = None) -> PlanResult:
        """Grow the RRT, join it to the target tree and smooth it (Algorithm 5).

        ``stats.total_time_s`` counts this call only; ``prepare_time_s`` (collision model and
        target tree) is the one-time cost of the constructor. The result is in the scenario's frame.
        """
        return self._plan(seed, time.perf_counter())

    def _plan(self, seed: int | np.random.Generator | None, started: float) -> PlanResult:
        """:meth:`plan`, its total time (and time budget) counted from ``started``."""
        result = self.to_world(self._plan_local(seed, started))
        result.stats.finish()  # the mapping back is part of the plan
        return result

    def plan_local(self, seed: int | np.random.Generator | None = None) -> PlanResult:
        """:meth:`plan`, with the result left in the goal frame (a plan of ``self.local``).

        Far from the origin the scenario's frame cannot hold a path exactly (at 1e9 m float64
        resolves about 1e-6 m per coordinate); this result can, and :meth:`to_world` maps it.
        """
        result = self._plan_local(seed, time.perf_counter())
        result.stats.finish()
        return result

    def _plan_local(self, seed: int | np.random.Generator | None, started: float) -> PlanResult:
        with budget.until(started + self.settings.time_limit_s):
            return self._plan_in_time(seed, started)

    def _plan_in_time(self, seed: int | np.random.Generator | None, started: float) -> PlanResult:
        rng = _rng(seed)  # checked first, whatever the outcome
        stats = replace(self.stats, started=started, rrt_steps=0, tree_nodes=1)
        bad_pose = self.invalid is not None and self.invalid[0] in (Status.INVALID_START, Status.INVALID_GOAL)
        if not bad_pose and self._parked_at_start():  # parked needs no target tree
            return self._already_parked(stats)
        if self.invalid is not None:
            stats.stop_reason = self.invalid[1]
            return PlanResult(self.invalid[0], None, stats, target_tree=self.target)
        if self.lure:
            found = self._one_word(started, "one Reeds-Shepp word into the driver's exit (the target tree "
                                            "has no line)")  # fmt: skip
            if found is not None:
                return found
        result = self._search(rng, stats)
        if self.search_skipped and result.status is Status.STEP_BUDGET_EXHAUSTED and not budget.passed():
            return self._searched_again(rng, stats, result)
        return result

    def _searched_again(self, rng: np.random.Generator, stats: PlannerStats, first: PlanResult) -> PlanResult:
        """Where the driver's exit stood in for the tree's search and the RRT did not join it within
        its steps: the tree's search too (built once per planner, kept apart from the tree every
        plan starts with, so a seed plans the same whatever was planned before), and the RRT once
        more, with its steps again and the time left. The first result if that fails too."""
        mine = {name: getattr(self, name) for name in _TREE_STATE}
        tree_stats = {name: getattr(self.stats, name) for name in _TREE_STATS}
        try:
            if self._with_search is None:
                with stats.timed("tree_time_s"):
                    try:
                        self._prepare_tree(self.local.parked_poses(), search=True)
                    except budget.OutOfTimeError as err:
                        first.stats.stop_reason += f"; the time limit was reached in {err.stage} after it"
                        return first
                self._with_search = ({name: getattr(self, name) for name in _TREE_STATE},
                                     {name: getattr(self.stats, name) for name in _TREE_STATS})  # fmt: skip
            state, figures = self._with_search
            vars(self).update(state)
            if self.invalid is not None or self.lure or not self.target.strategy.startswith("search"):
                first.stats.stop_reason += "; the tree's search, tried after, added no line"
                return first
            again = replace(stats, **figures)
            result = self._search(rng, again)
            if not result.success:
                first.stats.stop_reason += f"; with the tree's search after it: {result.stats.stop_reason}"
                return first
            alone = f"{first.stats.stop_reason} into the driver's exit alone"
            result.stats.stop_reason = f"{result.stats.stop_reason}, after {alone}"
            return result
        finally:
            vars(self).update(mine)
            vars(self.stats).update(tree_stats)

    def _parked_at_start(self) -> bool:
        """Is the start already within the goal tolerance of a parked pose (goal frame)?"""
        s, start = self.settings, self.local.start
        tol = (s.goal_tolerance_xy, s.goal_tolerance_yaw)
        return any(within(*start, *p, *tol) for p in self.local.parked_poses())

    def _already_parked(self, stats: PlannerStats) -> PlanResult:
        """Success with a path of no motion: the start is parked already (within the goal tolerance)."""
        start = self.local.start
        none_i, none_f = np.zeros(0, dtype=np.int64), np.zeros(0)
        path = Path(poses=start[None].copy(), directions=none_i, steering=none_f, source=none_i)
        stats.stop_reason = "the start is already parked (in tolerance)"
        search = SearchTree(start[None].copy(), np.array([-1], dtype=np.int64))
        return PlanResult(Status.SUCCESS, path, stats, search, self.target, None, self._timed(path, stats))

    def _search(self, rng: np.random.Generator, stats: PlannerStats) -> PlanResult:
        """The RRT search, then for its connection (``stop="anytime"``: for each, keeping the
        cheapest) the backtracking, join, smoothing and shortcut of one plan."""
        best: list = []  # [cost, path, unsmoothed, the connection's own figures]
        spent = {"building": 0.0, "repair_time_s": 0.0, "shortcut_time_s": 0.0}  # over every connection

        deadline = budget.current()

        def build(tree: RRTArrays, found: Found, expansion: tuple | None) -> None:
            t0 = time.perf_counter()
            if best and t0 > deadline:  # anytime, out of time: keep the best so far
                return
            cand = replace(stats)  # the figures of this connection's path (join, repair, shortcut)
            path, unsmoothed = self._path_of(tree, found, expansion, cand)
            cost = path_cost(path, self.local.vehicle, self.settings.cost)
            if not best or cost < best[0]:
                best[:] = [cost, path, unsmoothed, cand]
            spent["building"] += time.perf_counter() - t0
            spent["repair_time_s"] += cand.repair_time_s
            spent["shortcut_time_s"] += cand.shortcut_time_s

        with stats.timed("plan_time_s"):
            anytime = build if self.settings.stop == "anytime" else None
            tree, found, status, expansion = self._grow(rng, stats, anytime)
            nodes = tree.nodes
            search = SearchTree(nodes.poses[: tree.count].copy(), nodes.parent[: tree.count].copy())
        stats.plan_time_s -= spent["building"]  # counted as smoothing below
        if status is not Status.SUCCESS:
            return PlanResult(status, None, stats, search, self.target)
        if not best:
            build(tree, found, expansion)
        cost, path, unsmoothed, cand = best
        for name in _CONNECTION_FIGURES:
            setattr(stats, name, getattr(cand, name))
        stats.smooth_time_s += spent.pop("building")
        for name, seconds in spent.items():
            setattr(stats, name, seconds)
        stats.path_cost = cost
        trajectory = self._timed(path, stats)
        return PlanResult(Status.SUCCESS, path, stats, search, self.target, unsmoothed, trajectory)

    def _path_of(self, tree: RRTArrays, found: Found, expansion: tuple | None,
                 stats: PlannerStats) -> tuple[Path, Path | None]:  # fmt: skip
        """Backtracking, join, smoothing and shortcut of one connection (of the growth kernel, or a
        Reeds-Shepp ``expansion``): (path, unsmoothed path)."""
        if expansion is not None:
            return self._expansion_path(tree, expansion, stats)
        rrt_part, line, at = self._rrt_part(tree, found, stats)
        path, unsmoothed = self._smoothed(rrt_part, line, at, stats)
        return self._shortcut_in_time(path, stats), unsmoothed

    def _shortcut_in_time(self, path: Path, stats: PlannerStats) -> Path:
        """:meth:`_shortcut` where the settings ask for it and the deadline leaves time, at the
        words' turning radius and, with the trajectory stage on and a stop rule other than the
        early one, at each of ``timed_scales``: the quickest to drive by the stage is kept (a
        tighter radius makes shorter paths, a wider one lower steering, which the steering-rate
        limit lets the car drive faster)."""
        s = self.settings
        if not (s.method == "model" and s.shortcut.enabled) or budget.passed():
            return path
        with stats.timed("shortcut_time_s"):
            before = replace(stats)
            best = self._shortcut(path, stats, s.shortcut.radius_scale)
            scales = [k for k in s.shortcut.timed_scales if k != s.shortcut.radius_scale]
            if not (s.trajectory.enabled and s.stop != "early" and scales) or budget.passed():
                return best
            scratch = replace(before)  # the comparisons' stage runs count as shortcut time
            timed = self._timed(best, scratch)
            for k in scales:
                if budget.passed():
                    break
                cand = replace(before)
                other = self._shortcut(path, cand, k)
                quicker = self._quicker_than(other, timed, scratch)
                if quicker is not None:
                    best, timed = other, quicker
                    for name in ("shortcut_from", "shortcut_tightened", "exit_used"):
                        setattr(stats, name, getattr(cand, name))
        return best

    def _expansion_path(self, tree: RRTArrays, expansion: tuple,
                        stats: PlannerStats) -> tuple[Path, Path | None]:  # fmt: skip
        """The quicker to drive, after the shortcut, of the expansion's raw RRT branch with its word
        and the branch smoothed with a word of its own (:meth:`_expanded`): (path, the raw branch
        with its word where the smoothed one was kept, else None)."""
        best, ent, spent = None, self.entries, stats.shortcut_time_s
        found = self._expanded(tree, expansion)
        for i, (path, word) in enumerate(found):
            cand = replace(stats)
            cand.connected_line, cand.connected_index = int(ent.line[word.entry]), int(ent.index[word.entry])
            cand.exit_used = cand.connected_line < 0
            path = self._shortcut_in_time(path, cand)
            spent += cand.shortcut_time_s - stats.shortcut_time_s
            if best is None or self._quicker(path, best[0], cand):
                best = path, cand, i
        path, cand, i = best
        vars(stats).update(vars(cand))
        stats.shortcut_time_s = spent  # both candidates' searches
        return path, (found[0][0] if i > 0 else None)

    def _shortcut(self, path: Path, stats: PlannerStats, scale: float) -> Path:
        """``path`` with its cheapest Reeds-Shepp shortcut into the target tree, if one beats it, its
        words at ``scale`` times the least turning radius."""
        s, v = self.settings, self.local.vehicle
        s = replace(s, shortcut=replace(s.shortcut, radius_scale=scale))
        n_rrt = int(np.count_nonzero(path.source == SOURCE_RRT))
        models = self._margins()
        found = shortcut.search(path, n_rrt, self.tree_entries, models, v, s.shortcut, s.cost)
        if found is not None:
            stats.shortcut_from = found.at
            path = shortcut.apply(path, found, self.tree_entries, v)
        word = self._exit_word(path, s) if self.exit is not None and not stats.exit_used else None
        path, stats.shortcut_tightened = shortcut.tighten(path, *models, v, s.shortcut, s.cost)
        if word is not None:
            other, tightened = shortcut.tighten(word[1], *models, v, s.shortcut, s.cost)
            if self._quicker(other, path, stats):
                path, stats.shortcut_tightened = other, tightened
                stats.shortcut_from, stats.exit_used = word[0], True
        return path

    def _exit_word(self, path: Path, s: PlannerSettings) -> tuple[int, Path] | None:
        """The cheapest word (``s.shortcut``'s radius) from a pose of ``path`` into the driver's exit,
        from poses all along it (a shuffle may begin anywhere): (the pose, the path it gives)."""
        v = self.local.vehicle
        n = path.n_steps
        spread = replace(s.shortcut, every=max(1, math.ceil(n / s.shortcut.max_from)))
        found = shortcut.search(path, n, self.exit_entries, self._margins(), v, spread, s.cost)
        return None if found is None else (found.at, shortcut.apply(path, found, self.exit_entries, v))

    def _quicker(self, a: Path, b: Path, stats: PlannerStats) -> bool:
        """Is ``a`` quicker to drive than ``b``: the trajectory stage's durations (a path without a
        trajectory never is), or without the stage or past the deadline the path costs. ``a`` is
        not timed where its gear runs alone, rest to rest at the speed and acceleration limits,
        take longer than ``b``'s trajectory (the stage's steering pass moves that bound by 0.2 % at
        most on the built-in lots and TPCAP cases; ``_BOUND_SLACK`` leaves 1 %)."""
        s, v = self.settings, self.local.vehicle
        if not s.trajectory.enabled or budget.passed():
            return path_cost(a, v, s.cost) < path_cost(b, v, s.cost)
        scratch = replace(stats)
        tb = self._timed(b, scratch)
        return self._quicker_than(a, tb, scratch) is not None

    def _quicker_than(self, a: Path, tb: Trajectory | None, scratch: PlannerStats) -> Trajectory | None:
        """``a``'s trajectory if it is quicker to drive than ``tb`` (None: ``b`` has none), else None."""
        if tb is not None and _runs_bound(a, self.local.vehicle) * _BOUND_SLACK >= tb.duration:
            return None  # a cannot be quicker: no need to time it
        ta = self._timed(a, scratch)
        return ta if ta is not None and (tb is None or ta.duration < tb.duration) else None

    def _timed(self, path: Path, stats: PlannerStats) -> Trajectory | None:
        """The trajectory stage on ``path`` (goal frame), if the settings ask for it."""
        s = self.settings
        arrival = Arrival(self.local.parked_poses(), s.goal_tolerance_xy, s.goal_tolerance_yaw)
        return timed_trajectory(path, self.checker.model, self.local.vehicle, s.trajectory, stats, arrival)

    def _growth_params(self) -> GrowthParams:
        s = self.settings
        point = s.method == "rrt"  # basic RRT's "target tree" is the goal pose alone
        # the tracking join: model method only, and only into a tree's lines
        n_track = int(s.track_motions) if not (point or self.lure) else 0
        alternates = s.nearest_alternates if s.nearest_alternates is not None else 0 if point else 1
        basin_xy = float(s.track_basin_xy or 0.0) if n_track > 0 else 0.0
        tol = (0.0, -1.0) if self.lure else (float(s.goal_tolerance_xy), float(s.goal_tolerance_yaw))
        return GrowthParams(
            *tol, float(s.target_bias), s.stop == "early",
            int(alternates), n_track, int(s.track_lead), basin_xy, float(s.track_basin_yaw or 0.0),
            float(budget.current()),
        )  # fmt: skip

    def _grow(self, rng: np.random.Generator, stats: PlannerStats,
              on_connect=None) -> tuple[RRTArrays, Found, Status, tuple | None]:  # fmt: skip
        """Batches of RRT steps until a batch ends connected, or a budget runs out. With
        ``on_connect`` (the anytime rule) every batch's connection goes to it and the search goes
        on until a budget runs out; it succeeds if there was one."""
        s = self.settings
        params = self._growth_params()
        tree = RRTArrays(self.local.start, min(s.batch_steps, s.max_steps) + 1)
        found = no_connection(params.track_motions)
        miss = "goal not reached" if s.method == "rrt" else "no connection"
        ptr, steps = 0, 0
        while True:
            n = min(s.batch_steps, s.max_steps - steps)
            tree.reserve(n)
            choice = rng.random(n)
            samples, smap = self.region.draw_deferred(rng, (n, s.sample_tries))
            before = tree.count
            tree.count, ptr, ran = grow(self.checker.model, self.motions, tree.nodes, tree.count, self.packed,
                                        ptr, Draws(choice, samples, smap), params, found)  # fmt: skip
            steps += ran
            expansion = None if found.connected else self._expand(tree, before)
            connected = found.connected or expansion is not None
            if connected and on_connect is None:
                status = Status.SUCCESS
                reason = "reached the goal" if s.method == "rrt" else "connected to the target tree"
                reason += " by a Reeds-Shepp expansion" if expansion is not None else ""
                break
            if connected:
                on_connect(tree, found, expansion)
                stats.connections += 1
                found = no_connection(params.track_motions)
            if steps >= s.max_steps:
                status, reason = Status.STEP_BUDGET_EXHAUSTED, f"{miss} within {s.max_steps} steps"
                break
            if budget.passed():  # the kernel stopped at the deadline (or the batch ended past it)
                status, reason = Status.TIME_BUDGET_EXHAUSTED, f"{miss} within {s.time_limit_s:g} s"
                break
        if stats.connections:
            within = reason.rsplit("within ", 1)[1]
            status = Status.SUCCESS
            reason = f"the cheapest of {stats.connections} connections within {within}"
        stats.rrt_steps, stats.tree_nodes, stats.stop_reason = steps, tree.count, reason
        return tree, found, status, expansion

    def _expand(self, tree: RRTArrays, first: int) -> tuple[int, shortcut.Found] | None:
        """After a batch without a connection: Reeds-Shepp words from up to ``expand_nodes`` of the
        nodes it added (evenly spaced, nearest the goal first) into the target tree; the first free
        one as (node, word), or None."""
        s = self.settings
        n = s.shortcut.expand_nodes
        if s.method != "model" or not s.shortcut.enabled or n == 0 or tree.count <= first:
            return None
        picks = np.unique(np.linspace(first, tree.count - 1, num=min(n, tree.count - first)).astype(np.int64))
        poses = tree.nodes.poses[picks]
        picks = picks[np.argsort(np.hypot(poses[:, 0], poses[:, 1]), kind="stable")]  # the goal is at 0
        hit = shortcut.expand(tree.nodes.poses[picks], self.entries, self._margins(), self.local.vehicle,
                              s.shortcut, s.cost)  # fmt: skip
        return None if hit is None else (int(picks[hit[0]]), hit[1])

    def _margins(self):
        """The collision models with the soft margin and with the hard one."""
        hard = self.checker.model
        return hard._replace(body=hard.body + np.array([0.0, 0.0, 0.0, self.settings.soft_margin])), hard

    def _expanded(self, tree: RRTArrays, expansion: tuple) -> list[tuple[Path, shortcut.Found]]:
        """The RRT branch to the expanded node with its Reeds-Shepp word and the entry's rest, and
        (where smoothing finds one) the branch smoothed with a word of its own: (path, word) each."""
        node, word = expansion
        idx = tree.branch(node)
        nodes, v = tree.nodes, self.local.vehicle
        kap = self.motions.kappa[nodes.steer[idx[1:]]]
        n = len(idx) - 1
        branch = Path(poses=nodes.poses[idx].copy(), directions=nodes.direction[idx[1:]].astype(np.int64),
                      steering=np.arctan(kap * v.wheelbase), source=np.full(n, SOURCE_RRT))  # fmt: skip
        word = word._replace(at=n)
        found = [(shortcut.apply(branch, word, self.entries, v), word)]
        smoothed = self._smoothed_branch(branch) if n > 1 else None
        return found + ([smoothed] if smoothed is not None else [])

    def _smoothed_branch(self, branch: Path) -> tuple[Path, shortcut.Found] | None:
        """An expansion's RRT branch smoothed like an RRT part (Algorithm 4 and the cusp pass, towards
        its last pose), then a fresh word from its end, or from a pose before it, into the entries.

        The word is searched again because the smoothed branch arrives only within the goal
        tolerance of the expanded node, and the exit (and a tree line) is never moved rigidly."""
        s, v, mo = self.settings, self.local.vehicle, self.motions
        if not s.smooth or budget.passed():
            return None
        kap = np.tan(branch.steering) / v.wheelbase
        raw, end = (branch.poses, branch.directions, kap), branch.poses[-1]
        tol = (s.goal_tolerance_xy, s.goal_tolerance_yaw)
        sp, sd, sk, _ = smooth(self.checker.model, mo, raw, branch.n_steps, end, tol, s.smoothing)
        if budget.passed():  # no word search starts after the deadline
            return None
        head = _path(v, sp, sd, sk, np.full(len(sd), SOURCE_RRT))
        back = np.arange(head.n_steps, -1, -s.shortcut.every)[: s.shortcut.max_from]  # the end first
        hit = shortcut.expand(head.poses[back], self.entries, self._margins(), v, s.shortcut, s.cost)
        if hit is None:
            return None
        word = hit[1]._replace(at=int(back[hit[0]]))
        return shortcut.apply(head, word, self.entries, v), word

    def _rrt_part(self, tree: RRTArrays, found: Found, stats: PlannerStats):
        """Backtracking: the RRT's motions from the start to the connected node, with a tracking
        join's motions after them. Returns ((poses, directions, curvatures), line, rest start)."""
        pk, mo = self.packed, self.motions
        rec = found.record[0]
        j = int(rec["target"])
        idx = tree.branch(int(rec["node"]))
        nodes = tree.nodes
        poses, dirs, kap = nodes.poses[idx], nodes.direction[idx[1:]], mo.kappa[nodes.steer[idx[1:]]]
        line, at = int(pk.conn_line[j]), int(pk.conn_index[j])
        n_tr = stats.track_motions = found.tracked
        if n_tr > 0:  # tracking join: the tracked motions join the RRT part (smoothed with it)
            at = int(rec["rest"])
            td = found.track_d[:n_tr].copy()
            tk = mo.kappa[found.track_k[:n_tr]]
            tp = replay(np.ascontiguousarray(poses[-1]), td, tk, mo.step)
            poses, dirs = np.vstack((poses, tp[1:])), np.concatenate((dirs, td))
            kap = np.concatenate((kap, tk))
        stats.connected_line, stats.connected_index = line, at
        return (poses, dirs, kap), line, at

    def _smoothed(self, rrt_part, line: int, at: int, stats: PlannerStats) -> tuple[Path, Path | None]:
        """The RRT part joined to the target line's rest, then smoothed (Algorithm 4, the cusp pass
        and, where the RRT part still shuffles, the cusp repair): (path, unsmoothed path or None)."""
        s, v, mo = self.settings, self.local.vehicle, self.motions
        poses, dirs, kap, source = _join(*rrt_part, self.target, line, at)
        n_raw = len(rrt_part[1])
        raw = _path(v, poses, dirs, kap, source)
        if not (s.smooth and n_raw > 1) or budget.passed():  # out of time: the path as connected
            return raw, None
        goal = self.target.lines[line].poses[-1]
        tol = (s.goal_tolerance_xy, s.goal_tolerance_yaw)
        smoothed = smooth(self.checker.model, mo, (poses, dirs, kap), n_raw, goal, tol, s.smoothing)
        shuffles = cusp_repair.needed(smoothed[1], smoothed[3], s.repair, s.smoothing.short_run)
        if s.method == "model" and shuffles and budget.left() > 0:
            rs = replace(s.repair, time_limit_s=min(s.repair.time_limit_s, budget.left()))  # in the deadline
            with stats.timed("repair_time_s"):
                smoothed, stats.repair = cusp_repair.repair(
                    self.checker, mo, self.local, smoothed, dirs, n_raw, goal, tol, rs, s.smoothing
                )  # fmt: skip
        sp, sd, sk, n_rrt = smoothed
        return _path(v, sp, sd, sk, np.concatenate((np.full(n_rrt, SOURCE_RRT), source[n_raw:]))), raw

    def to_world(self, r: PlanResult) -> PlanResult:
        """A result of :meth:`plan_local` in the scenario's frame: poses moved rigidly (the first set
        to the exact start), directions and steering unchanged."""
        start = self.scenario.start

        def back(path: Path | None) -> Path | None:
            return None if path is None else path_to_frame(path, self.frame, start)

        search = r.search_tree
        if search is not None:
            search = SearchTree(poses_from(self.frame, search.nodes), search.parents)
            search.nodes[0] = start
        tr = r.trajectory
        if tr is not None:
            poses = poses_from(self.frame, tr.poses)
            poses[0] = start
            tr = tr.moved(poses)
        world = self.target_world
        if self._with_search is not None and r.target_tree is self._with_search[0]["target"]:
            world = self._with_search[0]["target_world"]  # planned with the tree's search (_searched_again)
        return PlanResult(r.status, back(r.path), r.stats, search, world, back(r.unsmoothed), tr)


def _same_polygons(a, b) -> bool:
    """Are two obstacle lists the same polygons, vertex for vertex?"""
    if len(a) != len(b):
        return False
    pairs = zip(a, b, strict=True)
    return all(np.shape(p) == np.shape(q) and np.array_equal(np.asarray(p, dtype=float), q) for p, q in pairs)


def _cut_tree(tree: TargetTree, checker: CollisionChecker) -> TargetTree:
    """``tree`` with each line cut back to its free part next to the goal (its last poses, whose
    bodies ``checker`` finds free); lines left with no node are dropped
    (:meth:`ParkingPlanner.replan`)."""
    lines = []
    for line in tree.lines:
        free = checker.pose_free(line.poses)
        if free.all():
            lines.append(line)
            continue
        first = int(np.flatnonzero(~free)[-1]) + 1  # the first pose after the last blocked one
        nodes = line.node_index[line.node_index >= first] - first
        if first >= len(line.poses) - 1 or len(nodes) == 0:
            continue
        straight = min(line.straight_steps, len(line.poses) - 1 - first)
        lines.append(replace(line, poses=line.poses[first:], directions=line.directions[first:],
                             kappas=line.kappas[first:], node_index=nodes, complete=False,
                             straight_steps=straight))  # fmt: skip
    return replace(tree, lines=tuple(lines), dropped=tree.dropped + len(tree.lines) - len(lines))


def _fits(checker: CollisionChecker | None, local: Scenario, s: PlannerSettings) -> bool:
    """Was ``checker`` built for ``local`` with these settings? (Then it can be reused.)"""
    if checker is None or checker.vehicle != local.vehicle:
        return False
    m = checker.model
    verts = np.vstack(local.obstacles) if local.obstacles else np.zeros((0, 2))
    bounds = np.array([-np.inf, np.inf, -np.inf, np.inf]) if local.bounds is None else np.array(local.bounds)
    return (
        m.verts.shape == verts.shape and np.array_equal(m.verts, verts) and np.array_equal(m.bounds, bounds)
        and m.body[3] == s.safety_margin and m.resolution == s.collision_resolution
    )  # fmt: skip


def _tree_to_frame(tree: TargetTree, frame: np.ndarray) -> TargetTree:
    """The target tree with every pose mapped out of ``frame`` (for plots and results)."""
    if not tree.lines:
        return replace(tree, goal=poses_from(frame, tree.goal)[0])
    moved = poses_from(frame, np.vstack([line.poses for line in tree.lines]))  # one call for all lines
    cuts = np.cumsum([len(line.poses) for line in tree.lines])[:-1]
    lines = tuple(replace(line, poses=p) for line, p in zip(tree.lines, np.split(moved, cuts), strict=True))
    return replace(tree, goal=poses_from(frame, tree.goal)[0], lines=lines)


def plan(
    scenario: Scenario,
    settings: PlannerSettings | None = None,
    seed: int | np.random.Generator | None = None,
    checker: CollisionChecker | None = None,
) -> PlanResult:
    """Plan a parking manoeuvre for ``scenario`` (Algorithm 5, or Algorithm 2 with ``method="rrt"``).

    Parameters
    ----------
    scenario : Scenario
        World, car, start and goal; any frame, any slot (classified when ``scenario.slot`` is None).
    settings : PlannerSettings, optional
        Method, stopping rule, budgets and tolerances.
    seed : int or numpy.random.Generator, optional
        Source of all randomness: a non-negative int, a Generator, or None for fresh entropy (then
        not reproducible: pass an int to get the same path again).
    checker : CollisionChecker, optional
        Reuse a checker (see :class:`ParkingPlanner`).

    Returns
    -------
    PlanResult
        In the scenario's frame, with :class:`PlannerStats`; ``stats.total_time_s`` counts the
        preparation (collision model and target tree) too.

    Examples
    --------
    >>> from parkplan.world.lots import perpendicular_lot
    >>> result = plan(perpendicular_lot(), seed=1)
    >>> result.status.value
    'success'
    """
    started = time.perf_counter()
    s = settings or PlannerSettings()
    return ParkingPlanner(scenario, s, checker, _deadline=started + s.time_limit_s)._plan(seed, started)


_BOUND_SLACK = 0.99  # see ParkingPlanner._quicker
# What ParkingPlanner._prepare_tree sets, of the planner and of its stats (see _searched_again)
_TREE_STATE = ("target", "target_world", "packed", "lure", "entries", "tree_entries", "exit", "exit_entries",
               "motions", "invalid", "search_skipped")  # fmt: skip
_TREE_STATS = ("target_lines", "target_nodes", "target_lines_dropped", "target_strategy", "exit_moves",
               "exit_time_s")  # fmt: skip


def _runs_bound(path: Path, v: Vehicle) -> float:
    """The least time [s] of ``path``'s gear runs, each from rest to rest at ``v``'s speed and
    acceleration limits (:func:`~parkplan.world.trajectory.duration_lower_bound`)."""
    return duration_lower_bound(gear_runs_of(path), v.max_speed, v.max_accel)


def _path(v, poses, dirs, kap, source) -> Path:
    steering = np.arctan(kap * v.wheelbase)
    return Path(poses=poses, directions=dirs, steering=steering, source=source.astype(np.int64))


def _join(poses, dirs, kap, target: TargetTree, line: int, node: int):
    """RRT part plus the target line's remainder moved rigidly to start at the RRT part's last pose.

    The growth kernel checked that remainder for collision when it accepted the connection.
    Returns poses, directions, curvatures and the source of each motion.
    """
    ln = target.lines[line]
    tail = _moved(poses[-1], ln.poses[node], np.ascontiguousarray(ln.poses[node + 1 :], dtype=float))
    all_dirs = np.concatenate((dirs, ln.directions[node:])).astype(np.int64)
    all_kap = np.concatenate((kap, ln.kappas[node:]))
    source = np.concatenate((np.full(len(dirs), SOURCE_RRT), np.full(len(ln.directions) - node, SOURCE_TREE)))
    return np.vstack((poses, tail)), all_dirs, all_kap, source


@njit(cache=True)
def _moved(a: np.ndarray, t: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """``poses`` moved rigidly so that pose ``t`` would land on ``a``: (a * t^-1) * p for each p."""
    gx, gy, gyaw = mover(a[0], a[1], a[2], t[0], t[1], t[2])
    out = np.empty_like(poses)
    for i in range(poses.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = compose(gx, gy, gyaw, poses[i, 0], poses[i, 1], poses[i, 2])
    return out


@functools.cache
def warm_up() -> float:
    """Load (or compile) the planner's kernels once per process, with a small plan; returns its seconds.

    Numba loads each compiled kernel from its cache on first call (about 0.5 s for all of them on
    this project's 2-core machine; a first-ever run compiles them, about 100 s). Calling this first
    keeps that one-time cost out of the times a plan reports; the CLI and the benchmarks do.
    """
    from parkplan.baselines.hybrid_astar import load_kernels
    from parkplan.planning.slot_exit import load_kernels as load_exit_kernels
    from parkplan.world.lots import echelon_lot

    t0 = time.perf_counter()
    # No time limit: a first run compiles inside this plan, and a deadline passed while compiling
    # would skip the stages after the search (and leave their kernels to compile in the next plan).
    plan(echelon_lot(), PlannerSettings(stop="early", time_limit_s=math.inf), seed=0)
    load_kernels()  # the cusp repair's (cusp_repair.py)
    load_exit_kernels()  # the driver's exit's (slot_exit.py), which the echelon plan does not use
    return time.perf_counter() - t0
