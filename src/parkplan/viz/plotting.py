"""Figures: scenarios, target trees, RRT trees and paths (matplotlib, no display needed).

Forward motion is drawn blue, reverse orange; the car's outline is drawn every ``outline_every``
metres along the path; the goal footprint is dashed green.
"""

from __future__ import annotations

from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from parkplan.world.result import SOURCE_TREE, Path, PlanResult, SearchTree  # noqa: E402
from parkplan.world.scenario import Scenario  # noqa: E402

FORWARD = "tab:blue"
REVERSE = "tab:orange"


def draw_scenario(ax, scenario: Scenario) -> None:
    """Obstacles, bounds, slot, start and goal footprints."""
    for poly in scenario.obstacles:
        ax.add_patch(PolygonPatch(poly, closed=True, facecolor="0.55", edgecolor="0.25", lw=0.8))
    if scenario.bounds is not None:
        x0, x1, y0, y1 = scenario.bounds
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.3", lw=0.8, ls=":", label="bounds")
    slot = scenario.meta.get("slot_polygon")
    if slot:
        ax.add_patch(
            PolygonPatch(
                np.asarray(slot), closed=True, facecolor="#e8f5e9", edgecolor="green", lw=0.8, zorder=0
            )
        )
    v = scenario.vehicle
    ax.add_patch(
        PolygonPatch(
            v.footprint(scenario.start), closed=True, fill=False, edgecolor="black", lw=1.2, label="start"
        )
    )
    ax.add_patch(
        PolygonPatch(
            v.footprint(scenario.goal),
            closed=True,
            fill=False,
            edgecolor="green",
            lw=1.2,
            ls="--",
            label="goal",
        )
    )


def draw_target_tree(ax, tree, color: str = "tab:green", nodes: bool = True) -> None:
    """Lines of a target tree, with their nodes."""
    for line in tree.lines:
        ax.plot(line.poses[:, 0], line.poses[:, 1], color=color, lw=0.6, alpha=0.7)
    if nodes and tree.lines:
        pts = tree.nodes()
        ax.plot(pts[:, 0], pts[:, 1], ".", color=color, ms=2.5, label=f"target tree ({tree.n_nodes} nodes)")


def draw_search_tree(ax, search: SearchTree, color: str = "0.6") -> None:
    """Edges of the RRT tree."""
    if search is None or len(search.nodes) < 2:
        return
    child = np.arange(1, len(search.nodes))
    segs = np.stack((search.nodes[search.parents[child], :2], search.nodes[child, :2]), axis=1)
    ax.add_collection(
        LineCollection(segs, colors=color, lw=0.4, alpha=0.8, label=f"RRT tree ({len(search.nodes)})")
    )


def draw_path(
    ax, path: Path, scenario: Scenario, outline_every: float = 1.5, lw: float = 1.8, outlines: bool = True,
    junction: bool = True,
) -> None:
    """The path coloured by direction, its direction changes marked, with the car's outline at
    intervals (and the RRT / target tree junction, for the model-based planner's paths)."""
    segs = np.stack((path.poses[:-1, :2], path.poses[1:, :2]), axis=1)
    colors = [FORWARD if d > 0 else REVERSE for d in path.directions]
    ax.add_collection(LineCollection(segs, colors=colors, lw=lw, zorder=5))
    ax.plot([], [], color=FORWARD, lw=lw, label="forward")
    ax.plot([], [], color=REVERSE, lw=lw, label="reverse")
    cusps = np.flatnonzero(np.diff(path.directions)) + 1  # poses where the gear changes
    if len(cusps):  # marked, since back-and-forth of 0.1 m motions is invisible in the line
        ax.plot(*path.poses[cusps, :2].T, "x", color="k", ms=5, mew=1.2, zorder=7,
                label="direction change")  # fmt: skip
    if not outlines:
        return
    v = scenario.vehicle
    every = max(1, int(round(outline_every / v.step)))
    for i in [*range(0, len(path.poses) - every // 2, every), len(path.poses) - 1]:
        forward = path.n_steps == 0 or path.directions[min(i, path.n_steps - 1)] > 0  # none: parked already
        color = FORWARD if forward else REVERSE
        ax.add_patch(
            PolygonPatch(
                v.footprint(path.poses[i]),
                closed=True,
                fill=False,
                edgecolor=color,
                lw=0.5,
                alpha=0.6,
                zorder=4,
            )
        )
    if junction:
        at = path.n_steps - int(np.count_nonzero(np.cumprod((path.source == SOURCE_TREE)[::-1])))
        ax.plot(*path.poses[at, :2], "o", color="purple", ms=5, zorder=6, label="target tree from here")


def finish(ax, title: str, scenario: Scenario | None = None) -> None:
    """Equal aspect, metres, title, legend."""
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    if scenario is not None and scenario.bounds is not None:
        x0, x1, y0, y1 = scenario.bounds
        ax.set_xlim(x0 - 0.5, x1 + 0.5)
        ax.set_ylim(y0 - 0.8, y1 + 0.8)
    else:
        ax.autoscale_view()
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)


def plot_plan(
    scenario: Scenario, result: PlanResult, out: str | FilePath | None = None, title: str | None = None
):
    """The standard picture of one plan: scenario, target tree, RRT tree, path; with the plan's
    trajectory, its speed, steering and steering rate against time on the right
    (:func:`~parkplan.viz.profile.draw_profile`)."""
    if result.trajectory is None:
        fig, ax = plt.subplots(figsize=(11, 6.5), dpi=120)
    else:
        from parkplan.viz.profile import draw_profile

        fig = plt.figure(figsize=(16, 6.5), dpi=120)
        grid = fig.add_gridspec(3, 2, width_ratios=(1.6, 1.0))
        ax = fig.add_subplot(grid[:, 0])
        first = fig.add_subplot(grid[0, 1])
        timed = [first] + [fig.add_subplot(grid[k, 1], sharex=first) for k in (1, 2)]
        draw_profile(timed, result.trajectory, "trajectory")
    draw_scenario(ax, scenario)
    if result.search_tree is not None:
        draw_search_tree(ax, result.search_tree)
    if result.target_tree is not None and result.target_tree.kind != "point":
        draw_target_tree(ax, result.target_tree)
    if result.path is not None:
        draw_path(ax, result.path, scenario)
    if result.trajectory is not None:  # the geometry the trajectory drives, after the steering pass
        ax.plot(result.trajectory.x, result.trajectory.y, color="k", lw=0.9, ls=":", zorder=6,
                label="trajectory driven")  # fmt: skip
    st = result.stats
    label = title or f"{scenario.name}: {st.method} planner, {result.status.value}"
    if result.path is not None:
        label += (
            f" — {result.path.length:.1f} m, {result.path.cusps_text}, {st.rrt_steps or 0} steps, "
            f"{1e3 * st.total_time_s:.0f} ms"
        )
    finish(ax, label, scenario)
    return laid_out(fig, out)


def laid_out(fig, out: str | FilePath | None):
    """``fig`` laid out tightly; saved to ``out`` and closed when ``out`` is given."""
    fig.tight_layout()
    if out is not None:
        fig.savefig(out)
        plt.close(fig)
    return fig


def draw_connection_zone(ax, pose: np.ndarray, radius: float = 1.5, label: str = "connection zone") -> None:
    """A shaded circle around the junction of the RRT part and the target-tree part, labelled."""
    from matplotlib.patches import Circle

    ax.add_patch(Circle((pose[0], pose[1]), radius, facecolor="purple", alpha=0.15, edgecolor="purple",
                        lw=0.8, zorder=2, label=label))  # fmt: skip
    ax.annotate(label, (pose[0], pose[1] + radius), xytext=(0, 4), textcoords="offset points", ha="center",
                va="bottom", fontsize=8, color="purple")  # fmt: skip


def draw_footprints(
    ax, vehicle, poses: np.ndarray, directions: np.ndarray | None = None, every: int = 1,
    color: str | None = None, label: str | None = None, lw: float = 0.7,
) -> None:
    """Car outlines at every ``every``-th pose (and the last), by direction unless ``color`` is given."""
    poses = np.asarray(poses)
    if len(poses) == 0:
        return
    picks = sorted({*range(0, len(poses), max(1, every)), len(poses) - 1})
    for n, i in enumerate(picks):
        c = color
        if c is None:
            d = directions[min(i, len(directions) - 1)] if directions is not None and len(directions) else 1
            c = FORWARD if d > 0 else REVERSE
        ax.add_patch(PolygonPatch(vehicle.footprint(poses[i]), closed=True, fill=False, edgecolor=c, lw=lw,
                                  alpha=0.75, zorder=4, label=label if n == 0 else None))  # fmt: skip
