"""The picture of the lot built from scans: an evidence grid, its obstacles and what stalls hold.

Each scan (:class:`~parkplan.sim.sensor.Scan`) adds evidence to square cells of ``cell`` metres:
*occupied* where a ray ended on a surface, *free* along each ray up to just before its end (a ray
that met nothing is free to ``range_m``). The free cells of a ray are found by sampling it every
``sample * cell`` metres, which with the default half a cell misses no cell a ray crosses by more
than a corner (a ray traversal in the manner of Amanatides and Woo would be exact; the difference
is a sliver of a few cells far out, and the sampling is a few numpy calls for a whole scan).

A cell counts at most once per scan for each kind of evidence; its log-odds are
``hit_weight * scans that hit it - pass_weight * scans that passed through it``. With the default
weights one hit outweighs two passes: a cell at a car's edge that grazing rays pass through stays
occupied. A cell is occupied when its log-odds are positive, free when negative, unknown when it
has no evidence (or they cancel).

Read out:

* :meth:`LotMap.obstacles`: the occupied cells as axis-aligned boxes (each grid row's runs of
  occupied cells, runs of equal extent in neighbouring rows merged), grown by ``inflate``; every box
  is a valid 4-vertex polygon for a :class:`~parkplan.world.scenario.Scenario`. Unknown cells are
  obstacles only when asked (``unknown=True``: the planner then drives only where the map has seen
  free space); without them a plan may cross space nobody has seen.
* :meth:`LotMap.stall_state`: "taken" when any occupied cell lies in the stall shrunk by
  ``stall_margin`` (the shrink keeps the neighbours' and the wall's edge cells out), "free" when
  none does and at least ``free_share`` of the shrunk stall's cells are seen free, else "unknown".

Where it departs from a real mapper: no pose error (the scans are placed at the true pose), no
decay of old evidence (moving obstacles leave traces until passed through again), and occupancy is
binary per cell rather than a probability the planner could weigh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from parkplan.checks import fraction, in_range, non_negative, positive, setting, validate
from parkplan.sim.sensor import Scan

UNKNOWN, FREE, OCCUPIED = -1, 0, 1


@dataclass(frozen=True)
class MapSettings:
    """The grid: cell size [m], ray sampling [cells], evidence weights, read-out margins [m].

    ``pad`` widens the grid beyond the bounds so that walls just outside them are mapped too.
    """

    cell: float = setting(0.2, positive)
    sample: float = setting(0.5, in_range(0.0, 1.0, open_low=True))
    hit_weight: float = setting(0.85, positive)
    pass_weight: float = setting(0.4, positive)
    inflate: float = setting(0.0, non_negative)
    pad: float = setting(0.5, non_negative)
    stall_margin: float = setting(0.15, non_negative)
    free_share: float = setting(0.85, fraction)

    def __post_init__(self) -> None:
        validate(self, "map.")


class LotMap:
    """An evidence grid over ``bounds`` (xmin, xmax, ymin, ymax), filled by :meth:`add`.

    Examples
    --------
    >>> import numpy as np
    >>> from parkplan.sim.sensor import RangeSensor, SensorSettings
    >>> wall = np.array([[5.0, -3.0], [6.0, -3.0], [6.0, 3.0], [5.0, 3.0]])
    >>> lot = LotMap((-1.0, 8.0, -4.0, 4.0))
    >>> sensor = RangeSensor([wall], SensorSettings(noise_sd=0.0), mount=0.0)
    >>> lot.add(sensor.scan(np.zeros(3), np.random.default_rng(0)))
    >>> lot.state_at(np.array([[2.0, 0.0], [5.05, 0.0], [7.0, 0.0]])).tolist()  # free, occupied, hidden
    [0, 1, -1]
    """

    def __init__(self, bounds: tuple[float, float, float, float],
                 settings: MapSettings | None = None) -> None:  # fmt: skip
        self.settings = s = settings or MapSettings()
        xmin, xmax, ymin, ymax = (float(b) for b in bounds)
        if not (xmin < xmax and ymin < ymax):
            raise ValueError(f"bounds: need xmin < xmax and ymin < ymax, got {bounds!r}")
        self.bounds = (xmin, xmax, ymin, ymax)
        self.x0, self.y0 = xmin - s.pad, ymin - s.pad
        self.nx = math.ceil((xmax + s.pad - self.x0) / s.cell)
        self.ny = math.ceil((ymax + s.pad - self.y0) / s.cell)
        self.hits = np.zeros((self.ny, self.nx), dtype=np.int32)
        self.passes = np.zeros((self.ny, self.nx), dtype=np.int32)
        self.scans = 0
        self._state: tuple[int, np.ndarray] | None = None  # (scans, state) of the last read-out

    # --- filling ---------------------------------------------------------------------------------

    def add(self, scan: Scan) -> None:
        """Add one scan's evidence (each cell at most once per scan for hits and for passes)."""
        s = self.settings
        d = scan.directions
        ends = scan.origin + scan.ranges[scan.hit, None] * d[scan.hit]
        hit_cells = self._cells(ends[:, 0], ends[:, 1])
        step = s.sample * s.cell
        t = (np.arange(math.ceil(scan.range_m / step)) + 0.5) * step  # (m,) samples along a ray
        stop = np.where(scan.hit, scan.ranges - 0.5 * s.cell, scan.ranges)  # free up to half a cell short
        xs = scan.origin[0] + d[:, :1] * t  # (rays, m)
        ys = scan.origin[1] + d[:, 1:] * t
        pass_cells = self._cells(xs.ravel(), ys.ravel(), (t < stop[:, None]).ravel())
        # Fancy-index += adds once per distinct index, however often it repeats: once per scan.
        self.hits.ravel()[hit_cells] += 1
        self.passes.ravel()[pass_cells] += 1
        self.scans += 1

    def _cells(self, x: np.ndarray, y: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
        """Flat indices of the cells holding points ``(x, y)`` (off the grid, or not ``keep``: dropped)."""
        i = np.floor((x - self.x0) / self.settings.cell).astype(np.int64)
        j = np.floor((y - self.y0) / self.settings.cell).astype(np.int64)
        on = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        if keep is not None:
            on &= keep
        return j[on] * self.nx + i[on]

    # --- reading ---------------------------------------------------------------------------------

    def state(self) -> np.ndarray:
        """Per cell (ny, nx): :data:`OCCUPIED` (1), :data:`FREE` (0) or :data:`UNKNOWN` (-1);
        row ``j``, column ``i`` is the cell from ``(x0 + i cell, y0 + j cell)``. Kept until the next
        :meth:`add` (read-only)."""
        if self._state is None or self._state[0] != self.scans:
            s = self.settings
            odds = s.hit_weight * self.hits - s.pass_weight * self.passes
            state = np.where(odds > 0, OCCUPIED, np.where(odds < 0, FREE, UNKNOWN)).astype(np.int8)
            state.flags.writeable = False
            self._state = (self.scans, state)
        return self._state[1]

    def state_at(self, points: np.ndarray) -> np.ndarray:
        """The state of the cells holding ``points`` (k, 2); :data:`UNKNOWN` off the grid."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        i = np.floor((points[:, 0] - self.x0) / self.settings.cell).astype(np.int64)
        j = np.floor((points[:, 1] - self.y0) / self.settings.cell).astype(np.int64)
        on = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        out = np.full(len(points), UNKNOWN, dtype=np.int8)
        out[on] = self.state()[j[on], i[on]]
        return out

    def cells_in(self, polygon: np.ndarray, shrink: float = 0.0) -> np.ndarray:
        """States of the cells whose centres lie in ``polygon`` shrunk by ``shrink`` metres."""
        area = shapely.Polygon(np.asarray(polygon, dtype=float))
        if shrink > 0:
            area = area.buffer(-shrink, join_style="mitre")
        if area.is_empty:
            return np.zeros(0, dtype=np.int8)
        c = self.settings.cell
        x0, y0, x1, y1 = area.bounds
        i = np.arange(max(0, math.floor((x0 - self.x0) / c)), min(self.nx, math.ceil((x1 - self.x0) / c)))
        j = np.arange(max(0, math.floor((y0 - self.y0) / c)), min(self.ny, math.ceil((y1 - self.y0) / c)))
        if not len(i) or not len(j):
            return np.zeros(0, dtype=np.int8)
        jj, ii = np.meshgrid(j, i, indexing="ij")
        inside = shapely.contains_xy(area, self.x0 + (ii + 0.5) * c, self.y0 + (jj + 0.5) * c)
        return self.state()[jj[inside], ii[inside]]

    def free_fraction(self, polygon: np.ndarray, shrink: float = 0.0) -> float:
        """Share of the cells in ``polygon`` (shrunk by ``shrink``) seen free; 0 if it holds none."""
        states = self.cells_in(polygon, shrink)
        return float(np.mean(states == FREE)) if len(states) else 0.0

    def stall_state(self, polygon: np.ndarray) -> str:
        """"taken", "free" or "unknown" for a stall outline (module docstring)."""
        s = self.settings
        states = self.cells_in(polygon, s.stall_margin)
        if not len(states):
            return "unknown"
        if (states == OCCUPIED).any():
            return "taken"
        return "free" if np.mean(states == FREE) >= s.free_share else "unknown"

    def obstacles(self, unknown: bool = False) -> tuple[np.ndarray, ...]:
        """The occupied cells as boxes (4, 2), counter-clockwise, grown by ``inflate``.

        ``unknown=True`` adds the unknown cells (the grid's pad beyond the bounds left out): a
        planner given these can only drive where the map has seen free space.
        """
        c, grow = self.settings.cell, self.settings.inflate
        state = self.state()
        mask = state == OCCUPIED
        if unknown:
            mask = mask | ((state == UNKNOWN) & self._inside_bounds())
        out = []
        for j0, j1, i0, i1 in occupied_boxes(mask):
            xa, xb = self.x0 + i0 * c - grow, self.x0 + i1 * c + grow
            ya, yb = self.y0 + j0 * c - grow, self.y0 + j1 * c + grow
            out.append(np.array([[xa, ya], [xb, ya], [xb, yb], [xa, yb]]))
        return tuple(out)

    def _inside_bounds(self) -> np.ndarray:
        """Which cells (ny, nx) lie wholly inside the bounds."""
        c = self.settings.cell
        xmin, xmax, ymin, ymax = self.bounds
        x = self.x0 + np.arange(self.nx) * c
        y = self.y0 + np.arange(self.ny) * c
        rows = (y >= ymin - 1e-9) & (y + c <= ymax + 1e-9)
        return rows[:, None] & ((x >= xmin - 1e-9) & (x + c <= xmax + 1e-9))


def occupied_boxes(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of ``mask`` (ny, nx) with boxes ``(j0, j1, i0, i1)`` (rows j0..j1-1,
    columns i0..i1-1): each row's runs, a run extended down the rows while the same run repeats."""
    open_: dict[tuple[int, int], int] = {}  # run (i0, i1) -> first row
    out = []
    for j in range(mask.shape[0] + 1):
        runs = set(_runs(mask[j])) if j < mask.shape[0] else set()
        for run in [r for r in open_ if r not in runs]:
            out.append((open_.pop(run), j, *run))
        for run in runs:
            open_.setdefault(run, j)
    return out


def _runs(row: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a boolean row as (start, stop)."""
    edges = np.diff(np.concatenate(([0], row.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))
