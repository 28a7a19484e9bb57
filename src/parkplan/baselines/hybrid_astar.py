"""Hybrid A*: a lattice search over exact car motions, the usual baseline for parking planners.

After Dolgov, Thrun, Montemerlo and Diebel, "Path planning for autonomous vehicles in unknown
semi-structured environments" (IJRR 29(5), 2010). The search keeps one continuous pose per cell
of an (x, y, yaw) lattice; expanding a node drives arcs forward and in reverse at ``n_steer``
front wheel angles spread over [-max, max], each about one cell diagonal long and made of
motions of at most ``vehicle.step``, every motion checked with
:func:`parkplan.geometry.collision.motion_free`. A child whose cell is closed, or that is not cheaper than
the best pose already queued for its cell, is dropped.

Cost of an arc of length ``s`` at front wheel angle ``phi``: ``s`` (times ``reverse_penalty`` in
reverse) ``+ steer_penalty * |phi| * s + steer_change_penalty * |phi - phi_parent|``, plus
``gear_change_penalty`` when the gear differs from the parent's.

Heuristic (times ``heuristic_weight``): the larger of

* the obstacle-aware 2-D distance: the 8-connected shortest-path (Dijkstra) distance over the
  lattice's xy cells from the goal cell(s), computed once per plan. A cell is blocked only when
  no rear-axle position in it can be collision-free: the body contains the disc of radius
  min(half width, rear overhang, front reach) (plus the safety margin) around the axle, so a
  cell whose centre is closer than that radius minus half the cell diagonal to an obstacle or
  the bounds holds no free axle. The goal cannot be reached by the car from a cell it cannot be
  reached from in this grid, so children in such cells are pruned;
* the obstacle-free Reeds-Shepp length at ``vehicle.min_turning_radius``
  (:mod:`parkplan.geometry.reeds_shepp`).

Analytic expansion: from every ``analytic_interval``-th expanded node, and from every node whose
heuristic is below ``analytic_near``, the Reeds-Shepp candidates to the goal are tried shortest
first (at most ``analytic_candidates``); the first whose every motion is collision-free ends the
search. It lands on the goal exactly, so the path ends at the goal.

Goals. Every pose of ``scenario.parked_poses()`` is a goal: with ``either_facing`` the car may
end in either facing (the heuristic takes the nearer goal, the analytic expansion tries both).

The path is the chain of arcs plus the Reeds-Shepp pieces, each split into ``ceil(len / step)``
equal motions, the poses integrated from the start with :func:`parkplan.geometry.vehicle.arc_step`; the
last pose is set to the goal it reached (it differs by rounding only). The search and the path
are deterministic: ties in the open list go to the node generated first.
"""

from __future__ import annotations

import functools
import heapq
import math
import time
from dataclasses import dataclass

import numpy as np
import shapely
from numba import njit

from parkplan.checks import (
    in_range,
    instance_of,
    integer,
    non_negative,
    optional,
    positive,
    positive_or_inf,
    setting,
    validate,
)
from parkplan.geometry.collision import CollisionChecker, CollisionModel, motion_free, pose_free
from parkplan.geometry.reeds_shepp import (
    MAX_PIECES,
    MAX_WORDS,
    rs_length,
    unit_goal,
    unit_words,
    word_free,
    word_motions,
)
from parkplan.geometry.vehicle import Vehicle, arc_step
from parkplan.planning.region import box_around
from parkplan.trajectory.stage import TrajectorySettings, check_trajectory_limits, timed_trajectory
from parkplan.world.result import SOURCE_RRT, Path, PlanResult, PlanStats, SearchTree, Status, finished
from parkplan.world.scenario import Scenario


@dataclass(frozen=True)
class HybridAStarSettings:
    """Parameters of :func:`plan_hybrid_astar` (see module docstring). SI units, radians.

    Parameters
    ----------
    xy_resolution : float
        Lattice cell edge in x and y [m]; also the cell of the 2-D heuristic grid.
    yaw_bins : int
        Lattice cells in yaw.
    n_steer : int
        Front wheel angles per gear, evenly spread over [-max, max] (odd keeps straight ahead).
    expansion_length : float or None
        Arc length of one expansion [m]; ``None`` means one cell diagonal.
    reverse_penalty : float
        Cost per metre driven in reverse, relative to forward (>= 1).
    gear_change_penalty : float
        Cost of a change between forward and reverse [m].
    steer_penalty : float
        Cost per metre per radian of front wheel angle.
    steer_change_penalty : float
        Cost per radian of change of the front wheel angle between arcs [m].
    heuristic_weight : float
        Factor on the heuristic (1 keeps it admissible up to grid effects).
    analytic_interval : int
        Try the Reeds-Shepp expansion from every this-many-th expanded node.
    analytic_near : float
        ... and from every node whose heuristic is below this [m].
    analytic_candidates : int
        Reeds-Shepp words tried per attempt, shortest first.
    max_expansions : int
        Budget of expanded nodes.
    time_limit_s : float
        Budget of wall time, setup included [s].
    collision_resolution : float
        Swept-footprint resolution of a checker built here [m].
    safety_margin : float
        Margin around the body of a checker built here [m].
    region_pad : float
        Without scenario bounds, the lattice covers start, goal and obstacles grown by this [m].
    trajectory : TrajectorySettings
        The trajectory stage for the path found (:mod:`parkplan.trajectory.stage`).
    """

    xy_resolution: float = setting(0.5, positive)
    yaw_bins: int = setting(72, integer(1))
    n_steer: int = setting(5, integer(2))  # both full locks
    expansion_length: float | None = setting(None, optional(positive))
    reverse_penalty: float = setting(1.5, in_range(1.0, math.inf))
    gear_change_penalty: float = setting(3.0, non_negative)
    steer_penalty: float = setting(0.5, non_negative)
    steer_change_penalty: float = setting(1.0, non_negative)
    heuristic_weight: float = setting(1.0, positive)
    analytic_interval: int = setting(5, integer(1))
    analytic_near: float = setting(8.0, non_negative)
    analytic_candidates: int = setting(8, integer(1))
    max_expansions: int = setting(20_000, integer(1))
    time_limit_s: float = setting(10.0, positive_or_inf)
    collision_resolution: float = setting(0.05, positive)
    safety_margin: float = setting(0.0, non_negative)
    region_pad: float = setting(5.0, non_negative)
    trajectory: TrajectorySettings = setting(rule=instance_of(TrajectorySettings), factory=TrajectorySettings)

    def __post_init__(self) -> None:
        validate(self)

    @property
    def arc_length(self) -> float:
        """Arc length of one expansion [m]."""
        return self.expansion_length or self.xy_resolution * math.sqrt(2.0)


# --------------------------------------------------------------------------- lattice and heuristic


@dataclass(frozen=True)
class _Lattice:
    """The (x, y, yaw) cells: origin, sizes and counts, packed for the kernels as ``arr``."""

    x0: float
    y0: float
    res: float
    nx: int
    ny: int
    nyaw: int

    @property
    def arr(self) -> np.ndarray:
        return np.array([self.x0, self.y0, self.res, self.nx, self.ny, self.nyaw], dtype=float)

    @property
    def size(self) -> int:
        return self.nx * self.ny * self.nyaw

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centres (ny, nx) of the xy grid."""
        xs = self.x0 + (np.arange(self.nx) + 0.5) * self.res
        ys = self.y0 + (np.arange(self.ny) + 0.5) * self.res
        return np.meshgrid(xs, ys)


def _region(scenario: Scenario, pad: float) -> tuple[float, float, float, float]:
    return box_around(scenario, pad)


def _lattice(scenario: Scenario, s: HybridAStarSettings) -> _Lattice:
    xmin, xmax, ymin, ymax = _region(scenario, s.region_pad)
    res = s.xy_resolution
    nx = max(1, math.ceil((xmax - xmin) / res))
    ny = max(1, math.ceil((ymax - ymin) / res))
    return _Lattice(xmin, ymin, res, nx, ny, int(s.yaw_bins))


def _axle_clearance(v: Vehicle, margin: float) -> float:
    """Radius of the disc around the rear axle that the (margin-grown) body always covers."""
    return min(0.5 * v.width, v.rear_overhang, v.length - v.rear_overhang) + margin


def _blocked_cells(scenario: Scenario, lat: _Lattice, margin: float) -> np.ndarray:
    """(ny, nx) bool: cells that hold no collision-free rear-axle position (module docstring)."""
    cx, cy = lat.centres()
    dist = np.full(cx.shape, np.inf)
    if scenario.obstacles:
        union = shapely.union_all([shapely.Polygon(p) for p in scenario.obstacles])
        dist = shapely.distance(shapely.points(cx.ravel(), cy.ravel()), union).reshape(cx.shape)
    if scenario.bounds is not None:
        xmin, xmax, ymin, ymax = scenario.bounds
        inside = np.minimum(np.minimum(cx - xmin, xmax - cx), np.minimum(cy - ymin, ymax - cy))
        dist = np.minimum(dist, inside)
    limit = _axle_clearance(scenario.vehicle, margin) - 0.5 * math.sqrt(2.0) * lat.res
    return dist < limit


@njit(cache=True)
def _grid_distance(blocked: np.ndarray, sources: np.ndarray, res: float) -> np.ndarray:
    """8-connected grid distance [m] from the ``sources`` cells (k, 2: ix, iy); inf where cut off.

    Alternating forward and backward raster sweeps relax every cell from its neighbours until
    nothing changes: the fixed point is the Dijkstra distance, reached in a few sweeps on parking
    lots (one per bend of the free space), and the loop compiles much faster than a heap.
    """
    ny, nx = blocked.shape
    dist = np.full((ny, nx), np.inf)
    for k in range(sources.shape[0]):
        ix, iy = sources[k, 0], sources[k, 1]
        if 0 <= ix < nx and 0 <= iy < ny and not blocked[iy, ix]:
            dist[iy, ix] = 0.0
    diag = res * math.sqrt(2.0)
    changed = True
    while changed:
        changed = False
        for backward in range(2):
            for a in range(ny * nx):
                cell = ny * nx - 1 - a if backward else a
                iy, ix = cell // nx, cell % nx
                if blocked[iy, ix]:
                    continue
                best = dist[iy, ix]
                for dy in range(-1, 2):
                    for dx in range(-1, 2):
                        jx, jy = ix + dx, iy + dy
                        if (dx != 0 or dy != 0) and 0 <= jx < nx and 0 <= jy < ny:
                            best = min(best, dist[jy, jx] + (diag if dx != 0 and dy != 0 else res))
                if best < dist[iy, ix]:
                    dist[iy, ix] = best
                    changed = True
    return dist


def _heuristic_grid(scenario: Scenario, lat: _Lattice, goals: np.ndarray, margin: float) -> np.ndarray:
    blocked = _blocked_cells(scenario, lat, margin)
    sources = np.floor((goals[:, :2] - [lat.x0, lat.y0]) / lat.res).astype(np.int64)
    return _grid_distance(blocked, np.ascontiguousarray(sources), lat.res)


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _cell(lat: np.ndarray, x: float, y: float, yaw: float):
    """(lattice key, ix, iy) of a pose, key -1 outside the lattice."""
    ix = int(math.floor((x - lat[0]) / lat[2]))
    iy = int(math.floor((y - lat[1]) / lat[2]))
    nx, ny, nyaw = int(lat[3]), int(lat[4]), int(lat[5])
    if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
        return -1, ix, iy
    iyaw = int(math.floor((yaw + math.pi) / (2.0 * math.pi) * nyaw)) % nyaw
    return (iyaw * ny + iy) * nx + ix, ix, iy


@njit(cache=True)
def _heuristic(hgrid: np.ndarray, ix: int, iy: int, x: float, y: float, yaw: float, goals, radius: float):
    """max(2-D grid distance, shortest Reeds-Shepp length) to the nearest goal; inf if cut off."""
    h2 = hgrid[iy, ix]
    if not math.isfinite(h2):
        return math.inf
    hrs = math.inf
    for k in range(goals.shape[0]):
        hrs = min(hrs, rs_length(x, y, yaw, goals[k, 0], goals[k, 1], goals[k, 2], radius))
    return max(h2, hrs)


@njit(cache=True)
def _arc_free(model: CollisionModel, x: float, y: float, yaw: float, kappa: float, ds: float, n: int) -> bool:
    """Are the ``n`` motions (kappa, ds) from (x, y, yaw) collision-free? (Each checked alone.)"""
    for _ in range(n):
        if not motion_free(model, x, y, yaw, kappa, ds):
            return False
        x, y, yaw = arc_step(x, y, yaw, kappa, ds)
    return True


@njit(cache=True)
def _children(
    model: CollisionModel,
    parent: np.ndarray,
    steers: np.ndarray,
    kappas: np.ndarray,
    costs: np.ndarray,
    arc: float,
    n_motions: int,
    lat: np.ndarray,
    closed: np.ndarray,
    best_g: np.ndarray,
    hgrid: np.ndarray,
    goals: np.ndarray,
    radius: float,
):
    """Drive every (gear, steering) arc from the parent; row ``gear * K + k``, gear 0 forward.

    ``parent`` is (x, y, yaw, g, gear, steer index); ``costs`` is (reverse factor, gear change,
    steer, steer change penalties). A child is kept when its cell is open, it is cheaper than the
    best pose seen there (``best_g`` is updated), the goal is reachable from its xy cell and its
    motions are free; the cheap tests come first. Returns the end poses (2K, 3), lattice keys
    (2K,; -1 where dropped), costs-to-come (2K,) and heuristics (2K,).
    """
    x, y, yaw, g0 = parent[0], parent[1], parent[2], parent[3]
    gear0, steer0 = int(parent[4]), int(parent[5])
    nk = kappas.shape[0]
    poses = np.zeros((2 * nk, 3))
    keys = np.full(2 * nk, -1, dtype=np.int64)
    gs = np.zeros(2 * nk)
    hs = np.zeros(2 * nk)
    for gi in range(2):
        gear = 1 if gi == 0 else -1
        ds = gear * arc / n_motions
        for k in range(nk):
            g = g0 + arc * ((1.0 if gear > 0 else costs[0]) + costs[2] * abs(steers[k]))
            if gear0 != 0 and gear != gear0:
                g += costs[1]
            if steer0 >= 0:
                g += costs[3] * abs(steers[k] - steers[steer0])
            px, py, pyaw = x, y, yaw
            for _ in range(n_motions):
                px, py, pyaw = arc_step(px, py, pyaw, kappas[k], ds)
            key, ix, iy = _cell(lat, px, py, pyaw)
            if key < 0 or closed[key] or g >= best_g[key] or not math.isfinite(hgrid[iy, ix]):
                continue
            if not pose_free(model, px, py, pyaw) or not _arc_free(
                model, x, y, yaw, kappas[k], ds, n_motions
            ):
                continue
            best_g[key] = g
            row = gi * nk + k
            poses[row, 0], poses[row, 1], poses[row, 2] = px, py, pyaw
            keys[row] = key
            gs[row] = g
            hs[row] = _heuristic(hgrid, ix, iy, px, py, pyaw, goals, radius)
    return poses, keys, gs, hs


@njit(cache=True)
def _analytic(
    model: CollisionModel, x, y, yaw, goals, radius: float, step: float, max_tries: int, probe: float
):
    """The first collision-free Reeds-Shepp word to any goal among the ``max_tries`` shortest.

    Returns (goal index or -1, kinds (5,), lengths (5,) [m]).
    """
    n = goals.shape[0] * MAX_WORDS
    kinds = np.zeros((n, MAX_PIECES), dtype=np.int64)
    lens = np.zeros((n, MAX_PIECES))
    npieces = np.zeros(n, dtype=np.int64)
    owner = np.zeros(n, dtype=np.int64)
    count = 0
    for g in range(goals.shape[0]):
        gx, gy, gphi = unit_goal(x, y, yaw, goals[g, 0], goals[g, 1], goals[g, 2], radius)
        k = unit_words(gx, gy, gphi, kinds[count:], lens[count:], npieces[count:])
        owner[count : count + k] = g
        count += k
    total = np.zeros(count)
    order = np.arange(count)
    for i in range(count):
        for j in range(MAX_PIECES):
            total[i] += abs(lens[i, j])
        # Insertion sort: stable (ties keep the solving order) and cheap for a few dozen words.
        j = i
        while j > 0 and total[order[j - 1]] > total[i]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = i
    for r in range(min(max_tries, count)):
        w = order[r]
        word = lens[w] * radius
        if word_free(model, x, y, yaw, kinds[w], word, radius, step, probe):
            return owner[w], kinds[w].copy(), word
    return -1, np.zeros(MAX_PIECES, dtype=np.int64), np.zeros(MAX_PIECES)


@njit(cache=True)
def _integrate(x: float, y: float, yaw: float, kappas: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Poses (M + 1, 3) after each motion (kappa, signed length) from (x, y, yaw)."""
    out = np.empty((kappas.shape[0] + 1, 3))
    out[0, 0], out[0, 1], out[0, 2] = x, y, yaw
    for i in range(kappas.shape[0]):
        x, y, yaw = arc_step(x, y, yaw, kappas[i], lengths[i])
        out[i + 1, 0], out[i + 1, 1], out[i + 1, 2] = x, y, yaw
    return out


# --------------------------------------------------------------------------- search


@dataclass
class _Nodes:
    """Search nodes, one entry per generated node (lists grow as the search goes)."""

    poses: list
    parent: list
    g: list
    h: list
    gear: list  # +1, -1; 0 at the root
    steer: list  # index into the steering grid; -1 at the root
    key: list

    def add(self, pose, parent: int, g: float, h: float, gear: int, steer: int, key: int) -> int:
        self.poses.append(pose)
        self.parent.append(parent)
        self.g.append(g)
        self.h.append(h)
        self.gear.append(gear)
        self.steer.append(steer)
        self.key.append(key)
        return len(self.g) - 1

    def chain(self, leaf: int) -> list[int]:
        """Node indices from the root to ``leaf``."""
        out = [leaf]
        while self.parent[out[-1]] >= 0:
            out.append(self.parent[out[-1]])
        return out[::-1]


@dataclass
class _Problem:
    """What the search reads: the checker's model, the car, the lattice, heuristic and steering."""

    model: CollisionModel
    vehicle: Vehicle
    settings: HybridAStarSettings
    lat: _Lattice
    hgrid: np.ndarray
    goals: np.ndarray
    steers: np.ndarray
    kappas: np.ndarray
    n_motions: int


def _problem(scenario: Scenario, s: HybridAStarSettings, checker: CollisionChecker) -> _Problem:
    v = scenario.vehicle
    goals = np.ascontiguousarray(scenario.parked_poses(), dtype=float)
    lat = _lattice(scenario, s)
    steers = np.linspace(-v.max_steer, v.max_steer, int(s.n_steer))
    return _Problem(
        model=checker.model,
        vehicle=v,
        settings=s,
        lat=lat,
        hgrid=_heuristic_grid(scenario, lat, goals, s.safety_margin),
        goals=goals,
        steers=steers,
        kappas=np.tan(steers) / v.wheelbase,
        n_motions=max(1, math.ceil(s.arc_length / v.step - 1e-12)),
    )


class _Search:
    """Open list, closed cells and nodes of one search, with its two moves."""

    def __init__(self, p: _Problem, start: np.ndarray) -> None:
        s = p.settings
        self.p = p
        self.closed = np.zeros(p.lat.size, dtype=np.uint8)
        self.best_g = np.full(p.lat.size, np.inf)
        self.costs = np.array(
            [s.reverse_penalty, s.gear_change_penalty, s.steer_penalty, s.steer_change_penalty]
        )
        self.lat = p.lat.arr
        x, y, yaw = (float(c) for c in start)
        key, ix, iy = _cell(self.lat, x, y, yaw)
        if key < 0:
            raise ValueError("start: outside the search region")
        h = _heuristic(p.hgrid, ix, iy, x, y, yaw, p.goals, p.vehicle.min_turning_radius)
        self.nodes = _Nodes([], [], [], [], [], [], [])
        self.nodes.add((x, y, yaw), -1, 0.0, h, 0, -1, key)
        self.best_g[key] = 0.0
        self.heap = [(s.heuristic_weight * h, 0)]

    def pop(self) -> int:
        """The open node of least f whose cell is still open (now closed), or -1 when none is left."""
        while self.heap:
            _, i = heapq.heappop(self.heap)
            key = self.nodes.key[i]
            if not self.closed[key]:
                self.closed[key] = 1
                return i
        return -1

    def analytic(self, i: int):
        """The Reeds-Shepp expansion from node ``i`` (see :func:`_analytic`)."""
        p, s = self.p, self.p.settings
        x, y, yaw = self.nodes.poses[i]
        r = p.vehicle.min_turning_radius
        probe = 2.0 * s.xy_resolution
        return _analytic(p.model, x, y, yaw, p.goals, r, p.vehicle.step, s.analytic_candidates, probe)

    def expand(self, i: int) -> None:
        """Queue the usable children of node ``i``."""
        p, s, nd = self.p, self.p.settings, self.nodes
        x, y, yaw = nd.poses[i]
        parent = np.array([x, y, yaw, nd.g[i], nd.gear[i], nd.steer[i]])
        poses, keys, gs, hs = _children(
            p.model, parent, p.steers, p.kappas, self.costs, s.arc_length, p.n_motions, self.lat,
            self.closed, self.best_g, p.hgrid, p.goals, p.vehicle.min_turning_radius,
        )  # fmt: skip
        nk = len(p.kappas)
        for row, (key, pose, g, h) in enumerate(
            zip(keys.tolist(), poses.tolist(), gs.tolist(), hs.tolist(), strict=True)
        ):
            if key >= 0:
                j = nd.add(tuple(pose), i, g, h, 1 if row < nk else -1, row % nk, key)
                heapq.heappush(self.heap, (g + s.heuristic_weight * h, j))


def _search(search: _Search, t0: float, stats: HybridAStarStats):
    """Run the A* loop; returns (status, reason, leaf node, Reeds-Shepp word or None)."""
    s = search.p.settings
    expansions = attempts = 0
    while True:
        if expansions >= s.max_expansions:
            return Status.STEP_BUDGET_EXHAUSTED, f"no path within {s.max_expansions} expansions", -1, None
        if time.perf_counter() - t0 > s.time_limit_s:
            return Status.TIME_BUDGET_EXHAUSTED, f"no path within {s.time_limit_s:g} s", -1, None
        i = search.pop()
        if i < 0:
            # Status has no "no solution" member; an exhausted lattice is the search's budget.
            return (
                Status.STEP_BUDGET_EXHAUSTED,
                "the search space is exhausted: no path on the lattice",
                -1,
                None,
            )
        expansions += 1
        stats.expansions = expansions
        if (expansions - 1) % s.analytic_interval == 0 or search.nodes.h[i] <= s.analytic_near:
            attempts += 1
            stats.analytic_attempts = attempts
            found = search.analytic(i)
            if found[0] >= 0:
                return Status.SUCCESS, "Reeds-Shepp expansion reached the goal", i, found
        search.expand(i)


def _build_path(p: _Problem, nodes: _Nodes, start: np.ndarray, leaf: int, found) -> Path:
    """Densify the arcs of the chain and the Reeds-Shepp pieces into motions of at most one step."""
    goal_index, kinds, lens = found
    arc = p.settings.arc_length
    kap: list[float] = []
    ds: list[float] = []
    for j in nodes.chain(leaf)[1:]:
        kap += [float(p.kappas[nodes.steer[j]])] * p.n_motions
        ds += [nodes.gear[j] * arc / p.n_motions] * p.n_motions
    word_kap, word_ds = word_motions(kinds, lens, p.vehicle.min_turning_radius, p.vehicle.step)
    kap_arr, ds_arr = np.concatenate((kap, word_kap)), np.concatenate((ds, word_ds))
    poses = _integrate(float(start[0]), float(start[1]), float(start[2]), kap_arr, ds_arr)
    poses[-1] = p.goals[goal_index]
    return Path(
        poses=poses,
        directions=np.where(ds_arr > 0, 1, -1).astype(np.int64),
        steering=np.arctan(kap_arr * p.vehicle.wheelbase),
        source=np.full(len(ds_arr), SOURCE_RRT, dtype=np.int64),
    )


@dataclass
class HybridAStarStats(PlanStats):
    """:class:`~parkplan.world.result.PlanStats` of Hybrid A*: ``rrt_steps`` and ``tree_nodes``
    are its expansions (closed cells, one per expansion).

    Attributes
    ----------
    expansions : int
        Nodes expanded.
    nodes : int
        Nodes generated.
    analytic_attempts : int
        Reeds-Shepp expansions tried.
    goal_index : int or None
        The parked pose reached (into ``scenario.parked_poses()``).
    heuristic_time_s : float
        Building the lattice and the 2-D heuristic.
    """

    expansions: int = 0
    nodes: int = 0
    analytic_attempts: int = 0
    goal_index: int | None = None
    heuristic_time_s: float = 0.0


def plan_hybrid_astar(
    scenario: Scenario,
    settings: HybridAStarSettings | None = None,
    checker: CollisionChecker | None = None,
) -> PlanResult:
    """Plan a parking manoeuvre with Hybrid A* (module docstring).

    Parameters
    ----------
    scenario : Scenario
        World, car, start and goal; every pose of ``scenario.parked_poses()`` is a goal.
    settings : HybridAStarSettings, optional
        Lattice, costs, heuristic and budgets; defaults to ``HybridAStarSettings()``.
    checker : CollisionChecker, optional
        Reuse a checker built for this scenario.

    Returns
    -------
    PlanResult
        With :class:`HybridAStarStats` (``method`` "hybrid-astar"); ``search_tree`` holds the
        generated nodes. The first call in a process compiles the kernels before its clock starts.

    Examples
    --------
    >>> from parkplan.world.lots import perpendicular_lot
    >>> plan_hybrid_astar(perpendicular_lot()).status.value
    'success'
    """
    s = settings or HybridAStarSettings()
    check_trajectory_limits(scenario.vehicle, s.trajectory)
    load_kernels()
    stats = HybridAStarStats(method="hybrid-astar")
    t0 = stats.started
    v = scenario.vehicle
    if checker is None:
        checker = CollisionChecker(
            scenario.obstacles, v, scenario.bounds, s.safety_margin, s.collision_resolution
        )
    if not checker.pose_free(scenario.start)[0]:
        stats.stop_reason = "the start pose is in collision or outside the bounds"
        return finished(Status.INVALID_START, stats)
    if not all(checker.pose_free(scenario.parked_poses())):
        stats.stop_reason = "the goal pose is in collision or outside the bounds"
        return finished(Status.INVALID_GOAL, stats)
    with stats.timed("heuristic_time_s"):
        p = _problem(scenario, s, checker)
    search = _Search(p, scenario.start)
    with stats.timed("plan_time_s"):
        status, stats.stop_reason, leaf, found = _search(search, t0, stats)
    stats.tree_nodes = stats.rrt_steps = stats.expansions
    stats.nodes = len(search.nodes.g)
    nodes = search.nodes
    tree = SearchTree(np.array(nodes.poses), np.array(nodes.parent, dtype=np.int64))
    if found is None:
        return finished(status, stats, search_tree=tree)
    stats.goal_index = int(found[0])
    path = _build_path(p, nodes, scenario.start, leaf, found)
    trajectory = timed_trajectory(path, checker.model, v, s.trajectory, stats)
    return finished(status, stats, path, search_tree=tree, trajectory=trajectory)


@functools.cache
def load_kernels() -> None:
    """Run every kernel once on a small lot, with the argument types planning uses.

    Numba compiles (or loads from its cache) on first use, which takes seconds; doing it here,
    before a plan's clock starts, keeps that out of the time budget and the reported times.
    """
    box = np.array([[4.0, 2.0], [5.0, 2.0], [5.0, 3.0], [4.0, 3.0]])
    scenario = Scenario(
        start=np.zeros(3), goal=np.array([8.0, 0.0, 0.0]), obstacles=(box,), bounds=(-6.0, 16.0, -6.0, 6.0)
    )
    s = HybridAStarSettings()
    checker = CollisionChecker(scenario.obstacles, scenario.vehicle, scenario.bounds)
    checker.pose_free(scenario.start)
    search = _Search(_problem(scenario, s, checker), scenario.start)
    found = search.analytic(0)
    search.expand(0)
    _build_path(search.p, search.nodes, scenario.start, 0, found)
