"""RRT growth towards a target tree (paper Algorithms 2, 3 and the loop of Algorithm 5).

One compiled kernel serves both planners. Basic RRT (Algorithm 2) is the case of a target tree
that holds the goal pose alone; the model-based planner gives it the imagined tree.

Each step: random choice (Algorithm 3) picks, with probability ``bias`` (the paper's 0.5), the next
target-tree node in a fixed cyclic order, otherwise a uniformly random collision-free pose of the
sampling region; the nearest tree node N under d = dx^2 + dy^2 + dyaw^2 is found by a linear scan;
point pursuit (Algorithm 1) moves N one step towards the sample; the end pose A joins the tree.

Connection. The lines of the target tree are fixed motion sequences, so replaying line l's motions
from any pose A (instead of from its node T) ends exactly at A * (T^-1 * goal_l). A new node A
connects to node T when that end lies within the goal tolerance of the line's parked pose and the
replayed remainder of the line is collision-free. The joined path is then exact motion by motion,
and its end is within tolerance of the goal; there is no jump at the junction.

Cyclic order ("in proper order", which the paper leaves open): outermost nodes of all lines first,
then the next layer in, and so on, because the outer nodes lie in the aisle where the RRT arrives.
Connection is tested against every pose of the lines' fixed-angle parts, not only the 20 nodes
(:class:`parkplan.target_tree.PackedTree`); a cheap necessary test comes first: replaying a line
rotates its end by exactly the heading difference between A and the candidate, so that difference
must already be within the yaw tolerance.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from parkplan.collision import CollisionModel, motion_free, pose_free
from parkplan.poses import angle_diff, compose, inverse, pose_distance
from parkplan.pursuit import Motions, point_pursuit, within


class Tree:
    """Preallocated arrays of a growing RRT tree."""

    def __init__(self, root: np.ndarray, capacity: int) -> None:
        self.nodes = np.zeros((capacity, 3))
        self.parent = np.full(capacity, -1, dtype=np.int64)
        self.direction = np.zeros(capacity, dtype=np.int64)
        self.k = np.zeros(capacity, dtype=np.int64)
        self.cost = np.zeros(capacity)
        self.nodes[0] = root
        self.count = 1

    def branch(self, leaf: int) -> np.ndarray:
        """Node indices from the root to ``leaf``."""
        out = []
        while leaf >= 0:
            out.append(leaf)
            leaf = int(self.parent[leaf])
        return np.array(out[::-1], dtype=np.int64)


@njit(cache=True)
def tail_free(
    model: CollisionModel,
    step: float,
    ax: float,
    ay: float,
    ayaw: float,
    tx: float,
    ty: float,
    tyaw: float,
    line_poses: np.ndarray,
    line_dirs: np.ndarray,
    line_kappas: np.ndarray,
    start: int,
    stop: int,
) -> bool:
    """Is the line remainder poses[start:stop], moved rigidly so its node T lands on A, free?"""
    ix, iy, iyaw = inverse(tx, ty, tyaw)
    gx, gy, gyaw = compose(ax, ay, ayaw, ix, iy, iyaw)
    for i in range(start, stop - 1):
        px, py, pyaw = compose(gx, gy, gyaw, line_poses[i, 0], line_poses[i, 1], line_poses[i, 2])
        if not motion_free(model, px, py, pyaw, line_kappas[i], line_dirs[i] * step):
            return False
    return True


@njit(cache=True)
def grow(
    model: CollisionModel,
    mo: Motions,
    nodes: np.ndarray,
    parent: np.ndarray,
    edge_dir: np.ndarray,
    edge_k: np.ndarray,
    cost: np.ndarray,
    count: int,
    targets: np.ndarray,
    rel: np.ndarray,
    target_goal: np.ndarray,
    order: np.ndarray,
    ptr: int,
    tol_xy: float,
    tol_yaw: float,
    line_poses: np.ndarray,
    line_len: np.ndarray,
    line_dirs: np.ndarray,
    line_kappas: np.ndarray,
    node_line: np.ndarray,
    node_index: np.ndarray,
    u_choice: np.ndarray,
    samples: np.ndarray,
    bias: float,
    early: bool,
    best: np.ndarray,
):
    """Run ``len(u_choice)`` RRT steps (module docstring); update the tree arrays in place.

    ``best`` holds (node, target, path cost) of the cheapest connection found so far, node -1
    if none. With ``early`` the kernel returns at the first connection.

    Returns
    -------
    count : int
        Nodes in the tree.
    ptr : int
        Position in the cyclic target order.
    steps : int
        Steps run.
    """
    yaw_order = np.argsort(targets[:, 2])
    yaw_sorted = targets[yaw_order, 2].copy()
    for it in range(u_choice.shape[0]):
        if u_choice[it] < bias:
            j = order[ptr]
            ptr = (ptr + 1) % order.shape[0]
            px, py, pyaw = targets[j, 0], targets[j, 1], targets[j, 2]
        else:
            px, py, pyaw = samples[it, 0, 0], samples[it, 0, 1], samples[it, 0, 2]
            for m in range(samples.shape[1]):
                px, py, pyaw = samples[it, m, 0], samples[it, m, 1], samples[it, m, 2]
                if pose_free(model, px, py, pyaw):
                    break
        nn = 0
        nd = np.inf
        for i in range(count):
            d = pose_distance(nodes[i, 0], nodes[i, 1], nodes[i, 2], px, py, pyaw)
            if d < nd:
                nd = d
                nn = i
        nx, ny, nyaw = nodes[nn, 0], nodes[nn, 1], nodes[nn, 2]
        ok, ax, ay, ayaw, dr, k = point_pursuit(model, mo, nx, ny, nyaw, px, py, pyaw, True)
        if not ok or count >= nodes.shape[0]:
            continue
        nodes[count, 0] = ax
        nodes[count, 1] = ay
        nodes[count, 2] = ayaw
        parent[count] = nn
        edge_dir[count] = dr
        edge_k[count] = k
        cost[count] = cost[nn] + mo.step
        ca = math.cos(ayaw)
        sa = math.sin(ayaw)
        # Only candidates whose heading is within tol_yaw can connect (module docstring): scan the
        # window of the yaw-sorted candidates, in two pieces where it wraps round +-pi.
        lo = ayaw - tol_yaw
        hi = ayaw + tol_yaw
        for piece in range(2):
            if piece == 0:
                a = max(lo, -math.pi)
                b = min(hi, math.pi)
            elif lo < -math.pi:
                a, b = lo + 2.0 * math.pi, math.pi
            elif hi > math.pi:
                a, b = -math.pi, hi - 2.0 * math.pi
            else:
                break
            start = np.searchsorted(yaw_sorted, a, side="left")
            stop = np.searchsorted(yaw_sorted, b, side="right")
            for q in range(start, stop):
                j = yaw_order[q]
                if abs(angle_diff(ayaw, targets[j, 2])) > tol_yaw:
                    continue
                fx = ax + ca * rel[j, 0] - sa * rel[j, 1]
                fy = ay + sa * rel[j, 0] + ca * rel[j, 1]
                fyaw = ayaw + rel[j, 2]
                g = target_goal[j]
                if not within(fx, fy, fyaw, g[0], g[1], g[2], tol_xy, tol_yaw):
                    continue
                line = node_line[j]
                total = cost[count] + (line_len[line] - 1 - node_index[j]) * mo.step
                # Keep the cheapest connection; on a tie the earlier node, then the lower index.
                worse = total > best[2] or (total == best[2] and (best[0] < count or j > best[1]))
                if best[0] >= 0 and worse:
                    continue
                t = targets[j]
                if tail_free(model, mo.step, ax, ay, ayaw, t[0], t[1], t[2], line_poses[line],
                             line_dirs[line], line_kappas[line], node_index[j], line_len[line]):  # fmt: skip
                    best[0] = count
                    best[1] = j
                    best[2] = total
        count += 1
        if early and best[0] >= 0:
            return count, ptr, it + 1
    return count, ptr, u_choice.shape[0]
