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


def test_profile_lists_the_kernels_of_both_cases(capsys) -> None:
    from farmcover.benchmark.env import profile_cases

    text = profile_cases(scale=0.01, n_envs=8, top=40)
    head_pz, head_vec = (ln for ln in text.splitlines() if "a step under cProfile" in ln)
    assert head_pz.startswith("farmcover_v0, 32×32, 4 drones, wind, egocentric: 30 steps")
    assert head_vec.startswith("FarmcoverVecEnv B = 8, the same scenario: 2 steps")
    pz, vec = text.split("\n\nFarmcoverVecEnv")
    for part in (pz, vec):
        # the numba kernels of a step, once a step each: the drones, the wind, the forecast, the image
        for kernel in ("step_drones", "wind_advance", "wind_ta_near", "_egocentric_serial"):
            row = next(ln for ln in part.splitlines() if f"({kernel})" in ln)
            assert row.split("|")[2].strip() == "1.00", row
    shares = [int(ln.split("|")[4].strip().rstrip("%")) for ln in pz.splitlines() if ln.startswith("| `")]
    assert shares == sorted(shares, reverse=True) and all(0 <= x <= 100 for x in shares)  # by own time
    assert main(["benchmark", "env", "--profile", "--scale", "0.01"]) == 0
    assert "FarmcoverVecEnv B = 1024" in capsys.readouterr().out
