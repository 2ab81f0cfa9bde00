"""``farmcover/SingleDrone-v0``: a Gymnasium env for one-drone scenarios, on the same batched core."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from farmcover.config import CloudsSection, Scenario
from farmcover.env.batch import EnvCore
from farmcover.env.parallel_env import FarmcoverParallelEnv
from farmcover.errors import ScenarioError
from farmcover.sim.actions import N_ACTIONS, STAY


def default_single_scenario() -> Path:
    """``scenarios/single_drone.yaml`` of the source tree (or of the current folder)."""
    here = Path(__file__).resolve().parents[2] / "scenarios" / "single_drone.yaml"
    return here if here.is_file() else Path("scenarios/single_drone.yaml")


class SingleDroneEnv(gym.Env[np.ndarray, np.int64]):
    """One drone covers a field under moving cloud shadows.

    ## Description
    The ``fleet.count = 1`` case of ``farmcover_v0`` as a plain Gymnasium env: the same core, observations
    and rewards, so a policy trained here runs in ``farmcover_v0`` unchanged.

    ## Action Space
    ``Discrete(5)``: 0 up (north), 1 down, 2 left (west), 3 right, 4 stay.

    ## Observation Space
    The scenario's ``observation`` preset (``Box``; see :mod:`farmcover.env.observations`).

    ## Rewards
    The scenario's reward terms (default +10 new cell, −1 refused move, −0.1·W revisit); each step's terms
    are in ``info["reward_terms"]``.

    ## Episode End
    Terminated when every free cell is covered; truncated at ``episode.max_steps`` (or ``max_cycles``) or
    when the battery is empty (``info["TimeLimit.truncated"]`` is then true).

    ## Arguments
    ``scenario`` (path or Scenario; default ``scenarios/single_drone.yaml``), ``render_mode``
    (``"rgb_array"`` or ``"human"``), ``max_cycles``, ``clouds`` and observation keys as in
    ``farmcover_v0.parallel_env``.

    ## Version History
    * v0: initial release (farmcover 0.1.0).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 8}  # noqa: RUF012  (gymnasium's type)

    def __init__(
        self,
        scenario: str | Path | Scenario | None = None,
        render_mode: str | None = None,
        max_cycles: int | None = None,
        clouds: CloudsSection | dict[str, Any] | str | None = None,
        **kwargs: Any,
    ) -> None:
        if scenario is None:
            scenario = default_single_scenario()
        # the PettingZoo env does the argument handling and owns the core; this class only adapts it
        self._par = FarmcoverParallelEnv(
            scenario, render_mode=render_mode, max_cycles=max_cycles, clouds=clouds, **kwargs
        )
        if self._par.k != 1:
            raise ScenarioError(
                f"farmcover/SingleDrone-v0: the scenario has {self._par.k} drones; it needs fleet.count: 1 "
                "(use farmcover_v0 for fleets)"
            )
        self.scenario = self._par.scenario
        self.render_mode = render_mode
        self.observation_space = self._par.observation_space("drone_0")
        self.action_space = spaces.Discrete(N_ACTIONS)

    @property
    def core(self) -> EnvCore:
        return self._par.core

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs, infos = self._par.reset(seed=seed, options=options)
        return obs["drone_0"], infos["drone_0"]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = STAY if action is None else int(action)
        obs, rew, term, trunc, infos = self._par.step({"drone_0": a})
        return obs["drone_0"], rew["drone_0"], term["drone_0"], trunc["drone_0"], infos["drone_0"]

    def action_masks(self) -> np.ndarray:
        """``bool[5]``: the actions that are not refused for certain (:meth:`farmcover.sim.Sim.action_mask`);
        the method sb3-contrib's ``MaskablePPO`` looks for."""
        return self._par.sim.action_mask()[0, 0]

    def render(self) -> Any:  # an RGB array, or None (gymnasium types it as its RenderFrame)
        return self._par.render()

    def close(self) -> None:
        self._par.close()
