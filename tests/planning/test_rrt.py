"""The growth kernel's helpers (:mod:`parkplan.planning.rrt`, :mod:`parkplan.planning.connection`):
tree storage and the tail check against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from parkplan.geometry.collision import motion_free
from parkplan.geometry.poses import compose, inverse
from parkplan.planning.connection import tail_free
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.planning.rrt import RRTArrays
from parkplan.world.lots import builtin_scenario
from tests.shared import NO_SHORTCUT


def test_reserve_keeps_the_tree_and_grows_geometrically() -> None:
    rng = np.random.default_rng(0)
    tree = RRTArrays(np.array([1.0, 2.0, 0.5]), 4)
    for _ in range(300):  # grow a random tree node by node, reserving as the planner does
        tree.reserve(1)
        i, a = tree.count, tree.nodes
        a.poses[i] = rng.random(3)
        a.parent[i] = rng.integers(0, i)
        a.direction[i] = rng.choice((-1, 1))
        a.steer[i] = rng.integers(0, 61)
        a.cost[i] = a.cost[a.parent[i]] + 0.1
        tree.count += 1
    snapshot = [a[: tree.count].copy() for a in tree.nodes]
    size = len(tree.nodes.parent)
    tree.reserve(size - tree.count + 1)  # one more than fits: at least doubles
    assert len(tree.nodes.parent) >= 2 * size and tree.nodes.poses.shape == (len(tree.nodes.parent), 3)
    for old, new in zip(snapshot, tree.nodes, strict=True):
        assert np.array_equal(new[: tree.count], old)
    assert np.all(tree.nodes.parent[tree.count :] == -1)
    assert tuple(tree.nodes.poses[0]) == (1.0, 2.0, 0.5)
    tree.reserve(1)  # room enough: nothing moves
    assert len(tree.nodes.parent) >= 2 * size
    for leaf in rng.integers(0, tree.count, 20):
        path = tree.branch(int(leaf))
        assert path[0] == 0 and path[-1] == leaf
        assert all(tree.nodes.parent[b] == a for a, b in zip(path[:-1], path[1:], strict=True))
    assert list(tree.branch(0)) == [0]


@pytest.mark.parametrize("name", ["parallel", "perpendicular"])
def test_tail_check_matches_brute_force(name: str) -> None:
    planner = ParkingPlanner(builtin_scenario(name), PlannerSettings(stop="early"))
    model, pk, step = planner.checker.model, planner.packed, planner.motions.step
    rng = np.random.default_rng(2)
    answers = []
    for _ in range(120):
        j = int(rng.integers(0, len(pk.conn_poses)))
        line, at = int(pk.conn_line[j]), int(pk.conn_index[j])
        t = pk.conn_poses[j]
        a = t + rng.normal(0.0, [0.1, 0.1, 0.02])
        a[2] = np.arctan2(np.sin(a[2]), np.cos(a[2]))
        poses, dirs, kap, n = pk.line_poses[line], pk.line_dirs[line], pk.line_kappas[line], pk.line_len[line]
        g = compose(*a, *inverse(*t))
        expected = all(
            motion_free(model, *compose(*g, *poses[i]), kap[i], dirs[i] * step) for i in range(at, n - 1)
        )
        answers.append(expected)
        assert tail_free(model, step, *a, *t, poses, dirs, kap, at, n) == expected
    assert any(answers) and not all(answers)


def test_tracking_join_connects_where_the_rigid_rest_collides() -> None:
    """Perpendicular seed 28 (early stop): no rigid connection until step 1001; the tracking join
    (rrt.track) connects earlier, and the path passes the independent verifier."""
    from parkplan.verify import verify_result

    sc = builtin_scenario("perpendicular")
    rigid = ParkingPlanner(sc, PlannerSettings(stop="early", track_motions=0, shortcut=NO_SHORTCUT)).plan(28)
    tracked = ParkingPlanner(sc, PlannerSettings(stop="early", shortcut=NO_SHORTCUT)).plan(28)
    assert rigid.stats.rrt_steps > 1000 and rigid.stats.track_motions == 0
    assert tracked.stats.rrt_steps < rigid.stats.rrt_steps and tracked.stats.track_motions > 0
    assert verify_result(sc, tracked).ok and verify_result(sc, rigid).ok


def test_rigid_connections_are_unchanged_by_tracking() -> None:
    """A run whose first connection is rigid gives the same path with tracking on or off."""
    sc = builtin_scenario("perpendicular")
    on = ParkingPlanner(sc, PlannerSettings(stop="early"))
    off = ParkingPlanner(sc, PlannerSettings(stop="early", track_motions=0))
    same = 0
    for seed in range(10):
        a, b = on.plan(seed), off.plan(seed)
        assert a.stats.rrt_steps <= b.stats.rrt_steps
        if a.stats.track_motions == 0:
            assert np.array_equal(a.path.poses, b.path.poses)
            same += 1
    assert same > 0
