"""Flight time and energy, with expected values worked out by hand from the model's equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from farmcover.errors import ScenarioError
from farmcover.flight import AIRFRAMES, FlightSection, check_battery, fly
from farmcover.flight.power import GRAVITY_MPS2

# a 100 m leg east, 10 m north, 100 m west: two 90° turns, then 10 m back to launch
U_TURN = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 10.0], [0.0, 10.0]])


def test_stop_at_right_angle_turns_hand_computed() -> None:
    f = FlightSection(airframe="mavic3m", accel_mps2=2.0, decel_mps2=2.0)
    r = fly(U_TURN, np.zeros(4), altitude_m=60.0, airspeed_mps=8.0, flight=f)
    # 100 m from rest to rest at 8 m/s, 2 m/s²: 4 s up (16 m), 68 m / 8 = 8.5 s, 4 s down -> 16.5 s
    # 10 m from rest to rest never reaches 8 m/s: peak sqrt(2·10) = 4.472 m/s, 2 × 2.236 s
    leg10 = 2 * math.sqrt(20.0) / 2.0
    assert r.survey_s == pytest.approx(16.5 + leg10 + 16.5)
    assert r.return_s == pytest.approx(leg10)
    assert r.climb_s == pytest.approx(60.0 / 6.0)  # 6 m/s climb (spec)
    assert r.descent_s == pytest.approx(60.0 / 6.0)
    assert r.time_s == pytest.approx(10.0 + 33.0 + 2 * leg10 + 10.0)
    assert r.turns == 2
    assert r.stops == 2
    assert r.distance_m == pytest.approx(220.0)


def test_slow_down_follows_the_turn_angle() -> None:
    f = FlightSection(accel_mps2=2.0, decel_mps2=2.0)
    straight = fly(np.array([[0.0, 0.0], [200.0, 0.0]]), np.zeros(2), 60.0, 8.0, f)
    times = []
    for deg in (0.0, 30.0, 60.0, 90.0, 135.0):
        a = math.radians(deg)
        xy = np.array([[0.0, 0.0], [100.0, 0.0], [100.0 + 100.0 * math.cos(a), 100.0 * math.sin(a)]])
        times.append(fly(xy, np.zeros(3), 60.0, 8.0, f).survey_s)
    assert times[0] == pytest.approx(straight.survey_s)
    assert times == sorted(times)
    assert times[3] == pytest.approx(times[4])  # stopped at 90° and at 135° alike
    # 60°: passes at 8 cos 60° = 4 m/s; braking 8 -> 4 and back costs (4/2 + 4/2) s - (12 + 12) m / 8 m/s
    assert times[2] - times[0] == pytest.approx(4.0 - 24.0 / 8.0)


def test_curved_turns_are_faster_and_shorter() -> None:
    stop = fly(U_TURN, np.zeros(4), 60.0, 8.0, FlightSection())
    curved = fly(U_TURN, np.zeros(4), 60.0, 8.0, FlightSection(curved_turns=True, max_bank_deg=20.0))
    assert curved.time_s < stop.time_s
    assert curved.stops == 0
    # the 10 m legs let each arc start 5 m before its corner: r = 5 m, v = sqrt(g tan 20° · 5); three
    # corners (the two survey turns and the turn onto the 10 m return leg) each save 2r - r·π/2
    r = 5.0
    assert curved.distance_m == pytest.approx(220.0 - 3 * (2 * r - r * math.pi / 2))
    assert math.sqrt(GRAVITY_MPS2 * math.tan(math.radians(20.0)) * r) == pytest.approx(4.22, abs=0.01)


def test_wind_along_a_leg_changes_ground_speed() -> None:
    out_and_back = np.array([[0.0, 0.0], [1000.0, 0.0]])
    calm = fly(out_and_back, np.zeros(2), 60.0, 10.0, FlightSection(accel_mps2=50, decel_mps2=50))
    # 4 m/s from the west: 14 m/s east, 6 m/s back west
    windy = fly(
        out_and_back, np.zeros(2), 60.0, 10.0, FlightSection(accel_mps2=50, decel_mps2=50, wind_speed_mps=4)
    )
    assert calm.survey_s + calm.return_s == pytest.approx(200.0, rel=0.01)
    assert windy.survey_s == pytest.approx(1000 / 14, rel=0.01)
    assert windy.return_s == pytest.approx(1000 / 6, rel=0.01)
    assert windy.energy_wh > calm.energy_wh


def test_crosswind_keeps_airspeed() -> None:
    # 6 m/s from the north on an eastward track at 10 m/s airspeed: ground speed sqrt(100 - 36) = 8
    f = FlightSection(accel_mps2=50, decel_mps2=50, wind_speed_mps=6, wind_from_deg=0)
    r = fly(np.array([[0.0, 0.0], [800.0, 0.0]]), np.zeros(2), 60.0, 10.0, f)
    assert r.survey_s == pytest.approx(100.0, rel=0.01)


def test_holds_cost_hover_energy() -> None:
    f = FlightSection()
    a = fly(U_TURN, np.zeros(4), 60.0, 8.0, f)
    b = fly(U_TURN, np.array([0.0, 30.0, 0.0, 0.0]), 60.0, 8.0, f)
    assert b.time_s - a.time_s == pytest.approx(30.0)
    assert b.energy_wh - a.energy_wh == pytest.approx(f.hover_power_w * 30.0 / 3600.0)


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_presets_reproduce_the_published_endurance(name: str) -> None:
    spec = AIRFRAMES[name]
    f = FlightSection(airframe=name)
    pm = f.power_model()
    assert spec.battery_wh * 60.0 / pm.power_w(0.0) == pytest.approx(spec.hover_min, rel=1e-3)
    assert spec.battery_wh * 60.0 / pm.power_w(spec.flight_speed_mps) == pytest.approx(
        spec.flight_min, rel=1e-3
    )
    # the U-shaped curve: cheaper at a moderate speed than in hover, dearer at the top speed than at 9 m/s
    assert pm.power_w(spec.flight_speed_mps) < pm.power_w(0.0) < pm.power_w(spec.max_speed_mps + 5.0)


def test_scenario_values_override_the_preset() -> None:
    f = FlightSection(airframe="m350", battery_wh=300.0)
    assert f.battery_wh == 300.0
    assert f.mass_kg == AIRFRAMES["m350"].mass_kg
    assert f.usable_wh == pytest.approx(300.0 * 0.8)


def test_speed_above_the_airframe_limit_is_refused() -> None:
    with pytest.raises(
        ScenarioError, match=r"fleet.speed_mps: 16 m/s exceeds the airframe's max_speed_mps 15"
    ):
        fly(U_TURN, np.zeros(4), 60.0, 16.0, FlightSection(airframe="mavic3m"))


def test_wind_stronger_than_the_airspeed_is_refused() -> None:
    with pytest.raises(ScenarioError, match="wind_speed_mps: 12 m/s of wind leaves no headway"):
        fly(U_TURN, np.zeros(4), 60.0, 10.0, FlightSection(wind_speed_mps=12))


def test_impossible_battery_names_the_limit() -> None:
    f = FlightSection(battery_wh=1.0)  # 0.8 Wh usable; the climb to 60 m alone takes about 0.5 Wh
    check_battery(0.0, 30.0, 8.0, f)
    with pytest.raises(
        ScenarioError, match=r"battery_wh: 1 Wh less the 20 % reserve leaves 0.80 Wh, less than"
    ):
        check_battery(200.0, 60.0, 8.0, f)
