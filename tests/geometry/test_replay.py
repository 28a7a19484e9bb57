"""Replayed rests (:mod:`parkplan.geometry.replay`): the pinch hint changes the order of checks,
never the answer."""

from __future__ import annotations

import numpy as np
import pytest

from parkplan.geometry.collision import motion_free
from parkplan.geometry.replay import replay, rest_free
from parkplan.geometry.vehicle import arc_step
from parkplan.planning.planner import ParkingPlanner, PlannerSettings
from parkplan.world.lots import builtin_scenario
from tests.shared import NO_SHORTCUT


def _brute_free(model, start, dirs, kap, step) -> bool:
    poses = replay(start, dirs, kap, step)
    return all(motion_free(model, *poses[i], kap[i], dirs[i] * step) for i in range(len(dirs)))


@pytest.fixture(scope="module", params=["parallel", "perpendicular"])
def raw_path(request):
    raw = PlannerSettings(stop="early", smooth=False, shortcut=NO_SHORTCUT)
    planner = ParkingPlanner(builtin_scenario(request.param), raw)
    path = planner.plan_local(0).path
    v = planner.local.vehicle
    kap = np.tan(path.steering) / v.wheelbase
    return planner.checker.model, path.poses, path.directions.astype(np.int64), kap, v.step


def test_replay_is_the_chain_of_exact_arcs(raw_path) -> None:
    _, poses, dirs, kap, step = raw_path
    out = replay(poses[0], dirs, kap, step)
    pose = poses[0]
    for i in range(len(dirs)):
        pose = arc_step(*pose, kap[i], dirs[i] * step)
        assert tuple(out[i + 1]) == pose
    assert np.allclose(out, poses, atol=1e-9)


def test_moved_rests_same_answer_for_any_pinch(raw_path) -> None:
    model, poses, dirs, kap, step = raw_path
    rng = np.random.default_rng(1)
    n = len(dirs)
    answers = []
    pinch = np.zeros(1, dtype=np.int64)  # carried over from call to call, as the smoothers do
    for _ in range(150):
        j = int(rng.integers(0, n - 1))
        start = poses[j] + rng.normal(0.0, [0.08, 0.08, 0.02])
        rest_d, rest_k = dirs[j:], kap[j:]
        expected = _brute_free(model, start, rest_d, rest_k, step)
        answers.append(expected)
        for hint in (0, 1, int(rng.integers(1, len(rest_d) + 1)), len(rest_d) + 5):
            assert rest_free(model, start, rest_d, rest_k, step, np.array([hint])) == expected
        before = int(pinch[0])
        assert rest_free(model, start, rest_d, rest_k, step, pinch) == expected
        if expected:
            assert pinch[0] == before  # nothing collided: the hint stays
        else:
            i = len(rest_d) - int(pinch[0])  # the hint names a motion that collides
            moved = replay(start, rest_d, rest_k, step)
            assert 0 < pinch[0] <= len(rest_d)
            assert not motion_free(model, *moved[i], rest_k[i], rest_d[i] * step)
    assert any(answers) and not all(answers)  # both kinds of rest were tested
