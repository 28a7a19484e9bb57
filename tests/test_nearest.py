"""The growth kernel's nearest-neighbour grid (:func:`parkplan.rrt.nearest`): exactly the linear
scan's answer (lowest index on a tie), also for queries far from the tree and for trees holding
exact copies of a pose, which are left out of the grid."""

from __future__ import annotations

import numpy as np
import pytest

from parkplan.poses import pose_distance
from parkplan.rrt import _build_grid, _insert, nearest


def _scan(nodes: np.ndarray, count: int, q: np.ndarray) -> int:
    d = [pose_distance(*nodes[i], *q) for i in range(count)]
    return int(np.argmin(d))  # the first of equal minima, as the kernel's scan


def _tree(rng: np.random.Generator, n: int, copies: bool) -> np.ndarray:
    """A tree strip along a long aisle; with ``copies`` on a 0.1 m lattice with many equal poses."""
    nodes = np.zeros((n + 10, 3))
    nodes[:n, 0] = rng.uniform(-60.0, 0.0, n)
    nodes[:n, 1] = rng.uniform(0.0, 6.0, n)
    nodes[:n, 2] = rng.uniform(-np.pi, np.pi, n)
    if copies:
        nodes[:n, :2] = np.round(nodes[:n, :2], 1)
        nodes[:n, 2] = rng.choice([0.0, 0.5, np.pi / 2], n)
        nodes[n // 2 : n] = nodes[rng.integers(n // 2, size=n - n // 2)]  # exact copies of earlier poses
    return nodes


@pytest.mark.parametrize("copies", [False, True])
def test_grid_answers_like_the_scan(copies: bool) -> None:
    rng = np.random.default_rng(11)
    n = 1500
    nodes = _tree(rng, n, copies)
    # Queries near the tree, on nodes (ties), and far beyond it (a long lot's other end).
    q = np.column_stack((rng.uniform(-70.0, 120.0, 300), rng.uniform(-2.0, 8.0, 300),
                         rng.uniform(-np.pi, np.pi, 300)))  # fmt: skip
    q[:100] = nodes[rng.integers(n, size=100)]
    q[100:150, 0] = rng.uniform(80.0, 120.0, 50)
    head, nxt, grid = _build_grid(nodes, n // 3, q[:1], q[:, None])
    for k in range(n // 3, n):  # the rest joins one by one, as in the growth kernel
        _insert(head, nxt, grid, nodes, k)
    for p in q:
        assert nearest(nodes, n, head, nxt, grid, *p) == _scan(nodes, n, p)


def test_copies_stay_out_of_the_grid() -> None:
    nodes = np.zeros((600, 3))
    nodes[:, 0] = np.repeat(np.arange(300) * 0.1, 2)  # every pose twice
    head, nxt, grid = _build_grid(nodes, 600, nodes[:1], nodes[None, :, :])
    listed = set()
    for c in np.flatnonzero(head >= 0):
        m = head[c]
        while m >= 0:
            listed.add(int(m))
            m = nxt[m]
    assert listed == set(range(0, 600, 2))  # the first of each pair only
    assert nearest(nodes, 600, head, nxt, grid, 10.0, 0.0, 0.0) == 200
