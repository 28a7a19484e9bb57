"""Plan files: self-contained (the scenario inside), read back exactly, bad files named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from parkplan.planning.planner import PlannerSettings, plan
from parkplan.world.lots import parallel_lot, perpendicular_lot
from parkplan.world.planfile import PlanFileError, plan_document, plan_from_dict, read_plan, write_plan


@pytest.fixture(scope="module")
def planned():
    sc = perpendicular_lot()
    return sc, plan(sc, PlannerSettings(stop="early"), seed=3)


def test_round_trip_keeps_path_trajectory_and_scenario(planned, tmp_path):
    sc, result = planned
    out = tmp_path / "plan.json"
    write_plan(out, plan_document(sc, result, {"verified": True}))
    back = read_plan(out)
    assert back.status == "success"
    np.testing.assert_array_equal(back.path.poses, result.path.poses)
    np.testing.assert_array_equal(back.path.directions, result.path.directions)
    np.testing.assert_array_equal(back.path.source, result.path.source)
    np.testing.assert_array_equal(back.trajectory.v, result.trajectory.v)
    np.testing.assert_array_equal(back.scenario.goal, sc.goal)
    assert len(back.scenario.obstacles) == len(sc.obstacles)
    assert back.stats["verified"] is True


def test_trees_are_rounded_copies(planned):
    sc, result = planned
    doc = plan_document(sc, result)
    lines = doc["trees"]["target"]
    assert len(lines) == len(result.target_tree.lines)
    np.testing.assert_allclose(lines[0], result.target_tree.lines[0].poses, atol=5e-4)
    search = doc["trees"]["search"]
    assert len(search["nodes"]) == len(result.search_tree.nodes) == len(search["parents"])
    back = plan_from_dict(json.loads(json.dumps(doc)))
    assert len(back.target_lines) == len(lines) and len(back.search_tree.nodes) == len(search["nodes"])


def test_without_trees(planned):
    sc, result = planned
    assert "trees" not in plan_document(sc, result, trees=False)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("scenario"), "scenario: missing"),
        (lambda d: d["scenario"].pop("goal"), "scenario.goal: missing"),
        (lambda d: d.__setitem__("poses", [[0, 1]]), "poses: must be a list of [x, y, yaw] triples"),
        (
            lambda d: d.__setitem__("source", ["rrt"]),
            "directions, steering, source: must have one entry per step",
        ),
        (lambda d: d["trajectory"].pop("v"), "trajectory.v: missing"),
        (lambda d: d["trees"]["search"].__setitem__("parents", [5]), "trees.search.parents"),
    ],
)
def test_bad_plan_files_name_the_field(planned, edit, message):
    sc, result = planned
    doc = json.loads(json.dumps(plan_document(sc, result)))
    edit(doc)
    with pytest.raises(PlanFileError, match=message.replace("[", r"\[").replace("]", r"\]")):
        plan_from_dict(doc)


def test_unknown_source_is_named(planned):
    sc, result = planned
    doc = json.loads(json.dumps(plan_document(sc, result)))
    doc["source"][0] = "magic"
    with pytest.raises(PlanFileError, match="source: unknown step source 'magic'"):
        plan_from_dict(doc)


def test_not_a_file_and_not_json(tmp_path):
    with pytest.raises(PlanFileError, match="no such plan file"):
        read_plan(tmp_path / "nothing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PlanFileError, match="not JSON"):
        read_plan(bad)


def test_failed_plan_has_no_path(tmp_path):
    sc = parallel_lot()
    result = plan(sc, PlannerSettings(max_steps=1), seed=0)
    back = plan_from_dict(json.loads(json.dumps(plan_document(sc, result))))
    if result.path is None:
        assert back.path is None and back.status != "success"
    else:  # one step can already connect; then the path comes back as it was
        np.testing.assert_array_equal(back.path.poses, result.path.poses)
