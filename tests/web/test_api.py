"""The JSON API: requests validated like the CLI (field: problem), plans verified in the answer."""

from __future__ import annotations

import json

import pytest

from parkplan.web.api import PlanOptions, RequestError, handle, parse_request
from parkplan.world.lots import echelon_lot


@pytest.fixture(scope="module")
def scenario():
    return echelon_lot().to_dict()


def test_a_plan_comes_back_verified(scenario):
    status, doc = handle(json.dumps({"scenario": scenario, "stop": "early", "seed": 4}).encode())
    assert status == 200
    assert doc["status"] == "success" and doc["stats"]["verified"] is True
    assert doc["stats"]["trajectory_verified"] is True and doc["stats"]["seed"] == 4
    assert doc["poses"][0] == [scenario["start"]["x"], scenario["start"]["y"], scenario["start"]["yaw"]]
    assert doc["scenario"]["name"] == scenario["name"] and "trees" in doc


def test_same_seed_same_plan(scenario):
    body = json.dumps({"scenario": scenario, "seed": 7, "trees": False}).encode()
    a, b = handle(body)[1], handle(body)[1]
    assert a["poses"] == b["poses"] and "trees" not in a


def test_hybrid_astar_too(scenario):
    status, doc = handle(json.dumps({"scenario": scenario, "method": "hybrid-astar"}).encode())
    assert status == 200 and doc["stats"]["method"] == "hybrid-astar" and doc["stats"]["verified"] is True


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (b"{", "body: not JSON"),
        (b"[1, 2]", "body: must be a JSON object"),
        (b"{}", "scenario: missing"),
        (b'{"scenario": 3}', "scenario: must be an object"),
        (b'{"scenario": {}, "methd": "rrt"}', "methd: unknown field"),
        (
            b'{"scenario": {"start": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0, "yaw": 0}}}',
            "scenario.obstacles: missing",
        ),
        (
            b'{"scenario": {"start": {"x": "a", "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0, "yaw": 0},'
            b' "obstacles": []}}',
            "scenario.start",
        ),
        (b"[" * 100_000 + b"]" * 100_000, "body: "),
    ],
)
def test_bad_requests_name_the_field(body, message):
    status, doc = handle(body)
    assert status == 400
    assert doc["error"].startswith(message), doc["error"]


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("method", "magic", "method: must be one of model, rrt, hybrid-astar"),
        ("stop", "anytime", "stop: must be one of paper, early"),
        ("seed", -1, "seed: must be an integer"),
        ("time_limit_s", 0, r"time_limit_s: must lie in \(0, 60\]"),
        ("trees", "yes", "trees: must be True or False"),
    ],
)
def test_bad_options_name_the_field(scenario, field, value, message):
    with pytest.raises(RequestError, match=message):
        parse_request(json.dumps({"scenario": scenario, field: value}))


def test_time_limit_is_capped_by_the_server(scenario):
    with pytest.raises(RequestError, match="time_limit_s: at most 5 on this server"):
        parse_request(json.dumps({"scenario": scenario, "time_limit_s": 9}), max_time_limit_s=5)
    assert PlanOptions().time_limit_s == 2.0


def test_a_drag_in_the_same_lot_keeps_its_planner(scenario):
    from parkplan.web import api

    api._PREPARED.clear()
    moved = json.loads(json.dumps(scenario))
    moved["start"]["x"] = moved["start"]["x"] + 0.5
    first = handle(json.dumps({"scenario": scenario, "stop": "early", "trees": False}).encode())[1]
    kept = handle(json.dumps({"scenario": moved, "stop": "early", "trees": False}).encode())[1]
    assert first["stats"]["prepared_again"] is True and kept["stats"]["prepared_again"] is False
    assert kept["stats"]["verified"] and kept["stats"]["total_time_s"] >= kept["stats"]["prepare_time_s"]
    api._PREPARED.clear()
    fresh = handle(json.dumps({"scenario": moved, "stop": "early", "trees": False}).encode())[1]
    assert fresh["stats"]["prepared_again"] is True
    assert fresh["poses"] == kept["poses"]  # the same plan either way
