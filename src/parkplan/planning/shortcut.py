"""Reeds-Shepp shortcuts into the target tree: Hybrid A*'s analytic expansion, applied to a found path.

The RRT part of a found path wanders (it is grown from random samples and only smoothed), while the
target tree's lines are the drive-in manoeuvres the path ends with. From the start, and from every
``every``-th pose of the path's RRT part (at most ``max_from`` poses), this tries every Reeds-Shepp
word (Reeds and Shepp 1990; :mod:`parkplan.geometry.reeds_shepp`) at the car's least turning radius
times ``radius_scale`` to every connection candidate of the target tree
(:class:`~parkplan.planning.target_tree.PackedTargetTree`: the poses of the lines' fixed-angle
parts), followed by that line's rest into the slot. The words are ranked by the cost of the whole
path they give (:mod:`parkplan.planning.cost`: the prefix kept, the word, the line's rest), and
tested for collision cheapest first with the planner's exact swept test, motion by motion; the first
free one that is cheaper than the best path so far replaces it. At most ``max_checks`` words are
tested per pose, so the work is bounded whatever the lot.

The words are cut into motions of at most one step (:func:`~parkplan.geometry.reeds_shepp.word_motions`)
at full lock where the word turns; the line's rest keeps its own poses, so the path still ends
exactly at the line's parked pose. Beyond the paper (which returns the smoothed RRT path and the
line): on the built-in lots this removes most of the RRT part's detours (docs/COMPARISON.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan.checks import each, flag, integer, positive, setting, validate
from parkplan.geometry.collision import CollisionModel, arcs_free
from parkplan.geometry.poses import wrap
from parkplan.geometry.reeds_shepp import (
    MAX_PIECES,
    MAX_WORDS,
    TINY_PIECE,
    rs_words,
    unit_goal,
    unit_words,
    word_free,
    word_motions,
)
from parkplan.geometry.replay import replay_arcs
from parkplan.geometry.vehicle import Vehicle
from parkplan.planning.cost import CostSettings, rates, run_time, suffix_runs, tail_cost
from parkplan.planning.slot_exit import ExitLine
from parkplan.planning.target_tree import PackedTargetTree
from parkplan.world.result import SOURCE_SHORTCUT, SOURCE_TREE, Path
from parkplan.world.trajectory import arc_lengths


@dataclass(frozen=True)
class ShortcutSettings:
    """Where and how hard the planner looks for Reeds-Shepp shortcuts (module docstring).

    Parameters
    ----------
    enabled : bool
        Look for shortcuts after smoothing (model-based method only).
    every : int
        Motions of the RRT part between the poses tried (the start is always tried).
    max_from : int
        Poses tried, at most, start included.
    max_checks : int
        Words tested for collision per pose, cheapest first.
    entry_every : int
        Entries ranked first: every n-th connection candidate (then the neighbours of the best).
    max_tightened : int
        Stretches of the path the tightening replaces, at most (a bound on its work on long paths).
    expand_nodes : int
        After an RRT batch without a connection, the nodes it added (at most this many, evenly
        spaced) from which Reeds-Shepp words into the target tree are tried, as Hybrid A*'s
        analytic expansion is (0: never).
    radius_scale : float
        The words' turning radius, in units of the car's least turning radius (>= 1).
    timed_scales : tuple of float
        Further turning radii (same units, each >= 1) at which the planner runs the shortcut and
        its tightening again; each result is timed by the trajectory stage and the quickest to
        drive is kept. Empty, with the stage off, or with the early stop rule (the fastest
        answer): ``radius_scale`` alone. Each scale costs a shortcut and a stage run: on the
        built-in lots the two of the default double the planning time (docs/PERFORMANCE.md).
    probe : float
        Spacing [m] of the cheap pose test that runs before a word's motion-by-motion test.
    """

    enabled: bool = setting(True, flag)
    every: int = setting(10, integer(1))
    max_from: int = setting(8, integer(1))
    max_checks: int = setting(64, integer(1))
    entry_every: int = setting(10, integer(1))
    expand_nodes: int = setting(16, integer(0))
    max_tightened: int = setting(16, integer(0))
    radius_scale: float = setting(1.25, positive)
    timed_scales: tuple[float, ...] = setting((1.0, 1.5), each(positive))
    probe: float = setting(0.5, positive)

    def __post_init__(self) -> None:
        validate(self)
        scales = [("radius_scale", self.radius_scale)] + [("timed_scales", k) for k in self.timed_scales]
        for name, scale in scales:
            if scale < 1.0:
                raise ValueError(f"{name}: must be at least 1 (the car turns no tighter), got {scale!r}")


class Entries(NamedTuple):
    """Places a shortcut may enter (the target tree's connection candidates, the way out of a
    driver's exit, or poses of a path), each with the rest that follows it summed up in ``rest``
    (:func:`suffix_runs`), and what :func:`rest_of` rebuilds that rest from."""

    poses: np.ndarray  # (C, 3)
    line: np.ndarray  # (C,) the target-tree line of each (0 for poses of a path; -1 - k: exit k)
    rest: np.ndarray  # (C, 5) float: the rest's runs, see suffix_runs
    index: np.ndarray | None = None  # (C,) the position of each on its line or exit
    packed: PackedTargetTree | None = None  # the target tree whose candidates come first
    exits: tuple[ExitLine, ...] = ()  # the driver's exits whose entries follow


def entries(packed: PackedTargetTree | None, step: float, vehicle: Vehicle, cost: CostSettings) -> Entries:
    """:class:`Entries` of a packed target tree whose lines move ``step`` per motion (none: no entries)."""
    if packed is None:
        none = np.zeros(0, dtype=np.int64)
        return Entries(np.zeros((0, 3)), none, np.zeros((0, 5)), none)
    rest = _line_runs(packed.line_dirs, packed.line_kappas, packed.line_len, step, vehicle.wheelbase,
                      rates(vehicle, cost))  # fmt: skip
    return Entries(packed.conn_poses, packed.conn_line, rest[packed.conn_line, packed.conn_index],
                   packed.conn_index, packed)  # fmt: skip


def with_exit(ent: Entries, exit_line: ExitLine, vehicle: Vehicle, cost: CostSettings) -> Entries:
    """``ent`` and the entries of a driver's exit (:mod:`parkplan.planning.slot_exit`): the poses of
    its way out, each followed by the exit's way in."""
    p, n = exit_line.path, exit_line.n_entries
    runs = suffix_runs(p.directions, arc_lengths(p.poses), p.steering, rates(vehicle, cost))
    k = len(ent.exits)
    return ent._replace(
        poses=np.vstack((ent.poses, p.poses[:n])),
        line=np.concatenate((ent.line, np.full(n, -1 - k, dtype=np.int64))),
        rest=np.vstack((ent.rest, runs[:n])),
        index=np.concatenate((ent.index, np.arange(n, dtype=np.int64))),
        exits=(*ent.exits, exit_line),
    )


def rest_of(ent: Entries, entry: int, vehicle: Vehicle) -> Path:
    """The way from entry ``entry`` to its parked pose: its target-tree line's rest, or its exit's."""
    line, index = int(ent.line[entry]), int(ent.index[entry])
    if line < 0:
        return ent.exits[-1 - line].rest(index)
    packed = ent.packed
    n = int(packed.line_len[line])
    rest_kap = packed.line_kappas[line, index : n - 1]
    return Path(poses=packed.line_poses[line, index:n], directions=packed.line_dirs[line, index : n - 1],
                steering=np.arctan(rest_kap * vehicle.wheelbase), source=np.full(n - 1 - index, SOURCE_TREE))


@njit(cache=True)
def _line_runs(line_dirs, line_kappas, line_len, step, wheelbase, limits) -> np.ndarray:
    """:func:`suffix_runs` of every line, (L, P, 5)."""
    n_lines, width = line_dirs.shape
    rest = np.zeros((n_lines, width + 1, 5))
    for line in range(n_lines):
        m = line_len[line] - 1
        steer = np.arctan(line_kappas[line, :m] * wheelbase)
        rest[line, : m + 1] = suffix_runs(line_dirs[line, :m], np.full(m, step), steer, limits)
    return rest


@njit(cache=True)
def prefix_runs(dirs: np.ndarray, lengths: np.ndarray, steer: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """For every pose i of a path of motions, the runs of motions ..i-1 as :func:`_costs` needs them:
    (direction of the open run, 0 at the start; its length; the least time of the closed runs and of
    the wheel turns at their direction changes; gear changes; steering of motion i - 1)."""
    n = dirs.shape[0]
    out = np.zeros((n + 1, 5))
    for i in range(n):
        out[i + 1, 0], out[i + 1, 4] = dirs[i], steer[i]
        if out[i, 0] == 0 or out[i, 0] == dirs[i]:
            out[i + 1, 1] = out[i, 1] + lengths[i]
            out[i + 1, 2], out[i + 1, 3] = out[i, 2], out[i, 3]
        else:
            out[i + 1, 1] = lengths[i]
            turn = abs(steer[i] - out[i, 4]) / limits[2]
            out[i + 1, 2] = out[i, 2] + run_time(out[i, 1], limits[0], limits[1]) + turn
            out[i + 1, 3] = out[i, 3] + 1
    return out


class _Runs(NamedTuple):
    """A path's runs before and after each of its poses (:func:`prefix_runs`, :func:`suffix_runs`)
    and its cost (:mod:`parkplan.planning.cost`)."""

    head: np.ndarray
    tail: np.ndarray
    cost: float


def _runs(path: Path, vehicle: Vehicle, cost: CostSettings) -> _Runs:
    lim, lengths = rates(vehicle, cost), arc_lengths(path.poses)
    head = prefix_runs(path.directions, lengths, path.steering, lim)
    tail = suffix_runs(path.directions, lengths, path.steering, lim)
    return _Runs(head, tail, tail_cost(tail[0], lim, cost))


@njit(cache=True)
def _costs(x, y, yaw, which, ent_poses, ent_rest, head, radius, wheelbase, limits, weights, limit):
    """The cost of every word from (x, y, yaw) to the entries ``which``, with the runs ``head`` of the
    path kept before (:func:`prefix_runs`) and each entry's rest after (:func:`suffix_runs`): (costs,
    entry, word number) of the words cheaper than ``limit``."""
    v_max, a_max, w_max = limits[0], limits[1], limits[2]
    w_time, w_gear = weights[0], weights[1]
    c = which.shape[0]
    kinds = np.zeros((MAX_WORDS, MAX_PIECES), dtype=np.int64)
    lens = np.zeros((MAX_WORDS, MAX_PIECES))
    npieces = np.zeros(MAX_WORDS, dtype=np.int64)
    costs = np.empty(c * MAX_WORDS)
    owner = np.empty(c * MAX_WORDS, dtype=np.int64)
    word = np.empty(c * MAX_WORDS, dtype=np.int64)
    full = math.atan(wheelbase / radius)  # the words' steering on their arcs
    n = 0
    for q in range(c):
        j = which[q]
        e, r = ent_poses[j], ent_rest[j]
        # A lower bound first: the word is at least as long as the straight distance and as the
        # arcs its turn needs, and one run is the least time for a length (run_time is concave and
        # 0 at 0, so splitting a run never saves time).
        reach = max(math.hypot(e[0] - x, e[1] - y), radius * abs(wrap(e[2] - yaw)))
        low = w_time * (head[2] + run_time(head[1] + reach + r[1], v_max, a_max) + r[2])
        if low + w_gear * (head[3] + r[3]) >= limit:
            continue
        gx, gy, gphi = unit_goal(x, y, yaw, e[0], e[1], e[2], radius)
        for w in range(unit_words(gx, gy, gphi, kinds, lens, npieces)):
            d, run, t, g, phi = head[0], head[1], head[2], head[3], head[4]
            for p in range(npieces[w] + 1):  # the word's pieces, then the entry's rest
                if p < npieces[w]:
                    piece = lens[w, p] * radius
                    if abs(piece) <= TINY_PIECE:
                        continue
                    sgn, length, steer = (1.0 if piece > 0 else -1.0), abs(piece), kinds[w, p] * full
                elif r[0] != 0:
                    sgn, length, steer = r[0], r[1], r[4]
                else:
                    break
                if d != 0 and sgn != d:  # a direction change: stop, turn the wheels, start
                    t += run_time(run, v_max, a_max) + abs(steer - phi) / w_max
                    g += 1
                    run = 0.0
                d, run, phi = sgn, run + length, steer
            t += run_time(run, v_max, a_max) + r[2]
            cost = w_time * t + w_gear * (g + r[3])
            if cost < limit:
                costs[n], owner[n], word[n] = cost, j, w
                n += 1
    return costs[:n], owner[:n], word[:n]


@njit(cache=True)
def _first_free(model, x, y, yaw, ent_poses, costs, owner, word, radius, step, probe, max_checks):
    """The cheapest of the ranked words that is free: (row or -1, kinds, signed lengths [m])."""
    order = np.argsort(costs, kind="mergesort")  # stable: ties keep the entries' order
    for r in range(min(max_checks, order.shape[0])):
        i = order[r]
        e = ent_poses[owner[i]]
        kinds, lens, _ = rs_words(x, y, yaw, e[0], e[1], e[2], radius)
        if word_free(model, x, y, yaw, kinds[word[i]], lens[word[i]], radius, step, probe):
            return i, kinds[word[i]].copy(), lens[word[i]].copy()
    return -1, np.zeros(MAX_PIECES, dtype=np.int64), np.zeros(MAX_PIECES)


class Found(NamedTuple):
    """A shortcut: from pose ``at`` of the path, the word (``kinds``, ``lengths`` [m], turning
    ``radius`` [m]) to entry ``entry``, and the cost of the path it gives."""

    at: int
    entry: int
    kinds: np.ndarray
    lengths: np.ndarray
    radius: float
    cost: float


class _Query(NamedTuple):
    """What one shortcut search ranks and tests with (see :func:`search`)."""

    ent: Entries
    models: tuple[CollisionModel, ...]
    vehicle: Vehicle
    radius: float
    settings: ShortcutSettings
    cost: CostSettings


def _cheapest(q: _Query, at: int, pose: np.ndarray, head: np.ndarray, which: np.ndarray,
              below: float) -> Found | None:  # fmt: skip
    """The cheapest free word from ``pose`` (pose ``at`` of the path, after the runs ``head``) to the
    entries ``which``, if one is cheaper than ``below``."""
    v, e = q.vehicle, q.ent
    x, y, yaw = (float(u) for u in pose)
    weights, lim = np.array([q.cost.time_weight, q.cost.gear_weight]), rates(v, q.cost)
    costs, owner, word = _costs(x, y, yaw, which, e.poses, e.rest, head, q.radius, v.wheelbase, lim, weights,
                                below)  # fmt: skip
    if costs.shape[0] == 0:
        return None
    for model in q.models:  # the soft margin first, then the hard one
        row, kinds, lens = _first_free(model, x, y, yaw, e.poses, costs, owner, word, q.radius, v.step,
                                       q.settings.probe, q.settings.max_checks)  # fmt: skip
        if row >= 0:
            return Found(at, int(owner[row]), kinds, lens, q.radius, float(costs[row]))
    return None


def search(path: Path, n_rrt: int, ent: Entries, models: tuple[CollisionModel, ...], vehicle: Vehicle,
           settings: ShortcutSettings, cost: CostSettings) -> Found | None:  # fmt: skip
    """The cheapest shortcut of ``path`` (goal frame; its first ``n_rrt`` motions are the RRT part)
    that beats the path's own cost, or None (module docstring).

    The poses are tried in order, start first, until one has a shortcut. From each, the words to
    every ``entry_every``-th entry are ranked and tested; then those to the neighbours of the
    entry found, on its line.
    """
    n = ent.poses.shape[0]
    if n == 0:
        return None
    q = _Query(ent, models, vehicle, vehicle.min_turning_radius * settings.radius_scale, settings, cost)
    runs = _runs(path, vehicle, cost)
    coarse = np.arange(0, n, settings.entry_every)
    k = settings.entry_every
    for at in range(0, max(n_rrt, 1), settings.every)[: settings.max_from]:
        b = runs.head[at]
        found = _cheapest(q, at, path.poses[at], b, coarse, runs.cost)
        if found is None:
            continue
        near = np.arange(max(found.entry - k + 1, 0), min(found.entry + k, n))
        near = near[(ent.line[near] == ent.line[found.entry]) & (near != found.entry)]
        better = _cheapest(q, at, path.poses[at], b, near, found.cost) if len(near) else None
        return better or found
    return None


def expand(poses: np.ndarray, ent: Entries, models: tuple[CollisionModel, ...], vehicle: Vehicle,
           settings: ShortcutSettings, cost: CostSettings) -> tuple[int, Found] | None:  # fmt: skip
    """Hybrid A*'s analytic expansion from RRT nodes: the first of ``poses`` (in order) with a free
    word into the target tree, and that word (every ``entry_every``-th entry ranked, no path kept
    before it), as (index into ``poses``, word); None if none has one."""
    q = _Query(ent, models, vehicle, vehicle.min_turning_radius * settings.radius_scale, settings, cost)
    coarse = np.arange(0, ent.poses.shape[0], settings.entry_every)
    for i, pose in enumerate(poses):
        found = _cheapest(q, 0, pose, np.zeros(5), coarse, np.inf)
        if found is not None:
            return i, found
    return None


def apply(path: Path, found: Found, ent: Entries, vehicle: Vehicle) -> Path:
    """``path`` up to pose ``found.at``, the word, then the entry's way to its parked pose."""
    return splice(path, found, rest_of(ent, found.entry, vehicle), vehicle)


def splice(path: Path, found: Found, rest: Path, vehicle: Vehicle) -> Path:
    """``path`` up to pose ``found.at``, the word, then ``rest`` (which starts where the word ends)."""
    kap, ds = word_motions(found.kinds, found.lengths, found.radius, vehicle.step)
    at = found.at
    word_poses = replay_arcs(np.ascontiguousarray(path.poses[at]), kap, ds)[1:]
    if len(word_poses):
        word_poses[-1] = rest.poses[0]  # the word ends there exactly, up to rounding
    # else the rest starts where the path is (a loop back to the same pose, dropped whole)
    poses = np.vstack((path.poses[: at + 1], word_poses, rest.poses[1:]))
    dirs = np.concatenate((path.directions[:at], np.where(ds > 0, 1, -1), rest.directions)).astype(np.int64)
    steering = np.concatenate((path.steering[:at], np.arctan(kap * vehicle.wheelbase), rest.steering))
    source = np.concatenate((path.source[:at], np.full(len(ds), SOURCE_SHORTCUT), rest.source))
    source = source.astype(np.int64)
    return Path(poses=poses, directions=dirs, steering=steering, source=source)


def tighten(path: Path, soft: CollisionModel, hard: CollisionModel, vehicle: Vehicle,
            settings: ShortcutSettings, cost: CostSettings) -> tuple[Path, int]:  # fmt: skip
    """``path`` with later stretches of itself replaced by cheaper free words, and how many were.

    From the start, every ``every``-th pose after it (``max_from`` of them at most) and every
    direction change, the words to every ``every``-th later pose, every later direction change and
    the end are ranked by the whole path's cost and tested; the first free one cheaper than the path
    is spliced in, and the search goes on where it ends, for at most ``max_tightened`` words.
    Words keep the soft margin (model ``soft``); where the stretch a word replaces already comes
    nearer than that (in a tight slot), the hard margin (``hard``) is enough, if the word saves
    direction changes (:func:`_tighten_kernel`).
    """
    s = settings
    close = ~_motions_free(soft, path, vehicle)  # motions nearer than the soft margin
    plan = (np.ascontiguousarray(path.poses, dtype=float), path.directions.astype(np.int64),
            np.ascontiguousarray(path.steering, dtype=float), path.source.astype(np.int64),
            close)  # fmt: skip
    word = (vehicle.min_turning_radius * s.radius_scale, float(vehicle.wheelbase), float(vehicle.step),
            float(s.probe), int(s.max_checks))  # fmt: skip
    limits = (int(s.every), int(s.max_from), int(s.max_tightened))
    weights = np.array([cost.time_weight, cost.gear_weight])
    poses, dirs, steer, source, done = _tighten_kernel(soft, hard, plan, word, limits, rates(vehicle, cost),
                                                       weights)  # fmt: skip
    return Path(poses=poses, directions=dirs, steering=steer, source=source), int(done)


@njit(cache=True)
def _step_lengths(poses: np.ndarray) -> np.ndarray:
    """:func:`parkplan.world.trajectory.arc_lengths`, in the kernel."""
    n = poses.shape[0] - 1
    out = np.empty(n)
    for i in range(n):
        chord = math.hypot(poses[i + 1, 0] - poses[i, 0], poses[i + 1, 1] - poses[i, 1])
        d = poses[i + 1, 2] - poses[i, 2]
        half = 0.5 * abs(math.atan2(math.sin(d), math.cos(d)))
        out[i] = chord * (half / math.sin(max(half, 1e-12)) if half > 1e-9 else 1.0)
    return out


@njit(cache=True)
def _later_poses(at: int, n: int, every: int, cusps: np.ndarray) -> np.ndarray:
    """The poses a word from pose ``at`` may end at: every ``every``-th from ``at + 2``, every
    direction change after ``at + 1``, and the end, in order."""
    mark = np.zeros(n + 1, dtype=np.bool_)
    mark[at + 2 : n : every] = True
    for c in cusps:
        if c > at + 1:
            mark[c] = True
    mark[n] = True
    return np.flatnonzero(mark)


@njit(cache=True)
def _tighten_kernel(soft, hard, plan, word, limits, rates_, weights):
    """The loop of :func:`tighten` over the arrays of a path (poses, directions, steering, source,
    motions nearer than the soft margin): the new arrays and the words spliced in."""
    poses, dirs, steer, source, close = plan
    radius, wheelbase, step, probe, max_checks = word
    every, max_from, max_tightened = limits
    done, at, plain, changed = 0, 0, 0, True
    head_runs, tail_runs = np.zeros((1, 5)), np.zeros((1, 5))
    near, cusps, own = np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64), 0.0
    while at < dirs.shape[0] - 1 and done < max_tightened:
        n = dirs.shape[0]
        if changed:  # the path changed
            lengths = _step_lengths(poses)
            head_runs = prefix_runs(dirs, lengths, steer, rates_)
            tail_runs = suffix_runs(dirs, lengths, steer, rates_)
            t0 = tail_runs[0]
            own = weights[0] * (run_time(t0[1], rates_[0], rates_[1]) + t0[2]) + weights[1] * t0[3]
            near = np.zeros(n + 1, dtype=np.int64)
            near[1:] = np.cumsum(close)
            cusps = np.flatnonzero(dirs[1:] != dirs[:-1]) + 1
            changed = False
        later = _later_poses(at, n, every, cusps)
        ent_poses, ent_rest = poses[later], tail_runs[later]
        x, y, yaw = poses[at, 0], poses[at, 1], poses[at, 2]
        head = head_runs[at]
        costs, owner, wd = _costs(x, y, yaw, np.arange(later.shape[0]), ent_poses, ent_rest, head, radius,
                                  wheelbase, rates_, weights, own)  # fmt: skip
        row, kinds, lens = -1, np.zeros(MAX_PIECES, dtype=np.int64), np.zeros(MAX_PIECES)
        if costs.shape[0] > 0:
            row, kinds, lens = _first_free(soft, x, y, yaw, ent_poses, costs, owner, wd, radius, step, probe,
                                           max_checks)  # fmt: skip
        entry = owner[row] if row >= 0 else -1
        found_cost = costs[row] if row >= 0 else own
        hard_word = False
        # Stretches that break the soft margin already and hold a direction change: there a word with
        # the hard margin may do, if it saves direction changes.
        turn = n
        for c in cusps:
            if c > at:
                turn = c
                break
        tight = np.flatnonzero((near[later] > near[at]) & (later > turn))
        if tight.shape[0] > 0:
            c2, o2, w2 = _costs(x, y, yaw, tight, ent_poses, ent_rest, head, radius, wheelbase, rates_,
                                weights, found_cost)  # fmt: skip
            if c2.shape[0] > 0:
                r2, k2, l2 = _first_free(hard, x, y, yaw, ent_poses, c2, o2, w2, radius, step, probe,
                                         max_checks)  # fmt: skip
                if r2 >= 0 and _changes_with(dirs, at, later[o2[r2]], l2) < cusps.shape[0]:
                    entry, kinds, lens, hard_word = o2[r2], k2, l2, True
        if entry < 0:
            nxt = at + every if plain < max_from - 1 else n
            if nxt == at + every:
                plain += 1
            for c in cusps:
                if c > at:
                    nxt = min(nxt, c)
                    break
            at = nxt
            continue
        j = later[entry]
        kap, ds = word_motions(kinds, lens, radius, step)
        word_poses = replay_arcs(poses[at].copy(), kap, ds)[1:]
        if word_poses.shape[0] > 0:
            word_poses[-1, :] = poses[j]  # the word ends there exactly, up to rounding
        poses = np.concatenate((poses[: at + 1], word_poses, poses[j + 1 :]))
        word_dirs = np.where(ds > 0, 1, -1)
        dirs = np.concatenate((dirs[:at], word_dirs, dirs[j:]))
        steer = np.concatenate((steer[:at], np.arctan(kap * wheelbase), steer[j:]))
        source = np.concatenate((source[:at], np.full(ds.shape[0], SOURCE_SHORTCUT), source[j:]))
        end = j + (dirs.shape[0] - n)  # the pose where the word ends
        close = np.concatenate((close[:at], np.full(end - at, hard_word), close[j:]))
        at, changed = end, True
        done += 1
    return poses, dirs, steer, source, done


@njit(cache=True)
def _changes_with(dirs: np.ndarray, at: int, j: int, lens: np.ndarray) -> int:
    """Direction changes of a path of directions ``dirs`` with its poses ``at``..``j`` replaced by a
    word of signed piece lengths ``lens``."""
    changes, last = 0, 0
    for d in dirs[:at]:
        changes += last != 0 and d != last
        last = d
    for length in lens:
        if abs(length) > TINY_PIECE:
            d = 1 if length > 0 else -1
            changes += last != 0 and d != last
            last = d
    for d in dirs[j:]:
        changes += last != 0 and d != last
        last = d
    return changes


def _motions_free(model: CollisionModel, path: Path, vehicle: Vehicle) -> np.ndarray:
    """Is each motion of ``path`` free in ``model``?"""
    kappa = np.tan(path.steering) / vehicle.wheelbase
    s = path.directions * arc_lengths(path.poses)
    return arcs_free(model, np.ascontiguousarray(path.poses), kappa, s)
