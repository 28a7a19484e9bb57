"""The paper's figures 3 to 9, drawn from seeded runs of our planners (PNG, and SVG on request).

Each ``fig*`` function takes the scenarios and runs it needs and returns the paths it wrote;
:func:`make_figures` makes the runs (every random choice comes from ``seed``) and calls them all:

* fig3: the three target trees (complete lines solid, incomplete lines dashed);
* fig4: a model-based path per scenario, the connection zone (junction of the RRT part and the
  target-tree part) shaded;
* fig5: the searched space (RRT tree) of basic RRT beside the model-based planner's;
* fig6: the last few metres of both planners' paths, zoomed on the slot;
* fig7: a conventional smoother (a cubic B-spline through the raw path) that cuts into an
  obstacle, beside the kinematic smoother (Algorithm 4);
* fig8: front-wheel angle and heading along the path, before and after smoothing;
* fig9: very narrow slots.

Where a run may fail (basic RRT within its budget, narrow slots) or must show something (a spline
that cuts into an obstacle, a smoothing that changes the path), seeds are tried from ``seed``
upward and the seed used is stated in the title, as is a failure when no seed succeeds.

The conventional smoother of fig7 cuts the raw path at its cusps and replaces each forward or
reverse piece by an approximating uniform cubic B-spline whose control points are the piece's
poses about ``spacing`` metres apart (ends clamped), headings from the tangent. Like
``scipy.interpolate.splprep`` with smoothing, it rounds the path without any notion of steering
limits or obstacles; it is written in NumPy so the package needs no scipy. Splitting at cusps is
the usual practice (a spline across a cusp would only round it into a loop) and keeps the
comparison fair: what collides is the smoothing itself, not a cusp turned into a loop. The
example shown is the first seeded run whose spline reaches at least ``spline_min_depth`` (5 cm)
into an obstacle; the depth is measured with shapely and stated in the title.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import shapely  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from parkplan.checks import instance_of, integer, positive, setting, validate  # noqa: E402
from parkplan.geometry.collision import CollisionChecker  # noqa: E402
from parkplan.geometry.poses import wrap_array  # noqa: E402
from parkplan.planning.planner import PlannerSettings, plan  # noqa: E402
from parkplan.planning.shortcut import ShortcutSettings  # noqa: E402
from parkplan.viz.plotting import (  # noqa: E402
    FORWARD,
    REVERSE,
    draw_connection_zone,
    draw_footprints,
    draw_path,
    draw_scenario,
    draw_search_tree,
    draw_target_tree,
)
from parkplan.world.lots import echelon_lot, parallel_lot, perpendicular_lot  # noqa: E402
from parkplan.world.result import SOURCE_RRT, Path, PlanResult  # noqa: E402
from parkplan.world.scenario import Scenario  # noqa: E402

DPI = 130
ROW_HEIGHT = 4.6  # inches per row of map panels


@dataclass(frozen=True)
class FigureBudget:
    """Planner budgets and seed search limits of :func:`make_figures`.

    Attributes
    ----------
    model, rrt : PlannerSettings
        Settings of the model-based planner and of basic RRT.
    tries : int
        Seeds tried (from ``seed`` upward) for a successful run (fig4-6), or for one whose
        smoothing changed the path (fig8).
    smooth_tries : int
        Seeds tried per scenario for a raw path whose B-spline cuts into an obstacle (fig7).
    narrow_levels : int
        Slot sizes tried for fig9, from the limit downward.
    narrow_tries : int
        Seeds tried per narrow slot size.
    tail_length : float
        Length of the final part of the path shown in fig6 [m].
    spline_spacing : float
        Spacing of the B-spline's control points along the raw path [m].
    spline_min_depth : float
        How deep [m] the B-spline must cut into an obstacle for fig7's example.
    """

    # The paper's figures show the paper's pipeline: without the Reeds-Shepp shortcuts.
    model: PlannerSettings = setting(rule=instance_of(PlannerSettings), factory=lambda: PlannerSettings(
        max_steps=20_000, time_limit_s=30.0, shortcut=ShortcutSettings(enabled=False)))
    rrt: PlannerSettings = setting(
        rule=instance_of(PlannerSettings),
        factory=lambda: PlannerSettings(method="rrt", max_steps=60_000, time_limit_s=60.0),
    )
    tries: int = setting(10, integer(1))
    smooth_tries: int = setting(20, integer(1))
    narrow_levels: int = setting(5, integer(1))
    narrow_tries: int = setting(3, integer(1))
    tail_length: float = setting(6.0, positive)
    spline_spacing: float = setting(1.0, positive)
    spline_min_depth: float = setting(0.05, positive)

    def __post_init__(self) -> None:
        validate(self)

    @classmethod
    def quick(cls) -> FigureBudget:
        """Tiny budgets: every figure is drawn within seconds (for tests), runs may fail."""
        return cls(
            model=PlannerSettings(max_steps=4000, time_limit_s=5.0, shortcut=ShortcutSettings(enabled=False)),
            rrt=PlannerSettings(method="rrt", max_steps=2000, time_limit_s=5.0),
            tries=1,
            smooth_tries=2,
            narrow_levels=1,
            narrow_tries=1,
        )


@dataclass(frozen=True)
class Run:
    """One planner run for a figure: the scenario, its result, the seed used and the seeds tried."""

    scenario: Scenario
    result: PlanResult
    seed: int
    tried: int

    def seed_note(self) -> str:
        """'seed 3' on success, 'failed with seeds 0-9' otherwise."""
        if self.result.success:
            return f"seed {self.seed}"
        first = self.seed - self.tried + 1
        return f"failed with seed {first}" if self.tried == 1 else f"failed with seeds {first}-{self.seed}"


def first_success(scenario: Scenario, settings: PlannerSettings, seed: int, tries: int) -> Run:
    """Plan with seeds ``seed``, ``seed + 1``, ... until one succeeds (at most ``tries``).

    Returns the first successful run, or the last failed one.
    """
    for k in range(tries):
        result = plan(scenario, settings, seed=seed + k)
        if result.success:
            break
    return Run(scenario, result, seed + k, k + 1)


def scenarios_of_paper() -> list[Scenario]:
    """The three built-in lots with default dimensions."""
    return [perpendicular_lot(), parallel_lot(), echelon_lot()]


# ---------------------------------------------------------------------------------------------
# Geometry helpers


def step_lengths(path: Path) -> np.ndarray:
    """Arc length of each step [m] (from chord and turned angle, as ``Path.length``)."""
    d = np.diff(path.poses, axis=0)
    chord = np.hypot(d[:, 0], d[:, 1])
    half = 0.5 * np.abs(wrap_array(d[:, 2]))
    return chord * np.where(half > 1e-9, half / np.sin(np.maximum(half, 1e-12)), 1.0)


def distance_along(path: Path) -> np.ndarray:
    """Distance travelled at each pose (N + 1,) [m], starting at 0."""
    return np.concatenate(([0.0], np.cumsum(step_lengths(path))))


def tail_start(path: Path, length: float) -> int:
    """Index of the first pose of the path's last ``length`` metres."""
    s = distance_along(path)
    return int(np.searchsorted(s, s[-1] - length, side="right") - 1) if s[-1] > length else 0


def _cubic_bspline(points: np.ndarray, per_span: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples and tangents of the clamped uniform cubic B-spline with control points ``points``."""
    ctrl = np.vstack((points[:1], points[:1], points, points[-1:], points[-1:]))  # triple ends: clamped
    t = np.linspace(0.0, 1.0, per_span, endpoint=False)
    basis = np.stack(((1 - t) ** 3, 3 * t**3 - 6 * t**2 + 4, -3 * t**3 + 3 * t**2 + 3 * t + 1, t**3)) / 6
    dbasis = np.stack((-((1 - t) ** 2), 3 * t**2 - 4 * t, -3 * t**2 + 2 * t + 1, t**2)) / 2
    spans = [ctrl[k : k + 4] for k in range(len(ctrl) - 3)]
    xy = np.vstack([basis.T @ q for q in spans] + [points[-1:]])
    tangent = np.vstack([dbasis.T @ q for q in spans] + [points[-1:] - points[-2:-1]])
    return xy, tangent


def bspline_poses(
    poses: np.ndarray, directions: np.ndarray, spacing: float = 1.0, per_span: int = 10
) -> np.ndarray:
    """A conventional smoother: cubic B-splines through a path's poses, one per direction segment.

    The path is cut at its cusps (a spline across a cusp would only round it off into a loop) and
    each forward or reverse segment is replaced by a clamped uniform cubic B-spline whose control
    points are the segment's poses about ``spacing`` metres apart, so every cusp pose is kept.
    Headings follow the tangent (turned by pi on reverse segments), as a spline smoother gives.

    Parameters
    ----------
    poses : (N + 1, 3) array
        The raw path.
    directions : (N,) array
        +1 / -1 per step.
    spacing : float
        Distance between control points along the path [m] (larger: smoother, cuts more).
    per_span : int
        Samples per spline span.

    Returns
    -------
    (M, 3) array
        Spline poses, start first, ending at the raw path's end.
    """
    poses = np.asarray(poses, dtype=float)
    directions = np.asarray(directions)
    cuts = np.concatenate(([0], np.flatnonzero(np.diff(directions) != 0) + 1, [len(directions)]))
    out = [poses[:1]]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        seg = poses[a : b + 1]
        s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(seg[:, :2], axis=0).T))))
        n_ctrl = max(2, int(round(s[-1] / spacing)) + 1)
        idx = np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], n_ctrl)).clip(0, len(seg) - 1))
        idx = np.unique(np.concatenate(([0], idx, [len(seg) - 1])))
        if len(idx) < 2:
            continue
        xy, tangent = _cubic_bspline(seg[idx, :2], per_span)
        yaw = np.arctan2(tangent[:, 1], tangent[:, 0]) + (math.pi if directions[a] < 0 else 0.0)
        out.append(np.column_stack((xy, wrap_array(yaw)))[1:])
    return np.vstack(out)


def footprint_collisions(scenario: Scenario, poses: np.ndarray, checker: CollisionChecker | None = None):
    """Which poses' footprints collide with an obstacle or leave the bounds (bool array)."""
    checker = checker or CollisionChecker(scenario.obstacles, scenario.vehicle, scenario.bounds)
    return ~np.asarray(checker.pose_free(np.asarray(poses, dtype=float)), dtype=bool)


def spline_cuts_in(
    scenario: Scenario, path: Path, spacing: float = 1.0, checker: CollisionChecker | None = None
) -> bool:
    """Does the B-spline smoother (:func:`bspline_poses`) put the car of ``path`` into collision?"""
    spline = bspline_poses(path.poses, path.directions, spacing)
    return bool(footprint_collisions(scenario, spline, checker).any())


# ---------------------------------------------------------------------------------------------
# Drawing helpers


def _new_figure(rows: int, cols: int, width: float = 12.0, height: float | None = None):
    fig, axes = plt.subplots(rows, cols, figsize=(width, height or ROW_HEIGHT * rows), dpi=DPI, squeeze=False,
                             layout="constrained")  # fmt: skip
    return fig, axes


def _map_axes(ax, title: str, scenario: Scenario | None = None, window=None) -> None:
    """Equal aspect, metres, title; the view is ``window`` (x0, x1, y0, y1) or the bounds."""
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=10)
    if window is None and scenario is not None and scenario.bounds is not None:
        x0, x1, y0, y1 = scenario.bounds
        window = (x0 - 0.3, x1 + 0.3, y0 - 0.5, y1 + 0.5)
    if window is not None:
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
    else:
        ax.autoscale_view()


def _window(scenario: Scenario, poses: np.ndarray, pad: float = 1.0):
    """View box around the footprints at ``poses`` and the goal, grown by ``pad``."""
    v = scenario.vehicle
    pts = np.vstack([v.footprint(p) for p in (*poses, scenario.goal)])
    x0, y0 = pts.min(axis=0) - pad
    x1, y1 = pts.max(axis=0) + pad
    return x0, x1, y0, y1


def _shared_legend(fig, axes, ncol: int = 10) -> None:
    """One legend under the panels with every distinct label of ``axes``."""
    seen: dict[str, object] = {}
    for ax in np.ravel(axes):
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label and not label.startswith("_"):
                seen.setdefault(label, handle)
    fig.legend(seen.values(), seen.keys(), loc="outside lower center", ncol=min(ncol, len(seen)), fontsize=9,
               frameon=False)  # fmt: skip


def _save(fig, out_dir: FilePath, name: str, svg: bool) -> list[FilePath]:
    """Write PNG (and SVG) and close; the constrained layout leaves room for titles and legend."""
    out = [out_dir / f"{name}.png"]
    fig.savefig(out[0])
    if svg:
        out.append(out_dir / f"{name}.svg")
        fig.savefig(out[1])
    plt.close(fig)
    return out


def _path_summary(path: Path) -> str:
    return f"{path.length:.1f} m, {path.cusps} cusp{'s' if path.cusps != 1 else ''}"


def _status_text(run: Run) -> str:
    st = run.result.stats
    if run.result.success:
        return f"{run.seed_note()}, {st.rrt_steps} steps, {_path_summary(run.result.path)}"
    return f"{run.seed_note()}: {st.stop_reason or run.result.status.value}"


# ---------------------------------------------------------------------------------------------
# Figures


def fig3_target_trees(runs: Sequence[Run], out_dir: FilePath, svg: bool = True) -> list[FilePath]:
    """Fig. 3: the target tree each model-based run used, complete lines solid, incomplete dashed."""
    runs = [r for r in runs if r.result.target_tree is not None]
    fig, axes = _new_figure(len(runs), 1)
    for ax, run in zip(axes[:, 0], runs, strict=True):
        sc, tree = run.scenario, run.result.target_tree
        draw_scenario(ax, sc)
        complete = [ln for ln in tree.lines if ln.complete]
        incomplete = [ln for ln in tree.lines if not ln.complete]
        # Incomplete lines on top, so their dashes show where the two kinds overlap.
        for lines, color, ls, kind in ((complete, "tab:green", "-", "complete"),
                                       (incomplete, "tab:brown", "--", "incomplete")):  # fmt: skip
            for n, ln in enumerate(lines):
                label = f"{kind} line" if n == 0 else None
                ax.plot(ln.poses[:, 0], ln.poses[:, 1], color=color, ls=ls, lw=0.8, label=label)
            if lines:
                pts = np.vstack([ln.poses[ln.node_index] for ln in lines])
                ax.plot(pts[:, 0], pts[:, 1], ".", color=color, ms=2.5, label=f"nodes of {kind} lines")
        title = (f"{sc.name}: {len(tree.lines)} lines ({len(complete)} complete), {tree.n_nodes} nodes"
                 + (f", {tree.dropped} dropped" if tree.dropped else ""))  # fmt: skip
        _map_axes(ax, title, sc)
    _shared_legend(fig, axes)
    fig.suptitle("Fig. 3 - model-based target trees (imagined drive-out paths, reversed)", fontsize=12)
    return _save(fig, out_dir, "fig3_target_trees", svg)


def _draw_tree_part(ax, path: Path) -> None:
    """A light band under the target-tree part of a path."""
    j = int(np.count_nonzero(path.source == SOURCE_RRT))
    ax.plot(path.poses[j:, 0], path.poses[j:, 1], color="#b7e4b9", lw=7, solid_capstyle="round", zorder=3,
            label="target-tree part")  # fmt: skip


def fig4_paths(runs: Sequence[Run], out_dir: FilePath, svg: bool = True) -> list[FilePath]:
    """Fig. 4: the model-based path in each scenario with the connection zone shaded."""
    fig, axes = _new_figure(len(runs), 1)
    for ax, run in zip(axes[:, 0], runs, strict=True):
        sc, res = run.scenario, run.result
        draw_scenario(ax, sc)
        if res.path is not None:
            _draw_tree_part(ax, res.path)
            draw_path(ax, res.path, sc, outline_every=2.0)
            j = int(np.count_nonzero(res.path.source == SOURCE_RRT))
            draw_connection_zone(ax, res.path.poses[j], radius=1.5)
            rrt_len = float(step_lengths(res.path)[:j].sum())
            extra = f" (RRT part {rrt_len:.1f} m + target-tree part {res.path.length - rrt_len:.1f} m)"
        else:
            extra = ""
        _map_axes(ax, f"{sc.name}, model-based: {_status_text(run)}{extra}", sc)
    _shared_legend(fig, axes)
    fig.suptitle("Fig. 4 - planned paths (model-based) and the connection zone", fontsize=12)
    return _save(fig, out_dir, "fig4_paths", svg)


def fig5_search_space(
    rrt_runs: Sequence[Run], model_runs: Sequence[Run], out_dir: FilePath, svg: bool = True
) -> list[FilePath]:
    """Fig. 5: the RRT tree searched by basic RRT (top) and by the model-based planner (bottom)."""
    n = len(model_runs)
    fig, axes = _new_figure(2, n, width=6.0 * n, height=7.4)
    for row, (runs, label) in enumerate(((rrt_runs, "basic RRT"), (model_runs, "model-based"))):
        for ax, run in zip(axes[row], runs, strict=True):
            sc, res = run.scenario, run.result
            draw_scenario(ax, sc)
            draw_search_tree(ax, res.search_tree, color="0.45")
            tree = res.target_tree
            if tree is not None and getattr(tree, "kind", "point") != "point":
                draw_target_tree(ax, tree, nodes=False)
                ax.plot([], [], color="tab:green", lw=0.6, label="target tree")
            if res.path is not None:
                draw_path(ax, res.path, sc, outlines=False, lw=1.6)
            nodes = len(res.search_tree.nodes) if res.search_tree is not None else 0
            _map_axes(ax, f"{label}, {sc.name}\n{_status_text(run)}, {nodes} RRT nodes", sc)
    for ax in axes.ravel():  # per-panel RRT node counts are in the titles
        for line in ax.collections:
            if line.get_label().startswith("RRT tree"):
                line.set_label("RRT tree (searched space)")
                line.set_rasterized(True)  # tens of thousands of edges: keep the SVG small
    _shared_legend(fig, axes)
    fig.suptitle("Fig. 5 - searched space: basic RRT (top) vs model-based planner (bottom)", fontsize=12)
    return _save(fig, out_dir, "fig5_search_space", svg)


def fig6_final_part(
    rrt_runs: Sequence[Run], model_runs: Sequence[Run], out_dir: FilePath, tail: float = 6.0, svg: bool = True
) -> list[FilePath]:
    """Fig. 6: the last ``tail`` metres of each path, basic RRT (top) vs model-based (bottom)."""
    n = len(model_runs)
    fig, axes = _new_figure(2, n, width=5.0 * n, height=9.0)
    for row, (runs, label) in enumerate(((rrt_runs, "basic RRT"), (model_runs, "model-based"))):
        for ax, run in zip(axes[row], runs, strict=True):
            sc, path = run.scenario, run.result.path
            draw_scenario(ax, sc)
            if path is None:
                window = _window(sc, sc.goal[None, :], pad=3.0)
                ax.text(0.5, 0.5, "no path within budget", transform=ax.transAxes, ha="center", color="red",
                        bbox={"facecolor": "white", "edgecolor": "red"})  # fmt: skip
                _map_axes(ax, f"{label}, {sc.name}\n{_status_text(run)}", sc, window)
                continue
            i = tail_start(path, tail)
            part = Path(path.poses[i:], path.directions[i:], path.steering[i:], path.source[i:])
            draw_path(ax, part, sc, outlines=False, lw=2.0)
            draw_footprints(ax, sc.vehicle, part.poses, part.directions, every=max(1, len(part.poses) // 12))
            ax.plot(*part.poses[0, :2], "k^", ms=6, label=f"{tail:g} m before the end")
            changes = f"{part.cusps} direction change{'s' if part.cusps != 1 else ''}"
            title = f"{label}, {sc.name} ({run.seed_note()})\nlast {tail:g} m: {changes}"
            _map_axes(ax, title, sc, _window(sc, part.poses, pad=0.8))
    _shared_legend(fig, axes)
    fig.suptitle("Fig. 6 - final part of the path: basic RRT (top) vs model-based (bottom)", fontsize=12)
    return _save(fig, out_dir, "fig6_final_part", svg)


def overlap_regions(scenario: Scenario, poses: np.ndarray) -> list:
    """Polygons (shapely) where the car's footprints at ``poses`` overlap the obstacles."""
    if len(poses) == 0:
        return []
    cars = shapely.union_all([shapely.Polygon(scenario.vehicle.footprint(p)) for p in poses])
    overlap = cars.intersection(shapely.union_all([shapely.Polygon(o) for o in scenario.obstacles]))
    parts = getattr(overlap, "geoms", [overlap])
    return [g for g in parts if isinstance(g, shapely.Polygon) and not g.is_empty]


def overlap_depth(scenario: Scenario, poses: np.ndarray) -> float:
    """How deep [m] the footprints at ``poses`` reach into the obstacles (0 if they do not).

    The depth of an overlap region is its thickness: the shorter side of its minimum rotated
    rectangle (a strip's width, a corner's height over its long side).
    """
    depth = 0.0
    for region in overlap_regions(scenario, poses):
        corners = np.asarray(region.minimum_rotated_rectangle.exterior.coords)[:3]
        sides = np.hypot(*np.diff(corners, axis=0).T)
        depth = max(depth, float(sides.min()))
    return depth


def smoothing_changed(result: PlanResult) -> bool:
    """Did Algorithm 4 change the path (rather than replay the raw one)?"""
    raw, out = result.unsmoothed, result.path
    if raw is None or out is None:
        return False
    return raw.poses.shape != out.poses.shape or not np.allclose(raw.poses, out.poses)


def first_smoothed(scenario: Scenario, settings: PlannerSettings, seed: int, tries: int) -> Run:
    """The first successful run (seeds from ``seed``) whose path smoothing changed, else the first success."""
    first = None
    for k in range(tries):
        result = plan(scenario, settings, seed=seed + k)
        run = Run(scenario, result, seed + k, k + 1)
        if smoothing_changed(result):
            return run
        if first is None and result.success:
            first = run
    return first or run


def find_spline_collision(
    scenarios: Sequence[Scenario], settings: PlannerSettings, seed: int, tries: int, spacing: float = 1.0,
    min_depth: float = 0.05,
) -> tuple[Run, float]:
    """A model-based run whose raw path's B-spline smoother cuts into an obstacle.

    Tries seeds ``seed`` .. ``seed + tries - 1``, each on every scenario in turn, for a raw path
    (``result.unsmoothed``) whose B-spline (:func:`bspline_poses`) puts the car at least
    ``min_depth`` metres into an obstacle and which Algorithm 4 changed. Returns the first such
    run and the depth [m]; if there is none, the best run found, preferring depth >= ``min_depth``,
    then a changed path, then depth (depth 0 if the spline never collides).
    """
    best, best_key = None, None
    for k in range(tries):
        for sc in scenarios:
            res = plan(sc, settings, seed=seed + k)
            if not res.success or res.unsmoothed is None:
                continue
            spline = bspline_poses(res.unsmoothed.poses, res.unsmoothed.directions, spacing)
            hits = footprint_collisions(sc, spline)
            depth = overlap_depth(sc, spline[hits]) if hits.any() else 0.0
            key = (depth >= min_depth, smoothing_changed(res), depth)
            if best_key is None or key > best_key:
                best, best_key = (Run(sc, res, seed + k, k + 1), depth), key
            if key[0] and key[1]:
                return best
    if best is None:
        raise RuntimeError("fig7: no smoothed model-based path within the budget")
    return best


def _shade_overlap(ax, regions: list) -> None:
    """Fill the overlap regions red."""
    label = "overlap with an obstacle"
    for geom in regions:
        ax.fill(*geom.exterior.xy, color="red", alpha=0.7, zorder=9, label=label)
        label = None


def fig7_smoothing(run: Run, out_dir: FilePath, spacing: float = 1.0, svg: bool = True) -> list[FilePath]:
    """Fig. 7: B-spline smoother (left) vs the kinematic smoother (right); the bottom row zooms in."""
    sc, res = run.scenario, run.result
    raw, ours = res.unsmoothed, res.path
    spline = bspline_poses(raw.poses, raw.directions, spacing)
    hits = footprint_collisions(sc, spline)
    regions = overlap_regions(sc, spline[hits])
    depth = overlap_depth(sc, spline[hits])
    ours_hits = footprint_collisions(sc, ours.poses)
    fig, axes = _new_figure(2, 2, width=14.0, height=8.2)
    full = _window(sc, np.vstack((raw.poses[::10], spline[::10])), pad=1.0)
    if regions:
        deepest = max(regions, key=lambda g: g.area).centroid
        zoom = (deepest.x - 2.2, deepest.x + 2.2, deepest.y - 1.1, deepest.y + 1.1)
    else:
        zoom = _window(sc, sc.goal[None, :], pad=1.2)
    for ax in axes.ravel():
        draw_scenario(ax, sc)
        ax.plot(raw.poses[:, 0], raw.poses[:, 1], color="0.2", lw=1.0, ls="--", label="raw path (before)",
                zorder=8)  # fmt: skip
    for ax in axes[:, 0]:
        ax.plot(spline[:, 0], spline[:, 1], color="tab:purple", lw=1.8, label="B-spline path (after)",
                zorder=7)  # fmt: skip
        draw_footprints(ax, sc.vehicle, spline[hits], None, every=max(1, int(hits.sum()) // 6), color="red",
                        label="colliding footprint", lw=1.0)  # fmt: skip
        ax.plot(spline[hits, 0], spline[hits, 1], ".", color="red", ms=3, zorder=9)
        _shade_overlap(ax, regions)
    for ax in axes[:, 1]:
        draw_path(ax, ours, sc, outline_every=1.5)
    verdict = (f"{int(hits.sum())} of {len(spline)} poses collide, up to {100 * depth:.0f} cm deep"
               if hits.any() else "no collision")  # fmt: skip
    _map_axes(axes[0, 0], f"conventional: cubic B-splines between cusps, control points {spacing:g} m apart\n"
              f"headings from the tangent: {verdict}", sc, full)  # fmt: skip
    same = "" if smoothing_changed(res) else " (path unchanged)"
    _map_axes(axes[0, 1], f"kinematic smoother (Algorithm 4): {int(ours_hits.sum())} colliding poses\n"
              f"before {_path_summary(raw)} -> after {_path_summary(ours)}{same}", sc, full)  # fmt: skip
    where = "around the collision" if hits.any() else "around the slot"
    _map_axes(axes[1, 0], f"B-spline, zoom {where}", sc, zoom)
    if regions:
        axes[1, 0].annotate(f"car body {100 * depth:.0f} cm inside an obstacle", (deepest.x, deepest.y),
                            xytext=(deepest.x - 1.9, deepest.y + 0.75), color="red", fontsize=9,
                            arrowprops={"arrowstyle": "->", "color": "red"}, zorder=10)  # fmt: skip
    _map_axes(axes[1, 1], "kinematic smoother, same zoom", sc, zoom)
    _shared_legend(fig, axes)
    fig.suptitle(f"Fig. 7 - smoothing the raw path, {sc.name} ({run.seed_note()}, model-based planner)",
                 fontsize=12)  # fmt: skip
    return _save(fig, out_dir, "fig7_smoothing", svg)


def _by_direction(ax, x: np.ndarray, y: np.ndarray, directions: np.ndarray, lw: float = 1.6) -> None:
    """A polyline through (x, y) whose i-th segment has the colour of ``directions[i]``."""
    segs = np.stack((np.column_stack((x[:-1], y[:-1])), np.column_stack((x[1:], y[1:]))), axis=1)
    colors = [FORWARD if d > 0 else REVERSE for d in directions[: len(segs)]]
    ax.add_collection(LineCollection(segs, colors=colors, lw=lw, zorder=3))


def _profiles(path: Path):
    """Distance at each pose, steering [deg] per step (as a step line), heading [deg] per pose."""
    s = distance_along(path)
    steer = np.degrees(path.steering)
    xs = np.repeat(s, 2)[1:-1]  # each step's value held over [s_i, s_i+1]
    ys = np.repeat(steer, 2)
    return s, xs, ys, np.degrees(np.unwrap(path.poses[:, 2]))


def _steering_panel(ax, path: Path, lim: float, title: str) -> None:
    _, xs, ys, _ = _profiles(path)
    _by_direction(ax, xs, ys, np.repeat(path.directions, 2))
    ax.axhline(lim, color="red", lw=0.6, ls=":", label="steering limit")
    ax.axhline(-lim, color="red", lw=0.6, ls=":")
    ax.set_ylim(-lim - 5, lim + 5)
    ax.set_ylabel("front-wheel angle [deg]")
    ax.set_title(title, fontsize=10)


def fig8_profiles(runs: Sequence[Run], out_dir: FilePath, svg: bool = True) -> list[FilePath]:
    """Fig. 8: front-wheel angle (before; after) and heading against distance travelled."""
    runs = [r for r in runs if r.result.path is not None]
    fig, axes = _new_figure(3, len(runs), width=5.5 * len(runs), height=10.5)
    for col, run in enumerate(runs):
        after = run.result.path
        before = run.result.unsmoothed or after
        lim = run.scenario.vehicle.max_steer_deg
        note = "" if smoothing_changed(run.result) else " - smoothing left the path unchanged"
        head = f"{run.scenario.name} ({run.seed_note()}){note}\n"
        _steering_panel(axes[0, col], before, lim, f"{head}before smoothing: {_path_summary(before)}")
        _steering_panel(axes[1, col], after, lim, f"after smoothing: {_path_summary(after)}, largest "
                        f"steering change {math.degrees(after.max_steer_change):.0f} deg")  # fmt: skip
        s, _, _, heading = _profiles(before)
        axes[2, col].plot(s, heading, color="0.5", lw=1.0, ls="--", label="heading before smoothing")
        s, _, _, heading = _profiles(after)
        _by_direction(axes[2, col], s, heading, after.directions)
        axes[2, col].set_ylabel("heading [deg, unwrapped]")
        axes[2, col].set_title("heading, before and after smoothing", fontsize=10)
        for ax in axes[:, col]:
            ax.set_xlabel("distance travelled [m]")
            ax.grid(alpha=0.3)
            ax.set_xlim(0, max(before.length, after.length) * 1.02)
        axes[2, col].autoscale_view()
    for ax in axes.ravel():
        ax.plot([], [], color=FORWARD, lw=1.6, label="forward")
        ax.plot([], [], color=REVERSE, lw=1.6, label="reverse")
    _shared_legend(fig, axes)
    fig.suptitle("Fig. 8 - front-wheel angle and heading along the path, before and after smoothing",
                 fontsize=12)  # fmt: skip
    return _save(fig, out_dir, "fig8_profiles", svg)


@dataclass(frozen=True)
class NarrowTrial:
    """One slot size tried for fig9: its size [m], a label and the run."""

    size: float
    label: str
    run: Run


def narrow_scan(kind: str, budget: FigureBudget, seed: int) -> list[NarrowTrial]:
    """Plan narrower and narrower slots from the limit down.

    ``kind`` is "perpendicular" (slot width from car width + 0.5 m down in 0.1 m steps) or
    "parallel" (slot length from 1.4 car lengths down in 0.05 car-length steps). Each size gets
    up to ``budget.narrow_tries`` seeds; the scan stops after the first size for which none
    succeeds, or after ``budget.narrow_levels`` sizes. The first trial is the limit.
    """
    trials = []
    for level in range(budget.narrow_levels):
        sc, size, label = _narrow_scenario(kind, level)
        if sc is None:
            break
        trials.append(NarrowTrial(size, label, first_success(sc, budget.model, seed, budget.narrow_tries)))
        if not trials[-1].run.result.success:
            break
    return trials


def _narrow_scenario(kind: str, level: int):
    v = perpendicular_lot().vehicle
    if kind == "perpendicular":
        extra = 0.5 - 0.1 * level
        if extra <= 0:
            return None, 0.0, ""
        size = v.width + extra
        return (perpendicular_lot(slot_width=size), size,
                f"slot {size:.2f} m wide = car width {v.width:g} m + {extra:.2f} m")  # fmt: skip
    factor = 1.4 - 0.05 * level
    size = factor * v.length
    if size <= v.length:
        return None, 0.0, ""
    return parallel_lot(slot_length=size), size, f"slot {size:.2f} m long = {factor:.2f} car lengths"


def _narrow_window(trial: NarrowTrial):
    """View box: around the whole path (within the bounds), or around the goal if there is none."""
    sc, path = trial.run.scenario, trial.run.result.path
    if path is None:
        return _window(sc, sc.goal[None, :], pad=4.0)
    x0, x1, y0, y1 = _window(sc, path.poses[::5], pad=0.8)
    bx0, bx1, by0, by1 = sc.bounds if sc.bounds is not None else (x0, x1, y0, y1)
    return max(x0, bx0 - 0.3), min(x1, bx1 + 0.3), max(y0, by0 - 0.5), min(y1, by1 + 0.5)


def _narrow_panel(ax, trial: NarrowTrial, title: str) -> None:
    sc, path = trial.run.scenario, trial.run.result.path
    draw_scenario(ax, sc)
    if path is not None:
        draw_path(ax, path, sc, outlines=False)
        i = tail_start(path, 7.0)
        draw_footprints(ax, sc.vehicle, path.poses[i:], path.directions[i:], every=5)
    _map_axes(ax, title, sc, _narrow_window(trial))


def _outcome(trial: NarrowTrial) -> str:
    return f"{trial.run.result.status.value.replace('_', ' ')} ({trial.run.seed_note()})"


def _narrow_row(trials: Sequence[NarrowTrial]) -> list[tuple[NarrowTrial, str]]:
    """The panels of one scan: the limit, and the narrowest success if narrower; with titles."""
    ok = [t for t in trials if t.run.result.success]
    narrowest = ok[-1] if ok and ok[-1] is not trials[0] else None
    first = trials[0]
    title = f"{first.run.scenario.name} at the limit: {first.label}\nmodel-based, {_status_text(first.run)}"
    if narrowest is None and len(trials) > 1:
        title += f"\nnarrower, {trials[1].size:.2f} m: {_outcome(trials[1])}"
    panels = [(first, title)]
    if narrowest is not None:
        after = trials[trials.index(narrowest) + 1 :]
        title = f"narrowest that worked: {narrowest.label}\nmodel-based, {_status_text(narrowest.run)}"
        title += f"\nnarrower, {after[0].size:.2f} m: {_outcome(after[0])}" if after else " (narrowest tried)"
        panels.append((narrowest, title))
    return panels


def fig9_narrow(
    scans: Sequence[Sequence[NarrowTrial]], out_dir: FilePath, svg: bool = True, width: float = 14.0
) -> list[FilePath]:
    """Fig. 9: model-based plans into very narrow slots, the car's outline along the way in.

    One row per scan (:func:`narrow_scan`): the slot at the limit and, if a narrower one worked,
    the narrowest that did, with the next size's outcome.
    """
    rows = [_narrow_row(trials) for trials in scans]
    heights = []
    for panels in rows:
        aspect = max((w[3] - w[2]) / (w[1] - w[0]) for w in (_narrow_window(t) for t, _ in panels))
        heights.append(aspect * (width / len(panels) - 0.8) + 1.4)  # map plus titles and axis labels
    fig = plt.figure(figsize=(width, sum(heights) + 0.8), dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(len(rows), 2, height_ratios=heights)
    axes = []
    for r, panels in enumerate(rows):
        for c, (trial, title) in enumerate(panels):
            ax = fig.add_subplot(grid[r, c] if len(panels) > 1 else grid[r, :])
            _narrow_panel(ax, trial, title)
            axes.append(ax)
    _shared_legend(fig, axes)
    fig.suptitle("Fig. 9 - very narrow slots (model-based planner; car outlines every 0.5 m of the last 7 m)",
                 fontsize=12)  # fmt: skip
    return _save(fig, out_dir, "fig9_narrow_slots", svg)


# ---------------------------------------------------------------------------------------------


def make_figures(
    out_dir: str | FilePath,
    seed: int = 0,
    svg: bool = True,
    quick: bool = False,
    budget: FigureBudget | None = None,
) -> list[FilePath]:
    """Run the planners and draw figures 3 to 9 into ``out_dir``.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Created if missing.
    seed : int
        First seed of every run; failed runs are retried with the next seeds.
    svg : bool
        Also write SVG files.
    quick : bool
        Tiny budgets (:meth:`FigureBudget.quick`), for tests; some runs may then fail.
    budget : FigureBudget, optional
        Overrides ``quick``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = FilePath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    b = budget or (FigureBudget.quick() if quick else FigureBudget())
    scenarios = scenarios_of_paper()
    model_runs = [first_success(sc, b.model, seed, b.tries) for sc in scenarios]
    rrt_runs = [first_success(sc, b.rrt, seed, b.tries) for sc in scenarios]
    written = fig3_target_trees(model_runs, out, svg)
    written += fig4_paths(model_runs, out, svg)
    written += fig5_search_space(rrt_runs, model_runs, out, svg)
    written += fig6_final_part(rrt_runs, model_runs, out, b.tail_length, svg)
    smooth_run, _ = find_spline_collision(scenarios, b.model, seed, b.smooth_tries, b.spline_spacing,
                                          b.spline_min_depth)  # fmt: skip
    written += fig7_smoothing(smooth_run, out, b.spline_spacing, svg)
    written += fig8_profiles([first_smoothed(sc, b.model, seed, b.tries) for sc in scenarios], out, svg)
    narrow = [narrow_scan(kind, b, seed) for kind in ("perpendicular", "parallel")]
    written += fig9_narrow(narrow, out, svg)
    return written


__all__ = [
    "FigureBudget",
    "NarrowTrial",
    "Run",
    "bspline_poses",
    "distance_along",
    "fig3_target_trees",
    "fig4_paths",
    "fig5_search_space",
    "fig6_final_part",
    "fig7_smoothing",
    "fig8_profiles",
    "fig9_narrow",
    "find_spline_collision",
    "first_smoothed",
    "first_success",
    "footprint_collisions",
    "make_figures",
    "narrow_scan",
    "overlap_depth",
    "overlap_regions",
    "scenarios_of_paper",
    "smoothing_changed",
    "spline_cuts_in",
    "step_lengths",
    "tail_start",
]
