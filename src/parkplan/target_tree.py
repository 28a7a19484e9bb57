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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan.collision import CollisionModel, motion_free, pose_free
from parkplan.poses import compose, inverse
from parkplan.vehicle import Vehicle, arc_step


@dataclass(frozen=True)
class TreeSettings:
    """Parameters of the imagined drive-out strategies (see module docstring)."""

    nodes_per_line: int = 20
    line_length: float = 10.0
    steer_step_deg: float = 2.0
    max_straight: float = 8.0
    parallel_max_backup: float = 1.5
    half_out_shift: float | None = None

    def __post_init__(self) -> None:
        if self.nodes_per_line < 1:
            raise ValueError(f"nodes_per_line: must be at least 1, got {self.nodes_per_line}")
        for name in ("line_length", "steer_step_deg", "max_straight", "parallel_max_backup"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)!r}")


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

    @property
    def n_nodes(self) -> int:
        return int(sum(len(line.node_index) for line in self.lines))

    def nodes(self) -> np.ndarray:
        """Node poses (T, 3), line after line."""
        if not self.lines:
            return np.zeros((0, 3))
        return np.vstack([line.poses[line.node_index] for line in self.lines])

    def packed(self) -> PackedTree:
        """Padded arrays for the compiled RRT kernel (see :class:`PackedTree`)."""
        n_lines = len(self.lines)
        width = max(len(line.poses) for line in self.lines)
        line_poses = np.zeros((n_lines, width, 3))
        line_len = np.zeros(n_lines, dtype=np.int64)
        line_dirs = np.zeros((n_lines, max(width - 1, 1)), dtype=np.int64)
        line_kappas = np.zeros((n_lines, max(width - 1, 1)))
        conn_line, conn_index, sample, layer = [], [], [], []
        for i, line in enumerate(self.lines):
            n = len(line.poses)
            line_poses[i, :n] = line.poses
            line_len[i] = n
            line_dirs[i, : n - 1] = line.directions
            line_kappas[i, : n - 1] = line.kappas
            offset = len(conn_index)
            stop = int(line.node_index.max()) + 1  # the fixed-angle part, up to the innermost node
            conn_line.extend([i] * stop)
            conn_index.extend(range(stop))
            sample.extend(offset + line.node_index)
            layer.extend(range(len(line.node_index)))  # node_index is outermost first
        cl = np.array(conn_line, dtype=np.int64)
        ci = np.array(conn_index, dtype=np.int64)
        poses = line_poses[cl, ci]
        goal = line_poses[cl, line_len[cl] - 1]
        sample_a = np.array(sample, dtype=np.int64)
        order = sample_a[np.lexsort((cl[sample_a], np.array(layer)))]
        complete = np.array([line.complete for line in self.lines])
        if complete.any():  # sample the nodes of complete lines only (module docstring)
            order = order[complete[cl[order]]]
        return PackedTree(line_poses, line_len, line_dirs, line_kappas, cl, ci, poses,
                          _relative_goal(poses, goal), goal, order)


class PackedTree(NamedTuple):
    """A target tree as arrays for the compiled RRT kernel.

    Connection candidates are every pose of every line's fixed-angle part (from the outermost node
    to the innermost), so the RRT may join a line between two of its 20 nodes; random choice
    (Algorithm 3) samples only the nodes of complete lines, in ``order``: the outermost node of
    every line first, then the next layer in, and so on.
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


def _relative_goal(nodes: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Each node's line end in the node's frame, node^-1 * goal: replaying the line from A ends at A * rel."""
    rel = np.empty_like(nodes)
    for i, ((x, y, yaw), g) in enumerate(zip(nodes, goals, strict=True)):
        ix, iy, iyaw = inverse(x, y, yaw)
        rel[i] = compose(ix, iy, iyaw, g[0], g[1], g[2])
    return rel


@njit(cache=True)
def free_run(
    model: CollisionModel, x: float, y: float, yaw: float, kappa: float, s: float, n_max: int
) -> int:
    """How many consecutive motions (kappa, s) from this pose are collision-free (at most n_max)."""
    for i in range(n_max):
        if not motion_free(model, x, y, yaw, kappa, s):
            return i
        x, y, yaw = arc_step(x, y, yaw, kappa, s)
    return n_max


@njit(cache=True)
def _run_at_least(model, x, y, yaw, kappa, s, need: int) -> int:
    """free_run up to ``need`` motions, checking motion ``need - 1`` first (it usually fails)."""
    px, py, pyaw = x, y, yaw
    for _ in range(need - 1):
        px, py, pyaw = arc_step(px, py, pyaw, kappa, s)
    if not motion_free(model, px, py, pyaw, kappa, s):
        return 0
    return free_run(model, x, y, yaw, kappa, s, need)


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
    and the first m whose run reaches T. A run only matters if it beats the best so far, so each m
    first checks the one motion that would beat it, which usually collides and ends the work for m.

    Returns (m, run length), or (-1, best) if no run reaches ``per`` motions.
    """
    best = 0
    px, py, pyaw = x, y, yaw
    for m in range(n_trans + 1):
        run = _run_at_least(model, px, py, pyaw, kappa, s, best + 1)
        if run == best + 1:
            best = free_run(model, px, py, pyaw, kappa, s, max_arc)
            if best == max_arc:
                return m, best
        px, py, pyaw = arc_step(px, py, pyaw, t_kappa, s)
    need = (best // per) * per
    if need < per:
        return -1, best
    px, py, pyaw = x, y, yaw
    for m in range(n_trans + 1):
        if _run_at_least(model, px, py, pyaw, kappa, s, need) == need:
            return m, need
        px, py, pyaw = arc_step(px, py, pyaw, t_kappa, s)
    return -1, best


def _drive(start: np.ndarray, segments: list[tuple[float, int, int]], step: float):
    """Drive-out poses and motions for segments (kappa, direction, motions)."""
    poses = [np.asarray(start, dtype=float)]
    dirs: list[int] = []
    kappas: list[float] = []
    x, y, yaw = poses[0]
    for kappa, direction, n in segments:
        for _ in range(n):
            x, y, yaw = arc_step(x, y, yaw, kappa, direction * step)
            poses.append(np.array([x, y, yaw]))
            dirs.append(direction)
            kappas.append(kappa)
    return np.array(poses), np.array(dirs, dtype=np.int64), np.array(kappas)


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
    out_poses, out_dirs, out_kappas = _drive(start, [*head, (kappa, direction, arc_steps)], step)
    n = len(out_poses) - 1
    node_out = n - arc_steps + spacing * np.arange(n_nodes, 0, -1)  # outermost first
    return Line(
        poses=out_poses[::-1].copy(),
        directions=-out_dirs[::-1].copy(),
        kappas=out_kappas[::-1].copy(),
        node_index=(n - node_out).astype(np.int64),
        steer=steer,
        straight_steps=straight_steps,
        complete=complete,
    )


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
    step = vehicle.step
    s = direction * step
    per = settings.nodes_per_line
    max_arc = per * max(1, int(settings.line_length / (per * step) + 1e-9))
    bx, by, byaw = base
    n_trans = free_run(model, bx, by, byaw, transition_kappa, s, max_transition)
    lines, dropped = [], 0
    for steer in steers:
        kappa = math.tan(steer) / vehicle.wheelbase
        best_m, best_free = shortest_transition(model, bx, by, byaw, transition_kappa, kappa, s, n_trans,
                                                max_arc, per)  # fmt: skip
        if best_m < 0:  # fewer free motions than nodes
            dropped += 1
            continue
        sp = best_free // per
        segs = [*head, (transition_kappa, direction, best_m)]
        line = _line_from_drive_out(origin, segs, kappa, direction, sp * per, sp, per, step, float(steer),
                                    sum(n for _, _, n in segs), best_free == max_arc)  # fmt: skip
        lines.append(line)
    return lines, dropped


def _steer_range(vehicle: Vehicle, settings: TreeSettings, signed: bool) -> np.ndarray:
    """Fixed angles: -max..max (signed) or 0..max, ``steer_step_deg`` apart."""
    n = int(round(vehicle.max_steer_deg / settings.steer_step_deg))
    angles = np.radians(settings.steer_step_deg * np.arange(-n if signed else 0, n + 1))
    return np.clip(angles, -vehicle.max_steer, vehicle.max_steer)


def perpendicular_tree(model: CollisionModel, vehicle: Vehicle, goal: np.ndarray, settings: TreeSettings):
    """Perpendicular tree: forward out, shortest straight, fixed angle in [-30, 30] deg."""
    steers = _steer_range(vehicle, settings, signed=True)
    n = int(round(settings.max_straight / vehicle.step))
    lines, dropped = _fixed_angle_lines(model, vehicle, goal, [], goal, 1, steers, settings, 0.0, n)
    return TargetTree("perpendicular", goal, tuple(lines), dropped, settings)


def echelon_tree(model: CollisionModel, vehicle: Vehicle, goal: np.ndarray, settings: TreeSettings):
    """Echelon tree: reverse out, shortest straight, fixed angle in [0, 30] deg on the freer side."""
    best = None
    for sign in (1.0, -1.0):
        steers = sign * _steer_range(vehicle, settings, signed=False)
        n = int(round(settings.max_straight / vehicle.step))
        lines, dropped = _fixed_angle_lines(model, vehicle, goal, [], goal, -1, steers, settings, 0.0, n)
        if best is None or len(lines) > len(best[0]):
            best = (lines, dropped)
    return TargetTree("echelon", goal, tuple(best[0]), best[1], settings)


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


TREE_BUILDERS = {"perpendicular": perpendicular_tree, "parallel": parallel_tree, "echelon": echelon_tree}


def build_tree(
    kind: str,
    model: CollisionModel,
    vehicle: Vehicle,
    parked: np.ndarray,
    settings: TreeSettings | None = None,
) -> TargetTree:
    """Build the target tree of ``kind`` into the parked pose(s) ``parked`` ((3,) or (k, 3)).

    The first parked pose is the goal; further ones (other facings, parallel only) add lines.
    Every parked pose must be collision-free.
    """
    parked = np.atleast_2d(np.asarray(parked, dtype=float))
    for p in parked:
        if not pose_free(model, p[0], p[1], p[2]):
            raise ValueError("goal: the parked pose is in collision")
    try:
        builder = TREE_BUILDERS[kind]
    except KeyError:
        raise ValueError(f"slot: no target tree for {kind!r} (choose {', '.join(TREE_BUILDERS)})") from None
    if kind == "parallel":
        return parallel_tree(model, vehicle, parked, settings or TreeSettings())
    return builder(model, vehicle, parked[0], settings or TreeSettings())
