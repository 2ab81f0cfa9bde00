"""Rasterisation of a polygonal field (metres) into a cell mask.

Cell ``[r, c]`` spans ``x0 + c·s … x0 + (c+1)·s`` and ``y0 − (r+1)·s … y0 − r·s`` (row 0 at the north edge),
with ``x0, y0`` the west and north edges of the geometry's bounding box. Two rules:

``centre``
    a cell is in when its centre lies strictly inside the geometry (a centre exactly on the boundary is out;
    holes are outside). Computed by an even-odd scanline through the cell centres (numba), with cells whose
    centre lies within 1e-7 cells of the boundary decided exactly by ``shapely.contains_xy``.
``fraction``
    a cell is in when the share of its area inside the geometry is at least ``min_fraction``. Cells not
    touched by the boundary are wholly in or out (decided by their centre); cells the boundary passes
    through get their exact share from ``shapely.intersection``.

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
    need = math.ceil(max(h, cell_size_m) / cell_size_m - 1e-9) * math.ceil(
        max(w, cell_size_m) / cell_size_m - 1e-9
    )
    if need > max_cells:
        fit = math.sqrt(max(w, 1e-9) * max(h, 1e-9) / max_cells)
        raise LimitExceededError(
            f"{label}: {w:,.0f} m × {h:,.0f} m at {cell_size_m:g} m cells needs {need:,} cells, more than "
            f"the limit of {max_cells:,}; use cells of at least {fit:.3g} m, or raise field.max_cells in the "
            "scenario (--max-cells for 'farmcover field info')"
        )
    return grid_shape(bounds, cell_size_m)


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
def _touched(edges, x0, y0, s, rows, cols, out):
    # every cell an edge passes through or touches (a superset is fine: these get an exact share)
    for e in range(edges.shape[0]):
        ua = (edges[e, 0] - x0) / s
        va = (y0 - edges[e, 1]) / s
        ub = (edges[e, 2] - x0) / s
        vb = (y0 - edges[e, 3]) / s
        steps = math.ceil(max(abs(ub - ua), abs(vb - va))) + 1
        for i in range(steps):
            t0 = i / steps
            t1 = (i + 1) / steps
            pu0 = ua + t0 * (ub - ua)
            pu1 = ua + t1 * (ub - ua)
            pv0 = va + t0 * (vb - va)
            pv1 = va + t1 * (vb - va)
            c0 = max(0, math.floor(min(pu0, pu1) - 1e-9))
            c1 = min(cols - 1, math.floor(max(pu0, pu1) + 1e-9))
            r0 = max(0, math.floor(min(pv0, pv1) - 1e-9))
            r1 = min(rows - 1, math.floor(max(pv0, pv1) + 1e-9))
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    out[r, c] = True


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


def fraction_map(geom: Any, x0: float, y0: float, s: float, rows: int, cols: int) -> NDArray[np.float32]:
    """Share of each cell's area inside ``geom`` (0…1); exact on boundary cells."""
    import shapely

    frac = centre_mask(geom, x0, y0, s, rows, cols).astype(np.float32)
    edges = _edges(geom)
    if edges.shape[0] == 0:
        return frac
    touched = np.zeros((rows, cols), dtype=np.bool_)
    _touched(edges, float(x0), float(y0), float(s), rows, cols, touched)
    rr, cc = np.nonzero(touched)
    if rr.size == 0:
        return frac
    # clip to bands of rows, then to one strip per row: each intersection stays small even for large fields
    starts = np.flatnonzero(np.r_[True, rr[1:] != rr[:-1]])
    ends = np.r_[starts[1:], rr.size]
    area = s * s
    xmax = x0 + cols * s
    band_rows = 32
    band_id = -1
    band: Any = None
    for a, b in zip(starts, ends, strict=True):
        r = int(rr[a])
        if r // band_rows != band_id:
            band_id = r // band_rows
            btop = y0 - band_id * band_rows * s
            band = shapely.clip_by_rect(geom, x0, btop - band_rows * s, xmax, btop)
        ytop = y0 - r * s
        strip = shapely.clip_by_rect(band, x0, ytop - s, xmax, ytop)
        if shapely.is_empty(strip):
            frac[r, cc[a:b]] = 0.0
            continue
        xl = x0 + cc[a:b] * s
        boxes = shapely.box(xl, ytop - s, xl + s, ytop)
        frac[r, cc[a:b]] = np.clip(shapely.area(shapely.intersection(strip, boxes)) / area, 0.0, 1.0)
    return frac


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
    frac = fraction_map(geom_m, x0, y0, cell_size_m, rows, cols)
    return frac >= (min_fraction - 1e-6), x0, y0
