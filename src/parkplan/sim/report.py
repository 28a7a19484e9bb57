"""A closed-loop run for people: the summary lines, the run file, and what the animation plays."""

from __future__ import annotations

import math

import numpy as np

from parkplan.sim.run import Mover, SimRun
from parkplan.viz.timeline import Timeline
from parkplan.world.planfile import PlanFile
from parkplan.world.scenario import Scenario


def summary_lines(run: SimRun) -> list[str]:
    """What ``parkplan simulate`` prints."""
    when = (
        f" after {run.time_to_park_s:.1f} s" if run.time_to_park_s is not None else f" at {run.t[-1]:.1f} s"
    )
    lines = [f"outcome    {run.outcome} ({run.reason}){when}"]
    if run.replans:
        first = run.replans[0]
        lines.append(f"plan       {first.status} in {1e3 * first.time_s:.1f} ms at {first.t:.1f} s "
                     f"({first.reason}: {first.stop_reason})")
    again = run.replans[1:]
    times = ", ".join(f"{r.reason} at {r.t:.1f} s ({1e3 * r.time_s:.1f} ms, {r.status})" for r in again[:4])
    more = f", and {len(again) - 4} more" if len(again) > 4 else ""
    lines.append(f"replans    {len(again)}" + (f": {times}{more}" if again else ""))
    lines.append(
        f"final      {run.final_error_xy:.3f} m / {math.degrees(run.final_error_yaw):.2f} deg from the goal"
    )
    verdict = "passed" if run.verified else "FAILED: " + "; ".join(run.violations[:3])
    lines.append(
        f"executed   min clearance {run.min_clearance:.3f} m; verifier {verdict} (swept footprint of the "
        f"executed states)"
    )
    slot = run.extra.get("slot")
    if "scans" in run.extra:
        chosen = "none" if slot is None else f"stall {slot['index']} of row {slot['row']} ({slot['kind']})"
        dropped = run.extra.get("dropped") or []
        lines.append(f"explored   {run.extra['scans']} scans; slot {chosen}"
                     + (f"; {len(dropped)} given up on the way" if dropped else ""))
    if run.waits_s > 0:
        lines.append(f"waited     {run.waits_s:.1f} s for moving obstacles")
    return lines


def run_document(scenario: Scenario, run: SimRun, noise: float, seed: int) -> dict:
    """The run file (``--out``): the outcome, states, commands, replans, and the scenario."""
    out = run.to_dict()
    out.update(noise=noise, seed=seed, scenario=scenario.to_dict())
    return out


def run_timeline(run: SimRun) -> Timeline:
    """The executed states as a timeline the animation plays."""
    st = run.states
    return Timeline(run.t - run.t[0], st[:, :3].copy(), st[:, 3].copy(), st[:, 4].copy(), True)


def run_view(scenario: Scenario, run: SimRun) -> PlanFile:
    """The lot and the first plan's path, for the animation's background."""
    first = next((p for p in run.plans if p.path is not None), None)
    return PlanFile(scenario, run.outcome, None if first is None else first.path, None, {})


def crossing_walker(scenario: Scenario, speed: float, seed: int) -> Mover:
    """A pedestrian (0.5 m square) crossing the straight line from start to goal a third of the way
    along, from 4 m to one side, at ``speed``, starting 1 s in (``parkplan simulate --crossing``)."""
    a, b = scenario.start[:2], scenario.goal[:2]
    at = a + (b - a) / 3.0
    along = (b - a) / max(float(np.hypot(*(b - a))), 1e-9)
    side = np.array([-along[1], along[0]]) * (1 if seed % 2 == 0 else -1)
    centre = at + 4.0 * side
    square = centre + 0.25 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    return Mover(square, tuple(-side * speed), 1.0, 8.0 / speed)
