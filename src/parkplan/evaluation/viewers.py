"""Viewer pages of a benchmark: one plan per scenario and method, and an index page linking them.

``parkplan bench --out DIR`` writes ``DIR/index.html`` and ``DIR/viewers/*.html``. Each viewer is
the bench's first seed planned again in this process (planning is deterministic per seed, so it is
the plan of that trial), verified, and written by :func:`parkplan.viz.pages.write_viewer`. The
index lists every (scenario, method) with the bench's success rate and median time beside the
viewed plan's status, verdict, length, direction changes and duration.
"""

from __future__ import annotations

import html
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path as FilePath

from parkplan.evaluation.bench import METHODS, BenchSettings
from parkplan.viz.pages import asset, write_viewer
from parkplan.world.planfile import plan_document
from parkplan.world.scenario import Scenario


def _file_name(label: str, method: str) -> str:
    stem = re.sub(
        r"[^A-Za-z0-9_.-]+", "_", FilePath(label).stem if label.endswith((".json", ".csv")) else label
    )
    return f"{stem}-{method}.html"


def view_one(label: str, scenario: Scenario, method: str, s: BenchSettings, folder: FilePath) -> dict:
    """Plan ``scenario`` with ``method`` at the bench's first seed, verify it, write its viewer;
    returns the index row."""
    from parkplan.verify import verify_result, verify_trajectory

    row = {"scenario": label, "method": method, "file": f"viewers/{_file_name(label, method)}"}
    try:
        result = METHODS[method].run(scenario, s.seed, s.stop, s.max_steps, s.time_limit_s)
    except Exception as err:  # a trial that raised is a row saying so, as in the bench
        row.update(status="error", error=f"{type(err).__name__}: {err}", file=None)
        return row
    tol = {
        "goal_tolerance_xy": s.goal_tolerance_xy,
        "goal_tolerance_yaw": s.goal_tolerance_yaw,
        "margin": s.margin,
    }
    verdict: dict = {"seed": s.seed}
    if result.path is not None:
        check = verify_result(scenario, result, **tol)
        verdict.update(verified=check.ok, min_clearance_m=check.min_clearance)
    if result.trajectory is not None:
        verdict["trajectory_verified"] = verify_trajectory(scenario, result.trajectory, **tol).ok
    doc = plan_document(scenario, result, verdict)
    write_viewer(folder / _file_name(label, method), doc, title=f"parkplan: {label}, {method}, seed {s.seed}")
    st = doc["stats"]
    row.update(status=doc["status"], verified=st.get("verified"), length=st.get("path_length_m"),
               cusps=st.get("cusps"), duration=st.get("duration_s"))  # fmt: skip
    return row


def _cell(v, spec: str) -> str:
    return (
        ""
        if v is None
        else format(v, spec)
        if isinstance(v, (int, float)) and not isinstance(v, bool)
        else str(v)
    )


def index_html(rows: Sequence[dict], cells: Mapping[tuple[str, str], dict], title: str) -> str:
    """The index page: one table row per viewer."""
    head = ("scenario", "method", "bench success", "median time [ms]", "viewed plan", "verifier",
            "length [m]",
            "direction changes", "duration [s]")  # fmt: skip
    lines = [f"<tr>{''.join(f'<th>{h}</th>' for h in head)}</tr>"]
    for r in rows:
        cell = cells.get((r["scenario"], r["method"]), {})
        rate = cell.get("success_rate")
        med = (cell.get("time_s") or {}).get("median")
        name = html.escape(r["scenario"])
        link = f'<a href="{html.escape(r["file"])}">{name}</a>' if r.get("file") else name
        verdict = {True: "passed", False: "FAILED", None: ""}[r.get("verified")]
        values = (
            link,
            html.escape(r["method"]),
            _cell(None if rate is None else 100 * rate, ".0f") + "%",
            _cell(None if med is None else 1e3 * med, ".1f"),
            html.escape(str(r.get("status", ""))),
            verdict,
            _cell(r.get("length"), ".2f"),
            _cell(r.get("cusps"), "d"),
            _cell(r.get("duration"), ".1f"),
        )
        lines.append(f"<tr>{''.join(f'<td>{v}</td>' for v in values)}</tr>")
    style = asset("page.css").split("table.stats", 1)[0]  # the fonts, without the viewer's grid
    return (
        f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><link rel="icon" href="data:,">'
        f"<title>{html.escape(title)}</title><style>{style}"
        " body { display: block; height: auto; padding: 12px; }"
        " table { border-collapse: collapse; } th, td { border-bottom: 1px solid #ddd; padding: 3px 10px; "
        "text-align: right; } th:first-child, td:first-child, th:nth-child(2), td:nth-child(2) "
        "{ text-align: left; }</style>"
        f"</head><body><h1>{html.escape(title)}</h1><p>One plan per scenario and method (the bench's first "
        "seed): click a scenario to watch it.</p><table>" + "".join(lines) + "</table></body></html>\n"
    )


def write_viewers(
    out: str | FilePath,
    scenarios: Mapping[str, Scenario],
    methods: Sequence[str],
    s: BenchSettings,
    cells: Sequence[dict],
    progress: Callable[[str], None] | None = None,
) -> FilePath:
    """Write the viewers and ``index.html`` into ``out``; returns the index's path."""
    out = FilePath(out)
    folder = out / "viewers"
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for label, scenario in scenarios.items():
        for method in methods:
            rows.append(view_one(label, scenario, method, s, folder))
            if progress is not None:
                progress(f"{label} {method}")
    by_cell = {(c["scenario"], c["method"]): c for c in cells}
    index = out / "index.html"
    index.write_text(index_html(rows, by_cell, "parkplan bench: plans to watch"), encoding="utf-8")
    return index
