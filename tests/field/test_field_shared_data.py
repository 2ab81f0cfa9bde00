"""Every real field file in ../shared/data/fields imports, with the MANIFEST's geodesic reference area.

The MANIFEST reference is the geodesic area of each file's features, summed (overlapping features count
twice). We compare the sum of our repaired features' geodesic areas (pyproj.Geod on WGS84) and check that
the area in the projected (UTM) CRS is close too.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import shapely

from farmcover.field.pipeline import project_field, read_field

# every MANIFEST field id, with the path under fields/ that the importer is given
FILES = {
    "gj-fiboa-2713": "geojson/fiboa-2713-feature.json",
    "gj-fiboa-v030": "geojson/fiboa-v030-example.json",
    "gj-f2c-nl": "geojson/f2c-test-parcel-nl.json",
    "gj-f2c-il": "geojson/f2c-two-fields-illinois.json",
    "gj-farmvibes": "geojson/farmvibes-sensor-farm-boundary.geojson",
    "gj-isoxmlpy-zones": "geojson/isoxmlpy-app-map-zones.geojson",
    "gj-spen": "geojson/spen-farm-fields.geojson",
    "shp-dk": "shapefile/dk-marker-2026-utm32",
    "shp-se": "shapefile/se-skifte-2023-sweref99tm",
    "shp-bg": "shapefile/bg-arable-2024-utm35",
    "shp-in-10k": "shapefile/in-10k-wgs84",
    "shp-spen": "shapefile/spen-farm-updated-fields-wgs84",
    "kml-qgc-good": "kml/qgc-polygon-area-test.kml",
    "iso-generated": "isoxml/isoxmldotnet-generated-with-holes",
    "iso-cnh": "isoxml/isoxmlpy-cnh-export-v42",
    "iso-onesoil": "isoxml/isoxmlpy-onesoil-v3",
    "iso-farmdok": "isoxml/isoxmlpy-farmdok-field-export-v4",
    "iso-deutz": "isoxml/isoxmlpy-deutz-export-xfr",
}


def manifest_rows(shared: Path) -> dict[str, dict[str, str]]:
    text = (shared / "MANIFEST.md").read_text(encoding="utf-8")
    section = text.split("## Field boundaries", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    header = [h.strip() for h in lines[0].strip("|").split("|")]
    rows = {}
    for ln in lines[2:]:
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        row = dict(zip(header, cells, strict=False))
        rows[row["id"]] = row
    return rows


def reference_ha(row: dict[str, str]) -> float:
    return float(row["reference area ha (geodesic)"].replace(",", ""))


def test_every_manifest_field_file_is_tested(shared_data: Path) -> None:
    assert set(manifest_rows(shared_data)) == set(FILES)


@pytest.mark.parametrize("fid", sorted(FILES))
def test_imports_with_reference_area(shared_data: Path, fid: str) -> None:
    row = manifest_rows(shared_data)[fid]
    assert row["path (under fields/)"].strip("`").rstrip("/").endswith(FILES[fid].rsplit("/", 1)[-1])
    field = read_field(shared_data / "fields" / FILES[fid])
    total = sum(f.area_ha for f in field.features)
    ref = reference_ha(row)
    if fid == "gj-isoxmlpy-zones":
        # zone1's hole is wound like its shell: still a hole. The three zones tile the 'border' feature.
        by = {f.name: f for f in field.features}
        zones = by["zone0"].area_ha + by["zone1"].area_ha + by["zone3"].area_ha
        assert zones == pytest.approx(by["border"].area_ha, rel=1e-3)
        z1 = by["zone1"].geometry_wgs84
        assert z1.exterior.is_ccw and not z1.interiors[0].is_ccw  # the hole wound like its shell, reoriented
        assert "1 hole(s) wound like their shell (re-oriented)" in by["zone1"].repairs
    # 0.5%, or half a unit in the reference's last printed digit (0.005 ha) for tiny fields
    assert total == pytest.approx(ref, rel=0.005, abs=0.005), (fid, total, ref)
    # each feature in the UTM zone of its own centroid (files such as iso-generated span continents)
    projected_sum = sum(shapely.area(project_one(field, f)) for f in field.features) / 1e4
    assert projected_sum == pytest.approx(total, rel=0.005)


def project_one(field, feat):  # type: ignore[no-untyped-def]
    from farmcover.field.project import choose_crs, parse_crs, transform_geom

    dst, _ = choose_crs(feat.geometry_wgs84, None)
    return transform_geom(feat.geometry, parse_crs(field.crs_in), dst)


def test_spen_empty_features_are_reported(shared_data: Path) -> None:
    # MANIFEST: 7 features with empty MultiPolygon coordinates
    field = read_field(shared_data / "fields" / FILES["gj-spen"])
    assert len(field.dropped) == 7
    assert all("empty geometry" in why for _, _, why in field.dropped)
    assert sum("empty geometry" in n for n in field.notes) == 7
    assert len(field.features) == 55


def test_isoxml_holes_and_declared_areas(shared_data: Path) -> None:
    field = read_field(shared_data / "fields" / FILES["iso-generated"], feature="25.77ha with holes")
    (f,) = field.features
    assert len(f.geometry.interiors) == 3  # three LSG A=2 rings
    assert f.area_ha == pytest.approx(f.properties["declared_area_ha"], rel=0.005)


def test_deutz_boundary_comes_from_external_file(shared_data: Path) -> None:
    field = read_field(shared_data / "fields" / FILES["iso-deutz"])
    assert [f.name for f in field.features] == ["TESTFELD"]


def test_cnh_ignores_guidance_polygons(shared_data: Path) -> None:
    # the PLN A=8 inside a guidance pattern is not the boundary
    field = read_field(shared_data / "fields" / FILES["iso-cnh"])
    assert len(field.features) == 1 and field.features[0].area_ha == pytest.approx(0.36, rel=0.02)


def test_danish_latin1_attributes(shared_data: Path) -> None:
    field = read_field(shared_data / "fields" / FILES["shp-dk"])
    crops = {str(f.properties.get("Afgroede")) for f in field.features}
    assert any("ø" in c or "æ" in c or "å" in c for c in crops)
    assert field.crs_in == "EPSG:25832"


def test_india_spans_zones_and_uses_centroid_zone(shared_data: Path) -> None:
    field = read_field(shared_data / "fields" / FILES["shp-in-10k"])
    lons = [f.geometry_wgs84.centroid.x for f in field.features]
    assert min(lons) < 78 < max(lons)  # zone 43 | zone 44 boundary at 78° E
    proj = project_field(field)
    c = field.geometry_wgs84().centroid
    assert proj.utm_epsg == (32643 if c.x < 78 else 32644)


def test_scenario_fields_import(scenarios_dir: Path) -> None:
    from farmcover.config import load_scenario
    from farmcover.field import build_grid

    sizes = {}
    for name in ("two_drones", "single_drone"):
        g = build_grid(load_scenario(scenarios_dir / f"{name}.yaml"))
        sizes[name] = (g.shape, g.n_free)
        assert g.crs == "EPSG:32632"
        assert g.n_free * g.cell_area_m2 == pytest.approx(g.info["area_projected_ha"] * 1e4, rel=0.35)
    assert sizes["two_drones"] == ((11, 10), 71)
    assert sizes["single_drone"] == ((10, 7), 39)
