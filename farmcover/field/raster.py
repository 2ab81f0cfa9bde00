"""Rasterisation of a polygonal field (metres) into a cell mask.

Cell ``[r, c]`` spans ``x0 + c·s … x0 + (c+1)·s`` and ``y0 − (r+1)·s … y0 − r·s`` (row 0 at the north edge),
with ``x0, y0`` the west and north edges of the geometry's bounding box. Two rules:

``centre``
    a cell is in when its centre lies strictly inside the geometry (a centre exactly on the boundary is out;
    holes are outside). Computed by an even-odd scanline through the cell centres (numba), with cells whose
    centre lies within 1e-7 cells of the boundary decided exactly by ``shapely.contains_xy``.
``fraction``
    a cell is in when the share of its area inside the geometry is at least ``min_fraction``. The share is
    computed exactly for every cell in one pass per row (numba): see ``_coverage``.

A grid over ``max_cells`` cells is refused before anything is allocated.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numba
import numpy as np
from numpy.typing import NDArray

from farmcover.errors import LimitExceededError

CellRule = Literal["centre", "fraction"]
_EPS_CELLS = 1e-7


def grid_shape(bounds: tuple[float, float, float, float], cell_size_m: float) -> tuple[int, int]:
    """``(rows, cols)`` of the grid covering ``bounds`` (at least one cell each way)."""
    minx, miny, maxx, maxy = bounds
    rows = max(1, math.ceil((maxy - miny) / cell_size_m - 1e-9))
    cols = max(1, math.ceil((maxx - minx) / cell_size_m - 1e-9))
    return rows, cols


def check_size(
    bounds: tuple[float, float, float, float], cell_size_m: float, max_cells: int, label: str = "field"
) -> tuple[int, int]:
    """Grid shape, or :class:`LimitExceededError` with the needed count when it exceeds ``max_cells``."""
    minx, miny, maxx, maxy = bounds
    if not (cell_size_m > 0 and math.isfinite(cell_size_m)):
        raise LimitExceededError(
            f"{label}: cell size must be a positive number of metres (got {cell_size_m})"
        )
    w, h = maxx - minx, maxy - miny
    if not (math.isfinite(w) and math.isfinite(h)):
        raise LimitExceededError(f"{label}: the field's extent is not finite")
    need = cells_needed(bounds, cell_size_m)
    if need > max_cells:
        fit = fitting_cell_size(bounds, max_cells)
        raise LimitExceededError(
            f"{label}: {w:,.0f} m × {h:,.0f} m at {cell_size_m:g} m cells needs {need:,} cells, more than "
            f"the limit of {max_cells:,}; use cells of at least {fit:.3g} m, or raise field.max_cells in the "
            "scenario (--max-cells for 'farmcover field info')"
        )
    return grid_shape(bounds, cell_size_m)


def cells_needed(bounds: tuple[float, float, float, float], cell_size_m: float) -> int:
    """Cells of the grid covering ``bounds`` at ``cell_size_m`` (computed without allocating anything)."""
    minx, miny, maxx, maxy = bounds
    w, h = maxx - minx, maxy - miny
    rows = math.ceil(max(h, cell_size_m) / cell_size_m - 1e-9)
    cols = math.ceil(max(w, cell_size_m) / cell_size_m - 1e-9)
    return rows * cols


def fitting_cell_size(bounds: tuple[float, float, float, float], max_cells: int) -> float:
    """The smallest cell size (3 significant digits, rounded up) whose grid over ``bounds`` fits max_cells.

    >>> fitting_cell_size((0.0, 0.0, 1000.0, 1000.0), 100)
    100.0
    """
    minx, miny, maxx, maxy = bounds
    size = math.sqrt(max(maxx - minx, 1e-9) * max(maxy - miny, 1e-9) / max_cells)
    for _ in range(200):  # ceil() can leave a few cells over: grow by 0.5% until it fits
        digits = 2 - math.floor(math.log10(size))
        rounded = math.ceil(size * 10**digits - 1e-9) / 10**digits
        if cells_needed(bounds, rounded) <= max_cells:
            return rounded
        size = rounded * 1.005
    return rounded


def _edges(geom: Any) -> NDArray[np.float64]:
    """All ring edges of a polygonal geometry as ``[E, 4]`` (x1, y1, x2, y2)."""
    import shapely

    rings = shapely.get_rings(shapely.get_parts(geom))
    if len(rings) == 0:
        return np.zeros((0, 4))
    coords, ring_idx = shapely.get_coordinates(rings, return_index=True)
    same = ring_idx[1:] == ring_idx[:-1]
    return np.column_stack([coords[:-1][same], coords[1:][same]])


@numba.njit(cache=True)
def _scan_centres(edges, x0, y0, s, rows, cols, out, amb_cells, amb_rows):
    n = edges.shape[0]
    xs = np.empty(n, dtype=np.float64)
    eps = _EPS_CELLS
    for r in range(rows):
        yc = y0 - (r + 0.5) * s
        k = 0
        for e in range(n):
            ya = edges[e, 1]
            yb = edges[e, 3]
            if abs(ya - yc) <= eps * s or abs(yb - yc) <= eps * s:
                amb_rows[r] = True
            if (ya > yc) != (yb > yc):
                t = (yc - ya) / (yb - ya)
                xs[k] = edges[e, 0] + t * (edges[e, 2] - edges[e, 0])
                k += 1
        if k == 0:
            continue
        cross = np.sort(xs[:k])
        for i in range(k):
            u = (cross[i] - x0) / s - 0.5
            c = math.floor(u + 0.5)
            if abs(u - c) <= eps and 0 <= c < cols:
                amb_cells[r, c] = True
        for i in range(0, k - 1, 2):
            ua = (cross[i] - x0) / s - 0.5
            ub = (cross[i + 1] - x0) / s - 0.5
            c0 = max(0, math.floor(ua) + 1)
            c1 = min(cols - 1, math.ceil(ub) - 1)
            for c in range(c0, c1 + 1):
                out[r, c] = True


@numba.njit(cache=True)
def _antiderivative(u: float) -> float:
    # ∫ clamp(v, 0, 1) dv from 0 to u (0 for u ≤ 0)
    if u <= 0.0:
        return 0.0
    if u <= 1.0:
        return 0.5 * u * u
    return u - 0.5


@numba.njit(cache=True)
def _coverage(edges, x0, y0, s, rows, cols, out):
    # Exact share of each cell inside the polygon. For a cell [c, c+1] × [ya, yb] (cell units), the
    # boundary mapped by clamping into the cell keeps its winding number around interior points, so the
    # share is Σ over edges of ∫ (clamp(x, c, c+1) − c) dy along the edge clamped to the row's band:
    # pieces outside the band become horizontal (dy = 0), pieces left of the cell add dy, pieces right of
    # it add nothing, and the rest has a closed form through the antiderivative of clamp.
    n = edges.shape[0]
    diff = np.zeros(cols + 1)
    for r in range(rows):
        ya = -(r + 1.0)
        yb = -float(r)
        diff[:] = 0.0
        for e in range(n):
            x1 = (edges[e, 0] - x0) / s
            y1 = (edges[e, 1] - y0) / s
            x2 = (edges[e, 2] - x0) / s
            y2 = (edges[e, 3] - y0) / s
            if y1 == y2:
                continue
            if max(y1, y2) <= ya or min(y1, y2) >= yb:
                continue
            ta = (ya - y1) / (y2 - y1)
            tb = (yb - y1) / (y2 - y1)
            t0 = max(0.0, min(ta, tb))
            t1 = min(1.0, max(ta, tb))
            px = x1 + t0 * (x2 - x1)
            py = y1 + t0 * (y2 - y1)
            qx = x1 + t1 * (x2 - x1)
            qy = y1 + t1 * (y2 - y1)
            dy = qy - py
            xmin = min(px, qx)
            xmax = max(px, qx)
            c_lo = math.floor(xmin)
            k = min(max(c_lo, 0), cols)
            diff[0] += dy
            diff[k] -= dy
            dx = qx - px
            for c in range(max(c_lo, 0), min(math.floor(xmax), cols - 1) + 1):
                if abs(dx) < 1e-9:
                    out[r, c] += min(max(0.5 * (px + qx) - c, 0.0), 1.0) * dy
                else:
                    out[r, c] += dy / dx * (_antiderivative(qx - c) - _antiderivative(px - c))
        run = 0.0
        for c in range(cols):
            run += diff[c]
            out[r, c] += run


def centre_mask(geom: Any, x0: float, y0: float, s: float, rows: int, cols: int) -> NDArray[np.bool_]:
    """Cells whose centre lies strictly inside ``geom``."""
    import shapely

    out = np.zeros((rows, cols), dtype=np.bool_)
    amb = np.zeros((rows, cols), dtype=np.bool_)
    amb_rows = np.zeros(rows, dtype=np.bool_)
    edges = _edges(geom)
    if edges.shape[0] == 0:
        return out
    _scan_centres(edges, float(x0), float(y0), float(s), rows, cols, out, amb, amb_rows)
    amb[amb_rows, :] = True
    rr, cc = np.nonzero(amb)
    if rr.size:
        shapely.prepare(geom)
        xc = x0 + (cc + 0.5) * s
        yc = y0 - (rr + 0.5) * s
        out[rr, cc] = shapely.contains_xy(geom, xc, yc)
    return out


def fraction_map(
    geom: Any, x0: float, y0: float, s: float, rows: int, cols: int, dtype: Any = np.float32
) -> NDArray[Any]:
    """Exact share of each cell's area inside ``geom`` (0…1)."""
    import shapely

    out = np.zeros((rows, cols), dtype=np.float64)
    edges = _edges(shapely.orient_polygons(geom, exterior_cw=False))
    if edges.shape[0]:
        _coverage(edges, float(x0), float(y0), float(s), rows, cols, out)
    return np.clip(out, 0.0, 1.0).astype(dtype, copy=False)


def rasterize(
    geom_m: Any,
    cell_size_m: float,
    rule: CellRule = "centre",
    min_fraction: float = 0.5,
    max_cells: int = 4_000_000,
    *,
    bounds: tuple[float, float, float, float] | None = None,
    label: str = "field",
) -> tuple[NDArray[np.bool_], float, float]:
    """Cells of ``geom_m`` (a polygonal geometry in metres) under a cell rule.

    Args:
        geom_m: Polygon/MultiPolygon in a metric CRS; holes are outside.
        cell_size_m: cell edge in metres.
        rule: ``"centre"`` (centre strictly inside) or ``"fraction"`` (share inside ≥ ``min_fraction``).
        min_fraction: threshold of the ``fraction`` rule, in (0, 1].
        max_cells: refuse larger grids (before allocating).
        bounds: grid extent ``(minx, miny, maxx, maxy)``; the geometry's bounding box by default.
        label: names the field in messages.

    Returns:
        ``(mask, x0, y0)``: ``bool[rows, cols]`` and the grid's west and north edges.

    Raises:
        LimitExceededError: the grid would have more than ``max_cells`` cells.
    """
    import shapely

    if rule not in ("centre", "fraction"):
        raise ValueError(f"unknown cell rule {rule!r} (centre or fraction)")
    bb = bounds if bounds is not None else shapely.bounds(geom_m)
    b = (float(bb[0]), float(bb[1]), float(bb[2]), float(bb[3]))
    rows, cols = check_size(b, cell_size_m, max_cells, label)
    x0, y0 = b[0], b[3]
    if rule == "centre":
        return centre_mask(geom_m, x0, y0, cell_size_m, rows, cols), x0, y0
    frac = fraction_map(geom_m, x0, y0, cell_size_m, rows, cols, dtype=np.float64)
    return frac >= (min_fraction - 1e-6), x0, y0
