"""Determinism (issue 23): the same inputs and seed give byte-identical plan files across processes.

Plan files hold wall-clock figures (every ``stats.*_time_s``), which differ between any two runs;
``parkplan plan --no-timing`` leaves them out, and then two processes write the same bytes. With
the figures in, the files differ in those fields only.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from parkplan.world.generate import lots
from parkplan.world.planfile import TIMING_SUFFIX


def _plan_file(tmp_path, scenario_file, name: str, *extra: str) -> bytes:
    out = tmp_path / name
    cmd = [sys.executable, "-m", "parkplan.cli", "plan", str(scenario_file), "--seed", "5", "--out", str(out),
           *extra]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=300)
    assert run.returncode in (0, 1), run.stderr
    return out.read_bytes()


@pytest.fixture(scope="module")
def lot_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("det") / "lot.json"
    lots("parallel", 2, seed=11)[1].save(path)
    return path


def test_no_timing_plan_files_are_byte_identical_across_processes(tmp_path, lot_file) -> None:
    a = _plan_file(tmp_path, lot_file, "a.json", "--no-timing")
    b = _plan_file(tmp_path, lot_file, "b.json", "--no-timing")
    assert a == b
    stats = json.loads(a)["stats"]
    assert not [k for k in stats if k.endswith(TIMING_SUFFIX)]
    assert "rrt_steps" in stats and json.loads(a)["poses"]


def test_with_timing_plan_files_differ_only_in_the_timings(tmp_path, lot_file) -> None:
    a = json.loads(_plan_file(tmp_path, lot_file, "a.json"))
    b = json.loads(_plan_file(tmp_path, lot_file, "b.json"))
    assert [k for k in a["stats"] if k.endswith(TIMING_SUFFIX)]
    for doc in (a, b):
        doc["stats"] = {k: v for k, v in doc["stats"].items() if not k.endswith(TIMING_SUFFIX)}
    assert a == b
