"""Collision checking of the car's rectangle against polygons and bounds.

Narrow phase. The body rectangle intersects a simple polygon (convex or concave, either winding)
exactly when one of the polygon's edges meets the rectangle, or, if none does, when the rectangle's
centre lies inside the polygon (the rectangle is then wholly inside). Edges are clipped against
the rectangle in the car frame (Liang-Barsky); containment uses the crossing-number rule.
Touching counts as a collision.

Broad phase. A uniform grid over the obstacles lists, per cell, the edges and polygons whose
bounding boxes overlap it, so a query only looks at the few edges near the car; a lot with a
thousand obstacles costs about what one with ten does. The cell edge follows the edge density
(1-4 m).

Quick accept. A distance field (a grid of lower bounds on the distance from any point of a cell
to the nearest obstacle) lets most queries away from obstacles finish with five look-ups: the
rectangle is covered by five discs along its axis, and if every disc centre's clearance exceeds
the disc radius the rectangle is free. The bound is conservative (cells touched by an obstacle
count as occupied; the Euclidean distance transform of the occupancy is reduced by one cell
diagonal and by the distance to the edge of the grid), so the quick test never calls a colliding
pose free; otherwise the exact test decides. The grid may be turned, to lie along the sides of a
turned bounds box (walls after a change of frame): a query is then turned into the grid's axes.

Motions. :func:`motion_free` covers the whole swept footprint of one arc. It samples the arc so
that no point of the body moves more than ``resolution`` metres between samples, and tests each
sample with the rectangle grown by half that travel: a point that moves at most ``r`` between two
samples stays within ``r / 2`` of one of them, so the union of the grown rectangles contains the
swept area and no obstacle, however thin, slips between samples.

The kernels are compiled with numba and take a :class:`CollisionModel` (a tuple of arrays); the
:class:`CollisionChecker` class builds one and wraps the kernels for use from Python.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit

from parkplan.geometry.borrowed import borrowed
from parkplan.geometry.vehicle import Vehicle, arc_step

#: The broad phase's sizes below change its speed and memory, never an answer (every cell size
#: gives the same answers: tests/geometry/test_collision.py), so they are not settings.
#: Upper bound on broad-phase grid cells; beyond it the cells are made larger.
MAX_GRID_CELLS = 1 << 18
#: Least and greatest automatic broad-phase cell edge [m].
AUTO_CELL = (1.0, 4.0)
#: Where the body can be: (xmin, xmax, ymin, ymax), or the corners (4, 2) of a rectangle at any angle.
FieldBox = tuple[float, float, float, float] | Sequence[Sequence[float]] | np.ndarray


class CollisionModel(NamedTuple):
    """Arrays the compiled collision kernels work on (see module docstring)."""

    edges: np.ndarray  # (E, 4) x0, y0, x1, y1
    verts: np.ndarray  # (V, 2) polygon vertices, polygons one after another
    poly_start: np.ndarray  # (M + 1,) offsets of each polygon in verts
    poly_bbox: np.ndarray  # (M, 4) xmin, ymin, xmax, ymax
    grid: np.ndarray  # (3,) origin x, origin y, cell size
    grid_shape: np.ndarray  # (2,) nx, ny
    cell_edge_start: np.ndarray  # (nx * ny + 1,)
    cell_edges: np.ndarray
    cell_poly_start: np.ndarray  # (nx * ny + 1,)
    cell_polys: np.ndarray
    bounds: np.ndarray  # (4,) xmin, xmax, ymin, ymax; +-inf where absent
    body: np.ndarray  # (4,) rear extent, front extent, half width, safety margin
    resolution: float  # largest travel of any body point between two motion samples [m]
    clear: np.ndarray  # (ny, nx) lower bound on the obstacle distance of any point of each cell
    clear_grid: np.ndarray  # (5,) origin x, origin y, cell size of ``clear``; cos, sin of its x axis


@njit(cache=True)
def _broad_phase(verts: np.ndarray, poly_start: np.ndarray, cell_size: float):
    """Edges (E, 4), polygon boxes (M, 4), and the broad-phase grid: origin and cell (3,), shape
    (2,), and the CSR lists of the edges and of the polygons whose boxes overlap each cell."""
    m = poly_start.shape[0] - 1
    edges = np.empty((verts.shape[0], 4))
    poly_bbox = np.empty((m, 4))
    for p in range(m):
        a, b = poly_start[p], poly_start[p + 1]
        for k in range(a, b):
            n = k + 1 if k + 1 < b else a  # the last vertex's successor is the first
            edges[k, 0], edges[k, 1] = verts[k, 0], verts[k, 1]
            edges[k, 2], edges[k, 3] = verts[n, 0], verts[n, 1]
        poly_bbox[p, 0], poly_bbox[p, 1] = verts[a:b, 0].min(), verts[a:b, 1].min()
        poly_bbox[p, 2], poly_bbox[p, 3] = verts[a:b, 0].max(), verts[a:b, 1].max()
    if cell_size <= 0.0:  # automatic: about one edge per cell of the obstacles' box, within limits
        area = 1.0
        if m > 0:
            area = max((verts[:, 0].max() - verts[:, 0].min()) * (verts[:, 1].max() - verts[:, 1].min()), 1.0)
        cell_size = min(max(math.sqrt(area / max(edges.shape[0], 1)), AUTO_CELL[0]), AUTO_CELL[1])
    if m > 0:
        lo_x, lo_y = verts[:, 0].min() - cell_size, verts[:, 1].min() - cell_size
        hi_x, hi_y = verts[:, 0].max() + cell_size, verts[:, 1].max() + cell_size
    else:
        lo_x, lo_y, hi_x, hi_y = 0.0, 0.0, 1.0, 1.0
    ex, ey = hi_x - lo_x, hi_y - lo_y
    cell = max(cell_size, math.sqrt(ex * ey / MAX_GRID_CELLS))
    nx, ny = max(1, int(math.ceil(ex / cell))), max(1, int(math.ceil(ey / cell)))
    edge_boxes = np.empty_like(edges)
    for k in range(edges.shape[0]):
        edge_boxes[k, 0], edge_boxes[k, 1] = min(edges[k, 0], edges[k, 2]), min(edges[k, 1], edges[k, 3])
        edge_boxes[k, 2], edge_boxes[k, 3] = max(edges[k, 0], edges[k, 2]), max(edges[k, 1], edges[k, 3])
    ces, ce = _cell_lists(edge_boxes, lo_x, lo_y, cell, nx, ny)
    cps, cp = _cell_lists(poly_bbox, lo_x, lo_y, cell, nx, ny)
    grid = np.array([lo_x, lo_y, cell])
    return edges, poly_bbox, grid, np.array([nx, ny], dtype=np.int64), ces, ce, cps, cp


@njit(cache=True)
def _cell_lists(boxes: np.ndarray, x0: float, y0: float, cell: float, nx: int, ny: int):
    """CSR lists of the items whose boxes (K, 4: xmin, ymin, xmax, ymax) overlap each cell."""
    k = boxes.shape[0]
    i0, i1 = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    j0, j1 = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    for n in range(k):
        i0[n] = max(0, int(math.floor((boxes[n, 0] - x0) / cell)))
        i1[n] = min(nx - 1, int(math.floor((boxes[n, 2] - x0) / cell)))
        j0[n] = max(0, int(math.floor((boxes[n, 1] - y0) / cell)))
        j1[n] = min(ny - 1, int(math.floor((boxes[n, 3] - y0) / cell)))
    return _fill_cells(i0, i1, j0, j1, nx, ny)


@njit(cache=True)
def _fill_cells(i0, i1, j0, j1, nx: int, ny: int):
    """CSR of item k listed in cells [i0[k], i1[k]] x [j0[k], j1[k]], ascending per cell."""
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for k in range(i0.shape[0]):
        for j in range(j0[k], j1[k] + 1):
            for i in range(i0[k], i1[k] + 1):
                start[j * nx + i + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    items = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    for k in range(i0.shape[0]):
        for j in range(j0[k], j1[k] + 1):
            for i in range(i0[k], i1[k] + 1):
                items[fill[j * nx + i]] = k
                fill[j * nx + i] += 1
    return start, items


def _polygons(obstacles: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """All polygons' vertices (V, 2), one polygon after another, and each one's offset (M + 1,);
    a repeated first vertex (a closed ring of more than three points) is dropped."""
    polys = [np.asarray(p, dtype=float).reshape(-1, 2) for p in obstacles]
    if not polys:
        return np.zeros((0, 2)), np.zeros(1, dtype=np.int64)
    counts = np.array([len(p) for p in polys], dtype=np.int64)
    if not counts.all():
        raise ValueError(f"obstacle {int(np.argmin(counts))}: a polygon needs at least one vertex")
    return _open_rings(np.concatenate(polys), counts)


@njit(cache=True)
def _open_rings(verts: np.ndarray, counts: np.ndarray):
    """:func:`_polygons` for the vertices of every polygon in a row and their counts."""
    out = np.empty_like(verts)
    start = np.zeros(counts.shape[0] + 1, dtype=np.int64)
    a = 0
    for p in range(counts.shape[0]):
        k = counts[p]
        last = a + k - 1
        if k > 3 and verts[a, 0] == verts[last, 0] and verts[a, 1] == verts[last, 1]:
            k -= 1
        out[start[p] : start[p] + k] = verts[a : a + k]
        start[p + 1] = start[p] + k
        a += counts[p]
    return out[: start[-1]], start


def build_model(
    obstacles: Sequence[np.ndarray],
    vehicle: Vehicle,
    bounds: tuple[float, float, float, float] | None = None,
    margin: float = 0.0,
    resolution: float = 0.05,
    cell_size: float = 0.0,
    clearance: bool = True,
    field_box: FieldBox | None = None,
) -> CollisionModel:
    """Build the arrays of a :class:`CollisionModel`.

    Parameters
    ----------
    obstacles : sequence of (n_i, 2) arrays
        Simple polygons, open or closed (a repeated first vertex is dropped), any winding.
    vehicle : Vehicle
        Supplies the body rectangle.
    bounds : (xmin, xmax, ymin, ymax), optional
        The body must stay inside this box; ``None`` means no bounds.
    margin : float
        Safety margin added on every side of the body [m].
    resolution : float
        Largest travel of any body point between two samples of a motion [m].
    cell_size : float
        Broad-phase cell edge [m]; 0 (the default) chooses it: about one edge per cell over the
        obstacles' bounding box, within ``AUTO_CELL`` (a few large obstacles: few cells to visit
        per query; many small ones: few edges per cell). Enlarged if the grid would exceed
        ``MAX_GRID_CELLS``. Only speed depends on it, never an answer.
    clearance : bool
        Build the clearance field of the quick accept test (a few ms; worth it for a search, not
        for a one-off check of a few poses). Without it every query takes the exact test.
    field_box : (xmin, xmax, ymin, ymax) or (4, 2) corners, optional
        Where the body can be (for example a bounds box turned into walls by a change of frame,
        given by its corners as in ``meta["bounds_box"]``): the clearance field covers only this
        box plus 1 m, as it does ``bounds``. The grid of a turned rectangle's field is laid along
        its sides (each query is turned into it), so it holds little more than the rectangle.
        Queries outside the field take the exact test, so the box changes only speed, never an
        answer.
    """
    if not resolution > 0:
        raise ValueError(f"resolution: must be positive, got {resolution!r}")
    if not margin >= 0:
        raise ValueError(f"margin: must be non-negative, got {margin!r}")
    verts, poly_start = _polygons(obstacles)
    edges, poly_bbox, grid, grid_shape, ces, ce, cps, cp = _broad_phase(verts, poly_start, float(cell_size))
    b = np.array([-np.inf, np.inf, -np.inf, np.inf]) if bounds is None else np.asarray(bounds, dtype=float)
    body = np.array(
        [vehicle.rear_overhang, vehicle.length - vehicle.rear_overhang, 0.5 * vehicle.width, margin]
    )
    clear, clear_grid = _clearance_field(edges, verts, poly_start, b, field_box) if clearance else (
        np.zeros((0, 0)), np.zeros(5))  # fmt: skip
    return CollisionModel(
        edges=edges,
        verts=verts,
        poly_start=poly_start,
        poly_bbox=poly_bbox,
        grid=grid,
        grid_shape=grid_shape,
        cell_edge_start=ces,
        cell_edges=ce,
        cell_poly_start=cps,
        cell_polys=cp,
        bounds=b,
        body=body,
        resolution=float(resolution),
        clear=clear,
        clear_grid=clear_grid,
    )


#: The clearance field only lets the swept test accept motions that are free for sure (the exact
#: test decides the rest), so its sizes below change speed and memory, never an answer.
#: Cell edge of the clearance field [m], and the most cells it may have.
CLEAR_CELL = 0.1
MAX_CLEAR_CELLS = 1 << 22
#: Margin of the clearance field around the obstacles [m]; beyond it the exact test decides.
CLEAR_PAD = 3.0
#: Discs covering the body rectangle in the quick accept test.
N_DISCS = 5
#: Taken off the clearance of a turned field, per metre of the field's distance from the origin
#: (at least 1 m): turning the obstacles and each query rounds by far less. Far from the origin
#: (1e9 m: 1 m) the quick test then accepts almost nothing, which is safe; the planner works in
#: the goal's frame, near the origin.
TURN_SLACK = 1e-9
#: Most cells along one side of a distance transform: its integer envelope products stay below 2^63.
MAX_TRANSFORM_SIDE = 1 << 20


def _field_frame(bounds: np.ndarray, field_box: FieldBox | None) -> tuple[float, float, tuple, tuple]:
    """The clearance grid's axes and where it may end: the cosine and sine of its x axis, and the
    box (lo, hi corners in the grid's coordinates) around the places the body can reach plus 1 m.

    The axes are the world's, unless ``field_box`` is a turned rectangle (four corners): then they
    run along its sides, so that the grid covers little more than the rectangle.
    """
    box = None if field_box is None else np.asarray(field_box, dtype=float)
    if box is None or box.shape == (4,):  # (xmin, xmax, ymin, ymax), or none
        r = bounds if box is None else _meet(bounds, box)
        return 1.0, 0.0, (r[0] - 1.0, r[2] - 1.0), (r[1] + 1.0, r[3] + 1.0)
    if box.shape != (4, 2) or not np.all(np.isfinite(box)):
        raise ValueError(f"field_box: must be (xmin, xmax, ymin, ymax) or four finite corners, got {box!r}")
    c, s = _side_axes(box[1] - box[0])
    lo, hi = _turned_hull(box.tolist(), c, s)
    x0, x1, y0, y1 = bounds.tolist()
    if s == 0.0:  # upright: the bounds cut it side by side
        blo, bhi = (x0 - 1.0, y0 - 1.0), (x1 + 1.0, y1 + 1.0)
    elif math.isfinite(x0 + x1 + y0 + y1):
        blo, bhi = _turned_hull([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], c, s)
    else:
        return c, s, lo, hi
    return c, s, (max(lo[0], blo[0]), max(lo[1], blo[1])), (min(hi[0], bhi[0]), min(hi[1], bhi[1]))


def _turned_hull(points: list, c: float, s: float) -> tuple[tuple, tuple]:
    """The box, in the coordinates of axes turned to (c, s), around the points plus 1 m."""
    us = [c * x + s * y for x, y in points]
    vs = [c * y - s * x for x, y in points]
    return (min(us) - 1.0, min(vs) - 1.0), (max(us) + 1.0, max(vs) + 1.0)


def _side_axes(side: np.ndarray) -> tuple[float, float]:
    """Cosine and sine of the direction of ``side`` turned by a multiple of 90 degrees into
    [0, 90) degrees (any side of a rectangle gives the same grid); (1, 0) exactly for an
    axis-aligned side."""
    x, y = float(side[0]), float(side[1])
    if x == 0.0 and y == 0.0:
        raise ValueError("field_box: a side of zero length")
    while not (x > 0.0 and y >= 0.0):
        x, y = y, -x
    if y == 0.0:
        return 1.0, 0.0
    n = math.hypot(x, y)
    return x / n, y / n


def _meet(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The intersection of two (xmin, xmax, ymin, ymax) boxes (infinite sides allowed)."""
    return np.array([max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3])])


def _clearance_field(edges, verts, poly_start, bounds, field_box: FieldBox | None):
    """The conservative clearance grid of the quick accept test (module docstring) and its
    (x0, y0, cell, cos, sin): origin and cell in the grid's coordinates, and its axes.

    The grid covers the obstacles plus ``CLEAR_PAD``, cut to where the body can reach plus 1 m
    (:func:`_field_frame`); for a turned grid the obstacles are turned into its coordinates.
    """
    if len(poly_start) < 2:
        return np.zeros((0, 0)), np.zeros(5)
    c, s, lo, hi = _field_frame(bounds, field_box)
    return _field_grid(edges, verts, poly_start, c, s, lo[0], lo[1], hi[0], hi[1])


@njit(cache=True)
def _field_grid(edges, verts, poly_start, c, s, lo_x, lo_y, hi_x, hi_y):
    """:func:`_clearance_field` given the grid's axes and the box (grid coordinates) it may cover."""
    if s != 0.0:
        edges, verts = _turn_rows(edges, c, s), _turn_rows(verts, c, s)
    # Only the region the car may enter matters.
    lo_x = max(verts[:, 0].min() - CLEAR_PAD, lo_x)
    lo_y = max(verts[:, 1].min() - CLEAR_PAD, lo_y)
    hi_x = min(verts[:, 0].max() + CLEAR_PAD, hi_x)
    hi_y = min(verts[:, 1].max() + CLEAR_PAD, hi_y)
    if hi_x <= lo_x or hi_y <= lo_y:
        return np.zeros((0, 0)), np.zeros(5)
    ex, ey = hi_x - lo_x, hi_y - lo_y
    h = max(CLEAR_CELL, math.sqrt(ex * ey / MAX_CLEAR_CELLS), max(ex, ey) / (MAX_TRANSFORM_SIDE - 1))
    nx, ny = int(math.ceil(ex / h)), int(math.ceil(ey / h))
    occ = _occupancy(edges, verts, poly_start, lo_x, lo_y, h, nx, ny)
    slack = 0.0 if s == 0.0 else TURN_SLACK * max(1.0, abs(lo_x), abs(lo_y), abs(hi_x), abs(hi_y))
    if occ.any():
        clear = _clearance_from(squared_distance_transform(occ), ny, nx, h, slack)
    else:  # every obstacle lies beyond the grid (handled by the edge term)
        clear = _clearance_from(None, ny, nx, h, slack)
    return clear, np.array([lo_x, lo_y, h, c, s])


@njit(cache=True)
def _turn_rows(points: np.ndarray, c: float, s: float) -> np.ndarray:
    """Points (N, 2k: k points per row) in the coordinates of axes turned to (c, s)."""
    out = np.empty_like(points)
    for n in range(points.shape[0]):
        for k in range(0, points.shape[1], 2):
            x, y = points[n, k], points[n, k + 1]
            out[n, k], out[n, k + 1] = c * x + s * y, c * y - s * x
    return out


@njit(cache=True)
def _clearance_from(sq, ny: int, nx: int, h: float, slack: float) -> np.ndarray:
    """Per cell, the lower bound on the distance to any obstacle point: the distance between the
    cell centres less a cell diagonal, and at most the distance to the grid's edge less half a
    diagonal (obstacles beyond the grid are at least that far), less ``slack``. ``sq`` holds the
    squared distances in cells (0 in an occupied cell, whose clearance is then 0), or is None when
    no cell is occupied."""
    clear = np.empty((ny, nx))
    diag, half_diag = math.sqrt(2.0) * h, h / math.sqrt(2.0)
    for j in range(ny):
        ey = min(j + 0.5, ny - (j + 0.5)) * h
        for i in range(nx):
            d = np.inf if sq is None else math.sqrt(sq[j, i]) * h - diag
            e = min(min(i + 0.5, nx - (i + 0.5)) * h, ey) - half_diag
            clear[j, i] = max(min(d, e) - slack, 0.0)
    return clear


@njit(cache=True)
def squared_distance_transform(occ: np.ndarray) -> np.ndarray:
    """Squared Euclidean distance (in cells) from each cell centre to the nearest occupied one.

    Exact, in two passes (Felzenszwalb and Huttenlocher, "Distance transforms of sampled
    functions", Theory of Computing 8, 2012): the distance along each column, swept row by row
    (so both passes read memory in order), then per row the lower envelope of the parabolas
    (i - q)^2 + col_q, compared in integers (no division), leaving out the parabolas inside runs
    of occupied cells (a run's ends are nearer to any cell beyond it). Where no cell is occupied
    every value is (nx^2 + ny^2 + 1)^2. Several times faster than
    ``scipy.ndimage.distance_transform_edt``, which also computes the nearest cell's indices.
    Sides of at most ``MAX_TRANSFORM_SIDE`` cells (the integer products would overflow beyond).
    """
    ny, nx = occ.shape
    if max(nx, ny) > MAX_TRANSFORM_SIDE:
        raise ValueError("occ: at most MAX_TRANSFORM_SIDE (2^20) cells along each side")
    far = nx + ny + 1  # beyond any distance along a column: none occupied
    col = np.empty((ny, nx), dtype=np.int64)
    for i in range(nx):
        col[0, i] = 0 if occ[0, i] else far
    for j in range(1, ny):
        for i in range(nx):
            col[j, i] = 0 if occ[j, i] else col[j - 1, i] + 1
    for j in range(ny - 2, -1, -1):
        for i in range(nx):
            col[j, i] = min(col[j, i], col[j + 1, i] + 1)
    out = np.empty((ny, nx))
    v = np.empty(nx + 1, dtype=np.int64)  # the envelope's parabolas: apex abscissa
    w = np.empty(nx + 1, dtype=np.int64)  # and col^2 + abscissa^2
    for j in range(ny):
        k = -1
        cj = col[j]
        for q in range(nx):
            g = cj[q]
            if g >= far or (g == 0 and 0 < q < nx - 1 and cj[q - 1] == 0 and cj[q + 1] == 0):
                continue  # inside a run of occupied cells only the run's ends matter (beyond it)
            wq = g * g + q * q
            # Parabola q overtakes v[k] (at (wq - w[k]) / 2 (q - v[k])) no later than v[k] overtook
            # v[k - 1]: v[k] is never lowest.
            while k >= 1 and (wq - w[k]) * (v[k] - v[k - 1]) <= (w[k] - w[k - 1]) * (q - v[k]):
                k -= 1
            k += 1
            v[k] = q
            w[k] = wq
        if k < 0:
            out[j, :] = float(nx * nx + ny * ny + 1) ** 2
            continue
        v[k + 1], w[k + 1] = v[k], w[k] + 1  # a sentinel nothing moves past
        m = 0
        for q in range(nx):
            if cj[q] <= 1:  # occupied, or next to an occupied cell: no envelope needed
                out[j, q] = float(cj[q])
                continue
            while w[m + 1] - w[m] < 2 * q * (v[m + 1] - v[m]):
                m += 1
            d = q - v[m]
            out[j, q] = float(d * d + w[m] - v[m] * v[m])
    return out


@njit(cache=True)
def _occupancy(edges, verts, poly_start, x0, y0, h, nx, ny) -> np.ndarray:
    """Cells whose square meets an obstacle: crossed by an edge, or with the centre inside.

    Row by row: an edge is tested only against the cells of a row near its crossing of that
    row, and a polygon's inside is filled between its sorted crossings of the row's centre line
    (the crossing-number rule of :func:`point_in_polygon`, for a whole row at once).
    """
    occ = np.zeros((ny, nx), dtype=np.bool_)
    half = 0.5 * h
    for e in range(edges.shape[0]):
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        j0 = max(0, int(math.floor((min(ay, by) - y0) / h)))
        j1 = min(ny - 1, int(math.floor((max(ay, by) - y0) / h)))
        for j in range(j0, j1 + 1):
            lo_y = y0 + j * h - 1e-9 * h
            hi_y = y0 + (j + 1) * h + 1e-9 * h
            t0, t1 = 0.0, 1.0
            if by != ay:  # the part of the edge inside the row's band
                ta = (lo_y - ay) / (by - ay)
                tb = (hi_y - ay) / (by - ay)
                t0 = max(0.0, min(ta, tb))
                t1 = min(1.0, max(ta, tb))
            xa = ax + t0 * (bx - ax)
            xb = ax + t1 * (bx - ax)
            i0 = max(0, int(math.floor((min(xa, xb) - x0) / h)) - 1)
            i1 = min(nx - 1, int(math.floor((max(xa, xb) - x0) / h)) + 1)
            cy = y0 + (j + 0.5) * h
            for i in range(i0, i1 + 1):
                cx = x0 + (i + 0.5) * h
                if not occ[j, i] and _segment_hits_box(ax - cx, ay - cy, bx - cx, by - cy, half, half):
                    occ[j, i] = True
    xc = np.empty(verts.shape[0])
    for p in range(poly_start.shape[0] - 1):
        a, b = poly_start[p], poly_start[p + 1]
        j0 = max(0, int(math.floor((verts[a:b, 1].min() - y0) / h)))
        j1 = min(ny - 1, int(math.floor((verts[a:b, 1].max() - y0) / h)))
        for j in range(j0, j1 + 1):
            py = y0 + (j + 0.5) * h
            n = 0
            k = b - 1
            for i in range(a, b):
                yi, yk = verts[i, 1], verts[k, 1]
                if (yi > py) != (yk > py):
                    xc[n] = verts[i, 0] + (py - yi) * (verts[k, 0] - verts[i, 0]) / (yk - yi)
                    n += 1
                k = i
            _sort_small(xc, n)
            # A centre px is inside when an odd number of crossings lie beyond it (px < xc).
            for m in range(0, n - 1, 2):
                _fill_span(occ[j], xc[n - 2 - m], xc[n - 1 - m], x0, h)
    return occ


@njit(cache=True)
def _sort_small(xs: np.ndarray, n: int) -> None:
    """Sort ``xs[:n]`` in place: insertion sort (no allocation) for the few crossings of a row
    with a polygon, numpy's sort for many (a comb-shaped polygon; insertion sort is quadratic)."""
    if n > 32:
        xs[:n] = np.sort(xs[:n])
        return
    for a in range(1, n):
        key = xs[a]
        b = a - 1
        while b >= 0 and xs[b] > key:
            xs[b + 1] = xs[b]
            b -= 1
        xs[b + 1] = key


@njit(cache=True)
def _fill_span(row: np.ndarray, lo: float, hi: float, x0: float, h: float) -> None:
    """Mark the cells of ``row`` whose centre x0 + (i + 1/2) h lies in [lo, hi). Only the two
    cells at each end of the candidate range need the test: those between are a cell or more
    inside, where rounding cannot matter."""
    nx = row.shape[0]
    lo_i = max(0, int(math.ceil((lo - x0) / h - 0.5)) - 1)
    hi_i = min(nx - 1, int(math.floor((hi - x0) / h - 0.5)) + 1)
    mid0, mid1 = lo_i + 2, hi_i - 2
    for i in range(lo_i, min(mid0, hi_i + 1)):
        if lo <= x0 + (i + 0.5) * h < hi:
            row[i] = True
    if mid1 >= mid0:
        row[mid0 : mid1 + 1] = True
    for i in range(max(mid0, mid1 + 1), hi_i + 1):
        if lo <= x0 + (i + 0.5) * h < hi:
            row[i] = True


@njit(cache=True)
def _quick_free(
    model: CollisionModel,
    x: float,
    y: float,
    c: float,
    s: float,
    rear: float,
    front: float,
    b: float,
    sweep: float = 0.0,
) -> bool:
    """Do the clearance field's discs prove the rectangle free? (module docstring).

    With ``sweep`` > 0 the discs are grown by it: then they prove free every rectangle whose disc
    centres lie within ``sweep`` of these (a whole motion in which no body point travels farther).
    """
    clear = model.clear
    if clear.shape[0] == 0:
        return False
    length = front + rear
    piece = length / N_DISCS
    r = math.sqrt((0.5 * piece) ** 2 + b * b) + sweep
    g = model.clear_grid
    x0, y0, h, gc, gs = g[0], g[1], g[2], g[3], g[4]
    # The pose in the grid's (turned) coordinates; for unturned axes (1, 0) the same numbers.
    u, v = gc * x + gs * y, gc * y - gs * x
    cu, su = gc * c + gs * s, gc * s - gs * c
    ny, nx = clear.shape
    for k in range(N_DISCS):
        t = -rear + (k + 0.5) * piece
        i = int(math.floor((u + cu * t - x0) / h))
        j = int(math.floor((v + su * t - y0) / h))
        if i < 0 or i >= nx or j < 0 or j >= ny or clear[j, i] <= r:
            return False
    return True


@njit(cache=True)
def _segment_hits_box(x0: float, y0: float, x1: float, y1: float, a: float, b: float) -> bool:
    """Does the segment meet the closed box [-a, a] x [-b, b]? (Liang-Barsky clipping.)"""
    dx = x1 - x0
    dy = y1 - y0
    t0 = 0.0
    t1 = 1.0
    for k in range(4):
        if k == 0:
            p, q = -dx, x0 + a
        elif k == 1:
            p, q = dx, a - x0
        elif k == 2:
            p, q = -dy, y0 + b
        else:
            p, q = dy, b - y0
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            t = q / p
            if p < 0.0:
                if t > t1:
                    return False
                if t > t0:
                    t0 = t
            else:
                if t < t0:
                    return False
                if t < t1:
                    t1 = t
    return True


@njit(cache=True)
def point_in_polygon(verts: np.ndarray, start: int, stop: int, px: float, py: float) -> bool:
    """Crossing-number test of a point against polygon ``verts[start:stop]``."""
    inside = False
    j = stop - 1
    for i in range(start, stop):
        xi, yi = verts[i, 0], verts[i, 1]
        xj, yj = verts[j, 0], verts[j, 1]
        if (yi > py) != (yj > py):
            xc = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < xc:
                inside = not inside
        j = i
    return inside


@njit(cache=True, inline="always")
def rect_frame(x: float, y: float, yaw: float, rear: float, front: float, b: float):
    """The rectangle reaching ``rear`` behind and ``front`` ahead of the pose, ``b`` to each side:
    its half length, cos and sin of the heading, centre, and its bounding box's half extents."""
    a = 0.5 * (front + rear)
    off = 0.5 * (front - rear)
    c = math.cos(yaw)
    s = math.sin(yaw)
    cx = x + c * off
    cy = y + s * off
    return a, c, s, cx, cy, abs(c) * a + abs(s) * b, abs(s) * a + abs(c) * b


@njit(cache=True, inline="always")
def edge_meets_rect(x0: float, y0: float, x1: float, y1: float, cx: float, cy: float, c: float, s: float,
                    a: float, b: float) -> bool:  # fmt: skip
    """Does the segment (x0, y0)-(x1, y1) meet the rectangle of centre (cx, cy), heading (c, s),
    half length ``a`` and half width ``b``? (The segment in the rectangle's frame, clipped.)"""
    ux, uy, vx, vy = x0 - cx, y0 - cy, x1 - cx, y1 - cy
    return _segment_hits_box(c * ux + s * uy, -s * ux + c * uy, c * vx + s * vy, -s * vx + c * vy, a, b)


@njit(cache=True)
def rect_collides(model: CollisionModel, x: float, y: float, yaw: float, grow: float) -> bool:
    """Does the body at pose (x, y, yaw), grown by ``grow`` on every side, collide?"""
    rear = model.body[0] + grow
    front = model.body[1] + grow
    b = model.body[2] + grow
    a, c, s, cx, cy, ex, ey = rect_frame(x, y, yaw, rear, front, b)
    bd = model.bounds
    if cx - ex < bd[0] or cx + ex > bd[1] or cy - ey < bd[2] or cy + ey > bd[3]:
        return True
    if _quick_free(model, x, y, c, s, rear, front, b):
        return False
    gx0 = model.grid[0]
    gy0 = model.grid[1]
    cell = model.grid[2]
    nx = model.grid_shape[0]
    ny = model.grid_shape[1]
    i0 = max(0, int(math.floor((cx - ex - gx0) / cell)))
    i1 = min(nx - 1, int(math.floor((cx + ex - gx0) / cell)))
    j0 = max(0, int(math.floor((cy - ey - gy0) / cell)))
    j1 = min(ny - 1, int(math.floor((cy + ey - gy0) / cell)))
    edges = model.edges
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cid = j * nx + i
            for k in range(model.cell_edge_start[cid], model.cell_edge_start[cid + 1]):
                e = model.cell_edges[k]
                # An edge listed in several cells is tested once, in the first of them that this
                # query visits; the rectangle's bounding box rejects most edges before rotating.
                ex0 = min(edges[e, 0], edges[e, 2])
                ey0 = min(edges[e, 1], edges[e, 3])
                if (max(i0, int(math.floor((ex0 - gx0) / cell))) != i
                        or max(j0, int(math.floor((ey0 - gy0) / cell))) != j):  # fmt: skip
                    continue
                if (ex0 > cx + ex or ey0 > cy + ey or max(edges[e, 0], edges[e, 2]) < cx - ex
                        or max(edges[e, 1], edges[e, 3]) < cy - ey):  # fmt: skip
                    continue
                if edge_meets_rect(edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3], cx, cy, c, s, a, b):
                    return True
    # No edge meets the rectangle: it is wholly inside or wholly outside each polygon.
    i = int(math.floor((cx - gx0) / cell))
    j = int(math.floor((cy - gy0) / cell))
    if i < 0 or i >= nx or j < 0 or j >= ny:
        return False
    cid = j * nx + i
    for k in range(model.cell_poly_start[cid], model.cell_poly_start[cid + 1]):
        p = model.cell_polys[k]
        bb = model.poly_bbox[p]
        inside_box = bb[0] <= cx <= bb[2] and bb[1] <= cy <= bb[3]
        lo, hi = model.poly_start[p], model.poly_start[p + 1]
        if inside_box and point_in_polygon(model.verts, lo, hi, cx, cy):
            return True
    return False


@njit(cache=True)
def pose_free(model: CollisionModel, x: float, y: float, yaw: float) -> bool:
    """Is the body (plus the safety margin) at this pose collision-free and inside the bounds?"""
    return not rect_collides(model, x, y, yaw, model.body[3])


@njit(cache=True)
def body_travel(model: CollisionModel, kappa: float, s: float) -> float:
    """Longest path any point of the (margin-grown) body travels on the arc (kappa, s) [m].

    A body point at distance rho from the turning centre travels |s| * |kappa| * rho; the
    farthest corner gives rho^2 = (1/|kappa| + half width)^2 + reach^2.
    """
    return grown_travel(model, kappa, s, model.body[3])


@njit(cache=True)
def grown_travel(model: CollisionModel, kappa: float, s: float, grow: float) -> float:
    """:func:`body_travel` of the body grown by ``grow`` (not the margin) on every side: how far
    a corner of a sample's grown rectangle moves, which is what its room to the bounds must allow."""
    reach = max(model.body[0], model.body[1]) + grow
    half = model.body[2] + grow
    k = abs(kappa)
    return abs(s) * math.sqrt((1.0 + k * half) ** 2 + (k * reach) ** 2)


@njit(cache=True)
def _sweep_quick_free(
    model: CollisionModel, x: float, y: float, yaw: float, grow: float, travel: float, kappa: float,
    step: float,
) -> bool:  # fmt: skip
    """Does one look-up prove the whole motion (kappa, step) free? Every sample's grown rectangle
    lies in the start's discs grown by ``travel`` (no point of the body axis moves farther), and
    in the bounds less the travel of the grown rectangle's corners (:func:`grown_travel`)."""
    rear = model.body[0] + grow
    front = model.body[1] + grow
    b = model.body[2] + grow
    a, c, s, cx, cy, ex, ey = rect_frame(x, y, yaw, rear, front, b)
    bd = model.bounds
    if bd[0] > -np.inf or bd[1] < np.inf or bd[2] > -np.inf or bd[3] < np.inf:
        edge = grown_travel(model, kappa, step, grow)
        ex += edge
        ey += edge
        if cx - ex < bd[0] or cx + ex > bd[1] or cy - ey < bd[2] or cy + ey > bd[3]:
            return False
    return _quick_free(model, x, y, c, s, rear, front, b, travel)


@njit(cache=True)
def motion_samples(model: CollisionModel, kappa: float, s: float):
    """How :func:`motion_free` tests the arc (kappa, s): the body travel, the number of samples
    and the growth of each sample's rectangle (margin plus half the travel between samples)."""
    travel = body_travel(model, kappa, s)
    n = max(1, int(math.ceil(travel / model.resolution - 1e-12)))
    return travel, n, model.body[3] + 0.5 * travel / n


@njit(cache=True, inline="always")
def _between_free(model: CollisionModel, x: float, y: float, yaw: float, kappa: float, ds: float, n: int,
                  grow: float) -> bool:  # fmt: skip
    """Are the ``n - 1`` samples between a motion's ends (steps of ``ds``) free, each rectangle grown
    by ``grow``? (Inlined: no call, so no reference counting, in the hot callers.)"""
    px, py, pyaw = x, y, yaw
    for _ in range(n - 1):
        px, py, pyaw = arc_step(px, py, pyaw, kappa, ds)
        if rect_collides(model, px, py, pyaw, grow):
            return False
    return True


@njit(cache=True)
def motion_free_from(
    model: CollisionModel, x: float, y: float, yaw: float, kappa: float, s: float, start_grow: float
) -> bool:
    """:func:`motion_free` (the same answer) for a search that has tested the start pose before.

    ``start_grow`` is the growth with which the start's rectangle is known free (-1: unknown); the
    start is tested again only if this motion grows more. Where the end is free, one rectangle
    test at the start usually replaces the samples: a sample's rectangle grown by ``grow`` is its
    margin-grown body (whose points move at most ``travel``, :func:`body_travel`) plus a square of
    half-side ``grow - margin``, turned; so the start's rectangle grown by ``margin + travel +
    sqrt(2) (grow - margin)`` holds every sample's.
    """
    travel, n, grow = motion_samples(model, kappa, s)
    if _sweep_quick_free(model, x, y, yaw, grow, travel, kappa, s):
        return True
    ex, ey, eyaw = arc_step(x, y, yaw, kappa, s)
    if rect_collides(model, ex, ey, eyaw, grow):
        return False
    margin = model.body[3]
    if not rect_collides(model, x, y, yaw, margin + travel + math.sqrt(2.0) * (grow - margin)):
        return True
    if grow > start_grow and rect_collides(model, x, y, yaw, grow):
        return False
    return _between_free(model, x, y, yaw, kappa, s / n, n, grow)


@njit(cache=True)
def motion_free(
    model: CollisionModel, x: float, y: float, yaw: float, kappa: float, s: float, start_free: bool = False
) -> bool:
    """Is the whole swept footprint of the arc (kappa, s) from this pose free? (module docstring).

    ``start_free`` says the start's grown rectangle is already known free: in a run of equal
    motions each one's start is the previous one's end, tested with the same growth.
    """
    travel, n, grow = motion_samples(model, kappa, s)
    if _sweep_quick_free(model, x, y, yaw, grow, travel, kappa, s):
        return True
    return motion_exact(model, x, y, yaw, kappa, s, start_free, n, grow)


@njit(cache=True)
def arcs_free(model: CollisionModel, poses: np.ndarray, kappa: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Is each arc (``kappa[i]``, signed length ``s[i]``) from ``poses[i]`` free (:func:`motion_free`)?"""
    out = np.empty(s.shape[0], dtype=np.bool_)
    for i in range(s.shape[0]):
        out[i] = motion_free(model, poses[i, 0], poses[i, 1], poses[i, 2], kappa[i], s[i])
    return out


@njit(cache=True)
def motion_exact(
    model: CollisionModel, x: float, y: float, yaw: float, kappa: float, s: float, start_free: bool, n: int,
    grow: float,
) -> bool:
    """:func:`motion_free` without its quick accept (``n`` and ``grow`` from :func:`motion_samples`)."""
    # The end is likeliest to collide: test it first, then the start and the samples between.
    ex, ey, eyaw = arc_step(x, y, yaw, kappa, s)
    if rect_collides(model, ex, ey, eyaw, grow) or (not start_free and rect_collides(model, x, y, yaw, grow)):
        return False
    return _between_free(model, x, y, yaw, kappa, s / n, n, grow)


@njit(cache=True)
def quick_reach(model: CollisionModel, x: float, y: float, yaw: float, grow: float):
    """How far the clearance field proves the body free to travel from this pose [m]: (reach,
    room). Any sweep in which no point of the body axis travels ``reach`` or farther, and no
    corner of the ``grow``-grown rectangle ``room`` or farther, passes :func:`_sweep_quick_free`:
    ``reach`` is the least, over the discs, of clearance less radius (0 where nothing is proven),
    ``room`` the least room between the rectangle's bounding box and the bounds (inf without)."""
    clear = model.clear
    if clear.shape[0] == 0:
        return 0.0, 0.0
    rear = model.body[0] + grow
    front = model.body[1] + grow
    b = model.body[2] + grow
    a, c, s, cx, cy, ex, ey = rect_frame(x, y, yaw, rear, front, b)
    bd = model.bounds
    room = min(cx - ex - bd[0], bd[1] - cx - ex, cy - ey - bd[2], bd[3] - cy - ey)
    reach = np.inf
    piece = (front + rear) / N_DISCS
    r = math.sqrt((0.5 * piece) ** 2 + b * b)
    g = model.clear_grid
    x0, y0, h, gc, gs = g[0], g[1], g[2], g[3], g[4]
    u, v = gc * x + gs * y, gc * y - gs * x  # as in _quick_free
    cu, su = gc * c + gs * s, gc * s - gs * c
    ny, nx = clear.shape
    for k in range(N_DISCS):
        t = -rear + (k + 0.5) * piece
        i = int(math.floor((u + cu * t - x0) / h))
        j = int(math.floor((v + su * t - y0) / h))
        if i < 0 or i >= nx or j < 0 or j >= ny:
            return 0.0, room
        reach = min(reach, clear[j, i] - r)
    return max(reach, 0.0), room


@njit(cache=True)
def _poses_free(model: CollisionModel, poses: np.ndarray) -> np.ndarray:
    model = borrowed(model)  # read-only: no reference counting per pose (borrowed.py)
    out = np.empty(poses.shape[0], dtype=np.bool_)
    for i in range(poses.shape[0]):
        out[i] = pose_free(model, poses[i, 0], poses[i, 1], poses[i, 2])
    return out


class CollisionChecker:
    """Validity checking for one scenario: "is this pose free", "is this motion free".

    Planners receive a checker and never see the obstacles themselves.

    Parameters
    ----------
    obstacles : sequence of (n_i, 2) arrays
        Obstacle polygons.
    vehicle : Vehicle
        The car.
    bounds : (xmin, xmax, ymin, ymax), optional
        Region the body must stay in.
    margin : float
        Safety margin around the body [m].
    resolution : float
        Swept-motion resolution [m] (see module docstring).
    clearance : bool
        Build the quick accept's clearance field (see :func:`build_model`).
    field_box : (xmin, xmax, ymin, ymax) or (4, 2) corners, optional
        Where the body can be; limits the clearance field (see :func:`build_model`).

    Examples
    --------
    >>> import numpy as np
    >>> from parkplan.geometry.vehicle import Vehicle
    >>> box = np.array([[3.0, -1.0], [4.0, -1.0], [4.0, 1.0], [3.0, 1.0]])
    >>> checker = CollisionChecker([box], Vehicle())
    >>> bool(checker.pose_free(np.array([0.0, 0.0, 0.0]))[0])
    False
    >>> bool(checker.pose_free(np.array([-3.0, 0.0, 0.0]))[0])
    True
    """

    def __init__(
        self,
        obstacles: Sequence[np.ndarray],
        vehicle: Vehicle,
        bounds: tuple[float, float, float, float] | None = None,
        margin: float = 0.0,
        resolution: float = 0.05,
        clearance: bool = True,
        field_box: FieldBox | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.model = build_model(obstacles, vehicle, bounds, margin, resolution, clearance=clearance,
                                 field_box=field_box)  # fmt: skip

    def pose_free(self, poses: np.ndarray) -> np.ndarray:
        """Boolean array: which of the poses (N, 3) are collision-free."""
        poses = np.ascontiguousarray(np.atleast_2d(np.asarray(poses, dtype=float)))
        return _poses_free(self.model, poses)

    def motion_free(
        self, pose: np.ndarray, steer: float, direction: int, length: float | None = None
    ) -> bool:
        """Is the motion of ``length`` (default: one step) from ``pose`` collision-free?"""
        s = direction * (self.vehicle.step if length is None else length)
        kappa = math.tan(steer) / self.vehicle.wheelbase
        return bool(motion_free(self.model, float(pose[0]), float(pose[1]), float(pose[2]), kappa, s))
