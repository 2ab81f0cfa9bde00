"""Evaluation: metrics of hand-checked episodes, the JSON keys, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from farmcover.cli.app import main
from farmcover.config import load_scenario
from farmcover.evaluate import EpisodeMetrics, rollout, summarize
from farmcover.planners import get_planner

CORRIDOR = """
field:
  grid: {rows: 1, cols: 4}
fleet:
  count: 1
  start: [[0, 0]]
"""

KEYS = (
    "episodes", "completion_rate", "steps_mean", "steps_min", "steps_max", "steps_std", "lower_bound_mean",
    "ratio_to_lower_bound_mean", "revisits_mean", "collisions_mean", "coverage_mean",
)  # fmt: skip


@pytest.fixture
def corridor(tmp_path: Path) -> Path:
    p = tmp_path / "corridor.yaml"
    p.write_text(CORRIDOR)
    return p


def test_corridor_episode_by_hand(corridor: Path) -> None:
    # 1x4 corridor, one drone at the west end, no clouds: 3 moves east cover it; bound ceil((4-1)/1) = 3
    (ep,) = rollout(load_scenario(corridor), get_planner("stc"), episodes=1, seed=7)
    assert (ep.seed, ep.steps, ep.completed, ep.lower_bound) == (7, 3, True, 3)
    assert ep.ratio == 1.0 and ep.coverage == 1.0
    assert (ep.revisits, ep.collisions, ep.shadow_hits) == (0, 0, 0)
    assert ep.reward == pytest.approx(30.0)  # three new cells at +10


def test_cli_json_matches_the_hand_checked_episode(
    corridor: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["evaluate", str(corridor), "--planner", "frontier", "--episodes", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in KEYS:
        assert key in out
    assert out["episodes"] == 2 and out["completion_rate"] == 1.0
    assert (out["steps_mean"], out["steps_min"], out["steps_max"], out["steps_std"]) == (3.0, 3, 3, 0.0)
    assert out["lower_bound_mean"] == 3.0 and out["ratio_to_lower_bound_mean"] == 1.0
    assert out["revisits_mean"] == 0.0 and out["collisions_mean"] == 0.0 and out["coverage_mean"] == 1.0


def test_summary_statistics_by_hand() -> None:
    def ep(steps: int, done: bool, cov: float) -> EpisodeMetrics:
        return EpisodeMetrics(0, steps, done, cov, 10, 2, 1, 0, 0, 0.0, 0.1)

    s = summarize([ep(10, True, 1.0), ep(14, True, 1.0), ep(40, False, 0.5)])
    assert s["completion_rate"] == pytest.approx(2 / 3)
    assert (s["steps_mean"], s["steps_min"], s["steps_max"], s["steps_std"]) == (12.0, 10, 14, 2.0)
    assert s["ratio_to_lower_bound_mean"] == pytest.approx(1.2)
    assert s["coverage_mean"] == pytest.approx(2.5 / 3)
    assert s["revisits_mean"] == 2.0 and s["collisions_mean"] == 1.0
    empty = summarize([ep(40, False, 0.5)])
    assert empty["steps_mean"] is None and empty["completion_rate"] == 0.0


def test_same_seeds_same_result_whatever_the_batch() -> None:
    sc = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "study_6x6_moving.yaml")
    a = rollout(sc, get_planner("frontier"), episodes=5, seed=3, batch=5)
    b = rollout(sc, get_planner("frontier"), episodes=5, seed=3, batch=2)
    assert [e.steps for e in a] == [e.steps for e in b]
    assert [e.seed for e in a] == [3, 4, 5, 6, 7]


def test_cli_lists_planners_and_rejects_unknown(corridor: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--planner", "list"]) == 0
    names = capsys.readouterr().out.split()
    from farmcover.planners import PLANNER_NAMES

    # every registered planner, in registry order; the study's baselines and the guided mode among them
    assert names == list(PLANNER_NAMES)
    assert {"stc", "partition-stc", "stc-replan", "longest-path", "islands-stc", "frontier", "guided"} <= set(
        names
    )
    assert main(["evaluate", str(corridor), "--planner", "nope"]) == 2
    assert "unknown planner 'nope'" in capsys.readouterr().err


def test_table_output(corridor: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", str(corridor), "--planner", "stc", "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "completion_rate" in out and "steps_mean" in out


def test_cli_forecast_override_is_labelled_and_changes_what_planners_know(
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario = str(Path(__file__).resolve().parents[2] / "scenarios" / "study_6x6_moving.yaml")
    out = {}
    for args in ([], ["--forecast", "model"], ["--forecast", "oracle", "--oracle-steps", "1"]):
        assert main(["evaluate", scenario, "--planner", "frontier", "--episodes", "6", "--json", *args]) == 0
        row = json.loads(capsys.readouterr().out)
        out[row["forecast"]] = row
    assert set(out) == {"none", "model", "oracle-1"}  # the scenario's own is none
    assert out["oracle-1"]["collisions_mean"] == 0.0  # it sees where the obstacles go next
    assert out["none"]["steps_mean"] != out["oracle-1"]["steps_mean"]
    assert main(["evaluate", scenario, "--planner", "frontier", "--forecast", "psychic"]) == 2
    assert "unknown mode 'psychic'" in capsys.readouterr().err
    assert main(["evaluate", scenario, "--planner", "frontier", "--oracle-steps", "2"]) == 2
    assert "--oracle-steps is only read with --forecast oracle" in capsys.readouterr().err
