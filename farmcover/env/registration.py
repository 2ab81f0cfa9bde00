"""Registration of the farmcover environments with Gymnasium and PettingZoo."""

from __future__ import annotations

import gymnasium

#: Gymnasium id of the single-drone env
SINGLE_DRONE_ID = "farmcover/SingleDrone-v0"
#: PettingZoo registry id of farmcover_v0
PETTINGZOO_ID = "farmcover/farmcover-v0"


def register_envs() -> None:
    """Register the envs (idempotent)."""
    if SINGLE_DRONE_ID not in gymnasium.registry:
        gymnasium.register(
            id=SINGLE_DRONE_ID,
            entry_point="farmcover.env.single:SingleDroneEnv",
            # the Sim truncates at episode.max_steps itself; no TimeLimit wrapper
            max_episode_steps=None,
            disable_env_checker=False,
        )
    try:
        from pettingzoo.env_registry import registration
    except ImportError:  # PettingZoo before the registry existed
        return
    if PETTINGZOO_ID not in registration.parallel_registry:
        registration.register("parallel", PETTINGZOO_ID, entry_point="farmcover.farmcover_v0:parallel_env")
    if PETTINGZOO_ID not in registration.aec_registry:
        registration.register("aec", PETTINGZOO_ID, entry_point="farmcover.farmcover_v0:env")
