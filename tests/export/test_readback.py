"""Every export read back by a parser that farmcover did not write.

* ``QGC WPL 110``: pymavlink's ``MAVWPLoader`` (the loader MAVProxy uses), items checked against MAVLink's
  own command and frame tables.
* QGroundControl ``.plan``: no maintained reader exists on PyPI (MAVSDK's importer needs its gRPC server),
  so each item is rebuilt as a pymavlink ``MISSION_ITEM_INT`` message and packed, which checks every field's
  type and range, and its command and frame are looked up in pymavlink's MAVLink tables.
* KML: fastkml. GeoJSON: the ``geojson`` package's validator. DJI WPML: lxml (tests/export/test_wpml.py).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from farmcover.export import MissionSet

pymavlink = pytest.importorskip("pymavlink")
from pymavlink import mavutil, mavwp  # noqa: E402

MAV_CMD = mavutil.mavlink.enums["MAV_CMD"]
MAV_FRAME = mavutil.mavlink.enums["MAV_FRAME"]


@pytest.mark.parametrize("drone", [0, 1])
def test_wpl_read_by_pymavlink(exported: Path, holed_plan: MissionSet, drone: int) -> None:
    m = holed_plan.missions[drone]
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(exported / f"holed_drone{drone}.waypoints"))
    assert n == m.n_waypoints + 4  # home row, takeoff, speed, waypoints, return
    items = [loader.wp(i) for i in range(n)]
    names = [MAV_CMD[w.command].name for w in items]
    assert names[1:3] == ["MAV_CMD_NAV_TAKEOFF", "MAV_CMD_DO_CHANGE_SPEED"]
    assert names[-1] == "MAV_CMD_NAV_RETURN_TO_LAUNCH"
    wps = items[3:-1]
    assert {MAV_FRAME[w.frame].name for w in wps} == {"MAV_FRAME_GLOBAL_RELATIVE_ALT"}
    np.testing.assert_allclose([w.x for w in wps], m.lat, atol=1e-8)
    np.testing.assert_allclose([w.y for w in wps], m.lon, atol=1e-8)
    assert {w.z for w in wps} == {m.altitude_m}


@pytest.mark.parametrize("drone", [0, 1])
def test_plan_items_are_valid_mavlink(exported: Path, holed_plan: MissionSet, drone: int) -> None:
    doc = json.loads((exported / f"holed_drone{drone}.plan").read_text())
    mav = mavutil.mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    items = doc["mission"]["items"]
    for seq, it in enumerate(items):
        assert it["command"] in MAV_CMD and it["frame"] in MAV_FRAME
        p = [math.nan if v is None else float(v) for v in it["params"]]
        positional = MAV_FRAME[it["frame"]].name == "MAV_FRAME_GLOBAL_RELATIVE_ALT"
        x = round(p[4] * 1e7) if positional else 0
        y = round(p[5] * 1e7) if positional else 0
        msg = mavutil.mavlink.MAVLink_mission_item_int_message(
            1, 1, seq, it["frame"], it["command"], 0, int(it["autoContinue"]), *p[:4], x, y, p[6]
        )
        assert len(msg.pack(mav)) > 0
    lat = [it["params"][4] for it in items if it["command"] == 16]
    np.testing.assert_allclose(lat, holed_plan.missions[drone].lat, atol=1e-8)


def test_kml_read_by_fastkml(exported: Path, holed_plan: MissionSet) -> None:
    fastkml = pytest.importorskip("fastkml")
    doc = fastkml.kml.KML.parse(exported / "holed.kml").features[0]
    placemarks = list(doc.features)
    assert [p.name for p in placemarks] == ["holed field", "drone 0", "drone 1"]
    field = placemarks[0].kml_geometry.geometry
    assert len(list(field.interiors)) == 1  # the hole
    for pm, m in zip(placemarks[1:], holed_plan.missions, strict=True):
        coords = np.asarray(pm.kml_geometry.geometry.coords)
        np.testing.assert_allclose(coords[:, 0], m.lon, atol=1e-8)
        np.testing.assert_allclose(coords[:, 1], m.lat, atol=1e-8)
        assert set(coords[:, 2]) == {m.altitude_m}
        assert pm.kml_geometry.altitude_mode.value == "relativeToGround"


def test_geojson_valid_for_the_geojson_package(exported: Path, holed_plan: MissionSet) -> None:
    geojson = pytest.importorskip("geojson")
    for name in ["holed.geojson", "holed_drone0.geojson", "holed_drone1.geojson"]:
        obj = geojson.loads((exported / name).read_text())
        assert obj.is_valid, (name, obj.errors())
    fc = geojson.loads((exported / "holed.geojson").read_text())
    lines = [f for f in fc["features"] if f["properties"]["kind"] == "mission"]
    for f, m in zip(lines, holed_plan.missions, strict=True):
        np.testing.assert_allclose(np.asarray(f["geometry"]["coordinates"])[:, 0], m.lon, atol=1e-7)
