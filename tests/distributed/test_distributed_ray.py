"""``--ray`` on a local 2-CPU Ray instance (started once for the module): ``farmcover evaluate`` and
``farmcover benchmark study`` / ``fields`` give the numbers of the local run, an unreachable address is one
error line within 30 s, and a local instance listens on 127.0.0.1 only."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from farmcover.cli.app import main
from farmcover.distributed import Cluster, connect
from tests.distributed.conftest import require_ray

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
#: timings, not results: they differ between any two runs, on Ray or not
TIMING_KEYS = {"wall_s", "wall_s_per_episode"}

pytestmark = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module")
def local_ray() -> Iterator[Cluster]:
    """One local Ray instance of 2 CPUs for the module; the commands run here join it (connect() reuses
    an instance this process already holds)."""
    require_ray()
    with connect(None, num_cpus=2) as cluster:
        yield cluster


def _without_timings(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def _json_of(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict[str, Any]:
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 0, captured.err[-2000:]
    return json.loads(captured.out)


def test_a_local_instance_is_private(local_ray: Cluster) -> None:
    host, port = local_ray.address.rsplit(":", 1)
    assert host == "127.0.0.1" and local_ray.started_here and local_ray.num_cpus == 2
    with socket.create_connection(("127.0.0.1", int(port)), timeout=5):
        pass
    # the GCS does not answer on the machine's network address (where it has one)
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect(("192.0.2.1", 9))  # a route lookup: UDP connect sends nothing
            outside = probe.getsockname()[0]
    except OSError:
        outside = "127.0.0.1"
    if not outside.startswith("127."):
        with pytest.raises(OSError), socket.create_connection((outside, int(port)), timeout=5):
            pass


@pytest.mark.parametrize(
    "argv",
    [
        # the planner of the README's table that plays 200 episodes in seconds (sampled-rollout: minutes)
        ["study_6x6_moving.yaml", "--planner", "frontier-rollout", "--episodes", "200"],
        ["two_drones.yaml", "--planner", "frontier", "--episodes", "200"],
        ["two_drones.yaml", "--planner", "stc", "--episodes", "200", "--seed", "1000", "--ray-tasks", "3"],
    ],
    ids=["study_6x6_moving", "two_drones", "two_drones-3-tasks"],
)
def test_evaluate_on_ray_prints_the_local_json(local_ray: Cluster, capsys, argv: list[str]) -> None:
    cmd = ["evaluate", str(SCENARIOS / argv[0]), *argv[1:], "--json"]
    cmd_local = [a for a in cmd if a not in ("--ray-tasks", "3")]
    local = _json_of(capsys, cmd_local)
    on_ray = _json_of(capsys, [*cmd, "--ray"])
    assert local["episodes"] == 200 and local["completed"] > 150
    assert _without_timings(on_ray) == _without_timings(local)
    assert on_ray["wall_s_per_episode"] > 0


def test_evaluate_a_policy_on_ray_loads_it_in_the_workers(local_ray: Cluster, capsys) -> None:
    zip_path = ROOT / "policies" / "study_6x6_moving" / "model.zip"
    cmd = ["evaluate", str(SCENARIOS / "study_6x6_moving.yaml"), "--policy", str(zip_path)]
    cmd += ["--episodes", "70", "--seed", "5", "--json"]
    local = _json_of(capsys, cmd)
    on_ray = _json_of(capsys, [*cmd, "--ray"])
    assert _without_timings(on_ray) == _without_timings(local)
    assert local["steps_mean"] > 35  # not trivially equal: at least the lower bound


def test_benchmark_study_on_ray_equals_the_local_run(local_ray: Cluster, capsys, tmp_path: Path) -> None:
    # one policy (ppo and ppo [model] rows, loaded in the workers), two planners, the four multi tasks
    policies = tmp_path / "policies" / "study_6x6_moving"
    policies.mkdir(parents=True)
    (policies / "model.zip").write_bytes((ROOT / "policies" / "study_6x6_moving" / "model.zip").read_bytes())
    cmd = ["benchmark", "study", "--episodes", "40", "--tasks", "moving", "--planners", "frontier,stc"]
    cmd += ["--multi-episodes", "8", "--policy-dir", str(tmp_path / "policies"), "--json"]
    local = _json_of(capsys, cmd)
    on_ray = _json_of(capsys, [*cmd, "--ray"])
    rows = on_ray["study"]["moving"]["rows"]
    assert set(rows) == {"ppo", "frontier", "stc", "ppo [model]", "frontier [model]", "stc [model]"}
    # a task per row: 6 rows of 40 episodes (one wave each) and 8 multi rows of 8
    assert on_ray["meta"].pop("ray") == {"cpus": 2, "tasks": 6 + 8}
    assert _without_timings(on_ray) == _without_timings(local)


def test_benchmark_fields_on_ray_equals_the_local_run(local_ray: Cluster, capsys, shared_data: Path) -> None:
    cmd = ["benchmark", "fields", "--fields", "dk_9ha_hole", "--planners", "frontier,stc"]
    cmd += ["--episodes", "6", "--policy-dir", str(ROOT / "no-policies-here"), "--json"]
    local = _json_of(capsys, cmd)
    on_ray = _json_of(capsys, [*cmd, "--ray", "--ray-tasks", "2"])
    assert len(local["cases"]) == 4 and on_ray["meta"].pop("ray") == {"cpus": 2, "tasks": 8}
    assert _without_timings(on_ray) == _without_timings(local)


def test_an_unreachable_address_is_one_error_line_within_30_s() -> None:
    require_ray()
    t0 = time.monotonic()
    args = ["--planner", "stc", "--episodes", "2", "--ray", "--address", "127.0.0.1:1"]
    proc = subprocess.run(
        [sys.executable, "-m", "farmcover.cli.app", "evaluate", str(SCENARIOS / "two_drones.yaml"), *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert time.monotonic() - t0 < 30
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: --address 127.0.0.1:1: no Ray cluster answers there")
    assert proc.stdout == ""
