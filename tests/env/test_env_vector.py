"""The native SB3 VecEnv and the SuperSuit route: slots, auto-reset, seeding, attributes, PPO."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import scenario

from farmcover import farmcover_v0
from farmcover.config import CloudsSection
from farmcover.env.vector import FarmcoverVecEnv, slots_of, supersuit_vec_env
from farmcover.sim.actions import STAY


def test_slots_and_auto_reset_infos() -> None:
    venv = FarmcoverVecEnv(scenario(k=2, clouds="none"), 3, seed=0, max_cycles=4)
    assert venv.num_envs == 6
    obs = venv.reset()
    assert obs.shape == (6, *venv.observation_space.shape)
    stay = np.full(6, STAY)
    for t in range(4):
        obs, rew, dones, infos = venv.step(stay)
        assert rew.shape == (6,) and dones.dtype == bool
        if t < 3:
            assert not dones.any() and all("terminal_observation" not in i for i in infos)
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == venv.observation_space.shape
        assert info["episode_steps"] == 4
    assert (venv.sim.t == 0).all() and not venv.sim.done.any()  # reset at once


def test_seed_matches_pettingzoo_reset_seed() -> None:
    sc = scenario(k=2, clouds="grid")
    venv = FarmcoverVecEnv(sc, 2, seed=0)
    assert venv.seed(40) == [40, 40, 41, 41]
    obs = venv.reset()
    for e in range(2):
        o, _ = farmcover_v0.parallel_env(sc).reset(seed=40 + e)
        np.testing.assert_array_equal(obs[slots_of([e], 2)], np.stack([o["drone_0"], o["drone_1"]]))


def test_attributes_methods_and_images() -> None:
    venv = FarmcoverVecEnv(scenario(k=2), 2, render_mode="rgb_array")
    venv.reset()
    assert venv.get_attr("render_mode") == ["rgb_array"] * 4
    venv.set_attr("label", "a", indices=[1])
    assert venv.get_attr("label", indices=[1]) == ["a"]
    frames = venv.env_method("render", indices=[0, 3])
    assert len(frames) == 2 and frames[0].dtype == np.uint8
    assert len(venv.get_images()) == 4
    assert venv.env_is_wrapped(object) == [False] * 4
    big = venv.render()
    assert big is not None and big.ndim == 3


def test_reward_terms_in_infos_sum_to_the_reward() -> None:
    venv = FarmcoverVecEnv(scenario(k=2, clouds="grid"), 2, info_reward_terms=True)
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, rew, _, infos = venv.step(rng.integers(0, 5, 4))
        for s in range(4):
            assert sum(infos[s]["reward_terms"].values()) == pytest.approx(rew[s], abs=1e-5)


def test_set_clouds_switches_the_cloud_model() -> None:
    venv = FarmcoverVecEnv(scenario(k=1, clouds="none"), 2, seed=3)
    venv.reset()
    obs = venv.set_clouds(CloudsSection(model="grid", count=4))
    assert venv.sim.clouds_cfg.model == "grid" and obs.shape[0] == 2
    assert venv.sim.shadow.reshape(2, -1).sum(axis=1).max() >= 1


@pytest.mark.parametrize("route", ["native", "supersuit"])
def test_ppo_runs_with_a_seed(route: str) -> None:
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    sc = scenario(k=2, clouds="grid", observation={"layout": "flat"})
    venv = FarmcoverVecEnv(sc, 2, seed=0) if route == "native" else supersuit_vec_env(sc, 2, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=5, device="cpu")
    model.learn(total_timesteps=64)
    assert model.num_timesteps >= 64
