"""``parkplan serve`` over real HTTP: plans, clear errors with their status codes, body limits, and
planner processes that do not outlive the server."""

from __future__ import annotations

import json
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.web.conftest import request, start_server


def test_page_and_lots(server):
    import urllib.request

    with urllib.request.urlopen(server, timeout=30) as reply:
        page = reply.read().decode()
    assert reply.status == 200 and "parkplan planner" in page and 'id="scenario-data"' in page
    status, lots = request(server + "lots")
    assert status == 200 and lots["lots"] == ["perpendicular", "parallel", "echelon"]
    status, lot = request(server + "lots/parallel")
    assert status == 200 and lot["slot"] == "parallel"
    status, err = request(server + "lots/garage")
    assert status == 404 and err["error"].startswith("lot: no built-in lot 'garage'")


def test_plan_over_http(server):
    _, lot = request(server + "lots/echelon")
    status, doc = request(server + "plan", json.dumps({"scenario": lot, "stop": "early"}).encode())
    assert status == 200 and doc["status"] == "success" and doc["stats"]["verified"] is True


def test_errors_are_json_with_a_field(server):
    status, err = request(server + "plan", b'{"scenario": {}, "sed": 1}')
    assert status == 400 and err == {
        "error": "sed: unknown field (fields: scenario, method, stop, seed, time_limit_s, trees)"
    }
    status, err = _declared_too_long(server)
    assert status == 413 and err["error"].startswith("body: larger than 2000000 bytes")
    status, err = request(server + "nowhere")
    assert status == 404 and "no such page" in err["error"]
    status, err = request(server + "plan", method="GET")
    assert status == 405 and "not allowed" in err["error"]


def _declared_too_long(server: str) -> tuple[int, dict]:
    """A request that says its body is 3 MB: refused from its headers, before the body is read."""
    import http.client
    from urllib.parse import urlsplit

    u = urlsplit(server)
    conn = http.client.HTTPConnection(u.hostname, u.port, timeout=30)
    conn.putrequest("POST", "/plan")
    conn.putheader("content-type", "application/json")
    conn.putheader("content-length", "3000000")
    conn.endheaders()
    conn.send(b"{" + b" " * 999)
    reply = conn.getresponse()
    out = reply.status, json.loads(reply.read())
    conn.close()
    return out


def test_chunked_body_is_limited_as_it_arrives(server):
    import http.client
    from urllib.parse import urlsplit

    u = urlsplit(server)
    conn = http.client.HTTPConnection(u.hostname, u.port, timeout=30)
    conn.request(
        "POST",
        "/plan",
        body=iter([b"[" + b" " * 500_000] * 5),
        encode_chunked=True,
        headers={"content-type": "application/json", "transfer-encoding": "chunked"},
    )
    try:
        reply = conn.getresponse()
        assert reply.status == 413 and "larger than" in json.loads(reply.read())["error"]
    finally:
        conn.close()


def test_concurrent_requests_all_answered(server):
    _, lot = request(server + "lots/perpendicular")
    bodies = [
        json.dumps({"scenario": lot, "stop": "early", "seed": k, "trees": False}).encode() for k in range(12)
    ]
    bodies[5] = b'{"scenario": 1}'
    with ThreadPoolExecutor(12) as ex:
        answers = list(ex.map(lambda b: request(server + "plan", b), bodies))
    assert [s for s, _ in answers].count(200) == 11 and answers[5][0] == 400
    assert all(doc["stats"]["verified"] for s, doc in answers if s == 200)


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from Linux's /proc")
@pytest.mark.parametrize("stop", ["terminate", "kill"])
def test_planner_processes_leave_with_the_server(stop):
    proc, _ = start_server(1)
    workers = _children(proc.pid)
    assert workers, "the server has no planner process"
    getattr(proc, stop)()
    proc.wait(10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.1)
    left = [w for w in workers if Path(f"/proc/{w}/stat").exists() and "Z" not in _state(w)]
    assert not left, f"planner processes {left} outlived the server ({stop})"


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from Linux's /proc")
def test_a_planner_process_told_to_stop_stops():
    import os
    import signal

    proc, _ = start_server(1)
    try:
        (worker,) = _children(proc.pid)
        os.kill(worker, signal.SIGTERM)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and _state(worker) not in ("gone", "Z"):
            time.sleep(0.1)
        assert _state(worker) in ("gone", "Z"), "a planner process ignored SIGTERM"
    finally:
        proc.kill()
