"""Model-based target trees: imagination (paper Sec. III-C, Fig. 3).

Imagine the car already parked at the goal, drive it out with pre-defined strategies, and reverse
those drive-out paths: every reversed path is a feasible way in, and together they form the
target tree that the RRT only has to reach.

Strategies (the paper's), each line ending in ``nodes_per_line`` = 20 nodes:

* perpendicular: forward, straight for as short as collision-freedom allows, then a fixed steering
  angle from -30 to 30 deg in 2 deg steps: 31 lines, 620 nodes (the car parks in reverse);
* parallel: back up as far as is free (at most ``parallel_max_backup``), then forward at full
  lock towards the aisle until half the body is out of the slot (body centre moved
  ``half_out_shift`` sideways; further, as little as needed, if a line's fixed-angle part would
  otherwise collide), then a fixed angle from -30 to 30 deg: 31 lines for each of the two facings
  the parked car may have in the slot (the goal, and the goal turned by pi about the body centre,
  when the scenario allows ``either_facing``): 62 lines, 1240 nodes;
* echelon: reverse, straight, then a fixed angle from 0 to 30 deg, turning towards the aisle's
  open side: 16 lines, 320 nodes (the car parks nose in).

Any goal (beyond the paper). Trees are built in the goal pose's frame from the real obstacles, so
they work for any goal a user describes:

* perpendicular and echelon leave through the slot's open end(s) found by
  :mod:`parkplan.world.classify` (``exits``: forward for a car parked in reverse, reverse for one parked
  nose in, both for a drive-through stall); each exit adds its lines;
* **open** (no enclosing slot): fixed angles straight from the goal, ``open_steers`` = 17 evenly
  from -max to max steering (0 included), forward and in reverse: 2 x 17 = 34 lines, 680 nodes.
  Where none of them is complete (a goal in a cramped place), the **open search**
  (:func:`open_tree_by_search`) adds lines: a fewest-cusp search over 1 m moves for poses from which
  a full fixed-angle line is free, in each gear, and those lines, with nodes along their heads as
  well. In TPCAP case 20 (a pocket at the bottom of a winding channel: every one-move line ends
  within 2.5 m of the goal) the escapes lie up the channel, 1-3 cusps out, and over seeds 0-19 at
  0.75 rad the median RRT steps fell from 62,838 to 12,615 and the paths' cusps from 19 to 1;
* when the one-move strategy yields no complete line (a slot too short or narrow), the planner
  asks for two multi-move fallbacks in turn, keeping one only if it has more complete lines:
  the **shuffle** (:func:`parallel_shuffle_tree`, :func:`slot_shuffle_tree`): full-lock moves,
  each as far as is free, alternating forward and reverse with opposite lock (both turn the car
  the same way), at most ``max_shuffles`` = 8 pairs, trying the exit before each pair; then the
  **search** (:func:`tree_by_search`): a fewest-cusp search over single motions with 21 steering
  values, for poses from which the car is out and a full fixed-angle line is free. Lines keep the
  fixed motion length, so every motion of every line is still exactly one step. A perpendicular
  or echelon search also **turns round**: a second search for escapes facing the other way
  (within ``turn_round_tol_deg`` = 90 deg of the first lines' mean entrance heading plus pi)
  with a free fixed-angle run in the other gear, whose lines are added. All the first lines'
  entrances face one way along the aisle; an RRT that arrives facing the other way (from a start
  facing away from the slot) then finds entrances it can join without turning the car itself.
  In TPCAP case 19 at 42.97 deg (start 172 deg from every entrance) the first search gives 47
  lines and the turning search (151,892 poses; it turns at the aisle's open far end, 1-2 cusps)
  52 more: 99 lines, 1,980 nodes; 20 of 20 seeds plan (median 0.24 s CPU, 75 m, 6 cusps) against
  3 of 5 (2.7 s, 50 m, 37 cusps). Where no turn is free (``lots.echelon_lot`` with a 3.5 m
  aisle, where the tree's search is asked for directly) the second search adds nothing and costs its
  ``search_max_nodes`` (about 1 s); the paper's trees (no fallback) never run it.
  In a parallel or echelon slot the planner asks for the search only where its driver's exit
  (:mod:`parkplan.planning.slot_exit`: moves of any length, tested at a finer resolution) finds
  no way out; that exit leaves the slot in far fewer moves than these whole-motion lines, and
  where the aisle blocks the fixed-angle runs (the 3.5 m echelon aisle above) it is found in
  milliseconds where the search spent 8-9 s.

Choices where the paper is silent (all in :class:`TreeSettings`): each line's fixed-angle part is
``line_length`` (10 m) long with its 20 nodes evenly along it (0.5 m apart), so the outer nodes lie
well out in the aisle, where the RRT arrives; the straight (perpendicular, echelon) or full-lock
(parallel) transition is the shortest, in whole motions, for which the whole line is
collision-free. Where no transition length frees the whole line (a low steering angle running into
the far side of the aisle, say), the line is kept *incomplete*: its 20 nodes are spread over its
longest free prefix (whole motions apart), and it is dropped only if that prefix is shorter than 20
motions. Random choice samples only the nodes of complete lines (when there are any); incomplete
lines stay connection targets. Their nodes end against walls, heading across the aisle, and chasing
them cost the RRT about four times as many steps in the built-in perpendicular lot (median 3500 vs
880 steps over 20 seeds). The turning side of the parallel and echelon strategies is the one giving
more free lines. Every motion of every line is checked with the swept-footprint test, so every
node and every way in is collision-free.

Perpendicular lines run on (``extend_kinds``). A perpendicular drive-out leaves straight across
the aisle, so a line only meets the RRT, which arrives along the aisle, once it has turned about a
quarter turn; a quarter turn takes pi R / 2, which 10 m covers only from 22 deg up (R <= 6.4 m).
So a complete perpendicular line's fixed angle continues, where it is free, up to
``max_line_length`` (15 m: a quarter turn for every angle from 18 deg, R = 8 m) and at most a half
turn, in whole node spacings, its 20 nodes spread evenly over the longer part (:func:`_extended`);
lines stopped by the far side stay as they are. With 10 m lines the RRT passed the slot heading
along the aisle where no line had a matching pose (in the built-in lot only 115 of 200 seeds joined
within the first 1000 steps; 11 of 100 in an 8 m aisle); run on, 199 of 200 and 100 of 100. In
open space the lines reach out where the RRT seldom goes, so the cap matters: at 20-30 m the TPCAP
perpendicular cases 2 and 8 joined in the first 1000 steps less often than at 15 m (22-87 vs 97-100
of 100). Echelon and parallel lines already run along the aisle within 10 m and connect within the
first 1000 steps in every seed; running them on only added cusps, so they keep ``line_length``.
For the same reason random choice in a perpendicular tree also samples the nodes of an incomplete
line whose free part has turned a quarter turn: it runs along the aisle and is stopped only past it
(at full lock in a 5.5 m aisle, by the row); there 77 of 100 seeds joined in the first 1000 steps
without them, 90 with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan import budget
from parkplan.budget import kernel_passed
from parkplan.checks import in_range, integer, non_negative, optional, positive, setting, validate
from parkplan.geometry.borrowed import borrowed
from parkplan.geometry.collision import (
    CollisionModel,
    edge_meets_rect,
    grown_travel,
    motion_exact,
    motion_free,
    motion_free_from,
    motion_samples,
    point_in_polygon,
    pose_free,
    quick_reach,
    rect_frame,
)
from parkplan.geometry.poses import in_frames
from parkplan.geometry.replay import replay
from parkplan.geometry.vehicle import Vehicle, arc_step


@dataclass(frozen=True)
class TreeSettings:
    """Parameters of the imagined drive-out strategies (module docstring). Lengths in metres.

    Parameters
    ----------
    nodes_per_line : int
        Tree nodes on each line's fixed-angle part (the paper's 20).
    line_length : float
        Fixed-angle length a complete line needs.
    max_line_length, max_line_turn_deg : float
        For the kinds in ``extend_kinds``, complete lines run on where free up to this length and
        this turn [deg].
    extend_kinds : tuple of str
        Slot kinds whose lines run on (perpendicular: they leave across the aisle).
    steer_step_deg : float
        Spacing of the fixed steering angles [deg] (the paper's 2).
    max_straight : float
        Longest straight (or full-lock) transition before the fixed angle.
    parallel_max_backup : float
        How far the parallel strategy backs up first, at most.
    half_out_shift : float or None
        Sideways shift of the body centre at which a parallel drive-out is half out of the slot
        (None: 0.6 car widths).
    handover_gap : float
        Connection candidates keep the body this far clear of the parked footprint, so every
        motion in the slot is the tree line's.
    open_steers : int
        Fixed angles of an open goal's lines, from -max to max steering.
    max_shuffles : int
        Full-lock move pairs of the shuffle fallback, at most.
    search_steers, search_cell, search_yaw_cell_deg, search_max_nodes, search_max_exits
        The search fallback (:func:`tree_by_search`): steering values, merge grid [m, deg], node
        budget (0: off) and escapes kept.
    turn_round_tol_deg : float
        Heading tolerance of the search's turned-round lines [deg] (0: no turned-round lines).
    turn_round_heads : int
        Escapes of the first search from which the turned-round lines are looked for.
    escape_test_steers : int
        Steering values (full lock to full lock) of the test that a searched pose can leave: is a
        full fixed-angle run free at one of them? Five keep the test cheap; the lines use every
        angle.
    open_search_motions, open_search_steers, open_search_cell, open_search_yaw_cell_deg,
    open_search_max_nodes
        The open goal's search (:func:`open_tree_by_search`): motions per move, steering values,
        merge grid [m, deg], node budget per gear (0: off).
    """

    nodes_per_line: int = setting(20, integer(1))
    line_length: float = setting(10.0, positive)
    max_line_length: float = setting(15.0, positive)
    max_line_turn_deg: float = setting(180.0, positive)
    extend_kinds: tuple[str, ...] = ("perpendicular",)
    steer_step_deg: float = setting(2.0, positive)
    max_straight: float = setting(8.0, positive)
    parallel_max_backup: float = setting(1.5, positive)
    half_out_shift: float | None = setting(None, optional(non_negative))
    handover_gap: float = setting(1.0, non_negative)
    open_steers: int = setting(17, integer(1))
    max_shuffles: int = setting(8, integer(0))
    search_steers: int = setting(21, integer(2))  # spread from full lock left to full lock right
    search_cell: float = setting(0.01, positive)
    search_yaw_cell_deg: float = setting(1.0, positive)
    search_max_nodes: int = setting(200_000, integer(0))
    search_max_exits: int = setting(16, integer(0))
    turn_round_tol_deg: float = setting(90.0, in_range(0.0, 180.0))
    turn_round_heads: int = setting(4, integer(0))
    escape_test_steers: int = setting(5, integer(2))
    open_search_motions: int = setting(10, integer(1))
    open_search_steers: int = setting(11, integer(2))
    open_search_cell: float = setting(0.2, positive)
    open_search_yaw_cell_deg: float = setting(4.0, positive)
    open_search_max_nodes: int = setting(20_000, integer(0))

    def __post_init__(self) -> None:
        validate(self, "tree.")


@dataclass(frozen=True)
class Line:
    """One way in: poses in parking-in order (the last is the goal) and the motions between them."""

    poses: np.ndarray  # (n + 1, 3)
    directions: np.ndarray  # (n,) +1 / -1
    kappas: np.ndarray  # (n,)
    node_index: np.ndarray  # indices into poses of this line's tree nodes, outermost first
    steer: float  # steering angle of the fixed-angle part [rad]
    straight_steps: int  # motions in the transition (straight or full-lock) part before the fixed angle
    complete: bool = True  # the fixed-angle part reached its full length (``line_length``)


@dataclass(frozen=True)
class TargetTree:
    """The target tree: lines into one goal, and their nodes."""

    kind: str
    goal: np.ndarray
    lines: tuple[Line, ...]
    dropped: int = 0  # strategy lines that could not be made collision-free
    settings: TreeSettings = field(default_factory=TreeSettings)
    # "single" (one move), "shuffle-k" (k full-lock moves), "search-k": k direction changes, in the
    # searched head of a slot's lines, in the whole line of an open goal's (which has no slot part)
    strategy: str = "single"
    note: str = ""  # what a fallback strategy found when it was not kept

    @property
    def n_nodes(self) -> int:
        return int(sum(len(line.node_index) for line in self.lines))

    def nodes(self) -> np.ndarray:
        """Node poses (T, 3), line after line."""
        if not self.lines:
            return np.zeros((0, 3))
        return np.vstack([line.poses[line.node_index] for line in self.lines])

    def packed(self) -> PackedTargetTree:
        """Padded arrays for the compiled RRT kernel (see :class:`PackedTargetTree`)."""
        lines = self.lines
        along = self.kind in self.settings.extend_kinds  # perpendicular: lines along the aisle count
        chased = np.array([line.complete or (along and _fixed_turn(line) >= 0.5 * math.pi - 1e-9)
                           for line in lines])  # fmt: skip
        return PackedTargetTree(*_pack(
            np.concatenate([line.poses for line in lines]),
            np.concatenate([line.directions for line in lines]).astype(np.int64),
            np.concatenate([line.kappas for line in lines]).astype(float),
            np.array([len(line.poses) for line in lines], dtype=np.int64),
            np.concatenate([line.node_index for line in lines]).astype(np.int64),
            np.array([len(line.node_index) for line in lines], dtype=np.int64), chased,
        ))  # fmt: skip


@njit(cache=True)
def _pack(poses, dirs, kappas, n_poses, nodes, n_nodes, chased):
    """:class:`PackedTargetTree`'s arrays from the lines' arrays one after another (``n_poses`` poses and
    ``n_nodes`` nodes each). Candidates: each line's poses up to its innermost node; order: the
    outermost node of every line (of the ``chased`` lines, if any is), then the next layer in."""
    n_lines = n_poses.shape[0]
    width = n_poses.max()
    line_poses = np.zeros((n_lines, width, 3))
    line_dirs = np.zeros((n_lines, max(width - 1, 1)), dtype=np.int64)
    line_kappas = np.zeros((n_lines, max(width - 1, 1)))
    first_node = np.zeros(n_lines + 1, dtype=np.int64)
    stops = np.zeros(n_lines, dtype=np.int64)
    p = m = 0
    for i in range(n_lines):
        n = n_poses[i]
        line_poses[i, :n] = poses[p : p + n]
        line_dirs[i, : n - 1] = dirs[m : m + n - 1]
        line_kappas[i, : n - 1] = kappas[m : m + n - 1]
        p += n
        m += n - 1
        first_node[i + 1] = first_node[i] + n_nodes[i]
        stops[i] = nodes[first_node[i] : first_node[i + 1]].max() + 1
    offsets = np.cumsum(stops) - stops
    total = stops.sum()
    cl = np.empty(total, dtype=np.int64)
    ci = np.empty(total, dtype=np.int64)
    cand = np.empty((total, 3))
    goal = np.empty((total, 3))
    for i in range(n_lines):
        for k in range(stops[i]):
            c = offsets[i] + k
            cl[c], ci[c] = i, k
            cand[c] = line_poses[i, k]
            goal[c] = line_poses[i, n_poses[i] - 1]
    use = chased if chased.any() else np.ones(n_lines, dtype=np.bool_)
    order = np.empty(first_node[n_lines], dtype=np.int64)
    n_order = 0
    for layer in range(n_nodes.max()):
        for i in range(n_lines):
            if use[i] and layer < n_nodes[i]:
                order[n_order] = offsets[i] + nodes[first_node[i] + layer]
                n_order += 1
    return (line_poses, n_poses, line_dirs, line_kappas, cl, ci, cand, in_frames(cand, goal), goal,
            order[:n_order].copy())  # fmt: skip


class PackedTargetTree(NamedTuple):
    """A target tree as arrays for the compiled RRT kernel.

    Connection candidates are every pose of every line's fixed-angle part (from the outermost node
    to the innermost), so the RRT may join a line between two of its 20 nodes; random choice
    (Algorithm 3) samples only the nodes of complete lines (in a perpendicular tree also of lines
    that turn a quarter turn; module docstring), in ``order``: the outermost node of every line
    first, then the next layer in, and so on.
    """

    line_poses: np.ndarray  # (L, P, 3) poses in parking-in order, padded
    line_len: np.ndarray  # (L,) poses per line
    line_dirs: np.ndarray  # (L, P - 1) motion directions
    line_kappas: np.ndarray  # (L, P - 1) motion curvatures
    conn_line: np.ndarray  # (C,) line of each connection candidate
    conn_index: np.ndarray  # (C,) its index on the line
    conn_poses: np.ndarray  # (C, 3)
    conn_rel: np.ndarray  # (C, 3) the line's parked pose in the candidate's frame
    conn_goal: np.ndarray  # (C, 3) the line's parked pose
    order: np.ndarray  # indices into the candidates of the tree nodes, in sampling order

    def restricted(self, keep: np.ndarray) -> PackedTargetTree:
        """The same tree with only the candidates ``keep`` (bool, (C,)); the order is remapped."""
        new = np.full(len(keep), -1, dtype=np.int64)
        new[keep] = np.arange(int(keep.sum()))
        order = new[self.order]
        return self._replace(
            conn_line=self.conn_line[keep], conn_index=self.conn_index[keep],
            conn_poses=self.conn_poses[keep], conn_rel=self.conn_rel[keep],
            conn_goal=self.conn_goal[keep], order=order[order >= 0],
        )  # fmt: skip


def _fixed_turn(line: Line) -> float:
    """How far the fixed-angle part of ``line`` turns the car [rad]."""
    n_arc = len(line.poses) - 1 - line.straight_steps
    return float(np.abs(np.diff(np.unwrap(line.poses[: n_arc + 1, 2]))).sum())


def handover(packed: PackedTargetTree, vehicle: Vehicle, gap: float) -> PackedTargetTree:
    """Keep only the candidates where the body is clear of the parked footprint grown by ``gap``.

    The RRT then hands over to the target tree outside the slot, and every movement inside the slot
    comes from the tree line (no shuffling at the slot mouth: in the built-in perpendicular lot,
    direction changes while the body overlaps the stall fell from a mean 0.95 to 0 over 40 seeds,
    for 13 % more steps). Where that leaves no candidate, the tree is kept whole.
    """
    if gap <= 0:
        return packed
    keep = np.ones(len(packed.conn_poses), dtype=bool)
    ends = packed.line_poses[np.arange(len(packed.line_len)), packed.line_len - 1]
    for goal in {tuple(end) for end in ends}:  # each parked pose (facing) once
        mine = np.all(packed.conn_goal == goal, axis=1) & _may_meet(packed.conn_poses, goal, vehicle, gap)
        if mine.any():
            grown = vehicle.footprint(np.array(goal), margin=gap)
            keep[mine] = _clear_of(packed.conn_poses, np.flatnonzero(mine), grown, vehicle.rear_overhang,
                                   vehicle.length - vehicle.rear_overhang, 0.5 * vehicle.width)  # fmt: skip
    return packed.restricted(keep) if keep.any() and keep[packed.order].any() else packed


@njit(cache=True)
def _clear_of(poses: np.ndarray, which: np.ndarray, poly: np.ndarray, rear: float, front: float, b: float):
    """Is the body (rear, front extents, half width ``b``) at each ``poses[which]`` clear of the
    convex polygon ``poly``? The collision checker's exact test (rect_collides with no bounds, no
    margin, no field), with the same arithmetic, for one small obstacle and many poses."""
    out = np.empty(which.shape[0], dtype=np.bool_)
    n = poly.shape[0]
    lo_x, hi_x = poly[:, 0].min(), poly[:, 0].max()
    lo_y, hi_y = poly[:, 1].min(), poly[:, 1].max()
    for m in range(which.shape[0]):
        x, y, yaw = poses[which[m], 0], poses[which[m], 1], poses[which[m], 2]
        a, c, s, cx, cy, ex, ey = rect_frame(x, y, yaw, rear, front, b)
        hit = False
        for e in range(n):
            x0, y0, x1, y1 = poly[e, 0], poly[e, 1], poly[(e + 1) % n, 0], poly[(e + 1) % n, 1]
            if (min(x0, x1) > cx + ex or min(y0, y1) > cy + ey
                    or max(x0, x1) < cx - ex or max(y0, y1) < cy - ey):  # fmt: skip
                continue
            if edge_meets_rect(x0, y0, x1, y1, cx, cy, c, s, a, b):
                hit = True
                break
        if not hit and lo_x <= cx <= hi_x and lo_y <= cy <= hi_y:
            hit = point_in_polygon(poly, 0, n, cx, cy)
        out[m] = not hit
    return out


def _may_meet(poses: np.ndarray, goal, vehicle: Vehicle, gap: float) -> np.ndarray:
    """Which bodies at ``poses`` are near enough to the parked footprint grown by ``gap`` to touch it:
    their circumscribed circles meet (the others are certainly clear, so the exact test skips them)."""
    centre = 0.5 * (vehicle.length - 2.0 * vehicle.rear_overhang)  # body centre ahead of the rear axle
    half_l, half_w = 0.5 * vehicle.length, 0.5 * vehicle.width
    reach = math.hypot(half_l, half_w) + math.hypot(half_l + gap, half_w + gap)
    gx = goal[0] + centre * math.cos(goal[2])
    gy = goal[1] + centre * math.sin(goal[2])
    dx = poses[:, 0] + centre * np.cos(poses[:, 2]) - gx
    dy = poses[:, 1] + centre * np.sin(poses[:, 2]) - gy
    return np.hypot(dx, dy) <= reach * (1.0 + 1e-9) + 1e-9  # rounding: err towards the exact test


@njit(cache=True, inline="always")
def _whole(length: float, per: float, most: int) -> int:
    """The most whole ``per`` (> 0) that stay strictly below ``length``, at most ``most``."""
    if per <= 0.0 or length <= 0.0:
        return 0
    q = length / per
    k = most if q > most else int(q)
    while k > 0 and k * per >= length:
        k -= 1
    return k


@njit(cache=True)
def free_run(
    model: CollisionModel, x: float, y: float, yaw: float, kappa: float, s: float, n_max: int
) -> int:
    """How many consecutive motions (kappa, s) from this pose are collision-free (at most n_max)."""
    model = borrowed(model)  # read-only: no reference counting below (borrowed.py)
    travel, n, grow = motion_samples(model, kappa, s)
    edge = grown_travel(model, kappa, s, grow)
    i = 0
    while i < n_max:
        # Motions whose whole sweep the field proves free are passed over together: the discs
        # grown by the block's travel hold every sample's rectangle, and the bounds their corners'
        # (motion_free's quick accept, for k motions), so each would be found free; one look-up
        # for many in the open.
        reach, room = quick_reach(model, x, y, yaw, grow)
        k = _whole(reach, travel, n_max - i)
        if room < np.inf:
            k = min(k, _whole(room, edge, n_max - i))
        if k == 0:
            if not motion_exact(model, x, y, yaw, kappa, s, i > 0, n, grow):  # start: the last one's end
                return i
            k = 1
        for _ in range(k):
            x, y, yaw = arc_step(x, y, yaw, kappa, s)
        i += k
    return n_max


@njit(cache=True)
def _motion_free_at(model, x, y, yaw, kappa, s, k: int) -> bool:
    """Is motion k of the run (kappa, s) from this pose free?

    Its start comes from one arc of k motions' length, not from k steps: the same pose to rounding
    (about 1e-15 m). A collision found here is taken as the run's (so the transition search is
    exact up to a contact within that rounding); a free answer only lets the exact count run.
    """
    px, py, pyaw = arc_step(x, y, yaw, kappa, k * s)
    return motion_free(model, px, py, pyaw, kappa, s)


@njit(cache=True)
def _run_at_least(model, x, y, yaw, kappa, s, need: int, hint: int) -> tuple[int, int]:
    """free_run up to ``need`` motions, 0 at once if motion ``hint`` or ``need - 1`` collides; with
    the motion found colliding (``need`` if none).

    Those two are checked first because they usually collide: ``hint`` is the motion that last
    stopped a run (the neighbouring transitions' runs end at the same obstacle), ``need - 1`` the
    last one asked for.
    """
    if 0 <= hint < need - 1 and not _motion_free_at(model, x, y, yaw, kappa, s, hint):
        return 0, hint
    if not _motion_free_at(model, x, y, yaw, kappa, s, need - 1):
        return 0, need - 1
    run = free_run(model, x, y, yaw, kappa, s, need)
    return run, run


@njit(cache=True)
def shortest_transition(
    model: CollisionModel,
    x: float,
    y: float,
    yaw: float,
    t_kappa: float,
    kappa: float,
    s: float,
    n_trans: int,
    max_arc: int,
    per: int,
):
    """The shortest transition m (0..n_trans) after which the fixed-angle run is longest.

    Exactly what trying every m would give: the first m whose run is full (``max_arc``); failing
    that, the longest run M over all m, rounded down to whole node spacings T = (M // per) * per,
    and the first m whose run reaches T.

    Only T matters, not M, so the search keeps the level L (whole spacings reached so far) and asks
    of each m only whether its run reaches the next level, L + per (or ``max_arc``): one or two
    motions that usually collide (:func:`_run_at_least`) end the work for most m, and a run is
    counted out only when it raises the level, at most ``max_arc // per`` times. The m that last
    raised the level is the answer: every earlier m fell short of a lower level. (Asking "does it
    beat the longest run so far" instead gives the same answer but counts out every small gain:
    about twice the motion tests in the built-in perpendicular lot.)

    Returns (m, T), or (-1, 0) if no run reaches ``per`` motions.
    """
    model = borrowed(model)  # read-only: no reference counting below (borrowed.py)
    level, longest, found = 0, 0, -1
    hint = -1  # the motion that stopped the last run measured, or that collided in the last pre-check
    px, py, pyaw = x, y, yaw
    for m in range(n_trans + 1):
        need = min(level + per, max_arc)
        run, stop = _run_at_least(model, px, py, pyaw, kappa, s, need, hint)
        if run < need:
            hint = stop
        else:  # motions 0..need-1 are free: count on from there
            qx, qy, qyaw = px, py, pyaw
            for _ in range(run):
                qx, qy, qyaw = arc_step(qx, qy, qyaw, kappa, s)
            longest = run + free_run(model, qx, qy, qyaw, kappa, s, max_arc - run)
            if longest == max_arc:
                return m, longest
            level, found, hint = (longest // per) * per, m, longest
        px, py, pyaw = arc_step(px, py, pyaw, t_kappa, s)
    if level < per:
        return -1, 0
    return found, level


@njit(cache=True)
def _way_in(start: np.ndarray, segments: np.ndarray, step: float):
    """A drive-out from ``start`` (rows of ``segments``: kappa, direction, motions) reversed into
    a way in: its poses backwards, its motions backwards with the directions negated."""
    n = 0
    for k in range(segments.shape[0]):
        n += int(segments[k, 2])
    dirs = np.empty(n, dtype=np.int64)
    kappas = np.empty(n)
    i = 0
    for k in range(segments.shape[0]):
        for _ in range(int(segments[k, 2])):
            dirs[i] = int(segments[k, 1])
            kappas[i] = segments[k, 0]
            i += 1
    poses = replay(start, dirs, kappas, step)
    return poses[::-1].copy(), -dirs[::-1], kappas[::-1].copy()


def _line_from_drive_out(
    start: np.ndarray,
    head: list[tuple[float, int, int]],
    kappa: float,
    direction: int,
    arc_steps: int,
    spacing: int,
    n_nodes: int,
    step: float,
    steer: float,
    straight_steps: int,
    complete: bool,
) -> Line:
    """Reverse a drive-out (``head`` segments, then the fixed-angle arc) into a way in."""
    segments = np.array([*head, (kappa, direction, arc_steps)], dtype=float).reshape(-1, 3)
    poses, dirs, kappas = _way_in(np.asarray(start, dtype=float), segments, step)
    return Line(
        poses=poses,
        directions=dirs,
        kappas=kappas,
        node_index=arc_steps - spacing * np.arange(n_nodes, 0, -1, dtype=np.int64),  # outermost first
        steer=steer,
        straight_steps=straight_steps,
        complete=complete,
    )


def _max_arc(settings: TreeSettings, step: float) -> int:
    """Motions of a full fixed-angle part: ``line_length`` rounded down to whole node spacings."""
    per = settings.nodes_per_line
    return per * max(1, int(settings.line_length / (per * step) + 1e-9))


def _fixed_angle_lines(
    model: CollisionModel,
    vehicle: Vehicle,
    origin: np.ndarray,
    head: list[tuple[float, int, int]],
    base: np.ndarray,
    direction: int,
    steers: np.ndarray,
    settings: TreeSettings,
    transition_kappa: float,
    max_transition: int,
) -> tuple[list[Line], int]:
    """Drive-out lines from ``origin``: the ``head`` segments (which end at ``base``), a transition
    part at ``transition_kappa`` as short as collision-freedom allows (at most ``max_transition``
    motions), then a fixed angle. Returned reversed, as ways in, with the number dropped."""
    n_trans = _transition_room(model, vehicle, base, direction, transition_kappa, max_transition)
    lines = [_fixed_angle_line(model, vehicle, origin, head, base, direction, float(steer), settings,
                               transition_kappa, n_trans) for steer in steers]  # fmt: skip
    kept = [line for line in lines if line is not None]
    return kept, len(lines) - len(kept)


def _transition_room(model, vehicle: Vehicle, base, direction: int, kappa: float, max_transition: int) -> int:
    """Free transition motions from ``base`` (at most ``max_transition``): the longest transition."""
    return free_run(model, base[0], base[1], base[2], kappa, direction * vehicle.step, max_transition)


def _fixed_angle_line(
    model: CollisionModel,
    vehicle: Vehicle,
    origin: np.ndarray,
    head: list[tuple[float, int, int]],
    base: np.ndarray,
    direction: int,
    steer: float,
    settings: TreeSettings,
    transition_kappa: float,
    n_trans: int,
) -> Line | None:
    """The line of :func:`_fixed_angle_lines` at one fixed angle ``steer``, or None if dropped."""
    budget.check("the target tree's lines")
    step = vehicle.step
    per = settings.nodes_per_line
    max_arc = _max_arc(settings, step)
    kappa = math.tan(steer) / vehicle.wheelbase
    best_m, best_free = shortest_transition(model, base[0], base[1], base[2], transition_kappa, kappa,
                                            direction * step, n_trans, max_arc, per)  # fmt: skip
    if best_m < 0:  # fewer free motions than nodes
        return None
    sp = best_free // per
    segs = [*head, (transition_kappa, direction, best_m)]
    return _line_from_drive_out(origin, segs, kappa, direction, sp * per, sp, per, step, steer,
                                sum(n for _, _, n in segs), best_free == max_arc)  # fmt: skip


def _extended(model: CollisionModel, vehicle: Vehicle, line: Line, settings: TreeSettings) -> Line:
    """A complete line whose fixed-angle part runs on, where free, up to ``max_line_length``.

    The extra motions continue the fixed angle from the outermost pose (the drive-out goes on), at
    most until the fixed-angle part has turned the car by ``max_line_turn_deg`` (past a half turn it
    heads back where it came from); the length is rounded down to whole node spacings and the 20
    nodes are spread evenly over it again. A line that gains less than one spacing is unchanged.
    """
    step, per = vehicle.step, settings.nodes_per_line
    n_arc = len(line.poses) - 1 - line.straight_steps
    kappa, way_in = float(line.kappas[0]), int(line.directions[0])
    cap = int(settings.max_line_length / step + 1e-9)
    if kappa != 0.0:
        cap = min(cap, int(math.radians(settings.max_line_turn_deg) / (abs(kappa) * step) + 1e-9))
    if cap <= n_arc:
        return line
    x, y, yaw = line.poses[0]
    total = ((n_arc + free_run(model, x, y, yaw, kappa, -way_in * step, cap - n_arc)) // per) * per
    if total <= n_arc:
        return line
    n_new = total - n_arc
    ahead = np.empty((n_new, 3))  # drive-out order, beyond the old outermost pose
    for i in range(n_new):
        x, y, yaw = arc_step(x, y, yaw, kappa, -way_in * step)
        ahead[i] = (x, y, yaw)
    return replace(
        line,
        poses=np.vstack((ahead[::-1], line.poses)),
        directions=np.concatenate((np.full(n_new, way_in, dtype=np.int64), line.directions)),
        kappas=np.concatenate((np.full(n_new, kappa), line.kappas)),
        node_index=(total // per) * np.arange(per, dtype=np.int64),
    )


def _steer_range(vehicle: Vehicle, settings: TreeSettings, signed: bool) -> np.ndarray:
    """Fixed angles: -max..max (signed) or 0..max, ``steer_step_deg`` apart."""
    n = int(round(vehicle.max_steer_deg / settings.steer_step_deg))
    angles = np.radians(settings.steer_step_deg * np.arange(-n if signed else 0, n + 1))
    return np.clip(angles, -vehicle.max_steer, vehicle.max_steer)


def perpendicular_tree(
    model: CollisionModel, vehicle: Vehicle, goal: np.ndarray, settings: TreeSettings, exits=(1,)
) -> TargetTree:
    """Perpendicular tree: out through each exit (forward by default), shortest straight, fixed
    angle in [-30, 30] deg."""
    steers = _steer_range(vehicle, settings, signed=True)
    n = int(round(settings.max_straight / vehicle.step))
    lines, dropped = [], 0
    for d in exits:
        more, lost = _fixed_angle_lines(model, vehicle, goal, [], goal, d, steers, settings, 0.0, n)
        lines += more
        dropped += lost
    return TargetTree("perpendicular", goal, tuple(lines), dropped, settings)


def echelon_tree(
    model: CollisionModel, vehicle: Vehicle, goal: np.ndarray, settings: TreeSettings, exits=(-1,)
) -> TargetTree:
    """Echelon tree: out through each exit (reverse by default), shortest straight, fixed angle in
    [0, 30] deg on the freer side (:func:`_freer_side`)."""
    n = int(round(settings.max_straight / vehicle.step))
    lines, dropped = [], 0
    for d in exits:
        more, lost = _freer_side(model, vehicle, goal, d, settings, n)
        lines += more
        dropped += lost
    return TargetTree("echelon", goal, tuple(lines), dropped, settings)


def _freer_side(
    model: CollisionModel, vehicle: Vehicle, goal: np.ndarray, d: int, settings: TreeSettings, n: int
) -> tuple[list[Line], int]:
    """The lines at fixed angles [0, 30] deg to the side (left or right) that keeps more of them,
    the left one on a tie, with the number dropped.

    Exactly what building both sides and counting gives, without the lines that cannot change
    the choice: the full-lock lines first (they are the ones that meet the neighbours; the right
    one only if the left one was dropped), then the whole side that kept its own (the left if
    both or neither did), then the other side from full lock inwards only while it can still
    keep enough lines to win.
    """
    angles = _steer_range(vehicle, settings, signed=False)
    n_trans = _transition_room(model, vehicle, goal, d, 0.0, n)
    built: dict[tuple[float, int], Line | None] = {}

    def line(sign: float, i: int) -> Line | None:
        if (sign, i) not in built:
            built[sign, i] = _fixed_angle_line(model, vehicle, goal, [], goal, d, float(sign * angles[i]),
                                               settings, 0.0, n_trans)  # fmt: skip
        return built[sign, i]

    last = len(angles) - 1
    lead = -1.0 if line(1.0, last) is None and line(-1.0, last) is not None else 1.0
    kept = sum(line(lead, i) is not None for i in range(len(angles)))
    other, lost = -lead, 0
    for i in range(last, -1, -1):
        lost += line(other, i) is None
        room = len(angles) - lost  # the most lines the other side can keep
        if room < kept or (room == kept and other < 0):  # the right side must keep more to win
            break
    else:
        if len(angles) - lost > kept or (len(angles) - lost == kept and other > 0):
            lead = other
    keep = [line(lead, i) for i in range(len(angles))]
    return [ln for ln in keep if ln is not None], sum(ln is None for ln in keep)


def open_tree(
    model: CollisionModel, vehicle: Vehicle, goal: np.ndarray, settings: TreeSettings
) -> TargetTree:
    """Open tree (no enclosing slot): straight from the goal at ``open_steers`` fixed angles evenly
    from -max to max steering, forward and in reverse (2 x 17 lines by default)."""
    steers = _open_steers(vehicle, settings)
    lines, dropped = [], 0
    for d in (1, -1):
        more, lost = _fixed_angle_lines(model, vehicle, goal, [], goal, d, steers, settings, 0.0, 0)
        lines += more
        dropped += lost
    return TargetTree("open", goal, tuple(lines), dropped, settings)


def _open_steers(vehicle: Vehicle, settings: TreeSettings) -> np.ndarray:
    """The open tree's fixed angles: ``open_steers`` evenly from -max to max (0 alone for one)."""
    if settings.open_steers == 1:
        return np.zeros(1)
    return np.linspace(-vehicle.max_steer, vehicle.max_steer, settings.open_steers)


def _head_free(model: CollisionModel, goal: np.ndarray, segs: list, step: float) -> np.ndarray | None:
    """The pose after the (kappa, direction, motions) segments from ``goal``, each motion of ``step``
    checked; None if one collides."""
    pose = np.asarray(goal, dtype=float)
    for k, d, n in segs:
        if free_run(model, pose[0], pose[1], pose[2], k, d * step, n) < n:
            return None
        pose = _advance(pose, k, d, n, step)
    return pose


def _nodes_on_head(line: Line) -> Line:
    """``line`` with more nodes, at its node spacing, along its head (the search's moves) down to the goal.

    A join far up a long line must be exact to a fraction of a degree (the replayed line turns its
    error about the goal, tens of metres away), so the head's poses, nearer the goal, are
    candidates too; where a body there overlaps the parked car, :func:`handover` drops them.
    """
    arc = len(line.poses) - 1 - line.straight_steps
    spacing = max(int(line.node_index[-1] - line.node_index[-2]) if len(line.node_index) > 1 else 1, 1)
    head = np.arange(arc, len(line.poses) - 1, spacing, dtype=np.int64)
    return replace(line, node_index=np.concatenate((line.node_index, head)))


def open_tree_by_search(model: CollisionModel, vehicle: Vehicle, goal: np.ndarray,
                     settings: TreeSettings) -> tuple[list[Line], int, list[int]]:  # fmt: skip
    """Lines out of a cramped open goal, where no single fixed-angle line is complete.

    A fewest-cusp search (the kernel of :func:`tree_by_search`) over *moves* of ``open_search_motions``
    motions (1 m) at ``open_search_steers`` steering values, forward or reverse, poses merged on a
    coarse grid (``open_search_cell``, ``open_search_yaw_cell_deg``), finds *escapes*: poses from
    which a fixed-angle run of the full line length is free, at most ``search_max_exits`` for each
    gear of that run. From each escape the open tree's fixed angles leave in that gear; the complete
    lines are kept. Each move is replayed as single motions (and checked again), so every motion
    of every line is one step, as in every tree. Long moves keep the search small (it explores
    the free space reachable with few cusps at a car's scale, not the 0.01 m of a slot search),
    and where the goal sits in a pocket at the bottom of a winding channel (TPCAP case 20) the
    escapes lie up the channel, past the pocket's manoeuvre: the RRT meets lines there instead of
    finding the turn into the pocket itself.

    Returns (lines, most direction changes in a line, node counts of the two searches).
    """
    step, kmax = vehicle.step, vehicle.max_curvature
    macro = settings.open_search_motions
    max_arc = _max_arc(settings, step)
    kappas = np.linspace(-kmax, kmax, settings.open_search_steers)
    test = np.linspace(-kmax, kmax, settings.escape_test_steers)
    steers = _open_steers(vehicle, settings)
    g = np.asarray(goal, dtype=float)
    lines: list[Line] = []
    cusps, searched = 0, []
    lateral, sign, need = False, 1, -math.inf  # an open goal has no slot: every pose counts as out
    any_heading = (0.0, 4.0)  # a tolerance >= pi accepts every heading
    for d in (1, -1):
        poses, parent, kap, dirs, found = _escape_search(
            model, g, vehicle.center_offset, kappas, macro * step, settings.open_search_cell,
            math.radians(settings.open_search_yaw_cell_deg), lateral, sign, need, d, test,
            int(math.ceil(max_arc / macro)), settings.open_search_max_nodes, settings.search_max_exits,
            *any_heading, budget.current(),
        )  # fmt: skip
        budget.check("the target tree's open search")
        searched.append(len(poses))
        for node in found:
            segs = [(k, dd, n * macro) for k, dd, n in _segments(parent, kap, dirs, int(node))]
            base = _head_free(model, g, segs, step)
            if base is None:
                continue
            more, _ = _fixed_angle_lines(model, vehicle, g, segs, base, d, steers, settings, 0.0, 0)
            complete = [_nodes_on_head(line) for line in more if line.complete]
            lines += complete
            cusps = max([cusps, *(int(np.count_nonzero(np.diff(line.directions))) for line in complete)])
    return lines, cusps, searched


def _lateral_shift(goal: np.ndarray, pose: np.ndarray, offset: float) -> float:
    """Sideways displacement of the body centre from its parked position, in the goal frame."""
    c, s = math.cos(goal[2]), math.sin(goal[2])
    gx, gy = goal[0] + offset * c, goal[1] + offset * s
    px, py = pose[0] + offset * math.cos(pose[2]), pose[1] + offset * math.sin(pose[2])
    return abs(-s * (px - gx) + c * (py - gy))


def _parallel_exit(model, vehicle, goal, exit_dir: int, side: float, settings: TreeSettings):
    """Head segments of one parallel exit: back up, then full lock until half out; None if blocked.

    Returns the head, the pose it ends at, the full-lock curvature and how many further full-lock
    motions the fixed-angle lines may use as their transition part.
    """
    step = vehicle.step
    backup = free_run(model, *goal, 0.0, -exit_dir * step, int(round(settings.parallel_max_backup / step)))
    x, y, yaw = goal
    for _ in range(backup):
        x, y, yaw = arc_step(x, y, yaw, 0.0, -exit_dir * step)
    kappa = side * vehicle.max_curvature
    shift = settings.half_out_shift if settings.half_out_shift is not None else 0.6 * vehicle.width
    turn = 0
    limit = int(math.ceil(math.pi / (vehicle.max_curvature * step)))
    while _lateral_shift(goal, np.array([x, y, yaw]), vehicle.center_offset) < shift:
        if turn >= limit or not motion_free(model, x, y, yaw, kappa, exit_dir * step):
            return None
        x, y, yaw = arc_step(x, y, yaw, kappa, exit_dir * step)
        turn += 1
    head = [(0.0, -exit_dir, backup), (kappa, exit_dir, turn)]
    # Full lock may go on past "half out" (as little as the lines need), up to a quarter turn.
    extra = max(0, int(math.ceil(0.5 * math.pi / (vehicle.max_curvature * step))) - turn)
    return head, np.array([x, y, yaw]), kappa, extra


def parallel_tree(model: CollisionModel, vehicle: Vehicle, parked: np.ndarray, settings: TreeSettings):
    """Parallel tree: for each facing, back up, full lock out of the slot, fixed angle in [-30, 30].

    ``parked`` (k, 3) lists the facings that count as parked (``Scenario.parked_poses``): with both,
    the goal and the goal turned by pi about the body centre, it gives the paper's 2 x 31 lines.
    """
    steers = _steer_range(vehicle, settings, signed=True)
    parked = np.atleast_2d(parked)
    lines: list[Line] = []
    dropped = 0
    for goal in parked:
        best = None
        for side in (1.0, -1.0):
            found = _parallel_exit(model, vehicle, goal, 1, side, settings)
            if found is None:
                continue
            head, base, kappa, extra = found
            more, lost = _fixed_angle_lines(
                model, vehicle, goal, head, base, 1, steers, settings, kappa, extra
            )
            if best is None or len(more) > len(best[0]):
                best = (more, lost)
        if best is None:
            dropped += len(steers)
        else:
            lines += best[0]
            dropped += best[1]
    return TargetTree("parallel", parked[0], tuple(lines), dropped, settings)


def _advance(pose: np.ndarray, kappa: float, direction: int, n: int, step: float) -> np.ndarray:
    """The pose after ``n`` motions (kappa, direction)."""
    x, y, yaw = pose
    for _ in range(n):
        x, y, yaw = arc_step(x, y, yaw, kappa, direction * step)
    return np.array([x, y, yaw])


def _score(lines: list[Line]) -> tuple[int, int]:
    """Complete lines first, then all lines: which of two strategies is better."""
    return sum(line.complete for line in lines), len(lines)


def _shuffle_lines(model, vehicle, goal, head, pose, exit_dir: int, kappa: float, steers, settings):
    """Lines after a shuffle: full-lock moves, each as far as is free (at most a quarter turn),
    alternating ``exit_dir`` at ``kappa`` with ``-exit_dir`` at ``-kappa`` (both turn the car the
    same way). Before each forward pair the exit is tried: full lock on (as little as needed, up to a
    quarter turn), then a fixed angle. Stops at the first try with a complete line, or after
    ``max_shuffles`` pairs. Returns (lines, dropped, moves in the shuffle).
    """
    step = vehicle.step
    quarter = int(math.ceil(0.5 * math.pi / (abs(kappa) * step)))
    head = list(head)
    best: tuple[list[Line], int, int] = ([], len(steers), 0)
    for k in range(settings.max_shuffles + 1):
        budget.check("the target tree's shuffle")
        lines, lost = _fixed_angle_lines(model, vehicle, goal, head, pose, exit_dir, steers, settings, kappa,
                                         quarter)  # fmt: skip
        if _score(lines) > _score(best[0]):
            best = (lines, lost, 2 * k)
        if best[0] and any(line.complete for line in best[0]):
            break
        for kap, d in ((kappa, exit_dir), (-kappa, -exit_dir)):
            n = free_run(model, pose[0], pose[1], pose[2], kap, d * step, quarter)
            if n == 0:
                return best
            head.append((kap, d, n))
            pose = _advance(pose, kap, d, n, step)
    return best


def parallel_shuffle_tree(
    model: CollisionModel, vehicle: Vehicle, parked: np.ndarray, settings: TreeSettings
) -> TargetTree:
    """Parallel tree for a slot too short for one move: back up, then shuffle out (full lock towards
    the road forward, opposite lock in reverse, ...) until the forward exit gives complete lines."""
    steers = _steer_range(vehicle, settings, signed=True)
    step, kmax = vehicle.step, vehicle.max_curvature
    lines: list[Line] = []
    dropped = moves = 0
    for goal in np.atleast_2d(parked):
        backup = free_run(model, *goal, 0.0, -step, int(round(settings.parallel_max_backup / step)))
        base = _advance(goal, 0.0, -1, backup, step)
        head = [(0.0, -1, backup)]
        found = [_shuffle_lines(model, vehicle, goal, head, base, 1, side * kmax, steers, settings)
                 for side in (1.0, -1.0)]  # fmt: skip
        best = max(found, key=lambda f: _score(f[0]))
        lines += best[0]
        dropped += best[1]
        moves = max(moves, best[2])
    first = np.atleast_2d(parked)[0]
    return TargetTree("parallel", first, tuple(lines), dropped, settings, f"shuffle-{moves}")


def slot_shuffle_tree(kind: str, model: CollisionModel, vehicle: Vehicle, goal: np.ndarray,
                      settings: TreeSettings, exits=(1,)) -> TargetTree:  # fmt: skip
    """Perpendicular or echelon tree for a slot too tight for one move: out straight (as far as makes
    the next full-lock move longest), then a shuffle (a reverse-forward wiggle at full lock) and the
    fixed-angle exit. Perpendicular keeps both turning sides, echelon the freer one."""
    step, kmax = vehicle.step, vehicle.max_curvature
    n_straight = int(round(settings.max_straight / step))
    lines: list[Line] = []
    dropped = moves = 0
    for d in exits:
        found = []
        for side in (1.0, -1.0):
            kappa = side * kmax
            steers = (_steer_range(vehicle, settings, signed=True) if kind == "perpendicular"
                      else side * _steer_range(vehicle, settings, signed=False))  # fmt: skip
            free = free_run(model, *goal, 0.0, d * step, n_straight)
            quarter = int(math.ceil(0.5 * math.pi / (kmax * step)))
            m, _ = shortest_transition(model, *goal, 0.0, kappa, d * step, free, quarter, 1)
            if m < 0:
                found.append(([], len(steers), 0))
                continue
            base = _advance(goal, 0.0, d, m, step)
            head = [(0.0, d, m)]
            found.append(_shuffle_lines(model, vehicle, goal, head, base, d, kappa, steers, settings))
        chosen = found if kind == "perpendicular" else [max(found, key=lambda f: _score(f[0]))]
        for more, lost, k in chosen:
            lines += more
            dropped += lost
            moves = max(moves, k)
    return TargetTree(kind, goal, tuple(lines), dropped, settings, f"shuffle-{moves}")


def point_tree(goal: np.ndarray) -> TargetTree:
    """The degenerate tree of basic RRT (Algorithm 2): the goal pose alone."""
    line = Line(
        poses=np.asarray(goal, dtype=float).reshape(1, 3),
        directions=np.zeros(0, dtype=np.int64),
        kappas=np.zeros(0),
        node_index=np.zeros(1, dtype=np.int64),
        steer=0.0,
        straight_steps=0,
    )
    return TargetTree("point", np.asarray(goal, dtype=float), (line,))


@njit(cache=True)
def _exit_free(model: CollisionModel, x: float, y: float, yaw: float, kappas: np.ndarray, s: float, n: int):
    """Is some fixed-angle run of ``n`` motions (curvature from ``kappas``) from this pose free?"""
    starts = np.empty((n, 3))
    for k in kappas:  # noqa: SIM110 (numba compiles loops, not generators)
        if _run_free(model, x, y, yaw, k, s, starts):
            return True
    return False


#: Every this many motions of a run are tested first by :func:`_run_free`. Not a setting: it
#: changes no answer, only the order of the tests.
RUN_STRIDE = 8


@njit(cache=True)
def _run_free(model, x, y, yaw, kappa, s, starts: np.ndarray) -> bool:
    """Are all ``len(starts)`` motions (kappa, s) from this pose free? (``starts``: scratch space.)

    The same answer as ``free_run(...) == len(starts)``, in another order: every ``RUN_STRIDE``-th
    motion from the last back first, so a blocked run (most runs of a search's candidate escapes
    are) usually fails after a few tests wherever it is blocked; then the others in order.
    """
    n = starts.shape[0]
    for i in range(n):
        starts[i, 0], starts[i, 1], starts[i, 2] = x, y, yaw
        x, y, yaw = arc_step(x, y, yaw, kappa, s)
    for i in range(n - 1, -1, -RUN_STRIDE):
        if not motion_free(model, starts[i, 0], starts[i, 1], starts[i, 2], kappa, s):
            return False
    for i in range(n):  # a motion's start is the last one's end, tested free with the same growth
        if (n - 1 - i) % RUN_STRIDE != 0 and not motion_free(
                model, starts[i, 0], starts[i, 1], starts[i, 2], kappa, s, i > 0):  # fmt: skip
            return False
    return True


@njit(cache=True)
def _cell_slot(keys: np.ndarray, value: np.ndarray, kx: int, ky: int, kyaw: int) -> int:
    """Slot of grid cell (kx, ky, kyaw) in an open-addressing table (linear probing; ``value`` -1:
    empty): where the cell is, or the empty slot where it goes. Several times faster than a typed
    Dict with tuple keys, which cost the search a fifth of its time."""
    mask = keys.shape[0] - 1
    h = (kx * 0x9E3779B97F4A7C15) ^ (ky * 0xC2B2AE3D27D4EB4F) ^ (kyaw * 0x165667B19E3779F9)
    j = (h ^ (h >> 29)) & mask
    while value[j] >= 0 and not (keys[j, 0] == kx and keys[j, 1] == ky and keys[j, 2] == kyaw):
        j = (j + 1) & mask
    return j


@njit(cache=True)
def _doubled(keys: np.ndarray, value: np.ndarray):
    """The table of :func:`_cell_slot` with twice the slots, every cell moved over."""
    new_keys = np.empty((2 * keys.shape[0], 3), dtype=np.int64)
    new_value = np.full(2 * keys.shape[0], -1, dtype=np.int64)
    for j in range(keys.shape[0]):
        if value[j] >= 0:
            t = _cell_slot(new_keys, new_value, keys[j, 0], keys[j, 1], keys[j, 2])
            new_keys[t] = keys[j]
            new_value[t] = value[j]
    return new_keys, new_value


@njit(cache=True)
def _escape_search(model, goal, off, kappas, step, cell, yaw_cell, lateral, sign, need, exit_dir,
                   test_kappas, max_arc, max_nodes, max_found, want_yaw, yaw_tol, deadline):  # fmt: skip
    """Fewest-cusp search over single motions out of a slot (see :func:`tree_by_search`).

    Breadth first with cusps as the cost (a 0-1 search: a motion in the direction of the one before
    is free, a change of direction costs one), poses merged on a grid of ``cell`` metres and
    ``yaw_cell`` radians. A pose *escapes* when its body centre has moved ``need`` out of the slot
    (sideways towards ``sign`` when ``lateral``, else along the axis) and a fixed-angle run of
    ``max_arc`` motions in ``exit_dir`` is free from it, and its heading is within ``yaw_tol`` of
    ``want_yaw`` (any heading for ``yaw_tol`` >= pi); escapes are recorded, not expanded.
    Each node keeps the growth its rectangle was proved free with, so a motion from it need not
    test its start again (:func:`~parkplan.geometry.collision.motion_free_from`).
    The clock is read every 16 expansions: past ``deadline`` (a ``time.perf_counter`` reading; inf:
    none) the search stops as if its budget were spent, and the caller's :func:`parkplan.budget.check`
    reports it.
    Returns the node poses, parents, curvatures, directions, and the escape nodes found.
    """
    poses = np.empty((max_nodes, 3))
    parent = np.full(max_nodes, -1, dtype=np.int64)
    kap = np.zeros(max_nodes)
    dirs = np.zeros(max_nodes, dtype=np.int64)
    cost = np.zeros(max_nodes, dtype=np.int64)
    grown = np.empty(max_nodes)
    queue = np.empty(2 * max_nodes + 2, dtype=np.int64)
    front = max_nodes + 1
    back = front + 1
    queue[front] = 0
    keys = np.empty((1024, 3), dtype=np.int64)  # grown as needed: most searches are small
    best = np.full(1024, -1, dtype=np.int64)  # fewest cusps of each cell's pose, -1: no pose yet
    poses[0, 0], poses[0, 1], poses[0, 2] = goal[0], goal[1], goal[2]
    grown[0] = -1.0  # the parked pose was tested with the margin alone: test it again
    model = borrowed(model)  # read-only: no reference counting below (borrowed.py)
    c, s = math.cos(goal[2]), math.sin(goal[2])
    gcx, gcy = goal[0] + off * c, goal[1] + off * s
    found = np.empty(max_found, dtype=np.int64)
    n, nf = 1, 0
    expanded = 0
    while front < back and nf < max_found and n < max_nodes:
        expanded += 1
        if (expanded & 15) == 0 and kernel_passed(deadline):
            break
        i = queue[front]
        front += 1
        x, y, yaw = poses[i, 0], poses[i, 1], poses[i, 2]
        for a in range(2 * kappas.shape[0]):
            d = 1 if a < kappas.shape[0] else -1
            k = kappas[a % kappas.shape[0]]
            c_new = cost[i] + (1 if i > 0 and dirs[i] != d else 0)
            nx, ny, nyaw = arc_step(x, y, yaw, k, d * step)
            kx, ky, kyaw = int(round(nx / cell)), int(round(ny / cell)), int(round(nyaw / yaw_cell))
            j = _cell_slot(keys, best, kx, ky, kyaw)
            if 0 <= best[j] <= c_new:
                continue
            if not motion_free_from(model, x, y, yaw, k, d * step, grown[i]):
                continue
            keys[j, 0], keys[j, 1], keys[j, 2] = kx, ky, kyaw
            best[j] = c_new
            if 2 * (n + 1) > best.shape[0]:  # at most n + 1 cells: keep the table under half full
                keys, best = _doubled(keys, best)
            poses[n, 0], poses[n, 1], poses[n, 2] = nx, ny, nyaw
            parent[n], kap[n], dirs[n], cost[n] = i, k, d, c_new
            grown[n] = motion_samples(model, k, d * step)[2]
            dx = nx + off * math.cos(nyaw) - gcx
            dy = ny + off * math.sin(nyaw) - gcy
            moved = -s * dx + c * dy if lateral else c * dx + s * dy
            turn = (nyaw - want_yaw + math.pi) % (2.0 * math.pi) - math.pi
            out = sign * moved >= need and abs(turn) <= yaw_tol
            if out and _exit_free(model, nx, ny, nyaw, test_kappas, exit_dir * step, max_arc):
                found[nf] = n
                nf += 1
            elif c_new == cost[i]:
                front -= 1
                queue[front] = n
            else:
                queue[back] = n
                back += 1
            n += 1
            if nf >= max_found or n >= max_nodes:
                break
    return poses[:n], parent[:n], kap[:n], dirs[:n], found[:nf]


def _segments(parent: np.ndarray, kap: np.ndarray, dirs: np.ndarray, node: int) -> list:
    """The motions from the root to ``node`` as (kappa, direction, count) runs."""
    chain = []
    while node > 0:
        chain.append(node)
        node = int(parent[node])
    segs: list[list] = []
    for j in reversed(chain):
        if segs and segs[-1][0] == kap[j] and segs[-1][1] == dirs[j]:
            segs[-1][2] += 1
        else:
            segs.append([float(kap[j]), int(dirs[j]), 1])
    return [(k, d, m) for k, d, m in segs]


def _search_lines(model, vehicle, goal, settings, steers, lateral: bool, sign: int, need: float,
                  exit_dir: int, heading: tuple[float, float] = (0.0, 4.0)):  # fmt: skip
    """Lines out of the escapes of one search (see :func:`tree_by_search`); also the cusps used.

    ``heading`` (wanted heading, tolerance) restricts the escapes' heading (default: any).
    """
    step, kmax = vehicle.step, vehicle.max_curvature
    max_arc = _max_arc(settings, step)
    kappas = np.linspace(-kmax, kmax, settings.search_steers)
    test = np.linspace(-kmax, kmax, settings.escape_test_steers)
    poses, parent, kap, dirs, found = _escape_search(
        model, np.asarray(goal, dtype=float), vehicle.center_offset, kappas, step, settings.search_cell,
        math.radians(settings.search_yaw_cell_deg), lateral, sign, need, exit_dir, test, max_arc,
        settings.search_max_nodes, settings.search_max_exits, heading[0], heading[1], budget.current(),
    )  # fmt: skip
    budget.check("the target tree's search")
    lines: list[Line] = []
    cusps = 0
    n_straight = int(round(settings.max_straight / step))
    c = vehicle.center_offset
    g = np.asarray(goal, dtype=float)
    rel = poses[:, :2] + c * np.column_stack((np.cos(poses[:, 2]), np.sin(poses[:, 2])))
    rel -= g[:2] + c * np.array([math.cos(g[2]), math.sin(g[2])])
    u = np.array([math.cos(g[2]), math.sin(g[2])])
    axis = np.array([-u[1], u[0]]) if lateral else u
    reach = float((sign * rel @ axis).max())
    exhausted = len(poses) < settings.search_max_nodes and len(found) < settings.search_max_exits
    heads = []  # (segments, end pose) of the escapes that gave complete lines
    for node in found:
        segs = _segments(parent, kap, dirs, int(node))
        more, _ = _fixed_angle_lines(model, vehicle, goal, segs, poses[node], exit_dir, steers, settings, 0.0,
                                     n_straight)  # fmt: skip
        complete = [line for line in more if line.complete]
        lines += complete
        if complete:
            heads.append((segs, poses[node].copy()))
        cusps = max(cusps, _cusps(segs))
        if len(lines) >= len(steers):
            break
    return lines, cusps, (len(poses), exhausted, reach, len(found)), heads


def _turned_round_lines(model, vehicle, goal, settings, heads, steers, exit_dir: int,
                        heading: tuple[float, float]):  # fmt: skip
    """Lines that leave with the car turned round, found from the first search's escapes.

    The car is already out of the slot at an escape, so the turn is a manoeuvre in the open: a
    fewest-cusp search over moves of ``open_search_motions`` motions from the escape's pose (the
    open search's grid and budget) for a pose within ``heading`` (wanted heading, tolerance) from
    which a full fixed-angle run in gear ``exit_dir`` is free. Each line is the escape's head, the
    turn (every 0.1 m motion checked again) and the fixed angles, complete lines only. Returns the
    lines, the most cusps in a head and the poses searched.
    """
    step, kmax = vehicle.step, vehicle.max_curvature
    macro = settings.open_search_motions
    kappas = np.linspace(-kmax, kmax, settings.open_search_steers)
    test = np.linspace(-kmax, kmax, settings.escape_test_steers)
    n_straight = int(round(settings.max_straight / step))
    lateral, sign, need = False, 1, -math.inf  # out of the slot already: every pose counts as out
    g = np.asarray(goal, dtype=float)
    lines: list[Line] = []
    cusps, searched = 0, 0
    if settings.open_search_max_nodes <= 0:  # the open search's budget, 0: off
        return lines, cusps, searched
    for head, start in heads[: settings.turn_round_heads]:
        poses, parent, kap, dirs, found = _escape_search(
            model, start, vehicle.center_offset, kappas, macro * step, settings.open_search_cell,
            math.radians(settings.open_search_yaw_cell_deg), lateral, sign, need, exit_dir, test,
            int(math.ceil(_max_arc(settings, step) / macro)), settings.open_search_max_nodes,
            settings.search_max_exits, heading[0], heading[1], budget.current(),
        )  # fmt: skip
        budget.check("the target tree's turning search")
        searched += len(poses)
        for node in found:
            turn = [(k, d, n * macro) for k, d, n in _segments(parent, kap, dirs, int(node))]
            segs = [*head, *turn]
            base = _head_free(model, g, segs, step)
            if base is None:
                continue
            more, _ = _fixed_angle_lines(model, vehicle, g, segs, base, exit_dir, steers, settings, 0.0,
                                         n_straight)  # fmt: skip
            complete = [line for line in more if line.complete]
            lines += complete
            if complete:
                cusps = max(cusps, _cusps(segs))
            if len(lines) >= len(steers):
                return lines, cusps, searched
    return lines, cusps, searched


def _cusps(segs: list) -> int:
    """Direction changes in (kappa, direction, count) segments."""
    return sum(1 for a, b in zip(segs, segs[1:], strict=False) if a[1] != b[1])


def _entrance_heading(lines: list[Line]) -> float:
    """Circular mean heading of the lines' outermost nodes [rad]."""
    yaw = np.array([line.poses[line.node_index[0], 2] for line in lines])
    return math.atan2(float(np.sin(yaw).sum()), float(np.cos(yaw).sum()))


def tree_by_search(kind: str, model: CollisionModel, vehicle: Vehicle, parked: np.ndarray,
                settings: TreeSettings, exits=(1,)) -> TargetTree:  # fmt: skip
    """Target tree for a slot too tight for one move or a shuffle: a search for the way out.

    From the parked pose, a fewest-cusp search over single motions (forward or reverse, steering on
    ``search_steers`` values from -max to max) finds poses from which the car is out: for a parallel
    slot the body centre has moved ``half_out_shift`` (0.6 car widths) sideways, for the other
    kinds half a car length along the exit; and a fixed-angle run of the full line length is free
    (parallel: forward; otherwise through the exit). From each such escape (at most
    ``search_max_exits``, fewest cusps first) the fixed-angle lines of the kind leave with a
    straight transition; only complete lines are kept. A parallel search looks both ways sideways.

    Perpendicular and echelon searches also **turn round**: all their lines' entrances (outermost
    nodes) face one way along the aisle, so an RRT that arrives facing the other way must turn the
    car itself. So for each exit a second search looks for poses whose heading is within
    ``turn_round_tol_deg`` of the mean entrance heading of that exit's lines plus pi and from which
    a fixed-angle run in the *other* gear is free; its lines (fixed angles -max..max) leave through
    the same exit with the car turned round, and are added. That search starts from the first
    search's escapes (the car is out of the slot there; :func:`_turned_round_lines`, 1 m moves),
    and only where it finds nothing from the parked pose in single motions (TPCAP case 19: 500
    poses instead of 144,000).
    """
    parked = np.atleast_2d(parked)
    lines: list[Line] = []
    cusps = 0
    if kind == "parallel":
        shift = settings.half_out_shift if settings.half_out_shift is not None else 0.6 * vehicle.width
        steers = _steer_range(vehicle, settings, signed=True)
        jobs = [(goal, True, side, shift, 1, steers) for goal in parked for side in (1, -1)]
    else:
        signed = kind != "echelon"
        jobs = []
        for d in exits:
            for side in ((1.0,) if signed else (1.0, -1.0)):
                steers = side * _steer_range(vehicle, settings, signed=signed)
                jobs.append((parked[0], False, d, 0.5 * vehicle.length, d, steers))
    notes = []
    by_exit: dict[int, list[Line]] = {}  # non-parallel lines of each exit, for turning round
    for goal, lateral, sign, need, exit_dir, steers in jobs:
        more, k, (n, exhausted, reach, n_out), heads = _search_lines(
            model, vehicle, goal, settings, steers, lateral, sign, need, exit_dir)  # fmt: skip
        lines += more
        cusps = max(cusps, k)
        how = "all" if exhausted else "first"
        notes.append(f"{how} {n} poses, {n_out} out, {reach:.2f} of {need:.2f} m")
        if not lateral:
            first, escapes = by_exit.setdefault(exit_dir, ([], []))
            first.extend(more)
            escapes.extend(heads)
    for d, (first, escapes) in by_exit.items():
        if not first or settings.turn_round_tol_deg <= 0:
            continue
        both = _steer_range(vehicle, settings, signed=True)
        back = (_entrance_heading(first) + math.pi, math.radians(settings.turn_round_tol_deg))
        turned, k, n = _turned_round_lines(model, vehicle, parked[0], settings, escapes, both, -d, back)
        if turned:
            heads = min(len(escapes), settings.turn_round_heads)
            notes.append(f"turned round from {heads} escapes: {n} poses, {len(turned)} lines")
        else:  # no turn in the open: search from the parked pose itself
            half = 0.5 * vehicle.length
            turned, k, info, _ = _search_lines(model, vehicle, parked[0], settings, both, False, d, half, -d,
                                               back)  # fmt: skip
            n, exhausted, _, n_out = info
            how = "all" if exhausted else "first"
            notes.append(f"turned round: {how} {n} poses, {n_out} out, {len(turned)} lines")
        lines += turned
        cusps = max(cusps, k)
    note = "search: " + "; ".join(notes)
    return TargetTree(kind, parked[0], tuple(lines), 0, settings, f"search-{cusps}", note)


TREE_BUILDERS = {"perpendicular": perpendicular_tree, "parallel": parallel_tree, "echelon": echelon_tree,
                 "open": open_tree}  # fmt: skip


def build_tree(
    kind: str,
    model: CollisionModel,
    vehicle: Vehicle,
    parked: np.ndarray,
    settings: TreeSettings | None = None,
    exits: tuple[int, ...] = (),
    shuffle: bool = False,
    search: bool = True,
) -> TargetTree:
    """Build the target tree of ``kind`` into the parked pose(s) ``parked`` ((3,) or (k, 3)).

    The first parked pose is the goal; further ones (other facings, parallel only) add lines.
    Every parked pose must be collision-free. ``exits`` are the drive-out directions of a
    perpendicular or echelon slot (+1 forward, -1 reverse; default the paper's: perpendicular
    forward, echelon reverse). With ``shuffle``, when the one-move strategy yields no complete line,
    the shuffle strategy (:func:`parallel_shuffle_tree`, :func:`slot_shuffle_tree`) is tried and
    kept if it yields more complete lines (then more lines), and after it the search
    (:func:`tree_by_search`); for an open goal (no shuffle strategy) ``shuffle`` turns on the open
    search (:func:`open_tree_by_search`) instead. The planner asks for this. Without ``search``
    the two searches are left out (the planner first looks for a driver's exit,
    :mod:`parkplan.planning.slot_exit`, and asks for them only where it finds none).

    Under a deadline (:func:`parkplan.budget.until`) the builder and its fall-backs stop once it has
    passed and raise :class:`parkplan.budget.OutOfTimeError`.
    """
    parked = np.atleast_2d(np.asarray(parked, dtype=float))
    for p in parked:
        if not pose_free(model, p[0], p[1], p[2]):
            raise ValueError("goal: the parked pose is in collision")
    if kind not in TREE_BUILDERS:
        raise ValueError(f"slot: no target tree for {kind!r} (choose {', '.join(TREE_BUILDERS)})")
    s = settings or TreeSettings()
    if kind == "parallel":
        tree = parallel_tree(model, vehicle, parked, s)
    elif kind == "open":  # no slot to leave: the lines are all there is
        tree = _open_with_fallback(model, vehicle, parked[0], s, shuffle and search)
        return _run_on(tree, model, vehicle, s)
    else:
        exits = tuple(exits) or ((1,) if kind == "perpendicular" else (-1,))
        tree = TREE_BUILDERS[kind](model, vehicle, parked[0], s, exits)
    if not shuffle or any(line.complete for line in tree.lines):
        return _run_on(tree, model, vehicle, s)
    if s.max_shuffles > 0:
        if kind == "parallel":
            other = parallel_shuffle_tree(model, vehicle, parked, s)
        else:
            other = slot_shuffle_tree(kind, model, vehicle, parked[0], s, exits)
        if _score(list(other.lines)) > _score(list(tree.lines)):
            tree = other
    searching = search and s.search_max_exits > 0 and s.search_max_nodes > 0
    if searching and not any(line.complete for line in tree.lines):
        other = tree_by_search(kind, model, vehicle, parked, s, exits)
        better = _score(list(other.lines)) > _score(list(tree.lines))
        tree = other if better else replace(tree, note=other.note)
    return _run_on(tree, model, vehicle, s)


def _open_with_fallback(model, vehicle, goal, settings: TreeSettings, fallback: bool) -> TargetTree:
    """The open tree; where none of its lines is complete (and ``fallback``), with the lines of
    :func:`open_tree_by_search` added (strategy "search-k")."""
    tree = open_tree(model, vehicle, goal, settings)
    if not fallback or any(line.complete for line in tree.lines) or settings.open_search_max_nodes <= 0:
        return tree
    more, cusps, searched = open_tree_by_search(model, vehicle, goal, settings)
    note = f"open search: {searched[0]} + {searched[1]} poses, {len(more)} complete lines"
    if not more:
        return replace(tree, note=note)
    return replace(tree, lines=tree.lines + tuple(more), strategy=f"search-{cusps}", note=note)


def _run_on(tree: TargetTree, model: CollisionModel, vehicle: Vehicle, settings: TreeSettings) -> TargetTree:
    """The tree with its complete lines run on (:func:`_extended`) if its kind is in ``extend_kinds``."""
    if tree.kind not in settings.extend_kinds:
        return tree
    budget.check("the target tree's lines")
    lines = tuple(_extended(model, vehicle, line, settings) if line.complete else line for line in tree.lines)
    return replace(tree, lines=lines)
