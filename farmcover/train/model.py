"""Build the shared-policy PPO model for a scenario.

One policy drives every drone: the vector environment exposes one slot per drone, so a batch of ``n_envs``
environments with ``k`` drones is ``n_envs · k`` SB3 environments that share parameters. The network follows
the observation preset: an MLP (``training.net_arch``, ``training.activation``; the source study used two
layers of 64 tanh units) for vector observations, and a small CNN features extractor (:class:`SmallCnn`) for
the channels-first images of ``egocentric`` (SB3's NatureCNN needs inputs of at least 36×36 cells).

PPO settings come from ``training.ppo`` with stable-baselines3's own argument names (``n_steps``,
``batch_size``, ``clip_range``, ``ent_coef``, ...). Unknown names are refused with a message that names the
key.
"""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv

from farmcover.config import Scenario
from farmcover.errors import ScenarioError

#: PPO arguments the trainer sets itself; a scenario may not override them.
RESERVED_PPO_KEYS = {
    "policy": "set by farmcover from the observation preset",
    "env": "set by farmcover",
    "policy_kwargs": "use training.net_arch and training.activation",
    "seed": "use training.seed or --seed",
    "tensorboard_log": "the run folder's tb/ is used",
    "verbose": "set by farmcover",
    "device": "farmcover trains on the CPU",
    "_init_setup_model": "internal to stable-baselines3",
    "rollout_buffer_class": "not configurable from a scenario",
    "rollout_buffer_kwargs": "not configurable from a scenario",
    "use_sde": "gSDE needs continuous actions; farmcover's are discrete",
    "sde_sample_freq": "gSDE needs continuous actions; farmcover's are discrete",
}

#: Defaults used where the scenario gives no value (SB3's own defaults otherwise). 256 steps per slot keeps a
#: rollout of 16 envs × 2 drones at 8k transitions, which fits the 2-core budget of ``make train``.
DEFAULT_PPO: dict[str, Any] = {"n_steps": 256, "batch_size": 512, "n_epochs": 4, "ent_coef": 0.01}

_ACTIVATIONS: dict[str, type[torch.nn.Module]] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}


def allowed_ppo_keys() -> list[str]:
    """Names of :class:`stable_baselines3.PPO` arguments a scenario may set in ``training.ppo``."""
    names = inspect.signature(PPO.__init__).parameters
    return sorted(n for n in names if n != "self" and n not in RESERVED_PPO_KEYS)


#: widest hidden layer and most hidden layers of ``training.net_arch``: [1e8, 1e8] asked for ~51 GB of
#: weights; 4096 × 4096 float32 weights are 64 MB per layer, 16 such layers about 1 GB for policy and value
MAX_LAYER_WIDTH = 4096
MAX_LAYERS = 16


def _check_net_arch(scenario: Scenario, where: str) -> None:
    arch = list(scenario.training.net_arch)
    if len(arch) > MAX_LAYERS:
        raise ScenarioError(
            f"{where}: training.net_arch: {len(arch)} layers, more than the limit of {MAX_LAYERS}"
        )
    for i, width in enumerate(arch):
        if width > MAX_LAYER_WIDTH:
            raise ScenarioError(
                f"{where}: training.net_arch.{i}: {width:,} units, more than the limit of "
                f"{MAX_LAYER_WIDTH:,} per hidden layer"
            )


def ppo_kwargs(scenario: Scenario) -> dict[str, Any]:
    """The validated PPO keyword arguments of ``scenario.training.ppo`` over :data:`DEFAULT_PPO`.

    Raises:
        ScenarioError: a key is not a PPO argument, is reserved, or has a value PPO cannot use.
    """
    where = _where(scenario)
    allowed = set(allowed_ppo_keys())
    given = dict(scenario.training.ppo)
    for key in given:
        if key in RESERVED_PPO_KEYS:
            raise ScenarioError(f"{where}: training.ppo.{key}: not allowed here ({RESERVED_PPO_KEYS[key]})")
        if key not in allowed:
            raise ScenarioError(
                f"{where}: training.ppo.{key}: unknown PPO argument (stable-baselines3 names: "
                f"{', '.join(sorted(allowed))})"
            )
    kwargs = {**DEFAULT_PPO, **given}
    for key in ("n_steps", "batch_size", "n_epochs"):
        value = kwargs[key]
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ScenarioError(f"{where}: training.ppo.{key}: must be a positive integer (got {value!r})")
    if kwargs["batch_size"] < 2:
        # SB3 normalises advantages per minibatch: a minibatch of one gives NaN (PPO docstring).
        raise ScenarioError(
            f"{where}: training.ppo.batch_size: must be at least 2 (got {kwargs['batch_size']})"
        )
    for key in ("learning_rate", "clip_range", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm"):
        if key in kwargs and not isinstance(kwargs[key], int | float):
            raise ScenarioError(f"{where}: training.ppo.{key}: must be a number (got {kwargs[key]!r})")
    _check_net_arch(scenario, where)
    rw = training_scenario(scenario).rewards
    if rw.guidance_shaping != 0.0 and "gamma" not in given:
        # potential-based shaping keeps optimal policies only with the learner's own discount (Ng et al. 1999)
        kwargs["gamma"] = rw.shaping_gamma
    gamma = float(kwargs.get("gamma", 0.99))
    if not 0.0 < gamma <= 1.0:
        raise ScenarioError(f"{where}: training.ppo.gamma: must lie in (0, 1] (got {gamma})")
    if rw.guidance_shaping != 0.0 and gamma != rw.shaping_gamma:
        raise ScenarioError(
            f"{where}: rewards.shaping_gamma ({rw.shaping_gamma}) differs from training.ppo.gamma ({gamma}); "
            "potential-based shaping leaves the optimal policy unchanged only with PPO's own discount"
        )
    return kwargs


def training_scenario(scenario: Scenario) -> Scenario:
    """The scenario the training envs run: ``training.guidance_shaping`` (when set) replaces the rewards'."""
    shaping = scenario.training.guidance_shaping
    if shaping is None or shaping == scenario.rewards.guidance_shaping:
        return scenario
    return scenario.with_updates(rewards=scenario.rewards.model_copy(update={"guidance_shaping": shaping}))


def ppo_gamma(scenario: Scenario) -> float:
    """The discount PPO trains with (the shaping term uses the same one)."""
    return float(ppo_kwargs(scenario).get("gamma", 0.99))


class SmallCnn(BaseFeaturesExtractor):
    """Two 3×3 convolutions (16 and 32 channels, the second with stride 2) and a linear layer.

    Made for the small channels-first images of ``egocentric`` (11×11 by default): NatureCNN's 8×8 stride-4
    first layer needs 36×36 inputs. The convolutions use no padding from 7×7 up (11×11 → 9×9 → 4×4, every
    output sees a 7×7 patch), which on one CPU thread is ~7× faster than padded 32-channel layers at the
    same accuracy class; smaller images are padded so any side ≥ 3 works.
    """

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 128) -> None:
        super().__init__(observation_space, features_dim)
        channels, height, width = (int(x) for x in observation_space.shape)
        pad = 0 if min(height, width) >= 7 else 1
        self.cnn = torch.nn.Sequential(
            torch.nn.Conv2d(channels, 16, kernel_size=3, stride=1, padding=pad),
            torch.nn.ReLU(),
            torch.nn.Conv2d(16, 32, kernel_size=3, stride=2, padding=pad),
            torch.nn.ReLU(),
            torch.nn.Flatten(),
        )
        with torch.no_grad():
            sample = torch.zeros((1, channels, height, width), dtype=torch.float32)
            n_flat = int(self.cnn(sample).shape[1])
        self.linear = torch.nn.Sequential(torch.nn.Linear(n_flat, features_dim), torch.nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        # a channels-last input takes oneDNN's faster convolution kernels on the CPU: a training step of the
        # two_drones images (forward, backward, Adam; batch 1024, one thread) took 29 ms instead of 54
        # (median of 30 interleaved steps); the weights stay in the default layout SB3's init expects
        x = observations.float().contiguous(memory_format=torch.channels_last)
        return self.linear(self.cnn(x))


def policy_kwargs(scenario: Scenario, observation_space: gym.Space) -> dict[str, Any]:
    """Network description for the observation space: MLP for vectors, :class:`SmallCnn` + MLP for images."""
    arch = list(scenario.training.net_arch)
    kwargs: dict[str, Any] = {
        "net_arch": {"pi": arch, "vf": arch},
        "activation_fn": _ACTIVATIONS[scenario.training.activation],
    }
    shape = getattr(observation_space, "shape", None) or ()
    if len(shape) == 3:
        kwargs["features_extractor_class"] = SmallCnn
        kwargs["features_extractor_kwargs"] = {"features_dim": 128}
        # uint8 images are scaled to [0, 1] by SB3; float32 presets already are
        kwargs["normalize_images"] = bool(np.dtype(observation_space.dtype) == np.uint8)
    elif len(shape) != 1:
        raise ScenarioError(
            f"{_where(scenario)}: observation.preset {scenario.observation.preset}: observation shape "
            f"{tuple(shape)} is neither a vector nor a channels-first image"
        )
    return kwargs


def build_ppo(
    scenario: Scenario,
    env: VecEnv,
    *,
    seed: int | None,
    tensorboard_log: str | None = None,
    verbose: int = 0,
) -> PPO:
    """A fresh PPO model for ``scenario`` on ``env`` (CPU).

    ``seed=None`` leaves seeding to the caller (needed for SuperSuit's ConcatVecEnv, which has no ``seed``).
    """
    kwargs = ppo_kwargs(scenario)
    return PPO(
        "MlpPolicy",
        env,
        policy_kwargs=policy_kwargs(scenario, env.observation_space),
        tensorboard_log=tensorboard_log,
        verbose=verbose,
        seed=seed,
        device="cpu",
        **kwargs,
    )


def _where(scenario: Scenario) -> str:
    return str(scenario.source) if scenario.source is not None else scenario.display_name
