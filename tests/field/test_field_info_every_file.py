"""``farmcover field info`` describes every readable file: all features and areas, with or without a grid."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import shapely
from field_helpers import LON0, feature, square_lonlat, write_geojson

from farmcover.field.model import merge_polygons


def test_every_shared_field_file_is_described(shared_data: Path, run_cli) -> None:
    # 5 of these 18 used to fail with "more than the limit of 4,000,000 cells" instead of a description
    paths = sorted(p for kind in (shared_data / "fields").iterdir() if kind.is_dir() for p in kind.iterdir())
    assert len(paths) >= 18
    no_grid = []
    for p in paths:
        if p.suffix.lower() in (".shx", ".dbf", ".prj", ".cpg", ".md"):
            continue
        code, out, err = run_cli("field", "info", p, "--json")
        assert code == 0, (p, err)
        obj = json.loads(out)
        assert obj["features"] and all(f["area_ha"] > 0 for f in obj["features"]), p
        assert obj["sum_area_ha"] == pytest.approx(sum(f["area_ha"] for f in obj["features"]), abs=1e-3)
        assert 0 < obj["total_area_ha"] <= obj["sum_area_ha"] + 1e-3  # the union merges overlaps
        assert obj["crs_in"] and obj["crs"]
        if obj["grid"] is None:
            ng = obj["no_grid"]
            assert ng["cells_needed"] > ng["max_cells"] == 4_000_000 and ng["fits_cell_size_m"] > 10
            no_grid.append(p.name)
        else:
            assert obj["grid"]["free"] == obj["cells"] > 0
        if p.parent.name == "shapefile" and not p.name.startswith("spen"):
            # register extracts of separate parcels: the union is the sum (parts wound either way must
            # add up, not cancel: a merged union once gave in-10k 2.5 ha instead of 62.6)
            assert obj["total_area_ha"] == pytest.approx(obj["sum_area_ha"], rel=1e-4), p
    assert sorted(no_grid) == [
        "dk-marker-2026-utm32",
        "fiboa-v030-example.json",
        "in-10k-wgs84",
        "isoxmldotnet-generated-with-holes",
        "se-skifte-2023-sweref99tm",
    ]


def test_no_grid_names_a_cell_size_that_fits(shared_data: Path, run_cli) -> None:
    p = shared_data / "fields" / "geojson" / "fiboa-v030-example.json"
    code, out, _ = run_cli("field", "info", p, "--json")
    ng = json.loads(out)["no_grid"]
    assert ng["reason"].startswith(
        f"all {len(json.loads(out)['features'])} features span 96,995 m × 19,367 m"
    )
    code, out, err = run_cli("field", "info", p, "--json", "--cell-size", str(ng["fits_cell_size_m"]))
    assert code == 0, err
    assert json.loads(out)["grid"]["rows"] * json.loads(out)["grid"]["cols"] <= 4_000_000
    code, out, _ = run_cli("field", "info", p, "--cell-size", "10")
    assert code == 0 and "no grid: all" in out and "would fit (--cell-size)" in out
    code, out, _ = run_cli("field", "info", p, "--json", "--feature", "0")
    assert code == 0 and json.loads(out)["grid"]["free"] > 0  # one feature still rasterises


def test_png_without_a_grid_is_one_error(shared_data: Path, tmp_path: Path, run_cli) -> None:
    p = shared_data / "fields" / "geojson" / "fiboa-v030-example.json"
    code, _out, err = run_cli("field", "info", p, "--png", tmp_path / "f.png")
    assert code == 2 and err.count("\n") == 1 and "draw it with --cell-size 21.7 or one feature" in err
    assert list(tmp_path.iterdir()) == []


def test_union_merges_overlaps(tmp_path: Path, run_cli) -> None:
    fc = {
        "type": "FeatureCollection",
        "features": [feature([square_lonlat()], "a"), feature([square_lonlat()], "same again")],
    }
    code, out, _ = run_cli("field", "info", write_geojson(tmp_path / "two.geojson", fc), "--json")
    assert code == 0
    obj = json.loads(out)
    assert obj["sum_area_ha"] == pytest.approx(2 * obj["total_area_ha"], rel=1e-6)


def test_merge_polygons_equals_union_all() -> None:
    # disjoint squares, a chain of overlapping ones, two that only touch along an edge, one with a hole
    boxes = [shapely.box(3 * i, 0, 3 * i + 1, 1) for i in range(200)]
    boxes += [shapely.box(i, 10, i + 1.5, 11) for i in range(20)]
    boxes += [shapely.box(0, 20, 1, 21), shapely.box(1, 20, 2, 21)]
    boxes += [shapely.box(0, 30, 5, 35).difference(shapely.box(1, 31, 2, 32))]
    ours, ref = merge_polygons(boxes), shapely.union_all(boxes)
    assert shapely.is_valid(ours) and ours.geom_type == "MultiPolygon"
    assert shapely.equals(ours, ref) and len(ours.geoms) == len(ref.geoms) == 200 + 1 + 1 + 1


def test_far_apart_features_have_no_grid_but_all_areas(tmp_path: Path, run_cli) -> None:
    far = square_lonlat(100.0, lon0=LON0 + 3.0)  # about 200 km east
    fc = {"type": "FeatureCollection", "features": [feature([square_lonlat()], "a"), feature([far], "b")]}
    code, out, err = run_cli("field", "info", write_geojson(tmp_path / "f.geojson", fc))
    assert code == 0, err
    assert "#0    a" in out and "#1    b" in out and "no grid: all 2 features span" in out


def test_union_area_of_features_wound_either_way_adds_up(tmp_path: Path) -> None:
    # 40 separate squares and two overlapping ones: the overlapping pair is unioned (GEOS winds it
    # clockwise), the others keep their own winding; the union's area must still be the sum
    from farmcover.field.pipeline import read_field

    feats = [feature([square_lonlat(50.0, lon0=LON0 + 0.002 * i)], f"f{i}") for i in range(40)]
    feats += [
        feature([square_lonlat(50.0, lat0=51.99)], "a"),
        feature([square_lonlat(50.0, lat0=51.99)], "b"),
    ]
    field = read_field(
        write_geojson(tmp_path / "many.geojson", {"type": "FeatureCollection", "features": feats})
    )
    by = {f.name: f.area_ha for f in field.features}
    assert field.area_ha == pytest.approx(sum(by[f"f{i}"] for i in range(40)) + by["a"], rel=1e-9)
