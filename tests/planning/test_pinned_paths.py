"""Same seed, same path: a few plans of the built-in lots pinned, so a change that alters what the
planner computes cannot pass unnoticed.

Each row pins one plan (lot, stopping rule, seed): the RRT's step count, the raw path (steps and
the sum of its poses: the search and the join) and the smoothed path (the same for the path
returned). Two rows are pinned with the tracking join off (``track_motions=0``) as well as on,
because the join makes their first connection; the other rows are the same either way.

A change that is meant to alter the paths (a different smoother, new target-tree lines) re-records
the rows: run each row's ``plan(builtin_scenario(name), settings, seed=seed)`` and write down
``stats.rrt_steps``, ``unsmoothed.n_steps``, ``unsmoothed.poses.sum()``, ``path.n_steps`` and
``path.poses.sum()`` (6 decimals), and say in the commit message why the paths changed. A change
that is not meant to (a speed-up, a refactor) must leave every row as it is.
"""

from __future__ import annotations

import pytest

from parkplan.planning.planner import PlannerSettings, plan
from parkplan.world.lots import builtin_scenario
from tests.shared import NO_SHORTCUT

PINNED = [
    # scenario, stop rule, seed, RRT steps, raw path steps, raw pose sum, smoothed steps, smoothed pose sum,
    # tracking join on (the default) or off
    ("perpendicular", "paper", 0, 1000, 194, 118.835225, 201, 242.211314, True),
    ("perpendicular", "paper", 1, 1000, 195, 139.726884, 179, 27.229646, True),
    ("perpendicular", "early", 0, 812, 264, 676.048572, 238, 523.896877, False),
    ("perpendicular", "early", 0, 770, 263, 666.175429, 194, 184.047997, True),
    ("perpendicular", "early", 1, 211, 204, 210.104597, 202, 211.993524, True),
    ("parallel", "paper", 0, 1000, 241, 702.431713, 241, 702.431713, True),
    ("parallel", "paper", 1, 1000, 223, 602.756219, 220, 607.647693, True),
    ("parallel", "early", 0, 287, 259, 878.546549, 257, 878.025201, False),
    ("parallel", "early", 0, 286, 259, 880.016488, 255, 841.179320, True),
    ("parallel", "early", 1, 235, 223, 602.756219, 220, 607.647693, True),
    ("echelon", "paper", 0, 1000, 109, -276.247634, 109, -276.247634, True),
    ("echelon", "paper", 1, 1000, 109, -276.163092, 109, -276.163092, True),
    ("echelon", "early", 0, 49, 110, -276.978533, 110, -276.978533, True),
    ("echelon", "early", 1, 27, 109, -276.163092, 109, -276.163092, True),
]


COLUMNS = ("name", "stop", "seed", "steps", "raw_n", "raw_sum", "n_steps", "pose_sum", "track")


@pytest.mark.parametrize(COLUMNS, PINNED)
def test_pinned_path(name, stop, seed, steps, raw_n, raw_sum, n_steps, pose_sum, track):
    settings = PlannerSettings(stop=stop, shortcut=NO_SHORTCUT, track_motions=60 if track else 0)
    r = plan(builtin_scenario(name), settings, seed=seed)
    assert r.success
    assert r.stats.rrt_steps == steps
    assert r.unsmoothed.n_steps == raw_n
    assert float(r.unsmoothed.poses.sum()) == pytest.approx(raw_sum, abs=1e-5)
    assert r.path.n_steps == n_steps
    assert float(r.path.poses.sum()) == pytest.approx(pose_sum, abs=1e-5)
