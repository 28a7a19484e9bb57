"""``parkplan animate``, ``view``, ``plan --animate`` and ``serve``'s checks, as a user runs them."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from click.testing import CliRunner
from PIL import Image

from parkplan.cli import main


def _run(*args: str):
    return CliRunner().invoke(main, list(args))


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    result = _run("plan", "echelon", "--stop", "early", "--out", str(out))
    assert result.exit_code == 0, result.output
    return out


def test_plan_file_holds_the_scenario_and_trees(plan_file):
    doc = json.loads(plan_file.read_text())
    assert doc["scenario"]["slot"] == "echelon" and doc["stats"]["verified"] is True
    assert doc["trees"]["target"] and doc["trees"]["search"]["nodes"]


def test_animate_writes_a_gif(plan_file, tmp_path):
    out = tmp_path / "plan.gif"
    result = _run("animate", str(plan_file), "--out", str(out), "--speedup", "4", "--dpi", "50")
    assert result.exit_code == 0, result.output
    assert f"animation written to {out}" in result.output
    assert Image.open(out).n_frames > 5


def test_plan_animate_in_one_command(tmp_path):
    out = tmp_path / "p.gif"
    result = _run("plan", "echelon", "--stop", "early", "--animate", str(out))
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 10_000


def test_view_writes_one_page(plan_file, tmp_path):
    out = tmp_path / "plan.html"
    result = _run("view", str(plan_file), "--out", str(out))
    assert result.exit_code == 0, result.output
    page = out.read_text()
    assert page.startswith("<!DOCTYPE html>") and 'id="plan-data"' in page


@pytest.mark.parametrize(("args", "message"), [
    (["animate", "missing.json", "--out", "x.gif"], "error: missing.json: no such plan file"),
    (["animate", "{plan}", "--out", "x.avi"], "error: --out: x.avi: the animation file must end in .gif"),
    (["animate", "{plan}", "--out", "x.gif", "--fps", "0"], "error: --fps: must be an integer from 1 to 60"),
    (["animate", "{plan}", "--out", "x.gif", "--speedup", "-2"], "error: --speedup: must be positive"),
    (["animate", "{plan}", "--out", "/no/such/d/x.gif"], "error: --out: folder /no/such/d does not exist"),
    (["view", "{plan}", "--out", "x.png"], "error: --out: x.png: the page must end in .html"),
    (["view", "{old}", "--out", "x.html"], "error: scenario: missing"),
    (["plan", "echelon", "--animate", "x.txt"], "error: --animate: x.txt: the animation file must end in"),
])
def test_bad_input_is_one_line(plan_file, tmp_path, args, message):
    old = tmp_path / "old.json"
    old.write_text('{"status": "success", "poses": []}')
    args = [a.format(plan=plan_file, old=old) for a in args]
    result = _run(*args)
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines()[-1].startswith(message), result.output


def test_serve_refuses_a_port_in_use():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        result = _run("serve", "--port", str(port))
    assert result.exit_code == 2
    assert f"error: --port: cannot listen on 127.0.0.1:{port}" in result.output


def test_serve_checks_its_lot_first():
    result = _run("serve", "nowhere.json")
    assert result.exit_code == 2 and "nowhere.json" in result.output
