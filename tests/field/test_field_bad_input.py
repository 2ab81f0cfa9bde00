"""Broken and hostile field files: one line ``error: ...`` naming the problem, exit status 2."""

from __future__ import annotations

import time
import zipfile
from pathlib import Path

from field_helpers import LAT0, LON0, feature, square_lonlat, write_geojson, write_shapefile

SQUARE_UTM = "POLYGON ((500000 5760000, 500100 5760000, 500100 5760100, 500000 5760100, 500000 5760000))"


def assert_one_line_error(result: tuple[int, str, str], *needles: str) -> str:
    code, _out, err = result
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def test_truncated_shp(tmp_path: Path, run_cli) -> None:
    shp = write_shapefile(tmp_path / "s", [SQUARE_UTM], ["a"])
    data = shp.read_bytes()
    shp.write_bytes(data[: len(data) - 40])
    assert_one_line_error(run_cli("field", "info", shp), "truncated Shapefile", "fields.shp")


def test_shp_shorter_than_header(tmp_path: Path, run_cli) -> None:
    shp = write_shapefile(tmp_path / "s", [SQUARE_UTM], ["a"])
    shp.write_bytes(shp.read_bytes()[:60])
    assert_one_line_error(run_cli("field", "info", shp), "truncated Shapefile", "100-byte header")


def test_missing_prj_needs_assume_crs(tmp_path: Path, run_cli) -> None:
    shp = write_shapefile(tmp_path / "s", [SQUARE_UTM], ["a"])
    shp.with_suffix(".prj").unlink()
    assert_one_line_error(run_cli("field", "info", shp), "no .prj", "--assume-crs")
    code, out, _ = run_cli("field", "info", shp, "--assume-crs", "EPSG:32632", "--json")
    assert code == 0
    assert '"crs_in": "EPSG:32632"' in out


def test_unclosed_ring_is_closed_and_reported(tmp_path: Path, run_cli) -> None:
    ring = square_lonlat()[:-1]  # last point missing
    p = write_geojson(tmp_path / "open.geojson", feature([ring], "open"))
    code, out, err = run_cli("field", "info", p)
    assert code == 0, err
    assert "closed an unclosed ring" in out


def test_self_intersecting_ring_is_repaired_and_reported(tmp_path: Path, run_cli) -> None:
    a, b, c, d, _ = square_lonlat()
    p = write_geojson(tmp_path / "bow.geojson", feature([[a, c, b, d, a]], "bow"))  # a bow-tie
    code, out, err = run_cli("field", "info", p)
    assert code == 0, err
    assert "Self-intersection" in out and "make_valid" in out


def test_ring_with_two_points_is_an_error(tmp_path: Path, run_cli) -> None:
    a, b, *_ = square_lonlat()
    p = write_geojson(tmp_path / "flat.geojson", feature([[a, b, a, b, a]], "flat"))
    assert_one_line_error(run_cli("field", "info", p), "no polygon feature", "flat.geojson")


def test_collapsed_self_intersecting_ring_is_an_error(tmp_path: Path, run_cli) -> None:
    a, _b, c, *_ = square_lonlat()
    mid = [(a[0] + c[0]) / 2, (a[1] + c[1]) / 2]
    p = write_geojson(tmp_path / "zero.geojson", feature([[a, mid, c, mid, a]], "zero"))  # zero area
    assert_one_line_error(run_cli("field", "info", p), "no polygon feature")


def test_only_empty_geometries_is_an_error(tmp_path: Path, run_cli) -> None:
    fc = {"type": "FeatureCollection", "features": [feature([], "e1", "MultiPolygon"), feature([], "e2")]}
    p = write_geojson(tmp_path / "empty.geojson", fc)
    assert_one_line_error(run_cli("field", "info", p), "no polygon feature", "2 dropped")


def test_empty_geometries_are_dropped_with_a_note(tmp_path: Path, run_cli) -> None:
    fc = {
        "type": "FeatureCollection",
        "features": [feature([], "ghost", "MultiPolygon"), feature([square_lonlat()], "real")],
    }
    p = write_geojson(tmp_path / "mixed.geojson", fc)
    code, out, err = run_cli("field", "info", p)
    assert code == 0, err
    assert "ghost" in out and "empty geometry" in out


def test_junk_before_xml_declaration(tmp_path: Path, run_cli) -> None:
    body = (Path(__file__).parent.parent / "data" / "hand-drawn.kml").read_bytes()
    p = tmp_path / "junk.kml"
    p.write_bytes(b"PK\x03\x04garbage" + body)
    assert_one_line_error(run_cli("field", "info", p), "junk before the XML declaration")
    t = tmp_path / "TASKDATA.XML"
    t.write_bytes(b"\x00\x01 <?xml version='1.0'?><ISO11783_TaskData VersionMajor='4'/>")
    assert_one_line_error(run_cli("field", "info", t), "junk before the XML declaration")


XXE = b"""<?xml version="1.0"?>
<!DOCTYPE kml [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>
<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><name>&xxe;</name></Placemark></kml>"""

LAUGHS = b"""<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<ISO11783_TaskData VersionMajor="4"><PFD A="PFD1" C="&lol3;"/></ISO11783_TaskData>"""


def test_xxe_is_refused(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "xxe.kml"
    p.write_bytes(XXE)
    line = assert_one_line_error(run_cli("field", "info", p), "DOCTYPE", "xxe.kml")
    assert "root:" not in line  # nothing of /etc/passwd leaked


def test_billion_laughs_is_refused(tmp_path: Path, run_cli) -> None:
    d = tmp_path / "task"
    d.mkdir()
    (d / "TASKDATA.XML").write_bytes(LAUGHS)
    assert_one_line_error(run_cli("field", "info", d), "DOCTYPE")


def test_entity_without_doctype_forbidden_flag(tmp_path: Path) -> None:
    from farmcover.errors import FieldImportError
    from farmcover.field.limits import parse_xml

    try:
        parse_xml(LAUGHS, "x")
    except FieldImportError as exc:
        assert "refused" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("entity bomb parsed")


def test_kmz_bomb_is_refused_before_unpacking(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "bomb.kmz"
    with zipfile.ZipFile(p, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=9) as zf:
        zf.writestr("doc.kml", b" " * 20_000_000)
    info = zipfile.ZipFile(p).infolist()[0]
    assert info.file_size / info.compress_size > 900  # declares ~1000× its packed size
    t = time.perf_counter()
    line = assert_one_line_error(run_cli("field", "info", p), "doc.kml", "ratio", "FARMCOVER_MAX_ZIP_RATIO")
    assert time.perf_counter() - t < 1.0
    assert "limit 100" in line


def test_coordinates_out_of_range(tmp_path: Path, run_cli) -> None:
    ring = [[500000, 5760000], [500100, 5760000], [500100, 5760100], [500000, 5760000]]
    p = write_geojson(tmp_path / "metres.geojson", feature([ring], "metres"))
    assert_one_line_error(run_cli("field", "info", p), "outside ±180/±90", "metres", "--assume-crs")
    # the same file with its CRS given imports
    code, out, _ = run_cli("field", "info", p, "--assume-crs", "EPSG:32632", "--json")
    assert code == 0 and '"utm_epsg": 32632' in out


def test_huge_grid_is_refused_instantly(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "big.wkt"
    p.write_text(
        "SRID=32632;POLYGON ((500000 5700000, 510000 5700000, 510000 5710000, "
        "500000 5710000, 500000 5700000))"
    )
    import json

    import pytest

    from farmcover.errors import LimitExceededError
    from farmcover.field.pipeline import grid_from_file

    t = time.perf_counter()
    with pytest.raises(LimitExceededError, match=r"field\.max_cells") as exc:
        grid_from_file(p, cell_size_m=0.01)
    need = int(str(exc.value).split(" needs ")[1].split(" cells")[0].replace(",", ""))
    assert need == 1_000_000 * 1_000_000  # (10 km / 1 cm)²
    # field info describes the file instead, with no grid
    code, out, err = run_cli("field", "info", p, "--cell-size", "0.01", "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert obj["grid"] is None and obj["no_grid"]["cells_needed"] == need
    assert obj["no_grid"]["fits_cell_size_m"] == 5.0  # sqrt(1e8 m² / 4e6 cells)
    assert time.perf_counter() - t < 4.0  # includes reading the file twice; nothing is allocated


def test_unknown_extension(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "field.dxf"
    p.write_text("0\nSECTION\n")
    assert_one_line_error(run_cli("field", "info", p), "unknown field file type", "GeoJSON")


def test_missing_file(tmp_path: Path, run_cli) -> None:
    assert_one_line_error(run_cli("field", "info", tmp_path / "nope.geojson"), "not found")


def test_invalid_json(tmp_path: Path, run_cli) -> None:
    p = tmp_path / "bad.geojson"
    p.write_text('{"type": "FeatureCollection", "features": [')
    assert_one_line_error(run_cli("field", "info", p), "bad.geojson", "cannot be read")


def test_unknown_feature_name_lists_features(tmp_path: Path, run_cli) -> None:
    p = write_geojson(tmp_path / "one.geojson", feature([square_lonlat()], "North"))
    assert_one_line_error(run_cli("field", "info", p, "--feature", "South"), "'South'", "'North'")


def test_crs_override_must_be_projected(tmp_path: Path, run_cli) -> None:
    p = write_geojson(tmp_path / "one.geojson", feature([square_lonlat()], "North"))
    assert_one_line_error(run_cli("field", "info", p, "--crs", "EPSG:4326"), "not a projected")
    assert_one_line_error(run_cli("field", "info", p, "--crs", "EPSG:999999"), "unknown coordinate system")


def test_lon_lat_constants_are_sane() -> None:
    assert -180 < LON0 < 180 and -90 < LAT0 < 90


def test_kmz_member_that_lies_about_its_size(tmp_path: Path, run_cli) -> None:
    import struct

    p = tmp_path / "liar.kmz"
    with zipfile.ZipFile(p, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("doc.kml", b"<kml>" + b" " * 2_000_000 + b"</kml>")
    data = bytearray(p.read_bytes())
    struct.pack_into("<I", data, 22, 1000)  # local header: uncompressed size
    cd = data.find(b"PK\x01\x02")
    struct.pack_into("<I", data, cd + 24, 1000)  # central directory: uncompressed size
    p.write_bytes(bytes(data))
    assert zipfile.ZipFile(p).infolist()[0].file_size == 1000
    assert_one_line_error(run_cli("field", "info", p), "doc.kml")


def test_grid_over_many_features_suggests_selecting_one(tmp_path: Path, run_cli) -> None:
    far = square_lonlat(100.0, lon0=LON0 + 0.5)  # about 34 km east
    fc = {"type": "FeatureCollection", "features": [feature([square_lonlat()], "a"), feature([far], "b")]}
    p = write_geojson(tmp_path / "two.geojson", fc)
    import json

    import pytest

    from farmcover.errors import LimitExceededError
    from farmcover.field.pipeline import grid_from_file

    with pytest.raises(LimitExceededError, match="select one with --feature"):
        grid_from_file(p, cell_size_m=1.0)
    # field info describes both features and says why there is no grid
    code, out, err = run_cli("field", "info", p, "--cell-size", "1", "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert [f["name"] for f in obj["features"]] == ["a", "b"] and obj["grid"] is None
    assert obj["no_grid"]["reason"].startswith("all 2 features span ")
    code, out, _ = run_cli("field", "info", p, "--cell-size", "1", "--feature", "b", "--json")
    assert code == 0
    assert json.loads(out)["grid"]["free"] > 9_000  # 100 m × 100 m at 1 m cells
