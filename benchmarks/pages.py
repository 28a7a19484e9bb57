"""The pages and the server, measured: animation time, viewer size and opening time, the planner
page's latency from the end of a drag to the new plan drawn, and 200 concurrent requests.

Sections (all by default; ``--only NAME,...`` picks some):

* ``animate``: seconds for ``parkplan animate``'s work (read the plan file, render, write the GIF)
  of each built-in lot's plan (paper stop, seed 0), real time at 10 frames per second.
* ``viewer``: each TPCAP case (``../shared/benchmarks/tpcap``, when beside the checkout) and the
  built-in lots planned (paper stop, seed 0), the viewer page written with both trees, its size and
  the time headless Chromium takes from navigation to the page's first drawn frame (median of 3).
* ``latency``: a ``parkplan serve`` on a free port and headless Chromium on its page; for every lot
  (built-in lots, then the TPCAP cases loaded into the page), ``--drags`` drags of the start car by
  0.3-1.0 m, each timed by the page from the pointer's release to the new plan on screen
  (``state.lastLatencyMs``); the median and 95th percentile per lot and over each group.
* ``load``: 200 ``POST /plan`` requests at once from 200 threads (built-in lots, early and paper
  stop, seeds 0-199, a few malformed), every answer counted by status; the server's resident memory
  (its process and its planner processes, from ``/proc``) before, at the peak, and 5 s after.
* ``--screenshots DIR`` writes ``viewer.png`` and ``planner.png`` of the pages (for the README).

Run: ``python benchmarks/pages.py [--only animate,viewer,latency,load] [--drags 10]
[--screenshots docs/img]``.
Needs Chromium (``apt-get install chromium``) and Playwright (the test extra) for all but
``animate``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

import parkplan
from parkplan.viz.animation import AnimationSettings, animate_plan
from parkplan.viz.pages import write_viewer
from parkplan.world.planfile import plan_document, read_plan, write_plan

TPCAP_DIR = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "tpcap"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def lots(tpcap: bool) -> dict[str, parkplan.Scenario]:
    out = {name: parkplan.builtin_scenario(name) for name in parkplan.BUILTIN_LOTS}
    if tpcap and TPCAP_DIR.is_dir():
        for k in range(1, 21):
            out[f"Case{k}"] = parkplan.tpcap_scenario(TPCAP_DIR / f"Case{k}.csv")
    return out


def document(sc: parkplan.Scenario) -> dict:
    result = parkplan.plan(sc, parkplan.PlannerSettings(), seed=0)
    verdict = {}
    if result.path is not None:
        check = parkplan.verify_result(sc, result)
        verdict = {"verified": check.ok, "min_clearance_m": check.min_clearance}
    if result.trajectory is not None:
        verdict["trajectory_verified"] = parkplan.verify_trajectory(sc, result.trajectory).ok
    return plan_document(sc, result, verdict)


def section_animate(tmp: Path) -> None:
    print(
        "## Animation (GIF, real time, 10 frames/s)\n\n"
        "| lot | plan duration [s] | frames | seconds |\n|---|---:|---:|---:|"
    )
    for name, sc in lots(False).items():
        src = tmp / f"{name}.json"
        write_plan(src, document(sc))
        t0 = time.perf_counter()
        n = animate_plan(read_plan(src), tmp / f"{name}.gif", AnimationSettings())
        dt = time.perf_counter() - t0
        print(f"| {name} | {read_plan(src).trajectory.duration:.1f} | {n} | {dt:.2f} |")
    print()


def _browser(p):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        sys.exit("no Chromium here: apt-get install chromium")
    return p.chromium.launch(executable_path=exe, args=ARGS)


def section_viewer(tmp: Path, p, shots: Path | None) -> None:
    print(
        "## Viewer pages (both trees inlined)\n\n"
        "| lot | status | page [kB] | open [ms], median of 3 |\n|---|---|---:|---:|"
    )
    browser = _browser(p)
    sizes, opens = [], []
    for name, sc in lots(True).items():
        doc = document(sc)
        out = tmp / f"{name}.html"
        size = write_viewer(out, doc)
        times = []
        for _ in range(3):
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            t0 = time.perf_counter()
            page.goto(out.as_uri())
            page.wait_for_function("window.parkplan && window.parkplan.state.frames > 0")
            times.append(1e3 * (time.perf_counter() - t0))
            if shots is not None and name == "parallel" and len(times) == 1:
                page.evaluate("window.parkplan.seek(window.parkplan.state.duration * 0.55)")
                page.check("#show-target")
                page.screenshot(path=str(shots / "viewer.png"))
            page.close()
        sizes.append(size)
        opens.append(statistics.median(times))
        print(f"| {name} | {doc['status']} | {size / 1e3:.0f} | {opens[-1]:.0f} |")
    print(f"\nlargest page {max(sizes) / 1e6:.2f} MB, slowest open {max(opens):.0f} ms\n")
    browser.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``parkplan serve`` in a child process."""

    def __init__(self) -> None:
        self.port = _free_port()
        exe = Path(sys.executable).with_name("parkplan")
        self.proc = subprocess.Popen([str(exe), "serve", "--port", str(self.port)], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)  # fmt: skip
        self.url = f"http://127.0.0.1:{self.port}/"
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(self.url + "health", timeout=5):
                    return
            except (urllib.error.URLError, ConnectionError):
                time.sleep(0.3)
        sys.exit("parkplan serve did not start")

    def rss_mb(self) -> float:
        """Resident memory of the server and its planner processes [MB]."""
        pids, total = [self.proc.pid], 0
        for pid in os.listdir("/proc"):
            if pid.isdigit():
                try:
                    if int(Path(f"/proc/{pid}/stat").read_text().split()[3]) == self.proc.pid:
                        pids.append(int(pid))
                except (OSError, IndexError, ValueError):
                    continue
        for pid in pids:
            try:
                for line in Path(f"/proc/{pid}/status").read_text().splitlines():
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
            except OSError:
                continue
        return total / 1024

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(10)


def _drag_start(page, dx: float, dy: float) -> None:
    box = page.locator("#world").bounding_box()
    sc = page.evaluate("window.parkplan.scenario()")
    v, st = sc["vehicle"], sc["start"]
    mid = v["length"] / 2 - v["rear_overhang"]
    cx, cy = st["x"] + mid * math.cos(st["yaw"]), st["y"] + mid * math.sin(st["yaw"])
    a = page.evaluate("([x, y]) => window.parkplan.toScreen(x, y)", [cx, cy])
    b = page.evaluate("([x, y]) => window.parkplan.toScreen(x, y)", [cx + dx, cy + dy])
    n = page.evaluate("window.parkplan.state.plans + window.parkplan.state.errors")
    page.mouse.move(box["x"] + a[0], box["y"] + a[1])
    page.mouse.down()
    page.mouse.move(box["x"] + b[0], box["y"] + b[1], steps=4)
    page.mouse.up()
    page.wait_for_function(f"window.parkplan.state.plans + window.parkplan.state.errors > {n} "
                           "&& !window.parkplan.state.pending", timeout=60_000)  # fmt: skip


def section_latency(p, drags: int, shots: Path | None) -> None:
    server = Server()
    browser = _browser(p)
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(server.url)
    page.wait_for_function(
        "window.parkplan && window.parkplan.state.plans >= 1 && !window.parkplan.state.pending"
    )
    rng = np.random.default_rng(0)
    print("## From the end of a drag to the new plan drawn (parkplan serve, headless Chromium)\n")
    print(
        "| lot | drags | verified plans | median [ms] | p95 [ms] | other answers |\n"
        "|---|---:|---:|---:|---:|---|"
    )
    groups: dict[str, list[float]] = {"built-in": [], "TPCAP": []}
    for name, sc in lots(True).items():
        page.evaluate("(s) => window.parkplan.load(s)", json.loads(json.dumps(sc.to_dict())))
        page.wait_for_function("!window.parkplan.state.pending", timeout=60_000)
        got, other = [], {}
        for k in range(drags):
            r = rng.uniform(0.3, 1.0)
            angle = rng.uniform(0, 2 * math.pi)
            sign = 1 if k % 2 == 0 else -1  # back and forth, so the start stays near where the lot has it
            _drag_start(page, sign * r * math.cos(angle), sign * r * math.sin(angle))
            state = page.evaluate("window.parkplan.state")
            plan = state["plan"]
            if plan and plan["status"] == "success" and plan["stats"].get("verified"):
                got.append(state["lastLatencyMs"])
            else:  # a start dragged into a car, a plan out of budget: not counted in the times
                why = plan["status"] if plan else state["message"].split(":")[0]
                other[why] = other.get(why, 0) + 1
        groups["TPCAP" if name.startswith("Case") else "built-in"] += got
        times = f"{statistics.median(got):.0f} | {np.percentile(got, 95):.0f}" if got else "- | -"
        print(
            f"| {name} | {drags} | {len(got)} | {times} | {', '.join(f'{k} {v}' for k, v in other.items())} |"
        )
        if shots is not None and name == "perpendicular":
            page.screenshot(path=str(shots / "planner.png"))
    for g, values in groups.items():
        if values:
            print(
                f"\n{g}: median {statistics.median(values):.0f} ms, p95 {np.percentile(values, 95):.0f} ms "
                f"over {len(values)} drags that gave a verified plan"
            )
    print()
    browser.close()
    server.stop()


def _load_bodies(n: int) -> list[bytes]:
    names = list(parkplan.BUILTIN_LOTS)
    bodies = []
    for k in range(n):
        if k % 25 == 7:
            bodies.append(b'{"scenario": {"start": 1}}')
            continue
        sc = parkplan.builtin_scenario(names[k % 3]).to_dict()
        bodies.append(
            json.dumps(
                {"scenario": sc, "stop": ("early", "paper")[k % 2], "seed": k, "trees": False}
            ).encode()
        )
    return bodies


def _post(url: str, body: bytes) -> int:
    req = urllib.request.Request(url + "plan", data=body, headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=300) as reply:
            json.loads(reply.read())
            return reply.status
    except urllib.error.HTTPError as err:
        json.loads(err.read())  # every error is JSON
        return err.code
    except Exception:
        return -1


def _burst(server: Server, bodies: list[bytes]) -> tuple[dict, float, list[float], float]:
    """All ``bodies`` at once, one thread each: answers by status, wall time, waits, peak memory."""
    n = len(bodies)
    answers: list[tuple[int, float]] = [(0, 0.0)] * n
    peak = [server.rss_mb()]
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], server.rss_mb())
            time.sleep(0.05)

    def one(k: int) -> None:
        t0 = time.perf_counter()
        answers[k] = (_post(server.url, bodies[k]), time.perf_counter() - t0)

    watcher = threading.Thread(target=watch)
    watcher.start()
    threads = [threading.Thread(target=one, args=(k,)) for k in range(n)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    done.set()
    watcher.join()
    codes: dict[int, int] = {}
    for code, _ in answers:
        codes[code] = codes.get(code, 0) + 1
    return dict(sorted(codes.items())), wall, sorted(w for _, w in answers), peak[0]


def section_load(n: int = 200, rounds: int = 3) -> None:
    server = Server()
    bodies = _load_bodies(n)
    print(f"## {n} concurrent POST /plan, {rounds} rounds on one server\n")
    print(
        "| round | answers by status (-1: none) | wall [s] | wait median / max [s] | memory before / peak / "
        "5 s after [MB] |\n|---:|---|---:|---:|---:|"
    )
    for r in range(1, rounds + 1):
        before = server.rss_mb()
        codes, wall, waits, peak = _burst(server, bodies)
        time.sleep(5)
        after = server.rss_mb()
        print(
            f"| {r} | {codes} | {wall:.1f} | {statistics.median(waits):.2f} / {waits[-1]:.2f} | "
            f"{before:.0f} / {peak:.0f} / {after:.0f} |"
        )
    print("\nmemory: the server and its planner processes, resident, from /proc\n")
    server.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="animate,viewer,latency,load")
    ap.add_argument("--drags", type=int, default=10)
    ap.add_argument("--screenshots", type=Path, default=None)
    a = ap.parse_args()
    only = set(a.only.split(","))
    print(f"# parkplan pages, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores\n")
    parkplan.warm_up()
    if a.screenshots is not None:
        a.screenshots.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if "animate" in only:
            section_animate(tmp)
        if only & {"viewer", "latency"}:
            from playwright.sync_api import sync_playwright

            with sync_playwright() as p:
                if "viewer" in only:
                    section_viewer(tmp, p, a.screenshots)
                if "latency" in only:
                    section_latency(p, a.drags, a.screenshots)
        if "load" in only:
            section_load()


if __name__ == "__main__":
    main()
