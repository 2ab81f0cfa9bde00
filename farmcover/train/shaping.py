"""Potential-based reward shaping toward the STC guidance path (Ng, Harada & Russell, ICML 1999).

With the potential Φ(s) = −(Manhattan distance from the drone to its next guidance cell), each step adds
F(s, s') = γ·Φ(s') − Φ(s) to the drone's reward, scaled by ``rewards.guidance_shaping``, with γ the PPO
discount. A shaping term of this form leaves the set of optimal policies unchanged (Ng et al. 1999, Theorem
1): over any trajectory the added terms telescope to γ^T·Φ(s_T) − Φ(s_0), which does not depend on the
actions, so the term only speeds learning up. Φ is taken as 0 in terminal states, as the theorem requires for
episodic tasks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from farmcover.config import Scenario


def potential(pos: np.ndarray, next_cells: np.ndarray) -> np.ndarray:
    """Φ = −|Δrow| − |Δcol| between drones ``pos[..., 2]`` and their next guidance cells ``next_cells[...,
    2]``."""
    return (
        -np.abs(np.asarray(pos, dtype=np.int64) - np.asarray(next_cells, dtype=np.int64))
        .sum(axis=-1)
        .astype(np.float32)
    )


def shaping_term(
    phi_before: np.ndarray, phi_after: np.ndarray, terminal: np.ndarray, gamma: float
) -> np.ndarray:
    """F = γ·Φ(s') − Φ(s), with Φ(s') = 0 where the episode ended."""
    after = np.where(terminal, 0.0, phi_after)
    return (gamma * after - phi_before).astype(np.float32)


def needs_wrapper(scenario: Scenario, env: VecEnv) -> bool:
    """True when shaping is asked for and the environment does not add the term itself."""
    if scenario.rewards.guidance_shaping == 0.0:
        return False
    return not bool(getattr(env, "shapes_rewards", False))


class GuidanceShaping(VecEnvWrapper):
    """Adds ``coef · (γΦ(s') − Φ(s))`` to every slot's reward of a farmcover VecEnv.

    Reads the drones' positions and their next guidance cells from the wrapped env's ``sim`` and ``guidance``
    (a GuidedPlanner with ``next_cells(sim)``), before and after each step.
    """

    def __init__(self, venv: VecEnv, scenario: Scenario, gamma: float) -> None:
        super().__init__(venv)
        self.coef = float(scenario.rewards.guidance_shaping)
        self.gamma = float(gamma)
        self.k = int(scenario.fleet.count)
        self._phi: np.ndarray | None = None

    def _current_phi(self) -> np.ndarray:
        sim = self.venv.get_attr("sim", [0])[0] if not hasattr(self.venv, "sim") else self.venv.sim
        guide = getattr(self.venv, "guidance", None)
        if guide is None:
            raise RuntimeError("guidance shaping needs a VecEnv exposing its GuidedPlanner as .guidance")
        return potential(sim.pos, guide.next_cells(sim)).reshape(-1)

    def reset(self) -> Any:
        obs = self.venv.reset()
        self._phi = self._current_phi()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._phi is None:
            self._phi = self._current_phi()
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        phi_after = self._current_phi()  # after auto-reset for ended envs; masked by ``dones`` below
        assert self._phi is not None
        f = shaping_term(self._phi, phi_after, np.asarray(dones, dtype=bool), self.gamma)
        self._phi = phi_after
        return obs, rewards + self.coef * f, dones, infos
