"""QGroundControl .plan and QGC WPL 110 files, re-read and compared with files the real programs wrote."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from farmcover.export import MissionSet
from farmcover.export.geometry import signed_area


def _keys_and_types(obj: Any) -> Any:
    """The shape of a JSON value: dict keys with their shapes, list element shapes, scalar type names."""
    if isinstance(obj, dict):
        return {k: _keys_and_types(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return "list"
    if isinstance(obj, bool):
        return "bool"
    if isinstance(obj, int | float):
        return "number"
    return type(obj).__name__


def test_plan_has_the_structure_of_a_qgroundcontrol_file(exported: Path, qgc_sample: dict) -> None:
    plan = json.loads((exported / "holed_drone0.plan").read_text())
    ours, real = _keys_and_types(plan), _keys_and_types(qgc_sample)
    assert set(ours) == set(real)
    assert {k: v for k, v in ours.items() if k != "mission"} == {
        k: v for k, v in real.items() if k != "mission"
    }
    assert set(ours["mission"]) == set(real["mission"])
    assert plan["fileType"] == "Plan" and plan["version"] == 1 and plan["groundStation"] == "QGroundControl"
    m = plan["mission"]
    assert m["version"] == 2 and m["vehicleType"] == 2 and m["firmwareType"] == 12
    assert m["cruiseSpeed"] == m["hoverSpeed"] == 8
    assert plan["rallyPoints"] == {"points": [], "version": 2}
    # items: positional ones have the real file's waypoint keys and types, the others its RTL keys and types
    real_items = qgc_sample["mission"]["items"]
    real_wp = _keys_and_types(next(i for i in real_items if i["command"] == 16))
    real_rtl = _keys_and_types(next(i for i in real_items if i["command"] == 20))
    for item in m["items"]:
        expected = real_wp if item["frame"] == 3 else real_rtl
        shape = _keys_and_types(item)
        assert set(shape) == set(expected)
        assert {k: shape[k] for k in expected if k != "AMSLAltAboveTerrain"} == {
            k: v for k, v in expected.items() if k != "AMSLAltAboveTerrain"
        }
        assert len(item["params"]) == 7 and item["type"] == "SimpleItem" and item["autoContinue"] is True


def test_plan_items_follow_the_path(exported: Path, holed_plan: MissionSet) -> None:
    mission = holed_plan.missions[1]
    items = json.loads((exported / "holed_drone1.plan").read_text())["mission"]["items"]
    n = mission.n_waypoints
    assert len(items) == n + 3  # takeoff, speed, one per waypoint, RTL
    assert [i["command"] for i in items] == [22, 178] + [16] * n + [20]
    assert [i["doJumpId"] for i in items] == list(range(1, n + 4))
    assert [i["frame"] for i in items] == [3, 2] + [3] * n + [2]
    takeoff, speed, *wps, rtl = items
    assert takeoff["params"][4:] == pytest.approx([mission.lat[0], mission.lon[0], 60.0], abs=1e-8)
    assert speed["params"][:3] == [1, 8, -1]  # ground speed, 8 m/s, throttle unchanged
    lat = [w["params"][4] for w in wps]
    lon = [w["params"][5] for w in wps]
    np.testing.assert_allclose(lat, mission.lat, atol=1e-8)
    np.testing.assert_allclose(lon, mission.lon, atol=1e-8)
    assert all(w["params"][6] == 60 and w["Altitude"] == 60 and w["AltitudeMode"] == 1 for w in wps)
    assert all(w["params"][3] is None for w in wps)  # yaw NaN: keep heading
    assert rtl["params"] == [0] * 7
    home = json.loads((exported / "holed_drone1.plan").read_text())["mission"]["plannedHomePosition"]
    assert home[:2] == pytest.approx([mission.lat[0], mission.lon[0]], abs=1e-8)


def test_plan_geofence_is_the_field_clockwise_in_lat_lon(exported: Path, holed_plan: MissionSet) -> None:
    fence = json.loads((exported / "holed_drone0.plan").read_text())["geoFence"]
    assert fence["version"] == 2 and fence["circles"] == []
    (poly,) = fence["polygons"]  # the 2-cell hole closes when the outline grows by one cell
    assert poly["inclusion"] is True and poly["version"] == 1
    latlon = np.array(poly["polygon"])
    assert latlon.shape == (4, 2)  # a rectangle: mitre joins and simplification keep it to 4 corners
    assert (np.abs(latlon[:, 0] - 51.99) < 0.01).all() and (np.abs(latlon[:, 1] - 5.66) < 0.01).all()
    ring = np.vstack([latlon[:, ::-1], latlon[:1, ::-1]])  # back to closed (lon, lat)
    assert signed_area(ring) < 0  # clockwise on the map
    # the fence is the 70 m × 60 m field grown by 10 m on every side: 90 m × 80 m
    x, y = holed_plan.grid.lonlat_to_xy(ring[:, 0], ring[:, 1])
    assert x.max() - x.min() == pytest.approx(90.0, abs=0.01)
    assert y.max() - y.min() == pytest.approx(80.0, abs=0.01)


def _wpl_rows(text: str) -> tuple[str, list[list[str]]]:
    lines = text.splitlines()
    return lines[0], [ln.split("\t") for ln in lines[1:] if ln.strip()]


def test_wpl_matches_mission_planner_layout(exported: Path, mission_planner_sample: str, holed_plan) -> None:
    real_header, real_rows = _wpl_rows(mission_planner_sample)
    raw = (exported / "holed_drone0.waypoints").read_bytes()
    header, rows = _wpl_rows(raw.decode("ascii"))
    assert header == real_header == "QGC WPL 110"
    assert b"\r\n" in raw and raw.count(b"\r\n") == raw.count(b"\n")  # CRLF lines, as Mission Planner writes
    assert {len(r) for r in rows} == {len(r) for r in real_rows} == {12}
    # row 0: home, current, frame 0, command 16 — as in the real file
    assert rows[0][:4] == real_rows[0][:4] == ["0", "1", "0", "16"]
    assert all(r[1] == "0" and r[2] == "3" for r in rows[1:])
    assert {r[2] for r in real_rows[1:]} == {"3"}
    mission = holed_plan.missions[0]
    assert [int(r[0]) for r in rows] == list(range(mission.n_waypoints + 4))
    assert [int(r[3]) for r in rows[1:]] == [22, 178] + [16] * mission.n_waypoints + [20]
    assert all(r[11] == "1" for r in rows)
    # column 9 is latitude, column 10 longitude (in the real file too: 40.1 N, −105.2 E is Colorado)
    assert float(real_rows[0][8]) == pytest.approx(40.122269) and float(real_rows[0][9]) < -100
    wps = [r for r in rows if r[3] == "16"][1:]
    np.testing.assert_allclose([float(r[8]) for r in wps], mission.lat, atol=1e-8)
    np.testing.assert_allclose([float(r[9]) for r in wps], mission.lon, atol=1e-8)
    assert {float(r[10]) for r in wps} == {60.0}
    speed = next(r for r in rows if r[3] == "178")
    assert [float(v) for v in speed[4:8]] == [1.0, 8.0, -1.0, 0.0]
    # every numeric column parses
    for r in rows:
        [float(v) for v in r]
