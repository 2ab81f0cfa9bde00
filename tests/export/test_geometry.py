"""Field outline from free cells, ring orientation helpers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from farmcover.export.geometry import field_outline_m, polygons, signed_area
from farmcover.field import inline_grid


@settings(max_examples=80, deadline=None)
@given(mask=arrays(bool, st.tuples(st.integers(1, 14), st.integers(1, 14))))
def test_outline_from_runs_equals_union_of_cells(mask: np.ndarray) -> None:
    h, w = mask.shape
    blocked = [(int(r), int(c)) for r, c in np.argwhere(mask)]
    grid = inline_grid(h, w, blocked=blocked, cell_size_m=4.0, origin_lonlat=(5.66, 51.99))
    ours = field_outline_m(grid)
    if grid.n_free == 0:
        assert ours.is_empty
        return
    reference = grid.outline_m()  # one box per free cell
    assert ours.symmetric_difference(reference).area < 1e-6
    assert abs(ours.area - 16.0 * grid.n_free) < 1e-6


def test_outline_of_a_full_grid_is_one_rectangle() -> None:
    grid = inline_grid(300, 200, cell_size_m=5.0, origin_lonlat=(5.66, 51.99))
    (poly,) = polygons(field_outline_m(grid))
    assert len(poly.exterior.coords) == 5 and poly.area == 300 * 200 * 25.0


def test_signed_area_is_positive_counter_clockwise() -> None:
    ccw = np.array([(0, 0), (2, 0), (2, 1), (0, 1), (0, 0)], dtype=float)
    assert signed_area(ccw) == 2.0
    assert signed_area(ccw[::-1]) == -2.0
