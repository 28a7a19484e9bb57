"""Same seed, same path: a few seeds' results pinned before the fast core (issue 4).

The speed-ups must not change what the planner computes. These values were recorded with the
first, unoptimised implementation; a change here means the planner's decisions changed.
"""

from __future__ import annotations

import pytest

from parkplan.lots import builtin_scenario
from parkplan.planner import PlannerSettings, plan

PINNED = [
    # scenario, stop rule, seed, RRT steps, path steps, sum of all pose coordinates
    ("perpendicular", "paper", 0, 1000, 205, 266.135256),
    ("perpendicular", "paper", 1, 1000, 207, 327.306993),
    ("perpendicular", "early", 0, 236, 205, 266.135256),
    ("perpendicular", "early", 1, 201, 207, 327.306993),
    ("parallel", "paper", 0, 1000, 241, 704.335086),
    ("parallel", "paper", 1, 1000, 220, 607.647693),
    ("parallel", "early", 0, 287, 257, 868.341334),
    ("parallel", "early", 1, 235, 220, 607.647693),
    ("echelon", "paper", 0, 1000, 109, -273.222197),
    ("echelon", "paper", 1, 1000, 109, -274.50365),
    ("echelon", "early", 0, 49, 110, -275.303086),
    ("echelon", "early", 1, 27, 109, -274.50365),
]


@pytest.mark.parametrize(("name", "stop", "seed", "steps", "n_steps", "pose_sum"), PINNED)
def test_pinned_path(name, stop, seed, steps, n_steps, pose_sum):
    r = plan(builtin_scenario(name), PlannerSettings(stop=stop), seed=seed)
    assert r.success
    assert r.stats["rrt_steps"] == steps
    assert r.path.n_steps == n_steps
    assert float(r.path.poses.sum()) == pytest.approx(pose_sum, abs=1e-5)
