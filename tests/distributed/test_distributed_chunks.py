"""The pieces of ``--ray`` that need no Ray: how seeds are cut into chunks, a chunk's episodes against one
local rollout, a task's independence from field files, and the errors raised before Ray is reached."""

from __future__ import annotations

import inspect
import sys
from dataclasses import asdict
from pathlib import Path

import pytest

from farmcover.cli.app import main
from farmcover.config import load_scenario
from farmcover.distributed import ClusterError, connect
from farmcover.distributed.evaluate import (
    EVALUATE_BATCH,
    PolicySpec,
    RolloutJob,
    plan_chunks,
    play_chunk,
)
from farmcover.evaluate import rollout
from farmcover.field import build_grid
from tests.distributed.conftest import require_ray

ROOT = Path(__file__).resolve().parents[2]


def _episodes(metrics: list) -> list[dict]:
    """Per-episode metrics without the timing (``wall_s`` is a clock reading)."""
    return [{k: v for k, v in asdict(m).items() if k != "wall_s"} for m in metrics]


def _chunked(sc, spec: PolicySpec, episodes: int, seed: int, batch: int, tasks: int | None) -> list:
    """The chunks of ``--ray`` played one after another in this process, as the tasks play them."""
    grid = build_grid(sc)
    wave = min(batch, episodes)
    out: list = []
    for first, n in plan_chunks(episodes, seed, wave, tasks):
        out += play_chunk(RolloutJob(sc, grid, spec, wave), first, n)[0]
    return out


def test_chunks_are_whole_waves_covering_the_seeds_once() -> None:
    # 200 episodes in waves of 32: 6 full waves and one of 8
    assert plan_chunks(200, 0, 32) == [(0, 32), (32, 32), (64, 32), (96, 32), (128, 32), (160, 32), (192, 8)]
    # capped at 3 tasks: the 7 waves as 3 + 2 + 2, each chunk starting on a wave of the local run
    assert plan_chunks(200, 10, 32, tasks=3) == [(10, 96), (106, 64), (170, 40)]
    assert plan_chunks(5, 0, 32, tasks=8) == [(0, 5)]
    assert plan_chunks(0, 0, 32) == []
    for episodes, wave, tasks in [(1000, 256, None), (999, 32, 5), (33, 32, 2), (7, 1, 3)]:
        chunks = plan_chunks(episodes, 4, wave, tasks)
        seeds = [s for first, n in chunks for s in range(first, first + n)]
        assert seeds == list(range(4, 4 + episodes))
        assert all((first - 4) % wave == 0 for first, _ in chunks)


def test_wave_sizes_are_those_of_the_local_commands() -> None:
    from farmcover.benchmark.study import ROW_BATCH, evaluate_method

    assert inspect.signature(rollout).parameters["batch"].default == EVALUATE_BATCH
    assert inspect.signature(evaluate_method).parameters["batch"].default == ROW_BATCH


@pytest.mark.parametrize(
    ("stem", "planner", "episodes", "tasks"),
    [("study_6x6_moving", "frontier-rollout", 100, None), ("two_drones", "frontier", 70, 2)],
)
def test_chunked_planner_episodes_equal_one_rollout(stem: str, planner: str, episodes: int, tasks) -> None:
    from farmcover.planners import get_planner

    sc = load_scenario(ROOT / "scenarios" / f"{stem}.yaml")
    local = rollout(sc, get_planner(planner), episodes, seed=3)
    chunked = _chunked(sc, PolicySpec.of_planner(planner), episodes, 3, EVALUATE_BATCH, tasks)
    assert [m.seed for m in chunked] == list(range(3, 3 + episodes))
    assert _episodes(chunked) == _episodes(local)
    assert len({m.steps for m in local}) > 3  # the episodes differ: equal lists are not all one episode


def test_chunked_policy_from_its_bytes_equals_the_cli_load() -> None:
    from farmcover.train.load import LearnedPolicy

    sc = load_scenario(ROOT / "scenarios" / "study_6x6_moving.yaml")
    zip_path = ROOT / "policies" / "study_6x6_moving" / "model.zip"
    local = rollout(sc, LearnedPolicy.from_file(sc, zip_path), 22, seed=11, batch=8)
    chunked = _chunked(sc, PolicySpec.of_file(zip_path), 22, 11, 8, None)  # waves of 8, 8, 6: 3 chunks
    assert _episodes(chunked) == _episodes(local)


def test_a_task_reads_no_field_file(tmp_path: Path) -> None:
    """Workers get the driver's grid: a scenario whose field file is not there still plays (planner and
    policy), and gives the episodes of the real file."""
    from farmcover.errors import FieldImportError

    sc = load_scenario(ROOT / "scenarios" / "two_drones.yaml")
    grid = build_grid(sc)
    gone = sc.with_updates(field=sc.field.model_copy(update={"path": str(tmp_path / "absent.json")}))
    with pytest.raises(FieldImportError, match="not found"):
        build_grid(gone)
    policy = PolicySpec.of_file(ROOT / "policies" / "two_drones" / "model.zip")
    for spec in (PolicySpec.of_planner("frontier"), policy):
        here, _ = play_chunk(RolloutJob(sc, grid, spec, 4), 0, 4)
        there, _ = play_chunk(RolloutJob(gone, grid, spec, 4), 0, 4)
        assert _episodes(there) == _episodes(here)


def test_ray_missing_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(ClusterError, match=r"farmcover\[ray\]"), connect(None):
        pass


@pytest.mark.parametrize(
    ("address", "message"),
    [("nonsense", "give 'auto' or HOST:PORT"), ("10.0.0.5:99999", "give 'auto' or HOST:PORT")],
)
def test_malformed_address_is_refused(address: str, message: str) -> None:
    require_ray()
    with pytest.raises(ClusterError, match=message), connect(address):
        pass


@pytest.mark.parametrize("option", [["--address", "auto"], ["--ray-tasks", "3"]])
def test_ray_options_without_ray_are_refused(capsys, option: list[str]) -> None:
    scen = str(ROOT / "scenarios" / "two_drones.yaml")
    assert main(["evaluate", scen, "--planner", "stc", "--episodes", "1", *option]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {option[0]} is read with --ray only"]
