"""Every waypoint of every format lies inside the field outline grown by one cell (checked in metres)."""

from __future__ import annotations

import csv
import io
import json

import defusedxml.ElementTree as DET
import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from farmcover.export import build_missions, render_files
from farmcover.field import FieldGrid, inline_grid

NS = {"k": "http://www.opengis.net/kml/2.2"}


@st.composite
def grids_and_paths(draw: st.DrawFn) -> tuple[FieldGrid, list[np.ndarray]]:
    h = draw(st.integers(1, 12))
    w = draw(st.integers(1, 12))
    mask = np.array(draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w))).reshape(h, w)
    blocked = [(int(r), int(c)) for r, c in zip(*np.nonzero(mask), strict=True)]
    if len(blocked) == h * w:
        blocked = blocked[1:]
    lon = draw(st.floats(-179.0, 179.0))
    lat = draw(st.floats(-70.0, 70.0))
    size = draw(st.sampled_from([2.0, 7.5, 10.0, 30.0]))
    grid = inline_grid(h, w, blocked=blocked, cell_size_m=size, origin_lonlat=(lon, lat), name="random")
    free = np.argwhere(grid.free)
    paths = []
    for _ in range(draw(st.integers(1, 3))):
        cell = free[draw(st.integers(0, len(free) - 1))]
        path = [cell]
        for move in draw(st.lists(st.integers(0, 4), max_size=40)):
            nxt = path[-1] + np.array([(-1, 0), (1, 0), (0, -1), (0, 1), (0, 0)][move])
            if 0 <= nxt[0] < h and 0 <= nxt[1] < w and grid.free[nxt[0], nxt[1]]:
                path.append(nxt)
        paths.append(np.array(path))
    return grid, paths


def _reread(files: dict[str, bytes], stem: str, k: int) -> dict[str, np.ndarray]:
    """(lon, lat) of every waypoint, read back from each format."""
    out: dict[str, np.ndarray] = {}
    plan_pts, wpl_pts = [], []
    for i in range(k):
        items = json.loads(files[f"{stem}_drone{i}.plan"])["mission"]["items"]
        plan_pts += [(it["params"][5], it["params"][4]) for it in items if it["command"] in (16, 22)]
        rows = [
            r.split("\t") for r in files[f"{stem}_drone{i}.waypoints"].decode().splitlines()[2:]
        ]  # after home
        wpl_pts += [(float(r[9]), float(r[8])) for r in rows if r[3] in ("16", "22")]
    out["plan"], out["wpl"] = np.array(plan_pts), np.array(wpl_pts)
    root = DET.fromstring(files[f"{stem}.kml"])
    kml = [c.text for c in root.findall(".//k:LineString/k:coordinates", NS)]
    out["kml"] = np.array([[float(v) for v in t.split(",")[:2]] for text in kml for t in text.split()])
    feats = json.loads(files[f"{stem}.geojson"])["features"][1:]
    out["geojson"] = np.array(
        [
            c
            for f in feats
            for c in (
                f["geometry"]["coordinates"]
                if f["geometry"]["type"] == "LineString"
                else [f["geometry"]["coordinates"]]
            )
        ]
    )
    rows = list(csv.DictReader(io.StringIO(files[f"{stem}.csv"].decode())))
    out["csv"] = np.array([(float(r["lon"]), float(r["lat"])) for r in rows])
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=grids_and_paths())
def test_waypoints_inside_field_plus_one_cell(case: tuple[FieldGrid, list[np.ndarray]]) -> None:
    grid, paths = case
    plan = build_missions(grid, paths, altitude_m=50.0, speed_mps=6.0, name="random")
    files = render_files(plan, ("plan", "wpl", "kml", "geojson", "csv"))
    s = grid.cell_size_m
    allowed = grid.outline_m().buffer(s, join_style="mitre")
    n_expected = sum(m.n_waypoints for m in plan.missions)
    for fmt, lonlat in _reread(files, "random", len(paths)).items():
        x, y = grid.lonlat_to_xy(lonlat[:, 0], lonlat[:, 1])
        assert shapely.contains_xy(allowed, x, y).all(), fmt
        # and every point is the centre of a free cell (to 5 cm)
        rows, cols = grid.xy_to_cell(x, y)
        assert grid.free[rows, cols].all(), fmt
        cx, cy = grid.cell_to_xy(rows, cols)
        assert np.hypot(cx - x, cy - y).max() < 0.05, fmt
        # the takeoff item repeats the first cell; a KML LineString needs two positions even for one cell
        extra = {"plan": len(paths), "wpl": len(paths), "kml": sum(m.n_waypoints == 1 for m in plan.missions)}
        assert len(lonlat) == n_expected + extra.get(fmt, 0), fmt
    # the geofence of each .plan holds every waypoint
    fence = json.loads(files["random_drone0.plan"])["geoFence"]["polygons"]
    inc = [shapely.Polygon(np.array(p["polygon"])[:, ::-1]) for p in fence if p["inclusion"]]
    exc = [shapely.Polygon(np.array(p["polygon"])[:, ::-1]) for p in fence if not p["inclusion"]]
    pts = _reread(files, "random", len(paths))["plan"]
    inside = shapely.contains_xy(shapely.union_all(inc), pts[:, 0], pts[:, 1])
    if exc:
        inside &= ~shapely.contains_xy(shapely.union_all(exc), pts[:, 0], pts[:, 1])
    assert inside.all()
