"""The repair pipeline on hand-made geometries with hand-computed areas."""

from __future__ import annotations

import re

import pytest
import shapely

from farmcover.errors import FieldImportError
from farmcover.field.repair import Dropped, repair_polygonal


def test_valid_polygon_is_only_oriented() -> None:
    cw = shapely.Polygon([(0, 0), (0, 10), (10, 10), (10, 0)])  # clockwise shell
    out, notes, change = repair_polygonal(cw, "cw")
    assert notes == [] and change == 0.0
    assert out.exterior.is_ccw and out.area == 100.0


def test_hole_sticking_out_is_clipped_and_area_change_reported() -> None:
    # shell 10×10 = 100; hole 4×2 = 8, half of it outside the shell. Planar input area: 100 − 8 = 92.
    # Repaired: 100 − 4 = 96, a change of 4/92 = 4.35 %.
    g = shapely.Polygon([(0, 0), (10, 0), (10, 10), (0, 10)], [[(8, 4), (12, 4), (12, 6), (8, 6)]])
    out, notes, change = repair_polygonal(g, "f")
    assert out.area == pytest.approx(96.0)
    assert change == pytest.approx(4 / 92)
    assert any(n.startswith("invalid geometry") for n in notes)
    assert "area changed by 4.35% in repair" in notes


def test_bow_tie_keeps_both_lobes() -> None:
    out, notes, _ = repair_polygonal(shapely.from_wkt("POLYGON((0 0,4 4,4 0,0 4,0 0))"), "bow")
    assert out.geom_type == "MultiPolygon" and out.area == pytest.approx(8.0)  # two triangles of 4
    assert "Self-intersection" in notes[0]


def test_zero_area_parts_are_dropped() -> None:
    square = shapely.box(0, 0, 1, 1)
    sliver = shapely.Polygon([(5, 5), (6, 6), (7, 7)])  # collinear: no area
    out, notes, _ = repair_polygonal(shapely.MultiPolygon([square, sliver]), "m")
    assert out.geom_type == "Polygon" and out.area == 1.0
    assert any("non-polygonal" in n or "zero-area" in n for n in notes)


def test_lines_points_and_empties_are_dropped() -> None:
    for geom, why in (
        (None, "empty geometry"),
        (shapely.Polygon(), "empty geometry"),
        (shapely.LineString([(0, 0), (1, 1)]), "not polygonal (LineString)"),
        (shapely.Polygon([(0, 0), (1, 1), (2, 2), (0, 0)]), "zero area after repair"),
    ):
        with pytest.raises(Dropped, match=re.escape(why)):
            repair_polygonal(geom, "x")


def test_collection_keeps_polygons() -> None:
    gc = shapely.GeometryCollection([shapely.box(0, 0, 2, 2), shapely.Point(5, 5)])
    out, notes, _ = repair_polygonal(gc, "gc")
    assert out.area == 4.0 and "dropped 1 non-polygonal part(s)" in notes


def test_z_is_dropped() -> None:
    out, _, _ = repair_polygonal(shapely.from_wkt("POLYGON Z ((0 0 5, 1 0 5, 1 1 5, 0 0 5))"), "z")
    assert not out.has_z


def test_unrepairable_names_the_feature(monkeypatch: pytest.MonkeyPatch) -> None:
    # GEOS's make_valid always succeeds on real input; simulate a geometry that stays invalid
    monkeypatch.setattr(shapely, "is_valid", lambda g: False)
    with pytest.raises(FieldImportError, match=r"farm\.kml: feature 'North'"):
        repair_polygonal(shapely.box(0, 0, 1, 1), "farm.kml: feature 'North'")


def test_hole_wound_like_shell_is_reported_and_reoriented() -> None:
    shell = [(0, 0), (10, 0), (10, 10), (0, 10)]  # ccw
    hole = [(2, 2), (4, 2), (4, 4), (2, 4)]  # ccw too
    out, notes, change = repair_polygonal(shapely.Polygon(shell, [hole]), "h")
    assert notes == ["1 hole(s) wound like their shell (re-oriented)"] and change == 0.0
    assert out.exterior.is_ccw and not out.interiors[0].is_ccw and out.area == 96.0
