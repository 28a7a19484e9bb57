"""Self-contained HTML pages: the plan viewer (``parkplan view``) and the parts the planner page
of ``parkplan serve`` shares with it.

The pages are hand-written HTML with a canvas and a small script (``viz/page/plan_view.js``,
about 20 kB), no library: the viewer must open from a file, offline, and be small enough to mail
(a TPCAP case's page with both trees is well under 2 MB). A charting library that writes
standalone HTML (Bokeh inlines about 1 MB of its own scripts) would have spent half that budget
and still needed custom scripts for the car, its drag handles and the synchronised scrubbing.

Everything a page needs is inlined: the style sheet, the scripts, and the plan document
(:mod:`parkplan.world.planfile`) as JSON in a ``<script type="application/json">`` element.
"""

from __future__ import annotations

import html
from importlib import resources
from pathlib import Path as FilePath

from parkplan.world.jsonio import dumps


def asset(name: str) -> str:
    """The text of one of the pages' assets (``plan_view.js``, ``page.css``, ``viewer.html``, ...)."""
    return resources.files("parkplan.viz.page").joinpath(name).read_text(encoding="utf-8")


def inline_json(value: object) -> str:
    """``value`` as JSON that is safe inside a ``<script>`` element (no ``</`` can close it)."""
    return dumps(value).replace("</", "<\\/").replace("<!--", "<\\!--")


def _version() -> str:
    from parkplan import __version__

    return __version__


def fill(template: str, **parts: str) -> str:
    """Replace ``{{NAME}}`` in ``template`` by ``parts[NAME]`` (one pass, so inlined scripts
    that happen to hold ``{{...}}`` are left alone)."""
    import re

    return re.sub(r"\{\{([A-Z]+)\}\}", lambda m: parts[m.group(1)], template)


def viewer_html(document: dict, title: str | None = None) -> str:
    """The viewer page of one plan document: play / pause, a time slider, speed and steering
    plots synchronised with it, tree and label toggles, pan and zoom, the verdict and stats."""
    name = title or f"parkplan: {document.get('scenario', {}).get('name', 'plan')}"
    return fill(asset("viewer.html"), TITLE=html.escape(name), VERSION=_version(), CSS=asset("page.css"),
                DATA=inline_json(document), LIB=asset("plan_view.js"), PAGE=asset("viewer.js"))  # fmt: skip


def write_viewer(target: str | FilePath, document: dict, title: str | None = None) -> int:
    """Write the viewer page of ``document`` to ``target``; returns its size in bytes."""
    text = viewer_html(document, title)
    FilePath(target).write_text(text, encoding="utf-8")
    return len(text.encode("utf-8"))


def planner_html(scenario: dict, lots: list[str]) -> str:
    """The planner page of ``parkplan serve``, opening on ``scenario`` (its JSON form), with the
    built-in ``lots`` to load."""
    return fill(asset("planner.html"), VERSION=_version(), CSS=asset("page.css"), DATA=inline_json(scenario),
                LOTS=inline_json(lots), LIB=asset("plan_view.js"), PAGE=asset("planner.js"))  # fmt: skip
