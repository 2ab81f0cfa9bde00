"""The Gymnasium single-drone env passes Gymnasium's and SB3's env checkers."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from env_helpers import scenario
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import farmcover.env  # noqa: F401  (registers farmcover/SingleDrone-v0)
from farmcover import farmcover_v0
from farmcover.env.single import SingleDroneEnv
from farmcover.errors import ScenarioError


@pytest.mark.parametrize(
    ("preset", "clouds"),
    [("study", "static"), ("study_memory", "grid"), ("study_guided", "grid"), ("egocentric", "wind")],
)
def test_env_checkers(preset: str, clouds: str) -> None:
    # flat layout: SB3's checker asks image observations to be uint8 and at least 36×36
    sc = scenario(k=1, clouds=clouds, preset=preset, observation={"layout": "flat"})
    env = gymnasium.make("farmcover/SingleDrone-v0", scenario=sc, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker also builds a render_mode="human" copy, which warns once on a headless machine
        warnings.filterwarnings("ignore", message=".*needs a display")
        check_env(env.unwrapped)
        sb3_check_env(env.unwrapped)


def test_same_trajectory_as_farmcover_v0() -> None:
    sc = scenario(k=1, clouds="stochastic", max_steps=25)
    single = SingleDroneEnv(sc)
    par = farmcover_v0.parallel_env(sc)
    o1, _ = single.reset(seed=9)
    o2, _ = par.reset(seed=9)
    np.testing.assert_array_equal(o1, o2["drone_0"])
    for a in np.random.default_rng(2).integers(0, 5, 60):
        o1, r1, te1, tr1, info = single.step(a)
        o2, r2, te2, tr2, _ = par.step({"drone_0": a})
        np.testing.assert_array_equal(o1, o2["drone_0"])
        assert r1 == r2["drone_0"] and te1 == te2["drone_0"] and tr1 == tr2["drone_0"]
        assert "reward_terms" in info
        if te1 or tr1:
            o1, _ = single.reset()
            o2, _ = par.reset()


def test_fleet_scenario_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"fleet\.count: 1"):
        SingleDroneEnv(scenario(k=2))
