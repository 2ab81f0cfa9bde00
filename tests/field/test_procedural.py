"""Procedural fields: reproducible from the seed, the shape and area asked for, valid GeoJSON that the import
pipeline turns into the grid it should, and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely

from farmcover.errors import FarmcoverError
from farmcover.field.procedural import KINDS, random_field, write_field
from farmcover.field.project import geodesic_area_m2


def test_the_same_seed_draws_the_same_field_and_another_seed_another() -> None:
    a, b = random_field(5, "blob", 12.0, holes=2, no_fly=1), random_field(5, "blob", 12.0, holes=2, no_fly=1)
    assert shapely.to_wkb(a.field) == shapely.to_wkb(b.field)
    assert [shapely.to_wkb(g) for g in a.no_fly] == [shapely.to_wkb(g) for g in b.no_fly]
    assert not random_field(6, "blob", 12.0, holes=2, no_fly=1).field.equals(a.field)


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_has_its_area_its_holes_and_no_fly_areas_inside(kind: str) -> None:
    for seed in range(4):
        f = random_field(seed, kind, area_ha=15.0, holes=2, no_fly=2)
        assert f.field.is_valid and f.field.geom_type == "Polygon"
        assert len(f.field.interiors) == 2 and len(f.no_fly) == 2
        # the area to cover, holes removed: on the UTM plane exactly, on the ellipsoid within 0.5 %
        assert f.area_ha == pytest.approx(15.0, rel=1e-9)
        assert geodesic_area_m2(f.field) / 1e4 == pytest.approx(15.0, rel=5e-3)
        assert f.field.exterior.is_ccw and not any(r.is_ccw for r in f.field.interiors)  # RFC 7946
        outline = shapely.Polygon(f.field.exterior)
        for zone in f.no_fly:
            assert outline.contains(zone) and f.field.contains(zone)  # inside, clear of the holes


def test_the_kinds_have_their_shapes() -> None:
    from farmcover.field.project import parse_crs, transform_geom

    def metres(kind: str, seed: int) -> shapely.Polygon:  # back on the UTM plane it was drawn on
        f = random_field(seed, kind)
        return transform_geom(f.field, parse_crs("EPSG:4326"), parse_crs(f.crs))

    def fill(poly: shapely.Polygon) -> float:  # area over the area of the smallest enclosing rectangle
        return shapely.Polygon(poly.exterior).area / poly.minimum_rotated_rectangle.area

    def aspect(poly: shapely.Polygon) -> float:
        xy = np.asarray(poly.minimum_rotated_rectangle.exterior.coords)
        sides = np.hypot(*np.diff(xy[:3], axis=0).T)
        return float(sides.max() / sides.min())

    for seed in range(5):
        assert fill(metres("rect", seed)) == pytest.approx(1.0, abs=1e-6)
        assert aspect(metres("strip", seed)) > 3.0  # 4 to 10, less a bow of up to a quarter width
        assert 0.55 < fill(metres("l", seed)) < 0.95
        assert fill(metres("blob", seed)) < 0.95


def test_written_files_import_as_the_grid_they_describe(tmp_path: Path) -> None:
    from farmcover.config import load_scenario
    from farmcover.field import build_grid
    from farmcover.sim import Sim

    f = random_field(3, "l", area_ha=9.0, holes=1, no_fly=1)
    paths = write_field(f, tmp_path, drones=3, cell_size_m=10.0)
    assert [p.name for p in paths] == ["field.geojson", "no_fly.geojson", "scenario.yaml"]
    fc = json.loads(paths[0].read_text())
    assert fc["features"][0]["properties"]["kind"] == "l" and fc["features"][0]["properties"]["seed"] == 3
    sc = load_scenario(paths[-1])
    assert sc.fleet.count == 3 and sc.field.no_fly == ["no_fly.geojson"]
    grid = build_grid(sc)
    # 9 ha at 10 m cells, by the centre rule: about 900 cells to image
    assert abs(int(grid.free.sum()) - 900) < 45
    assert (~grid.passable).sum() > 0  # the no-fly area's cells
    sim = Sim(sc, batch_size=1, grid=grid)
    sim.reset(seeds=[0])
    assert sim.n_free == int(grid.free.sum())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["field.geojson", "no_fly.geojson", "scenario.yaml"]


def test_bad_requests_are_refused_with_the_reason() -> None:
    with pytest.raises(FarmcoverError, match="kind 'hexagon': use one of blob, strip, l, rect"):
        random_field(0, "hexagon")
    with pytest.raises(FarmcoverError, match="area 0 ha: must be above 0"):
        random_field(0, area_ha=0.0)
    with pytest.raises(FarmcoverError, match="could not place 15 holes"):
        random_field(0, area_ha=0.5, holes=15)
    with pytest.raises(FarmcoverError, match="could not place 1 holes"):  # a strip narrower than 2 margins
        random_field(0, "strip", area_ha=0.2, holes=1)
    with pytest.raises(FarmcoverError, match="latitude in −80…84"):
        random_field(0, origin_lonlat=(5.0, 88.0))


def test_cli_writes_the_field_and_refuses_a_bad_origin(run_cli, tmp_path: Path) -> None:
    out = tmp_path / "f"
    code, text, err = run_cli(
        "field", "random", "--out", out, "--kind", "strip", "--seed", "2", "--area-ha", "6", "--holes", "1",
        "--png", out / "grid.png",
    )  # fmt: skip
    assert code == 0, err
    assert "strip field, seed 2: 6.00 ha" in text
    assert sorted(p.name for p in out.iterdir()) == ["field.geojson", "grid.png", "scenario.yaml"]
    code, text, err = run_cli("field", "random", "--out", tmp_path / "g", "--origin", "5")
    assert code == 2 and err.strip() == "error: --origin '5': give LON,LAT in degrees, e.g. 5.0,52.0"
    assert not (tmp_path / "g").exists()
