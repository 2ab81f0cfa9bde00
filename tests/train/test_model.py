"""PPO settings from the scenario, network choice per observation shape."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from farmcover.errors import ScenarioError
from farmcover.train.load import spaces_env
from farmcover.train.model import SmallCnn, allowed_ppo_keys, build_ppo, ppo_kwargs


@pytest.fixture
def with_ppo(make_scenario, tiny_yaml):
    return lambda ppo: make_scenario(_ppo_text(tiny_yaml, ppo))


def _ppo_text(tiny_yaml: str, ppo: str) -> str:
    return re.sub(r"(?m)^  ppo: .*$", f"  ppo: {ppo}", tiny_yaml)


def test_ppo_kwargs_use_sb3_names_over_defaults(tiny) -> None:
    kw = ppo_kwargs(tiny)
    assert kw["n_steps"] == 64 and kw["batch_size"] == 256 and kw["gamma"] == 0.95
    assert kw["n_epochs"] == 4  # scenario value
    assert "clip_range" in allowed_ppo_keys() and "policy_kwargs" not in allowed_ppo_keys()


def test_unknown_ppo_key_is_named(with_ppo) -> None:
    sc = with_ppo("{n_step: 64}")
    with pytest.raises(ScenarioError, match=r"tiny\.yaml: training\.ppo\.n_step: unknown PPO argument"):
        ppo_kwargs(sc)


def test_reserved_ppo_key_says_where_it_belongs(with_ppo) -> None:
    sc = with_ppo("{seed: 4}")
    with pytest.raises(ScenarioError, match=r"training\.ppo\.seed: not allowed here \(use training\.seed"):
        ppo_kwargs(sc)


def test_bad_ppo_value_is_named(with_ppo) -> None:
    sc = with_ppo("{batch_size: 1}")
    with pytest.raises(ScenarioError, match=r"training\.ppo\.batch_size: must be at least 2"):
        ppo_kwargs(sc)
    sc = with_ppo("{gamma: 1.5}")
    with pytest.raises(ScenarioError, match=r"training\.ppo\.gamma: must lie in \(0, 1\]"):
        ppo_kwargs(sc)


def test_mlp_follows_net_arch_and_activation(tiny) -> None:
    model = build_ppo(tiny, spaces_env(tiny, gym.spaces.Box(-1, 1, (52,), np.float32)), seed=0)
    linears = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(52, 64), (64, 64)]
    assert any(isinstance(m, torch.nn.Tanh) for m in model.policy.mlp_extractor.policy_net)
    assert model.policy.action_net.out_features == 5


def test_small_cnn_takes_11x11_images(tiny) -> None:
    space = gym.spaces.Box(0, 1, (11, 11, 11), np.float32)
    model = build_ppo(tiny, spaces_env(tiny, space), seed=0)
    assert isinstance(model.policy.features_extractor, SmallCnn)
    actions, _ = model.predict(np.zeros((3, 11, 11, 11), np.float32), deterministic=True)
    assert actions.shape == (3,)
    fe = model.policy.features_extractor
    assert fe.features_dim == 128
    assert fe.linear[0].in_features == 32 * 4 * 4  # 11 → 9 (3×3) → 4 (3×3, stride 2)


@pytest.mark.parametrize("side", [3, 5, 7])
def test_small_cnn_takes_any_side_from_3(side: int) -> None:
    fe = SmallCnn(gym.spaces.Box(0, 1, (6, side, side), np.float32))
    assert fe(torch.zeros((2, 6, side, side))).shape == (2, 128)


def test_shaping_takes_ppo_discount(make_scenario, tiny_yaml: str) -> None:
    shaped = tiny_yaml.replace("episode:", "rewards: {guidance_shaping: 0.5, shaping_gamma: 0.95}\nepisode:")
    assert ppo_kwargs(make_scenario(shaped))["gamma"] == 0.95
    clash = shaped.replace("shaping_gamma: 0.95", "shaping_gamma: 0.9")
    with pytest.raises(
        ScenarioError, match=r"rewards\.shaping_gamma \(0\.9\) differs from training\.ppo\.gamma"
    ):
        ppo_kwargs(make_scenario(clash))


def test_training_only_shaping_override(make_scenario, tiny_yaml: str) -> None:
    from farmcover.train.model import training_scenario

    sc = make_scenario(tiny_yaml.replace("training:\n", "training:\n  guidance_shaping: 0.5\n"))
    assert training_scenario(sc).rewards.guidance_shaping == 0.5
    assert sc.rewards.guidance_shaping == 0.0  # evaluations keep the scenario's rewards
    with pytest.raises(
        ScenarioError, match=r"rewards\.shaping_gamma \(0\.99\) differs from training\.ppo\.gamma \(0\.95\)"
    ):
        ppo_kwargs(sc)
    assert training_scenario(make_scenario(tiny_yaml)).rewards.guidance_shaping == 0.0


def test_small_cnn_channels_last_input_gives_the_same_features() -> None:
    torch.manual_seed(0)
    net = SmallCnn(gym.spaces.Box(0.0, 1.0, (11, 11, 11), np.float32))
    x = torch.rand(64, 11, 11, 11)
    with torch.no_grad():
        plain = net.linear(net.cnn(x.contiguous()))  # the default layout, as before the channels-last input
        got = net(x)
    assert got.shape == (64, 128)
    torch.testing.assert_close(got, plain, rtol=1e-5, atol=1e-6)
    # gradients flow to every weight through the channels-last path
    net(x).sum().backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in net.parameters())
