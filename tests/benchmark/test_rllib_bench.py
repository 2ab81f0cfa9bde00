"""``farmcover benchmark rllib``: the projection's arithmetic, and one round of every contender on Ray."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from farmcover.benchmark.rllib import PROJECTED, project
from tests.distributed.conftest import require_ray


def test_projection_is_synchronous_ppo_arithmetic() -> None:
    # 4,096 agent-steps per iteration, 1,024 agent-steps/s per runner, a 2 s update
    rows = project(1024.0, 2.0, 4096)
    assert [r["runners"] for r in rows] == list(PROJECTED)
    assert rows[0]["iteration_s"] == pytest.approx(4.0 + 2.0)
    assert rows[1]["iteration_s"] == pytest.approx(2.0 + 2.0)
    assert rows[1]["agent_steps_per_s"] == pytest.approx(1024.0)
    # the update bounds it: never more than batch / update seconds
    assert all(r["agent_steps_per_s"] < 4096 / 2.0 for r in rows)


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_one_round_of_every_contender(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    require_ray()
    from farmcover.cli.app import main
    from tests.train.test_rllib import SMALL_YAML

    path = tmp_path / "small.yaml"
    path.write_text(SMALL_YAML, encoding="utf-8")
    assert main(["benchmark", "rllib", str(path), "--rounds", "1", "--runners", "1,2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    rows = result["rows"]
    assert set(rows) == {"sb3", "rllib-1", "rllib-2", "rllib-pettingzoo-1"}
    # SMALL_YAML: n_steps 64 × n_envs 4 = 256 env steps of 2 drones per iteration on every route
    assert {r["agent_steps_per_iteration"] for r in rows.values()} == {512}
    assert all(r["sampling_agent_steps_per_s"]["median"] > 0 for r in rows.values())
    assert result["sampling_ratio"]["of"] == "rllib-2 / rllib-1"
    assert result["meta"]["cores"] == os.cpu_count()
