"""Evaluation in flight time, energy and turns: hand-computed missions, planners, policies, JSON keys."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from farmcover.cli.app import main
from farmcover.config import Scenario, load_scenario
from farmcover.evaluate import EpisodeMetrics, rollout, summarize
from farmcover.evaluate.metrics import drone_flight
from farmcover.field import build_grid
from farmcover.flight import FlightSection, fly
from farmcover.planners import get_planner

REPO = Path(__file__).resolve().parents[2]

#: one row of 9 cells of 10 m, a drone at the west end flying 10 m/s at 60 m (mavic3m: climb and descent
#: at 6 m/s, acceleration and braking at 2 m/s²)
STRIP = """
field:
  grid: {rows: 1, cols: 9}
cell: {size_m: 10}
fleet:
  count: 1
  start: [[0, 0]]
  speed_mps: 10
  altitude_m: 60
"""

#: 3×3 with the south-west 2×2 blocked: the free cells form an L, east along row 0, then south down col 2
L_FIELD = """
field:
  grid: {rows: 3, cols: 3, blocked: [[1, 0], [1, 1], [2, 0], [2, 1]]}
cell: {size_m: 10}
fleet:
  count: 1
  start: [[0, 0]]
  speed_mps: 10
  altitude_m: 60
"""

#: two drones among moving obstacles, anchored on the map so that `farmcover plan` can fly it too
ANCHORED = """
field:
  grid: {rows: 8, cols: 9, blocked: [[3, 2], [3, 3]], origin_lonlat: [5.66, 51.99]}
cell: {size_m: 10}
fleet: {count: 2, speed_mps: 5}
clouds: {model: grid, count: 4}
"""

FLIGHT_KEYS = ("flight_time_s_mean", "flight_time_s_max", "energy_wh_mean", "energy_wh_max", "turns_mean")


def _scenario(tmp_path: Path, text: str, name: str = "s.yaml") -> Scenario:
    p = tmp_path / name
    p.write_text(text)
    return load_scenario(p)


def rest_to_rest_s(length_m: float, accel: float = 2.0, cruise: float = 10.0) -> float:
    """Time of a straight leg from standstill to standstill, accelerating and braking at ``accel``."""
    if length_m >= cruise**2 / accel:  # reaches cruise: accelerate, cruise, brake
        return 2 * cruise / accel + (length_m - cruise**2 / accel) / cruise
    return 2 * math.sqrt(length_m / accel)  # triangular: peak speed sqrt(accel · length)


def test_straight_strip_is_one_leg_of_the_flight_model(tmp_path: Path) -> None:
    # 8 moves east, no turn: climb 60/6 = 10 s, 80 m out (5 s up to 10 m/s over 25 m, 30 m cruise in 3 s,
    # 5 s braking) = 13 s, 80 m back = 13 s, descent 10 s: 46 s
    sc = _scenario(tmp_path, STRIP)
    (ep,) = rollout(sc, get_planner("stc"), episodes=1, seed=0)
    assert ep.steps == 8 and ep.completed
    assert rest_to_rest_s(80.0) == 13.0
    assert ep.flight_time_s == pytest.approx(10 + 13 + 13 + 10)
    assert ep.turns == 0
    grid = build_grid(sc)
    x, y = grid.cell_to_xy([0, 0], [0, 8])
    leg = fly(np.column_stack([x, y]), np.zeros(2), 60.0, 10.0, FlightSection())
    assert ep.flight_time_s == pytest.approx(leg.time_s)
    assert ep.energy_wh == pytest.approx(leg.energy_wh)


def test_l_shaped_path_has_exactly_one_turn(tmp_path: Path) -> None:
    # east 20 m, stop for the 90° turn, south 20 m, straight back 20·√2 m: each leg rest to rest
    sc = _scenario(tmp_path, L_FIELD)
    (ep,) = rollout(sc, get_planner("stc"), episodes=1, seed=0)
    assert ep.steps == 4 and ep.completed
    assert ep.turns == 1
    want = 10 + 2 * rest_to_rest_s(20.0) + rest_to_rest_s(20 * math.sqrt(2)) + 10
    assert ep.flight_time_s == pytest.approx(want)


def test_waits_hover_at_hover_power_and_final_waits_are_dropped(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, STRIP)
    grid = build_grid(sc)
    straight = np.array([(0, c) for c in range(9)])
    flown = drone_flight(straight, grid, sc)
    # two steps (1 s each: 10 m at 10 m/s) waiting at launch before flying: 2 s at hover power
    waited = drone_flight(np.vstack([straight[:1], straight[:1], straight]), grid, sc)
    assert waited.time_s == pytest.approx(flown.time_s + 2.0)
    assert waited.energy_wh == pytest.approx(flown.energy_wh + FlightSection().hover_power_w * 2.0 / 3600)
    # waiting at the end of the strip: the drone returns instead of hovering until the episode ends
    lingered = drone_flight(np.vstack([straight, straight[-1:], straight[-1:]]), grid, sc)
    assert lingered.time_s == flown.time_s and lingered.energy_wh == flown.energy_wh


def test_fleet_flight_matches_farmcover_plan_on_the_same_episode(tmp_path: Path) -> None:
    """The frontier episode evaluated on seed 4 is the mission `farmcover plan --seed 4` flies."""
    from farmcover.export.planning import plan_missions

    sc = _scenario(tmp_path, ANCHORED)
    grid = build_grid(sc)
    (ep,) = rollout(sc, get_planner("frontier"), episodes=1, seed=4, grid=grid)
    missions, _ = plan_missions(sc, grid, "frontier", seed=4)
    reports = missions.reports
    assert len(reports) == 2
    assert ep.flight_time_s == pytest.approx(max(r.time_s for r in reports))
    assert ep.energy_wh == pytest.approx(sum(r.energy_wh for r in reports))
    assert ep.turns == sum(r.turns for r in reports)


def test_planner_and_shipped_policy_report_flight_keys() -> None:
    from farmcover.train import LearnedPolicy

    sc = load_scenario(REPO / "scenarios" / "study_6x6_moving.yaml")
    policy = LearnedPolicy.from_file(sc, REPO / "policies" / "study_6x6_moving" / "model.zip")
    for player in (get_planner("frontier"), policy):
        episodes = rollout(sc, player, episodes=4, seed=0)
        for e in episodes:
            # at least the climb and descent (10 s each) and one second for every cell entered
            assert e.flight_time_s is not None and e.flight_time_s > 20 + 35
            assert e.energy_wh is not None and e.energy_wh > 0
            assert e.turns is not None and e.turns >= 1
        s = summarize(episodes)
        for key in FLIGHT_KEYS:
            assert s[key] is not None and s[key] > 0, (player, key)
        assert s["flight_time_s_max"] >= s["flight_time_s_mean"]


def test_same_seeds_same_flight_whatever_the_batch() -> None:
    sc = load_scenario(REPO / "scenarios" / "study_6x6_moving.yaml")
    a = rollout(sc, get_planner("frontier"), episodes=5, seed=3, batch=5)
    b = rollout(sc, get_planner("frontier"), episodes=5, seed=3, batch=2)
    c = rollout(sc, get_planner("frontier"), episodes=5, seed=3, batch=5)
    key = [(e.flight_time_s, e.energy_wh, e.turns) for e in a]
    assert key == [(e.flight_time_s, e.energy_wh, e.turns) for e in b]
    assert key == [(e.flight_time_s, e.energy_wh, e.turns) for e in c]
    assert len(set(key)) > 1  # the seeds differ, so the missions do


def test_summary_flight_statistics_by_hand() -> None:
    def ep(done: bool, time_s: float | None, wh: float | None, turns: int | None) -> EpisodeMetrics:
        return EpisodeMetrics(0, 10, done, 1.0, 10, 0, 0, 0, 0, 0.0, 0.1, time_s, wh, turns)

    s = summarize([ep(True, 100.0, 4.0, 6), ep(True, 140.0, 5.0, 9), ep(False, 900.0, 30.0, 50)])
    assert (s["flight_time_s_mean"], s["flight_time_s_max"]) == (120.0, 140.0)  # completed episodes only
    assert (s["energy_wh_mean"], s["energy_wh_max"], s["turns_mean"]) == (4.5, 5.0, 7.5)
    none = summarize([ep(True, None, None, None)])
    assert all(none[k] is None for k in FLIGHT_KEYS)


def test_speed_the_airframe_cannot_fly_leaves_flight_empty(tmp_path: Path) -> None:
    # 20 m/s is over the mavic3m preset's 15 m/s: steps are still evaluated, flight is None
    sc = _scenario(tmp_path, STRIP.replace("speed_mps: 10", "speed_mps: 20"))
    (ep,) = rollout(sc, get_planner("stc"), episodes=1, seed=0)
    assert ep.steps == 8 and ep.flight_time_s is None and ep.energy_wh is None and ep.turns is None
    (off,) = rollout(_scenario(tmp_path, STRIP), get_planner("stc"), episodes=1, seed=0, flight=False)
    assert off.steps == 8 and off.flight_time_s is None


def test_cli_json_has_the_flight_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "strip.yaml"
    p.write_text(STRIP)
    assert main(["evaluate", str(p), "--planner", "frontier", "--episodes", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in FLIGHT_KEYS:
        assert key in out
    assert out["steps_mean"] == 8.0
    assert out["flight_time_s_mean"] == pytest.approx(46.0) and out["flight_time_s_max"] == pytest.approx(
        46.0
    )
    assert out["turns_mean"] == 0.0 and out["energy_wh_mean"] > 0
