"""The pages are self-contained: everything inline, nothing fetched, data that cannot end a script."""

from __future__ import annotations

import json
import re

import pytest

from parkplan.planning.planner import PlannerSettings, plan
from parkplan.viz.pages import inline_json, planner_html, viewer_html
from parkplan.world.lots import perpendicular_lot
from parkplan.world.planfile import plan_document


@pytest.fixture(scope="module")
def document():
    sc = perpendicular_lot()
    return plan_document(sc, plan(sc, PlannerSettings(stop="early"), seed=0), {"verified": True})


def _no_network(page: str) -> None:
    assert not re.search(r"""(src|href)\s*=\s*["'](https?:)?//""", page), "the page links out"
    assert '<link rel="stylesheet"' not in page and "@import" not in page


def test_viewer_is_one_file_with_the_plan_inside(document):
    page = viewer_html(document)
    _no_network(page)
    data = re.search(r'<script type="application/json" id="plan-data">(.*?)</script>', page, re.S).group(1)
    back = json.loads(data)  # JSON reads "<\\/" as "</"
    assert back["poses"] == json.loads(json.dumps(document["poses"]))
    assert "ParkplanView" in page and "{{" not in page


def test_planner_page_is_one_file(document):
    page = planner_html(document["scenario"], ["perpendicular", "parallel"])
    _no_network(page)
    assert 'id="lots-data">["perpendicular", "parallel"]' in page


def test_names_cannot_close_the_script(document):
    doc = dict(document, scenario=dict(document["scenario"], name="</script><script>alert(1)</script>"))
    page = viewer_html(doc)
    assert page.count("</script>") == 3  # the data's, the library's and the page's own
    assert "<\\/script>" in inline_json(doc)
    assert "<title>parkplan: &lt;/script&gt;" in page
