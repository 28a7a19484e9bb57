"""RRT growth towards a target tree (paper Algorithms 2, 3 and the loop of Algorithm 5).

One compiled kernel serves both planners. Basic RRT (Algorithm 2) is the case of a target tree
that holds the goal pose alone; the model-based planner gives it the imagined tree.

Each step (:func:`grow`): random choice (Algorithm 3, :func:`_choose`) picks, with probability
``bias`` (the paper's 0.5), the next target-tree node in a fixed cyclic order, otherwise a
uniformly random collision-free pose of the sampling region; the nearest tree node N under
d = dx^2 + dy^2 + dyaw^2 is found (exactly, on a grid: :mod:`parkplan.planning.nearest`); point
pursuit (Algorithm 1) moves N one step towards the sample (:func:`_extend`); the end pose A joins
the tree and is tested for a connection to the target tree (:mod:`parkplan.planning.connection`),
else tracked along a target line (:mod:`parkplan.planning.tracking`). When every angle in the
chosen direction collides, the node is remembered as blocked in that direction, so the next
sample that picks it fails at once, as the full scan would.

Next-nearest retry (``alternates``, ours; 0 is the paper's Algorithm 2, which then skips the step).
When the nearest node cannot move towards the sample (blocked, or every angle collides), the
nearest of the other nodes is tried, up to ``alternates`` more times. On long routes the node
nearest to everything ahead is often pressed against the parked row with its forward angles all
blocked, so every target-biased step chose it and failed, and only a free-space sample near
another node moved the tree on (``benchmarks/growth.py`` measures the steps with it). In the
built-in lots the model-based planner's nearest node is never stuck this way: its paths there
are the same with or without (basic RRT's are not; the planner leaves it at 0 by default).

Cyclic order ("in proper order", which the paper leaves open): outermost nodes of all lines first,
then the next layer in, and so on, because the outer nodes lie in the aisle where the RRT arrives.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan.budget import kernel_passed
from parkplan.geometry.borrowed import borrowed
from parkplan.geometry.collision import CollisionModel, pose_free
from parkplan.geometry.pursuit import Motions, best_candidate, resolve
from parkplan.planning.connection import Found, scan, yaw_index
from parkplan.planning.nearest import build_grid, insert, nearest
from parkplan.planning.region import mapped_sample
from parkplan.planning.target_tree import PackedTargetTree
from parkplan.planning.tracking import horizon_ends, track


class RRTNodes(NamedTuple):
    """The arrays of a growing RRT as the growth kernel writes them (one row per node)."""

    poses: np.ndarray  # (C, 3)
    parent: np.ndarray  # (C,) -1 at the root
    direction: np.ndarray  # (C,) of the motion from the parent: +1 / -1
    steer: np.ndarray  # (C,) its steering index into Motions
    cost: np.ndarray  # (C,) path length from the root [m]


class RRTArrays:
    """A growing RRT: :class:`RRTNodes` with room for ``capacity`` nodes, ``count`` of them used;
    :meth:`reserve` makes more."""

    def __init__(self, root: np.ndarray, capacity: int) -> None:
        self.nodes = RRTNodes(np.zeros((capacity, 3)), np.full(capacity, -1, dtype=np.int64),
                              np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64),
                              np.zeros(capacity))  # fmt: skip
        self.nodes.poses[0] = root
        self.count = 1

    def reserve(self, extra: int) -> None:
        """Room for ``extra`` more nodes (at least doubling when it grows, so copies stay cheap).

        The growth kernel's per-call arrays are as long as the tree's, so an early stop after a
        few hundred steps should not pay for a 50,000-node tree.
        """
        need = self.count + extra
        size = len(self.nodes.parent)
        if need <= size:
            return
        size = max(need, 2 * size)
        grown = []
        for name, old in zip(RRTNodes._fields, self.nodes, strict=True):
            new = np.full((size, *old.shape[1:]), -1 if name == "parent" else 0, dtype=old.dtype)
            new[: self.count] = old[: self.count]
            grown.append(new)
        self.nodes = RRTNodes(*grown)

    def branch(self, leaf: int) -> np.ndarray:
        """Node indices from the root to ``leaf``."""
        return _branch(self.nodes.parent, leaf)


@njit(cache=True)
def _branch(parent: np.ndarray, leaf: int) -> np.ndarray:
    """Node indices from the root to ``leaf``, following ``parent`` (-1 at the root)."""
    n = 0
    i = leaf
    while i >= 0:
        n += 1
        i = parent[i]
    out = np.empty(n, dtype=np.int64)
    for q in range(n - 1, -1, -1):
        out[q] = leaf
        leaf = parent[leaf]
    return out


class GrowthParams(NamedTuple):
    """The growth kernel's settings (from :class:`~parkplan.planning.planner.PlannerSettings`)."""

    tol_xy: float  # goal tolerance [m]
    tol_yaw: float  # [rad]
    bias: float  # probability of a target-tree node as the sample (Algorithm 3)
    early: bool  # return at the first connection
    alternates: int  # next-nearest nodes tried when the nearest cannot move
    track_motions: int  # the tracking join's budget (0: off)
    track_lead: int  # how far ahead on the line it aims [motions]
    basin_xy: float  # track from nodes this near a candidate too (0: off) [m]
    basin_yaw: float  # [rad]
    deadline: float = np.inf  # time.perf_counter() reading at which the batch stops early (inf: none)


class Draws(NamedTuple):
    """One batch's random numbers: the choice of each step (in [0, 1)) and its free-space samples,
    ``samples[it, m]`` the m-th try of step ``it``, mapped by ``smap``
    (:func:`~parkplan.planning.region.mapped_sample`)."""

    choice: np.ndarray
    samples: np.ndarray
    smap: np.ndarray


@njit(cache=True, inline="always")
def _choose(model, tg, draws, it: int, ptr: int, bias: float):
    """Algorithm 3: the next target-tree node in the cyclic order with probability ``bias``, else the
    first collision-free try of the step's free-space samples (the last try if none is). Returns
    (x, y, yaw, ptr)."""
    if draws.choice[it] < bias:
        j = tg.order[ptr]
        ptr = (ptr + 1) % tg.order.shape[0]
        return tg.conn_poses[j, 0], tg.conn_poses[j, 1], tg.conn_poses[j, 2], ptr
    px, py, pyaw = mapped_sample(draws.samples, it, 0, draws.smap)
    for m in range(draws.samples.shape[1]):
        px, py, pyaw = mapped_sample(draws.samples, it, m, draws.smap)
        if pose_free(model, px, py, pyaw):
            break
    return px, py, pyaw, ptr


@njit(cache=True, inline="always")
def _extend(model, mo, poses, count, grid, px, py, pyaw, alternates, blocked, skip, it):
    """Point pursuit (Algorithm 1) from the nearest node towards the sample, then from up to
    ``alternates`` next nearest while it cannot move. Returns (ok, node, x, y, yaw, direction, k)."""
    head, nxt, cells = grid
    ok = False
    nn = -1
    ax, ay, ayaw, dr, k = 0.0, 0.0, 0.0, 1, 0
    for _ in range(alternates + 1):
        nn = nearest(poses, count, head, nxt, cells, px, py, pyaw, skip, it)
        if nn < 0:
            break
        nx, ny, nyaw = poses[nn, 0], poses[nn, 1], poses[nn, 2]
        dr, k = best_candidate(mo, nx, ny, nyaw, px, py, pyaw, True)
        side = 0 if dr > 0 else 1
        if not blocked[nn, side]:  # else every angle in this direction collides: known, no scan
            ok, ax, ay, ayaw, dr, k = resolve(model, mo, nx, ny, nyaw, px, py, pyaw, dr, k)
            blocked[nn, side] = not ok
        if ok:
            break
        skip[nn] = it
    return ok, nn, ax, ay, ayaw, dr, k


@njit(cache=True, inline="always")
def _add(tree, count, grid, parent, x, y, yaw, direction, k, step):
    """Node ``count`` at (x, y, yaw), reached from ``parent`` by one motion."""
    tree.poses[count, 0] = x
    tree.poses[count, 1] = y
    tree.poses[count, 2] = yaw
    insert(grid[0], grid[1], grid[2], tree.poses, count)
    tree.parent[count] = parent
    tree.direction[count] = direction
    tree.steer[count] = k
    tree.cost[count] = tree.cost[parent] + step


@njit(cache=True)
def grow(model: CollisionModel, mo: Motions, tree: RRTNodes, count: int, tg: PackedTargetTree, ptr: int,
         draws: Draws, p: GrowthParams, found: Found):  # fmt: skip
    """Run ``len(draws.choice)`` RRT steps (module docstring); update ``tree`` and ``found`` in place.

    ``found`` holds the cheapest connection so far (:mod:`parkplan.planning.connection`). A rigid
    connection always beats a tracking join: the tree grows as without tracking, a run whose first
    connection is rigid ends as without it, and with ``stop="paper"`` a batch with any rigid
    connection keeps the cheapest rigid one. With ``p.early`` the kernel returns at the first
    connection, and past ``p.deadline`` (checked every 64 steps) it returns early.

    Returns
    -------
    count : int
        Nodes in the tree.
    ptr : int
        Position in the cyclic target order.
    steps : int
        Steps run.
    """
    # Read-only inputs: no reference counting in the calls below (borrowed.py).
    model, mo, tg, draws = borrowed(model), borrowed(mo), borrowed(tg), borrowed(draws)
    yaw_order, yaw_sorted = yaw_index(tg.conn_poses)
    grid = build_grid(tree.poses, count, tg.conn_poses, draws.samples, draws.smap)
    capacity = tree.poses.shape[0]
    blocked = np.zeros((capacity, 2), dtype=np.bool_)
    skip = np.full(capacity, -1, dtype=np.int64)  # step at which a node was left out of the query
    cand_at = np.full(tg.line_poses.shape[:2], -1, dtype=np.int64)  # candidate of each line pose
    for j in range(tg.conn_poses.shape[0]):
        cand_at[tg.conn_line[j], tg.conn_index[j]] = j
    scratch_d = np.zeros(max(p.track_motions, 1), dtype=np.int64)
    scratch_k = np.zeros(max(p.track_motions, 1), dtype=np.int64)
    tracking = p.track_motions > 0
    win = max(p.tol_yaw, p.basin_yaw) if tracking and p.basin_xy > 0.0 else p.tol_yaw
    ends = horizon_ends(mo, max(p.track_lead, 1))
    best = found.record
    for it in range(draws.choice.shape[0]):
        if (it & 63) == 63 and kernel_passed(p.deadline):  # the clock every 64 steps: past it, stop
            return count, ptr, it
        px, py, pyaw, ptr = _choose(model, tg, draws, it, ptr, p.bias)
        ok, nn, ax, ay, ayaw, dr, k = _extend(model, mo, tree.poses, count, grid, px, py, pyaw, p.alternates,
                                              blocked, skip, it)  # fmt: skip
        if not ok or count >= capacity:
            continue
        _add(tree, count, grid, nn, ax, ay, ayaw, dr, k, mo.step)
        tr_j = scan(model, mo.step, tg, yaw_order, yaw_sorted, count, tree.cost[count], ax, ay, ayaw, win,
                    p.tol_xy, p.tol_yaw, p.basin_xy if tracking else 0.0, p.basin_yaw, tracking,
                    best)  # fmt: skip
        b = best[0]
        if tr_j >= 0 and not (b["node"] >= 0 and b["rest"] < 0):  # no rigid connection so far
            line = tg.conn_line[tr_j]
            n_tr, jr = track(model, mo, ends, ax, ay, ayaw, tg.line_poses[line], tg.line_len[line],
                             tg.line_dirs[line], tg.line_kappas[line], cand_at[line], tg.conn_index[tr_j],
                             p.tol_xy, p.tol_yaw, p.track_motions, scratch_d, scratch_k)  # fmt: skip
            if n_tr > 0:
                total = tree.cost[count] + (n_tr + tg.line_len[line] - 1 - jr) * mo.step
                if b["node"] < 0 or total < b["cost"]:
                    b["node"] = count
                    b["target"] = tr_j
                    b["cost"] = total
                    b["rest"] = jr
                    b["tracked"] = n_tr
                    found.track_d[:n_tr] = scratch_d[:n_tr]
                    found.track_k[:n_tr] = scratch_k[:n_tr]
        count += 1
        if p.early and best[0]["node"] >= 0:
            return count, ptr, it + 1
    return count, ptr, draws.choice.shape[0]
