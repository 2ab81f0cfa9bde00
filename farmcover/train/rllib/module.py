"""The RLlib module of ``farmcover train --backend rllib``: farmcover's own SB3 policy network inside RLlib.

:class:`SharedPolicyModule` holds a stable-baselines3 ``ActorCriticPolicy`` built from the scenario exactly
as ``farmcover train`` builds it (:func:`farmcover.train.model.policy_kwargs`: the MLP of
``training.net_arch`` or :class:`~farmcover.train.model.SmallCnn` for image presets), and runs its layers
in RLlib's forward passes: features, the policy's latent layers and ``action_net`` give the action logits
(RLlib's categorical distribution is SB3's), the value latent layers and ``value_net`` give the value.

Because the tensors are the SB3 policy's own, the export to farmcover's weights-only policy zip
(:func:`farmcover.train.rllib.export.export_policy`) is a ``state_dict`` copy: ``farmcover evaluate
--policy`` and ``farmcover plan --policy`` load it like any policy ``farmcover train`` wrote.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis import ValueFunctionAPI
from ray.rllib.core.rl_module.torch import TorchRLModule
from stable_baselines3.common.policies import ActorCriticPolicy

__all__ = ["SharedPolicyModule", "sb3_policy"]


def sb3_policy(observation_space: Any, action_space: Any, policy_kwargs: dict[str, Any]) -> ActorCriticPolicy:
    """The SB3 actor-critic network for the spaces (its optimizer is unused: RLlib's learner owns one)."""
    return ActorCriticPolicy(observation_space, action_space, lambda _: 0.0, **policy_kwargs)


class SharedPolicyModule(TorchRLModule, ValueFunctionAPI):
    """One module shared by every drone; ``model_config["policy_kwargs"]`` describes the SB3 network."""

    def setup(self) -> None:
        config: Any = self.model_config
        kwargs = config["policy_kwargs"]
        self.policy = sb3_policy(self.observation_space, self.action_space, kwargs)

    def _features(self, batch: dict[str, Any]) -> torch.Tensor:
        features = self.policy.extract_features(batch[Columns.OBS])
        assert isinstance(features, torch.Tensor)  # one features extractor shared by actor and critic
        return features

    def _forward(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        latent_pi = self.policy.mlp_extractor.forward_actor(self._features(batch))
        return {Columns.ACTION_DIST_INPUTS: self.policy.action_net(latent_pi)}

    def _forward_train(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        features = self._features(batch)
        latent_pi = self.policy.mlp_extractor.forward_actor(features)
        return {Columns.ACTION_DIST_INPUTS: self.policy.action_net(latent_pi), Columns.EMBEDDINGS: features}

    def compute_values(self, batch: dict[str, Any], embeddings: Any = None) -> torch.Tensor:
        features = self._features(batch) if embeddings is None else embeddings
        return self.policy.value_net(self.policy.mlp_extractor.forward_critic(features)).squeeze(-1)
