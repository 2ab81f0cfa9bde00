"""Input defects found by trying the importer as a user and as an attacker: each refused with one line.

Non-finite vertices in every reader, unknown coordinate systems, fields across the antimeridian, FIFOs and
other special files.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import pytest
from field_helpers import DLAT, LAT0, LON0, feature, square_lonlat, write_geojson, write_shapefile
from test_field_bad_input import SQUARE_UTM, assert_one_line_error

from farmcover.field.pipeline import grid_from_file, project_field, read_field


def _nan_ring(bad: float) -> list[list[float]]:
    """A 200 m square with a fifth vertex, at ``(bad, lat)``, on its east edge."""
    sq = square_lonlat(200.0)
    return [*sq[:2], [bad, LAT0 + DLAT], *sq[2:]]


@pytest.mark.parametrize(("bad", "shown"), [(float("nan"), "nan"), (float("inf"), "inf")])
def test_geojson_non_finite_vertex_is_refused(tmp_path: Path, run_cli, bad: float, shown: str) -> None:
    # GDAL keeps the vertex, make_valid dropped it with the area it spanned, and area_change_pct said 0.0
    p = write_geojson(tmp_path / "nan.geojson", feature([_nan_ring(bad)], "Big field"))
    assert ("NaN" if shown == "nan" else "Infinity") in p.read_text()
    line = assert_one_line_error(
        run_cli("field", "info", p), "nan.geojson: feature 'Big field' (#0): vertex 2"
    )
    assert f"vertex 2 ({shown}, 51.9859) is not a finite number" in line


def test_geojson_nan_in_second_feature_names_it(tmp_path: Path, run_cli) -> None:
    fc = {
        "type": "FeatureCollection",
        "features": [feature([square_lonlat()], "good"), feature([_nan_ring(float("nan"))], "bad")],
    }
    p = write_geojson(tmp_path / "two.geojson", fc)
    assert_one_line_error(run_cli("field", "info", p), "two.geojson: feature 'bad' (#1): vertex 2 (nan,")


def test_kml_non_finite_vertex_is_refused(tmp_path: Path, run_cli) -> None:
    coords = " ".join(f"{x},{y},0" for x, y in _nan_ring(float("nan")))
    good = " ".join(f"{x},{y},0" for x, y in square_lonlat(100.0, lon0=LON0 + 0.01))
    kml = (
        '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        f"<Placemark><name>Fine</name><Polygon><outerBoundaryIs><LinearRing><coordinates>{good}"
        "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>"
        f"<Placemark><name>North</name><Polygon><outerBoundaryIs><LinearRing><coordinates>{coords}"
        "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></Document></kml>"
    )
    p = tmp_path / "f.kml"
    p.write_text(kml)
    # the ring used to be dropped with a note, and the file imported without 'North'
    assert_one_line_error(run_cli("field", "info", p), "f.kml: placemark 'North': vertex 2 (nan, 51.9859)")


def test_isoxml_non_finite_vertex_is_refused(tmp_path: Path, run_cli) -> None:
    pts = "".join(f'<PNT A="2" C="{y}" D="{x}"/>' for x, y in _nan_ring(float("inf"))[:-1])
    good = "".join(f'<PNT A="2" C="{y}" D="{x}"/>' for x, y in square_lonlat(100.0, lon0=LON0 + 0.01)[:-1])
    xml = (
        '<?xml version="1.0" encoding="UTF-8"?><ISO11783_TaskData VersionMajor="4" VersionMinor="2" '
        'DataTransferOrigin="1"><PFD A="PFD1" C="Fine" D="10000"><PLN A="1"><LSG A="1">'
        f'{good}</LSG></PLN></PFD><PFD A="PFD2" C="East" D="40000"><PLN A="1"><LSG A="1">'
        f"{pts}</LSG></PLN></PFD></ISO11783_TaskData>"
    )
    d = tmp_path / "task"
    d.mkdir()
    (d / "TASKDATA.XML").write_text(xml)
    assert_one_line_error(run_cli("field", "info", d), "partfield 'East': vertex 2 (inf, 51.9859)")


def test_wkt_non_finite_vertex_is_refused(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "f.wkt"
    p.write_text(
        "SRID=32632;POLYGON ((500000 5760000, 500100 5760000, 500100 nan, 500000 5760100, 500000 5760000))"
    )
    assert_one_line_error(
        run_cli("field", "info", p), "f.wkt: feature 'feature 0' (#0): vertex 2 (500100, nan)"
    )


def test_shapefile_non_finite_vertex_is_refused(tmp_path: Path, run_cli) -> None:
    import struct

    shp = write_shapefile(tmp_path / "s", [SQUARE_UTM], ["a"])
    data = bytearray(shp.read_bytes())
    # GDAL refuses to write NaN, so it is patched in: header 100, record header 8, type 4, box 32,
    # part and point counts 8, one part index 4, then 16 bytes per point; x of point 2
    struct.pack_into("<d", data, 100 + 8 + 4 + 32 + 8 + 4 + 16 * 2, float("nan"))
    shp.write_bytes(bytes(data))
    assert_one_line_error(run_cli("field", "info", shp), "fields.shp: feature 'a' (#0): vertex 2 (nan, ")


# ---------------------------------------------------------------------------------------- CRS


@pytest.mark.parametrize("name", ["EPSG:99999999", "urn:ogc:def:crs:EPSG::99999999"])
def test_geojson_unknown_crs_member_is_refused(tmp_path: Path, run_cli, name: str) -> None:
    # GDAL read it as WGS84 without a word
    fc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": name}},
        "features": [feature([square_lonlat()], "a")],
    }
    p = write_geojson(tmp_path / "crs.geojson", fc)
    assert_one_line_error(
        run_cli("field", "info", p), f"crs.geojson: 'crs' member: unknown coordinate system {name!r}"
    )


def test_geojson_known_crs_member_still_reads(tmp_path: Path) -> None:
    fc = {
        "type": "FeatureCollection",
        "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32632"}},
        "features": [
            feature([[[500000, 5760000], [500100, 5760000], [500100, 5760100], [500000, 5760000]]], "t")
        ],
    }
    f = read_field(write_geojson(tmp_path / "utm.geojson", fc))
    assert f.crs_in == "EPSG:32632"


def test_unparseable_prj_is_refused(tmp_path: Path, run_cli) -> None:
    shp = write_shapefile(tmp_path / "s", [SQUARE_UTM], ["a"])
    shp.with_suffix(".prj").write_text('PROJCS["made up",GEOGCS["nowhere"')
    assert_one_line_error(
        run_cli("field", "info", shp), "fields.shp: the coordinate system in its .prj file cannot be read"
    )


def test_unknown_wkt_srid_is_refused(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "f.wkt"
    p.write_text(f"SRID=99999999;{SQUARE_UTM}")
    assert_one_line_error(run_cli("field", "info", p), "f.wkt: unknown coordinate system 'EPSG:99999999'")


def test_field_across_the_antimeridian_uses_its_own_utm_zone(tmp_path: Path) -> None:
    # Taveuni, Fiji: 179.9° E to 179.9° W (0.2° wide, not 359.8°); the planar centroid fell near 0° (zone 31)
    ring = [[179.95, -16.9], [-179.95, -16.9], [-179.95, -16.85], [179.95, -16.85], [179.95, -16.9]]
    p = write_geojson(tmp_path / "fiji.geojson", feature([ring], "fiji"))
    field = read_field(p)
    proj = project_field(field)
    assert proj.utm_epsg == 32701  # centroid at 180° → zone 1 south (zone 60 ends at 180°)
    # about 10.7 km × 5.5 km: the projected area agrees with the geodesic one
    assert proj.geometry_m.area / 1e4 == pytest.approx(field.area_ha, rel=0.002)
    g = grid_from_file(p, cell_size_m=100.0)
    rows, cols = g.shape
    assert 55 <= rows <= 58 and 106 <= cols <= 109 and g.n_free > 0.95 * rows * cols


def test_field_just_west_of_the_antimeridian_gets_zone_60(tmp_path: Path) -> None:
    ring = [[179.90, -16.9], [-179.98, -16.9], [-179.98, -16.85], [179.90, -16.85], [179.90, -16.9]]
    proj = project_field(read_field(write_geojson(tmp_path / "w.geojson", feature([ring], "w"))))
    assert proj.utm_epsg == 32760  # centroid 179.96° E


# ------------------------------------------------------------------------------------ special files


def test_fifo_field_file_is_refused_before_opening(tmp_path: Path, run_cli) -> None:
    fifo = tmp_path / "field.geojson"
    os.mkfifo(fifo)
    assert_one_line_error(
        run_cli("field", "info", fifo),
        "field.geojson: the field file is a FIFO (named pipe), not a regular file; refused before opening it",
    )


def test_symlink_to_a_fifo_is_refused(tmp_path: Path, run_cli) -> None:
    os.mkfifo(tmp_path / "pipe")
    (tmp_path / "f.kml").symlink_to(tmp_path / "pipe")
    assert_one_line_error(run_cli("field", "info", tmp_path / "f.kml"), "is a FIFO (named pipe)")


def test_character_device_is_refused(run_cli) -> None:
    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    assert_one_line_error(
        run_cli("field", "info", "/dev/zero"), "/dev/zero: the field file is a character device"
    )


def test_fifo_beside_a_shapefile_is_refused(tmp_path: Path, run_cli) -> None:
    shp = write_shapefile(tmp_path / "s", [SQUARE_UTM], ["a"])
    shp.with_suffix(".cpg").unlink()
    os.mkfifo(shp.with_suffix(".cpg"))  # GDAL would open it and block
    assert_one_line_error(run_cli("field", "info", shp), "fields.cpg: the Shapefile's .cpg file is a FIFO")


def test_fifo_no_fly_and_shadow_polygon_refused_by_every_command(tmp_path: Path, run_cli) -> None:
    (tmp_path / "f.wkt").write_text(f"SRID=32632;{SQUARE_UTM}")
    os.mkfifo(tmp_path / "pond.geojson")
    for name, text in {
        "nofly.yaml": "field: {path: f.wkt, no_fly: [pond.geojson]}\n",
        "shadow.yaml": "field: {path: f.wkt}\nclouds: {model: static, polygons: [pond.geojson]}\n",
    }.items():
        (tmp_path / name).write_text(text)
        key = "field.no_fly.0" if name == "nofly.yaml" else "clouds.polygons.0"
        for cmd in (["validate"], ["validate", "--no-field"], ["evaluate", "--planner", "stc"]):
            assert_one_line_error(run_cli(*cmd, tmp_path / name), f"{name}: {key}:", "is a FIFO (named pipe)")


def test_zip_with_fifo_member_name_is_read_from_the_archive(tmp_path: Path) -> None:
    # members of an archive are bytes in the archive, never files on disk: nothing to refuse
    z = tmp_path / "f.kmz"
    coords = " ".join(f"{x},{y}" for x, y in square_lonlat())
    with zipfile.ZipFile(z, "w") as zf:
        zf.writestr(
            "doc.kml",
            '<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>a</name><Polygon><outerBoundaryIs>'
            f"<LinearRing><coordinates>{coords}</coordinates></LinearRing></outerBoundaryIs></Polygon>"
            "</Placemark></kml>",
        )
    assert read_field(z).features[0].area_ha == pytest.approx(1.0, rel=0.01)
