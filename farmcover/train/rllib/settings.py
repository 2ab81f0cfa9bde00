"""``training.ppo`` translated for RLlib's PPO, checked key by key.

The scenario keeps stable-baselines3's names (one scenario trains on either backend). Each SB3 argument that
RLlib's PPO has is mapped to its RLlib name; the rest are refused with a message that names the key, so a
setting never silently does nothing:

================  =================================  ===========================================
SB3               RLlib                              note
================  =================================  ===========================================
n_steps           train_batch_size_per_learner       ``n_steps × training.n_envs`` env steps
batch_size        minibatch_size                     at most the train batch (RLlib's rule)
n_epochs          num_epochs
learning_rate     lr
gamma             gamma
gae_lambda        lambda\\_
clip_range        clip_param
ent_coef          entropy_coeff
vf_coef           vf_loss_coeff
max_grad_norm     grad_clip (``global_norm``)        SB3 clips the global norm too
================  =================================  ===========================================

Kept as in SB3: no KL penalty (``use_kl_loss=False``), no clipping of the value loss
(``vf_clip_param`` unbounded, SB3's ``clip_range_vf=None``). One difference stays: RLlib standardises the
advantages over the train batch, SB3 over each minibatch.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any

from stable_baselines3 import PPO

from farmcover.config import Scenario
from farmcover.errors import ScenarioError
from farmcover.train.model import ppo_kwargs

__all__ = ["RENAMED", "RllibSettings", "rllib_settings"]

#: SB3 name → RLlib ``training()`` name
RENAMED = {
    "n_epochs": "num_epochs",
    "learning_rate": "lr",
    "gamma": "gamma",
    "gae_lambda": "lambda_",
    "clip_range": "clip_param",
    "ent_coef": "entropy_coeff",
    "vf_coef": "vf_loss_coeff",
    "max_grad_norm": "grad_clip",
}
#: SB3 names handled otherwise (the batch sizes)
_SIZES = ("n_steps", "batch_size")
#: a value-loss clip no return reaches (SB3 does not clip the value loss)
_NO_VF_CLIP = 1.0e12


@dataclass(frozen=True)
class RllibSettings:
    """RLlib's ``training()`` arguments and the env-step batch of one train iteration."""

    training: dict[str, Any]
    train_batch: int

    @property
    def minibatch(self) -> int:
        return int(self.training["minibatch_size"])


def _sb3_defaults() -> dict[str, Any]:
    params = inspect.signature(PPO.__init__).parameters
    return {n: p.default for n, p in params.items() if p.default is not inspect.Parameter.empty}


def rllib_settings(scenario: Scenario) -> RllibSettings:
    """The RLlib PPO settings of ``scenario`` (its ``training.ppo`` over farmcover's and SB3's defaults).

    Raises:
        ScenarioError: a key is no PPO argument, or one RLlib's PPO has no counterpart for.
    """
    given = ppo_kwargs(scenario)  # the SB3 checks first: unknown and reserved keys, types, gamma
    where = str(scenario.source) if scenario.source is not None else scenario.display_name
    for key in dict(scenario.training.ppo):
        if key not in RENAMED and key not in _SIZES:
            supported = ", ".join(sorted([*RENAMED, *_SIZES]))
            raise ScenarioError(
                f"{where}: training.ppo.{key}: not supported by --backend rllib (supported: {supported})"
            )
    values = {**_sb3_defaults(), **given}
    training: dict[str, Any] = {RENAMED[k]: values[k] for k in RENAMED}
    for key in ("lr", "gamma", "lambda_", "clip_param", "entropy_coeff", "vf_loss_coeff", "grad_clip"):
        if not isinstance(training[key], int | float) or isinstance(training[key], bool):
            sb3 = next(k for k, v in RENAMED.items() if v == key)
            raise ScenarioError(f"{where}: training.ppo.{sb3}: must be a number with --backend rllib")
        training[key] = float(training[key])
    train_batch = int(values["n_steps"]) * int(scenario.training.n_envs)
    batch = int(values["batch_size"])
    if batch > train_batch:
        raise ScenarioError(
            f"{where}: training.ppo.batch_size ({batch}) is more than n_steps × training.n_envs "
            f"({train_batch}); RLlib's minibatch must fit in its train batch"
        )
    training.update(
        minibatch_size=batch,
        train_batch_size_per_learner=train_batch,
        grad_clip_by="global_norm",
        use_kl_loss=False,
        vf_clip_param=_NO_VF_CLIP,
    )
    return RllibSettings(training, train_batch)
