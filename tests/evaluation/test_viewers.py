"""The bench's viewer pages: one per scenario and method, the index linking each, failures listed."""

from __future__ import annotations

import json
import re

from parkplan.evaluation.bench import BenchSettings
from parkplan.evaluation.viewers import write_viewers
from parkplan.world.lots import echelon_lot, perpendicular_lot


def test_index_links_every_viewer(tmp_path):
    scenarios = {"echelon": echelon_lot(), "lots/my lot.json": perpendicular_lot()}
    s = BenchSettings(trials=1, seed=3, stop="early", workers=1)
    cells = [{"scenario": "echelon", "method": "model", "success_rate": 1.0, "time_s": {"median": 0.012}}]
    index = write_viewers(tmp_path, scenarios, ["model", "hybrid-astar"], s, cells)
    page = index.read_text()
    links = re.findall(r'href="(viewers/[^"]+)"', page)
    assert links == ["viewers/echelon-model.html", "viewers/echelon-hybrid-astar.html",
                     "viewers/my_lot-model.html", "viewers/my_lot-hybrid-astar.html"]
    for link in links:
        viewer = (tmp_path / link).read_text()
        data = re.search(r'id="plan-data">(.*?)</script>', viewer, re.S).group(1)
        doc = json.loads(data)
        assert doc["stats"]["seed"] == 3 and doc["stats"]["verified"] is True
    assert "<td>100%</td><td>12.0</td>" in page  # the bench's figures beside the viewed plan
    assert page.count("passed") == 4


def test_a_failed_plan_is_a_row(tmp_path):
    s = BenchSettings(trials=1, seed=0, stop="early", workers=1, max_steps=1)
    index = write_viewers(tmp_path, {"echelon": echelon_lot()}, ["rrt"], s, [])
    page = index.read_text()
    assert "echelon-rrt.html" in page and "step_budget_exhausted" in page
