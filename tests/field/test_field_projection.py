"""CRS handling: UTM zone choice, --crs override, round trips WGS84 → metres → WGS84 within 1 cm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from field_helpers import DATA, feature, square_lonlat, write_geojson
from pyproj import Geod

from farmcover.field.grid import utm_epsg
from farmcover.field.pipeline import grid_from_file


@pytest.mark.parametrize(
    ("lon", "lat", "epsg"),
    [
        (5.665, 51.985, 32631),
        (6.06, 51.51, 32632),
        (-122.1, 47.66, 32610),
        (-51.5, -14.8, 32722),
        (5.5, 60.0, 32632),
        (15.0, 78.0, 32633),
        (179.9, 0.0, 32660),
        (-180.0, 0.0, 32601),
    ],
)
def test_utm_zone(lon: float, lat: float, epsg: int) -> None:
    assert utm_epsg(lon, lat) == epsg


def test_round_trip_within_one_centimetre(tmp_path: Path) -> None:
    p = write_geojson(tmp_path / "sq.geojson", feature([square_lonlat(400.0)], "sq"))
    g = grid_from_file(p, cell_size_m=5.0)
    ring = np.array(square_lonlat(400.0))
    rng = np.random.default_rng(0)
    lon = np.r_[ring[:, 0], rng.uniform(ring[:, 0].min(), ring[:, 0].max(), 200)]
    lat = np.r_[ring[:, 1], rng.uniform(ring[:, 1].min(), ring[:, 1].max(), 200)]
    x, y = g.lonlat_to_xy(lon, lat)
    lon2, lat2 = g.xy_to_lonlat(x, y)
    _, _, dist = Geod(ellps="WGS84").inv(lon, lat, lon2, lat2)
    assert np.max(np.abs(dist)) < 0.01
    # cells map back to themselves through lon/lat
    rows, cols = np.nonzero(g.free)
    r2, c2 = g.lonlat_to_cell(*g.cell_to_lonlat(rows, cols))
    np.testing.assert_array_equal(r2, rows)
    np.testing.assert_array_equal(c2, cols)


def test_grid_geometry_matches_field(tmp_path: Path) -> None:
    p = write_geojson(tmp_path / "sq.geojson", feature([square_lonlat(100.0)], "sq"))
    g = grid_from_file(p, cell_size_m=10.0)
    assert g.crs == "EPSG:32631" and g.info["utm_epsg"] == 32631
    # a 100 m square rotated by the grid convergence (~2.1° this far east of zone 31's meridian)
    assert g.shape in ((11, 11), (12, 12))
    assert g.n_free * 100 == pytest.approx(g.info["area_projected_ha"] * 1e4, rel=0.15)
    # the first free cell's centre, taken back to lon/lat, lies inside the field's lon/lat box
    r, c = np.argwhere(g.free)[0]
    lon, lat = g.cell_to_lonlat(r, c)
    ring = np.array(square_lonlat(100.0))
    assert ring[:, 0].min() < lon < ring[:, 0].max() and ring[:, 1].min() < lat < ring[:, 1].max()


def test_crs_override(tmp_path: Path) -> None:
    p = write_geojson(tmp_path / "sq.geojson", feature([square_lonlat(100.0)], "sq"))
    g = grid_from_file(p, cell_size_m=10.0, crs="EPSG:32632")
    assert g.crs == "EPSG:32632" and g.info["utm_epsg"] is None


def test_projected_source_is_reprojected_to_utm() -> None:
    g = grid_from_file(DATA / "square-with-hole-utm32.wkt", cell_size_m=10.0, crs="EPSG:25832")
    assert g.info["crs_in"] == "EPSG:32632" and g.crs == "EPSG:25832"
    assert g.n_free == 12
