"""The RLlib environment of ``farmcover train --backend rllib``: a thin ``MultiAgentEnv`` over farmcover_v0.

RLlib's own PettingZoo wrapper (``ParallelPettingZooEnv``) fails RLlib's ``check_env`` (ray#39453) and
rebuilds its dicts every step; :class:`FarmcoverMultiAgentEnv` keeps farmcover_v0's agent names, spaces,
rewards and end-of-episode flags and adds only RLlib's ``"__all__"`` keys. Every drone is an agent; all
agents map to one policy id (:data:`POLICY_ID`). RLlib keeps the observations it is handed in its episode
buffers, so the env copies them (farmcover_v0's default).

Seeds: RLlib resets runner ``w``'s ``i``-th environment with ``training.seed + w + i``, so runner 1's second
environment and runner 2's first would play the same episodes. The env mixes the runner's index into the
seed it is given (:func:`episode_seed`), which makes every environment's stream its own and keeps a run
reproducible.

``env_config`` carries the training scenario (guidance shaping applied), the stage's clouds and the run's
field grid, so a worker on another node needs neither the scenario file nor the field file.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.env.multi_agent_env import MultiAgentEnv

__all__ = ["ENV_NAME", "POLICY_ID", "FarmcoverMultiAgentEnv", "env_config", "episode_seed", "register"]

#: the policy id every drone maps to
POLICY_ID = "shared"
#: the name the env is registered under with Ray Tune's registry
ENV_NAME = "farmcover_v0_rllib"


def env_config(scenario: Any, clouds: Any, grid: Any) -> dict[str, Any]:
    """The ``env_config`` of a stage: the training scenario, its clouds (None: the scenario's) and grid."""
    from farmcover.train.model import training_scenario

    return {"scenario": training_scenario(scenario), "clouds": clouds, "grid": grid}


class FarmcoverMultiAgentEnv(MultiAgentEnv):
    """farmcover_v0 as an RLlib ``MultiAgentEnv`` (see the module docstring)."""

    def __init__(self, config: dict[str, Any] | None = None, worker_index: int = 0) -> None:
        super().__init__()
        self.worker_index = int(worker_index)
        from farmcover.env.parallel_env import FarmcoverParallelEnv

        cfg = dict(config or {})
        self.env = FarmcoverParallelEnv(cfg["scenario"], clouds=cfg.get("clouds"), grid=cfg.get("grid"))
        names: list[str] = list(self.env.possible_agents)
        self.possible_agents = list(names)
        self.agents = list(names)
        self.observation_spaces = {a: self.env.observation_space(a) for a in names}
        self.action_spaces = {a: self.env.action_space(a) for a in names}

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        given = None if seed is None else episode_seed(seed, self.worker_index)
        obs, infos = self.env.reset(seed=given, options=options)
        self.agents = list(self.possible_agents)
        return obs, infos

    def step(self, action_dict: dict[Any, Any]) -> tuple[dict, dict, dict, dict, dict]:  # type: ignore[override]
        obs, rewards, terms, truncs, infos = self.env.step(action_dict)
        done = bool(next(iter(terms.values()))) if terms else True
        cut = bool(next(iter(truncs.values()))) if truncs else False
        terms["__all__"] = done
        truncs["__all__"] = cut
        if done or cut:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def close(self) -> None:
        self.env.close()


def episode_seed(seed: int, worker_index: int) -> int:
    """The seed the env plays with when RLlib gives it ``seed`` on runner ``worker_index``: distinct for
    every (runner, environment) pair, since RLlib's own ``seed + worker_index + i`` repeats across runners."""
    import numpy as np

    return int(np.random.SeedSequence([int(seed), int(worker_index)]).generate_state(1)[0])


def _make(cfg: Any) -> FarmcoverMultiAgentEnv:
    # RLlib hands an EnvContext: the env config (a dict) carrying the runner's index
    return FarmcoverMultiAgentEnv(dict(cfg), worker_index=int(getattr(cfg, "worker_index", 0) or 0))


def register() -> None:
    """Register :class:`FarmcoverMultiAgentEnv` under :data:`ENV_NAME` with the Ray instance this driver is
    connected to (Ray keeps the registry per instance: a new instance needs it again)."""
    import warnings

    from ray.tune.registry import register_env

    with warnings.catch_warnings():  # gymnasium warns when a name is registered a second time
        warnings.simplefilter("ignore")
        register_env(ENV_NAME, _make)
