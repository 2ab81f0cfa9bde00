"""Property tests (hypothesis) on repair and rasterisation."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from farmcover.field.raster import fraction_map, rasterize
from farmcover.field.repair import Dropped, repair_polygonal

coord = st.floats(min_value=0.0, max_value=50.0, allow_nan=False, allow_infinity=False)
# for rasterisation, vertices on a 1 cm lattice: with vertices 1e-38 apart GEOS's own overlay (the oracle
# below) loses area that contains_xy still sees
coord_cm = st.integers(min_value=0, max_value=5000).map(lambda v: v / 100.0)
ring_cm = st.lists(st.tuples(coord_cm, coord_cm), min_size=3, max_size=9)
ring = st.lists(st.tuples(coord, coord), min_size=3, max_size=9)


@settings(max_examples=150, deadline=None)
@given(shell=ring, hole=st.one_of(st.none(), ring))
@example(shell=[(0.0, 0.0), (0.0, 2.2250738585072014e-308), (1.0, 0.0)], hole=None)  # a subnormal sliver
def test_repair_gives_valid_polygonal_output(shell, hole) -> None:
    geom = shapely.Polygon(shell, [hole] if hole else None)
    try:
        out, notes, change = repair_polygonal(geom, "prop")
    except Dropped:
        return  # nothing with an area was left: reported as dropped, never a broken geometry
    assert out.geom_type in ("Polygon", "MultiPolygon")
    assert shapely.is_valid(out) and out.area > 0
    assert change >= 0
    for part in shapely.get_parts(out):
        assert part.exterior.is_ccw  # exteriors counter-clockwise
        assert all(not r.is_ccw for r in part.interiors)  # holes clockwise
    if shapely.is_valid(geom):
        assert out.area == pytest.approx(geom.area, rel=1e-9)
        assert all("re-oriented" in n for n in notes)  # a valid input is only re-oriented


def _field(shell) -> object:
    try:
        return repair_polygonal(shapely.Polygon(shell), "prop")[0]
    except Dropped:
        return None


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    shell=ring_cm,
    cell=st.floats(min_value=0.5, max_value=6.0),
    rule=st.sampled_from(["centre", "fraction"]),
    min_fraction=st.floats(min_value=0.05, max_value=1.0),
)
def test_raster_cells_lie_in_field_and_area_matches(shell, cell, rule, min_fraction) -> None:
    geom = _field(shell)
    if geom is None or geom.area < 1e-6:
        return
    mask, x0, y0 = rasterize(geom, cell, rule, min_fraction)
    rows, cols = np.indices(mask.shape)
    xl = x0 + cols.ravel() * cell
    yt = y0 - rows.ravel() * cell
    boxes = shapely.box(xl, yt - cell, xl + cell, yt)
    inside = shapely.area(shapely.intersection(geom, boxes)) / (cell * cell)
    m = mask.ravel()
    if rule == "centre":
        # every covered cell's centre (computed as FieldGrid.cell_to_xy does) is strictly inside the field
        xc = x0 + (cols.ravel()[m] + 0.5) * cell
        yc = y0 - (rows.ravel()[m] + 0.5) * cell
        assert shapely.contains_xy(geom, xc, yc).all()
    else:
        assert (inside[m] >= min_fraction - 1e-6).all()
        assert (inside[~m] < min_fraction + 1e-6).all()
    # area agrees with cells × cell area within the boundary band (cells the boundary passes through)
    band = shapely.intersects(geom.boundary, boxes)
    assert not (m & (inside == 0)).any()  # a covered cell always overlaps the field
    assert abs(m.sum() * cell * cell - geom.area) <= band.sum() * cell * cell + 1e-6
    # the fraction kernel's shares equal shapely's intersection areas
    frac = fraction_map(geom, x0, y0, cell, *mask.shape).ravel()
    np.testing.assert_allclose(frac, inside, atol=1e-5)
    # cells away from the boundary are decided exactly
    interior = ~band
    np.testing.assert_array_equal(m[interior], inside[interior] > 0.5)
