"""Environment facades over the batched core: observations, the PettingZoo env ``farmcover_v0``, a
Gymnasium single-drone env and a native stable-baselines3 VecEnv.

Importing this package registers ``farmcover/SingleDrone-v0`` with Gymnasium and ``farmcover/farmcover-v0``
with PettingZoo's registry (when the installed PettingZoo has one).
"""

from __future__ import annotations

from farmcover.env.registration import register_envs

register_envs()

__all__ = ["register_envs"]
