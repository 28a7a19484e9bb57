"""Driver's exits from tight slots: few, long moves, found by a search over whole moves.

Where a slot is too short or narrow for the target tree's one-move lines, the tree's fallbacks
(the shuffle and the search of :mod:`parkplan.planning.target_tree`) work in whole 0.1 m motions
and test them with the planner's swept test, whose samples are grown by half the collision
resolution (2.5 cm at the default 0.05 m). In a slot with a few centimetres to spare that leaves
moves of one or two motions: the search's lines leave TPCAP case 7 (a parallel slot 1.11 car
lengths long, a kerb 13 cm beside the car) in 109 direction changes. A driver instead makes each
move as long as the space allows, and turns the wheels between moves.

:func:`find_exit` does what the driver does. It searches breadth first over *moves* (one steering
value of ``n_steers`` = 3 evenly from full lock left to full lock right, one gear, gears alternating;
each move as far as is free, or half as far) from the parked pose outward, until it reaches a pose
from which a move of ``out_length`` (the car's length) in the next gear is free, at full lock
either way or straight: the car is out. After each move only the ``beam`` poses with the most room
for the next move are kept, so the first exit found has the fewest moves of those kept. A move ends
at the last free sample of a swept test that refines itself (:func:`longest_free`: samples
``resolution`` = 2 cm of travel apart, 16 times denser near what it meets, so a move ends within
a millimetre of it), with the body grown by ``margin`` = 6 mm beyond the hard safety margin, so
that the independent verifier's 1 cm test (whose cover exceeds the swept area by up to 5 mm)
passes too. Poses are merged in cells (``cell_xy``, ``cell_yaw``); the work is bounded
by ``max_nodes``, ``max_moves`` and the plan's time budget. Case 7 at 0.75 rad: 19 moves, about
1 s on this project's 2-core machine (``python benchmarks/slot_moves.py`` and docs/TPCAP.md give
more).

The result, an :class:`ExitLine`, is the way in, in parking-in order: the last move driven
backwards, then the moves driven backwards, ending exactly at the parked pose. Its moves are never
moved rigidly (a few millimetres would make them collide): the planner offers the poses of that
last move to its Reeds-Shepp words (:mod:`parkplan.planning.shortcut`) as further entries, and a
word ends on one of them exactly.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numba import types as nb_types
from numba.typed import Dict

from parkplan import budget
from parkplan.budget import kernel_passed
from parkplan.checks import flag, in_range, integer, non_negative, optional, positive, setting, validate
from parkplan.geometry.collision import CollisionModel, body_travel, build_model, quick_reach, rect_collides
from parkplan.geometry.replay import replay_arcs
from parkplan.geometry.vehicle import Vehicle, arc_step
from parkplan.world.result import SOURCE_TREE, Path
from parkplan.world.trajectory import arc_lengths


@dataclass(frozen=True)
class ExitSettings:
    """The search for a driver's exit (module docstring). Lengths in metres, angles in radians.

    Parameters
    ----------
    enabled : bool
        Search for an exit where the target tree needed a multi-move fallback or found nothing.
    n_steers : int
        Steering values of a move, evenly from full lock left to full lock right (odd: 0 included).
    resolution : float
        Travel between the samples of a move's swept test.
    margin : float
        Clearance the body keeps beyond the hard safety margin.
    cell_xy, cell_yaw : float
        Poses closer than this share a cell, and a cell is reached once.
    min_move, max_move : float
        Shortest move kept, and longest move tried.
    max_moves : int
        Moves of an exit, at most.
    beam : int
        Poses kept after each move, at most: those with the most room for the next move.
    max_nodes : int
        Poses the search keeps, at most.
    out_length : float or None
        The car is out where a move this long in the next gear is free (None: the car's length).
    time_share : float
        Share of the plan's time left that the search may take (under a finite time budget).
    """

    enabled: bool = setting(True, flag)
    n_steers: int = setting(3, integer(1, 41))
    resolution: float = setting(0.02, positive)
    margin: float = setting(0.006, non_negative)
    cell_xy: float = setting(0.01, positive)
    cell_yaw: float = setting(math.radians(0.5), positive)
    min_move: float = setting(0.02, positive)
    max_move: float = setting(1.0, positive)
    max_moves: int = setting(30, integer(1, 200))
    beam: int = setting(1000, integer(1))
    max_nodes: int = setting(20_000, integer(1))
    out_length: float | None = setting(None, optional(positive))
    time_share: float = setting(0.8, in_range(0.0, 1.0, open_low=True))

    def __post_init__(self) -> None:
        validate(self)


class ExitLine(NamedTuple):
    """A driver's exit as a way in: ``path`` ends at the parked pose; its first ``n_entries`` poses
    (outermost first) are those of the way out, where a Reeds-Shepp word may end."""

    path: Path
    n_entries: int
    moves: int  # moves inside the slot (the way out not counted)

    def rest(self, entry: int) -> Path:
        """The way in from entry pose ``entry`` to the parked pose."""
        p = self.path
        return Path(p.poses[entry:], p.directions[entry:], p.steering[entry:], p.source[entry:])


#: Where a sample collides, a move's swept test goes on ``REFINE`` times as densely, up to
#: ``LEVELS`` times (see :func:`longest_free`).
REFINE = 4
LEVELS = 2


@njit(cache=True)
def longest_free(model: CollisionModel, x: float, y: float, yaw: float, kappa: float, s_max: float) -> float:
    """The longest arc (``kappa``, length up to ``|s_max|`` in the gear of its sign) from this pose
    whose swept footprint is free; 0 if none.

    Samples lie one ``model.resolution`` of body travel apart, each rectangle grown by half of it
    beyond the margin (the covering of :func:`~parkplan.geometry.collision.motion_free`: each
    stretch between two samples lies in their grown rectangles). Where a sample so grown
    collides, the march goes on ``REFINE`` times as densely with rectangles grown ``REFINE`` times
    less (``LEVELS`` times at most), and back to the coarser spacing once a sample is free with
    the coarser growth again; so a move ends within a fraction of a millimetre of what it meets,
    and the next move can start there. Stretches that the clearance field proves free are passed
    over in one look-up.
    """
    d = 1.0 if s_max >= 0.0 else -1.0
    cap = abs(s_max)
    res = model.resolution
    per_m = body_travel(model, kappa, 1.0)
    margin = model.body[3]
    level = 0
    while rect_collides(model, x, y, yaw, margin + 0.5 * res / REFINE**level):
        level += 1
        if level > LEVELS:
            return 0.0
    s = 0.0
    tries = 0  # coarse samples since the clearance field last proved a stretch free
    while s < cap:
        if level == 0 and tries % 8 == 0:
            px, py, pyaw = arc_step(x, y, yaw, kappa, d * s)
            reach, room = quick_reach(model, px, py, pyaw, margin + 0.5 * res)
            jump = 0.999 * min(reach, room) / per_m
            if jump > res / per_m:  # every sample up to there lies in the proven discs
                s = min(s + jump, cap)
                tries = 0
                continue
        tries += 1
        spacing = res / REFINE**level
        nxt = min(s + spacing / per_m, cap)
        qx, qy, qyaw = arc_step(x, y, yaw, kappa, d * nxt)
        if rect_collides(model, qx, qy, qyaw, margin + 0.5 * spacing):
            if level == LEVELS:
                return s
            level += 1  # the same stretch again, sampled more densely
            continue
        s = nxt
        if level > 0 and not rect_collides(model, qx, qy, qyaw, margin + 0.5 * spacing * REFINE):
            level -= 1
    return cap


@njit(cache=True)
def _room(model: CollisionModel, x: float, y: float, yaw: float, kappas: np.ndarray, gear: float,
          out_length: float) -> tuple[float, int]:  # fmt: skip
    """How far the next move in ``gear`` can go from this pose (up to ``out_length``), and the
    first of ``kappas`` that goes that far."""
    best, which = -1.0, -1
    for k in range(kappas.shape[0]):
        free = longest_free(model, x, y, yaw, kappas[k], gear * out_length)
        if free > best:
            best, which = free, k
            if free >= out_length:
                break
    return best, which


@njit(cache=True)
def _cell(x: float, y: float, yaw: float, cell_xy: float, cell_yaw: float) -> int:
    off = 1 << 20
    ix = int(math.floor(x / cell_xy + 0.5)) + off
    iy = int(math.floor(y / cell_xy + 0.5)) + off
    iw = int(math.floor(yaw / cell_yaw + 0.5)) + off
    return (ix << 42) | (iy << 21) | iw


class _Nodes(NamedTuple):
    """The search's poses and the move that reached each."""

    pose: np.ndarray  # (N, 3)
    parent: np.ndarray  # (N,)
    gear: np.ndarray  # (N,) +1 / -1 (0: the parked pose)
    kappa: np.ndarray  # (N,)
    length: np.ndarray  # (N,)
    room: np.ndarray  # (N,) how far the next move can go


@njit(cache=True)
def _new_nodes(n: int) -> _Nodes:
    return _Nodes(np.empty((n, 3)), np.empty(n, dtype=np.int64), np.empty(n), np.empty(n), np.empty(n),
                  np.empty(n))  # fmt: skip


@njit(cache=True)
def _keep_roomiest(nd: _Nodes, first: int, n: int, beam: int) -> int:
    """Keep the ``beam`` nodes of ``first:n`` with the most room (in place); returns the new ``n``."""
    if n - first <= beam:
        return n
    order = first + np.argsort(-nd.room[first:n], kind="mergesort")[:beam]
    order.sort()  # keep the discovery order among those kept
    for j in range(beam):
        i = order[j]
        t = first + j
        nd.pose[t] = nd.pose[i]
        nd.parent[t], nd.gear[t], nd.kappa[t] = nd.parent[i], nd.gear[i], nd.kappa[i]
        nd.length[t], nd.room[t] = nd.length[i], nd.room[i]
    return first + beam


@njit(cache=True)
def _search(model, start, kappas, ways, out_length, cell_xy, cell_yaw, min_move, max_move, max_moves, beam,
            max_nodes, deadline):  # fmt: skip
    """Breadth-first search over moves, each depth cut to the ``beam`` poses with the most room
    (module docstring); the room for the next move is measured with the curvatures ``ways``.
    Returns (nodes, the last node or -1 if no exit was found within the bounds, the index into
    ``ways`` of the way out)."""
    nd = _new_nodes(max_nodes)
    nd.pose[0] = start
    nd.parent[0], nd.gear[0], nd.kappa[0], nd.length[0], nd.room[0] = -1, 0.0, 0.0, 0.0, 0.0
    seen = Dict.empty(key_type=nb_types.int64, value_type=nb_types.boolean)
    seen[_cell(start[0], start[1], start[2], cell_xy, cell_yaw)] = True
    first, n = 0, 1
    for _ in range(max_moves):
        stop = n
        for i in range(first, stop):
            if (i & 15) == 0 and kernel_passed(deadline):
                return nd, -1, -1
            x0, y0, yaw0 = nd.pose[i, 0], nd.pose[i, 1], nd.pose[i, 2]
            for g in (1.0, -1.0):
                if nd.gear[i] == g:  # gears alternate
                    continue
                for k in range(kappas.shape[0]):
                    full = longest_free(model, x0, y0, yaw0, kappas[k], g * max_move)
                    for frac in (1.0, 0.5):
                        s = frac * full
                        if s < min_move or n >= max_nodes:
                            continue
                        x, y, yaw = arc_step(x0, y0, yaw0, kappas[k], g * s)
                        key = _cell(x, y, yaw, cell_xy, cell_yaw)
                        if key in seen:
                            continue
                        seen[key] = True
                        room, way = _room(model, x, y, yaw, ways, -g, out_length)
                        nd.pose[n, 0], nd.pose[n, 1], nd.pose[n, 2] = x, y, yaw
                        nd.parent[n], nd.gear[n], nd.kappa[n] = i, g, kappas[k]
                        nd.length[n], nd.room[n] = s, room
                        n += 1
                        if room >= out_length:
                            return nd, n - 1, way
        if n == stop:
            break
        first, n = stop, _keep_roomiest(nd, stop, n, beam)
    return nd, -1, -1


def exit_model(scenario, safety_margin: float, settings: ExitSettings) -> CollisionModel:
    """The fine collision model the exit's moves are tested with: ``scenario``'s obstacles and
    bounds, the body grown by ``safety_margin`` plus ``settings.margin``."""
    return build_model(scenario.obstacles, scenario.vehicle, scenario.bounds, safety_margin + settings.margin,
                       settings.resolution)  # fmt: skip


def find_exit(model: CollisionModel, vehicle: Vehicle, goal: np.ndarray,
              settings: ExitSettings) -> ExitLine | None:  # fmt: skip
    """A driver's exit from ``goal`` (module docstring), or None if the search found none within
    its bounds or the time budget.

    Parameters
    ----------
    model : CollisionModel
        The fine model of :func:`exit_model`.
    vehicle : Vehicle
        The car: its steering limit and step.
    goal : (3,) array
        The parked pose.
    settings : ExitSettings
        The move set and the search's bounds.
    """
    v = vehicle
    steers = np.linspace(v.max_steer, -v.max_steer, settings.n_steers)
    kappas = np.tan(steers[np.argsort(-np.abs(steers), kind="stable")]) / v.wheelbase  # full lock first
    out_length = v.length if settings.out_length is None else settings.out_length
    ways = kappas[[0, 1, -1]] if len(kappas) >= 3 else kappas  # full lock either way, and straight
    nd, last, out = _search(
        model, np.asarray(goal, dtype=float), kappas, ways, out_length, settings.cell_xy, settings.cell_yaw,
        settings.min_move, settings.max_move, settings.max_moves, settings.beam, settings.max_nodes,
        _deadline(settings.time_share),
    )  # fmt: skip
    if last < 0:
        return None
    moves = []
    i = last
    while nd.parent[i] >= 0:
        moves.append((float(nd.gear[i]), float(nd.kappa[i]), float(nd.length[i])))
        i = nd.parent[i]
    moves.reverse()
    return _way_in(np.asarray(goal, dtype=float), moves, (-moves[-1][0], ways[out], out_length), v)


def _deadline(share: float) -> float:
    """When the search stops: after ``share`` of the time left before the plan's deadline (what is
    left after it is for the target tree's own search, where no exit is found)."""
    end = budget.current()
    now = time.perf_counter()
    return end if not math.isfinite(end) else now + share * max(end - now, 0.0)


def still_free(exit_line: ExitLine, model: CollisionModel, vehicle: Vehicle) -> bool:
    """Is every motion of ``exit_line`` free in ``model`` (a world whose obstacles changed)?"""
    p = exit_line.path
    lengths = arc_lengths(p.poses)
    kappas = np.tan(p.steering) / vehicle.wheelbase
    for pose, kappa, gear, length in zip(p.poses, kappas, p.directions, lengths, strict=False):
        if longest_free(model, *pose, kappa, gear * length) < length * (1 - 1e-9):
            return False
    return True


def _way_in(goal: np.ndarray, moves: list, way_out: tuple, v: Vehicle) -> ExitLine:
    """The drive out (``moves``, then the ``way_out`` move: gear, curvature, length) as a way in:
    reversed, in motions of at most one step."""
    kap, ds = [], []
    for g, k, s in [*moves, way_out]:
        n = max(1, math.ceil(s / v.step - 1e-9))
        kap += [k] * n
        ds += [g * s / n] * n
    kap_a, ds_a = np.array(kap), np.array(ds)
    out_poses = replay_arcs(goal, kap_a, ds_a)
    n_out = max(1, math.ceil(way_out[2] / v.step - 1e-9))  # the way out's motions
    poses = out_poses[::-1].copy()
    poses[-1] = goal
    dirs = np.where(ds_a[::-1] > 0, -1, 1).astype(np.int64)  # each motion driven the other way
    steering = np.arctan(kap_a[::-1] * v.wheelbase)
    path = Path(poses, dirs, steering, np.full(len(dirs), SOURCE_TREE, dtype=np.int64))
    return ExitLine(path, n_out, len(moves))


def load_kernels() -> None:
    """Load (or compile) this module's kernels with a search that ends after one move."""
    v = Vehicle()
    box = np.array([[20.0, 20.0], [21.0, 20.0], [21.0, 21.0], [20.0, 21.0]])
    model = build_model([box], v, margin=0.006, resolution=0.01)
    find_exit(model, v, np.zeros(3), ExitSettings())
