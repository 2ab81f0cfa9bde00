"""``farmcover benchmark env`` runs and reports every case (a smoke test; timings are not asserted)."""

from __future__ import annotations

import json

import numpy as np

from farmcover.benchmark.env import TARGETS, ToyDictEnv
from farmcover.cli.app import main


def test_toy_reference_env() -> None:
    env = ToyDictEnv(6, 6, 2, (5, 3), max_steps=3)
    obs, _ = env.reset(seed=0)
    assert obs["drone_0"].shape == (5, 3)
    for t in range(3):
        _, rew, _, trunc, _ = env.step({"drone_0": 4, "drone_1": 4})
        assert trunc["drone_1"] is (t == 2)
    assert rew == {"drone_0": 0.0, "drone_1": 0.0}  # staying covers nothing new


def test_benchmark_env_json(capsys) -> None:
    assert main(["benchmark", "env", "--json", "--repeats", "1", "--scale", "0.01"]) == 0
    out = json.loads(capsys.readouterr().out)
    cases = {c["case"]: c for c in out["cases"]}
    assert set(cases) == set(TARGETS)
    assert cases["batched_study"]["n_envs"] == 1024 and cases["batched_study"]["drones"] == 2
    assert cases["pettingzoo"]["obs_shape"] == [10, 11, 11]
    assert all(np.isfinite(c["agent_steps_per_s"]) and c["agent_steps_per_s"] > 0 for c in cases.values())
