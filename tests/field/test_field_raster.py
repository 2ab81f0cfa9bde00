"""Rasterisation: tiny hand-drawn cases for each cell rule (rasterio-style), the size cap, speed."""

from __future__ import annotations

import time

import numpy as np
import pytest
import shapely

from farmcover.errors import LimitExceededError
from farmcover.field.raster import fraction_map, rasterize

# Right triangle (0,0)-(4,0)-(0,4) on 1 m cells. Cell [r, c] has centre (c+0.5, 3.5-r): inside iff
# x + y < 4, i.e. c < r; on the hypotenuse (c == r) the centre lies exactly on the boundary.
TRIANGLE = shapely.Polygon([(0, 0), (4, 0), (0, 4)])
BELOW = np.tril(np.ones((4, 4), dtype=bool), k=-1)  # c < r
DIAG = np.eye(4, dtype=bool)


def test_centre_rule_triangle_excludes_centres_on_the_boundary() -> None:
    mask, x0, y0 = rasterize(TRIANGLE, 1.0, "centre")
    assert (x0, y0) == (0.0, 4.0)
    np.testing.assert_array_equal(mask, BELOW)


def test_fraction_rule_triangle() -> None:
    # cells below the diagonal are whole (1), diagonal cells are cut in half (0.5), the rest empty (0)
    frac = fraction_map(TRIANGLE, 0.0, 4.0, 1.0, 4, 4)
    np.testing.assert_allclose(frac, BELOW * 1.0 + DIAG * 0.5, atol=1e-6)
    half, _, _ = rasterize(TRIANGLE, 1.0, "fraction", min_fraction=0.5)
    np.testing.assert_array_equal(half, BELOW | DIAG)
    more, _, _ = rasterize(TRIANGLE, 1.0, "fraction", min_fraction=0.51)
    np.testing.assert_array_equal(more, BELOW)


def test_square_with_hole_both_rules() -> None:
    g = shapely.Polygon([(0, 0), (4, 0), (4, 4), (0, 4)], [[(1, 1), (3, 1), (3, 3), (1, 3)]])
    ring = np.ones((4, 4), dtype=bool)
    ring[1:3, 1:3] = False
    for rule in ("centre", "fraction"):
        mask, _, _ = rasterize(g, 1.0, rule)  # type: ignore[arg-type]
        np.testing.assert_array_equal(mask, ring)


def test_edge_through_cell_centres() -> None:
    # a 3 m square shifted by half a cell: its west and south edges pass through cell centres
    g = shapely.box(0.5, 0.5, 3.5, 3.5)
    mask, x0, y0 = rasterize(g, 1.0, "centre", bounds=(0, 0, 4, 4))
    assert (x0, y0) == (0.0, 4.0)
    # centres with x or y equal to 0.5 or 3.5 lie on an edge and are out; only (1.5|2.5, 1.5|2.5) are in
    expected = np.zeros((4, 4), dtype=bool)
    expected[1:3, 1:3] = True
    np.testing.assert_array_equal(mask, expected)
    frac = fraction_map(g, 0.0, 4.0, 1.0, 4, 4)
    assert frac[0, 0] == pytest.approx(0.25) and frac[1, 0] == pytest.approx(0.5)
    assert frac[1, 1] == pytest.approx(1.0)


def test_multipolygon_parts_and_grid_origin() -> None:
    g = shapely.MultiPolygon([shapely.box(100, 200, 102, 202), shapely.box(106, 200, 108, 202)])
    mask, x0, y0 = rasterize(g, 2.0, "centre")
    assert (x0, y0) == (100.0, 202.0)
    np.testing.assert_array_equal(mask, [[True, False, False, True]])


def test_cap_refuses_before_allocating() -> None:
    g = shapely.box(0, 0, 10_000, 10_000)
    t = time.perf_counter()
    with pytest.raises(LimitExceededError) as exc:
        rasterize(g, 0.01, "centre", max_cells=4_000_000)
    assert time.perf_counter() - t < 0.1
    msg = str(exc.value)
    assert "1,000,000,000,000 cells" in msg and "4,000,000" in msg and "field.max_cells" in msg
    assert "at least 5 m" in msg  # sqrt(1e8 m² / 4e6) = 5 m cells would fit
    mask, _, _ = rasterize(g, 5.0, "centre", max_cells=4_000_000)
    assert mask.shape == (2000, 2000) and mask.all()


def test_one_square_km_at_one_metre_is_fast() -> None:
    g = shapely.box(0, 0, 1000, 1000).difference(shapely.Point(500, 500).buffer(100))
    rasterize(g, 50.0, "centre")  # compile / load the numba cache
    times = []
    for _ in range(3):
        t = time.perf_counter()
        mask, _, _ = rasterize(g, 1.0, "centre")
        times.append(time.perf_counter() - t)
    assert mask.shape == (1000, 1000)
    assert abs(int(mask.sum()) - g.area) < 4 * 1000  # within the boundary band
    assert sorted(times)[1] < 0.5, times  # measured ≈ 0.01 s
