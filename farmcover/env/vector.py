"""Vectorised training envs for stable-baselines3: the native VecEnv and the SuperSuit route.

:class:`FarmcoverVecEnv` steps ``n_envs`` copies of a scenario in one batched :class:`farmcover.sim.Sim`
and exposes ``n_envs · k`` slots to SB3, one per drone (slot ``env · k + drone``), so one policy is shared
by every drone. Envs that finish are reset at once (their random stream continues), and the slots of a
finished env carry ``terminal_observation`` and ``TimeLimit.truncated`` in their infos, as SB3 expects.
There is no Python loop over envs in :meth:`FarmcoverVecEnv.step_wait` except over the envs that finished.

:func:`supersuit_vec_env` builds the same thing from the PettingZoo env with SuperSuit
(``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``). Its copies are made with cloudpickle, random
generators included, so every copy is reset with its own seed ``seed + env``; SuperSuit's SB3 wrapper has no
working ``seed()`` (``PPO(seed=...)`` raises on it), so the wrapper here stores the seed and passes it to the
next reset. For the same scenario, seed and actions both give the trajectories of
``farmcover_v0.parallel_env`` reset with ``seed + env``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from farmcover.config import CloudsSection, Scenario
from farmcover.env.batch import EnvCore
from farmcover.env.overrides import apply_overrides
from farmcover.env.parallel_env import parallel_env
from farmcover.sim.actions import N_ACTIONS
from farmcover.sim.core import TERM_NAMES

__all__ = ["FarmcoverVecEnv", "supersuit_vec_env"]

#: the info of a slot with nothing to report (read-only; SB3 and its wrappers only read such infos)
_NO_INFO: Mapping[str, Any] = MappingProxyType({})


class FarmcoverVecEnv(VecEnv):
    """SB3 VecEnv over a batched Sim: ``n_envs · k`` slots, slot index ``env · k + drone``.

    Args:
        scenario: scenario path or Scenario (None: ``scenarios/two_drones.yaml``).
        n_envs: number of environments (each with ``fleet.count`` drones).
        seed: env ``e`` is reset with ``seed + e`` at the first :meth:`reset` (and after :meth:`seed`).
        clouds: a CloudsSection replacing the scenario's clouds (curriculum stages; see :meth:`set_clouds`).
        max_cycles: step limit of an episode, overriding ``episode.max_steps``.
        render_mode: ``"rgb_array"`` to let :meth:`get_images` / :meth:`render` draw frames.
        info_reward_terms: put ``reward_terms`` (a dict of floats) into every slot's info each step
            (off by default: it costs a dict per slot per step).
        grid: a prebuilt FieldGrid; guidance_provider: see :class:`farmcover.env.guidance.GuidanceProvider`.
        **observation: keys of the scenario's ``observation`` section to override.

    Infos of slots with nothing to report are one shared read-only empty mapping; copy one before
    writing into it. The observation array returned by :meth:`step_wait` / :meth:`reset` is one of two
    buffers used in turn (a fresh 20 MB array per step costs more in page faults than building it); SB3
    copies it into its rollout buffer. Copy it yourself if you keep observations for more than one step.
    """

    def __init__(
        self,
        scenario: str | Path | Scenario | None,
        n_envs: int,
        seed: int | None = 0,
        clouds: CloudsSection | dict[str, Any] | str | None = None,
        *,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        info_reward_terms: bool = False,
        grid: Any = None,
        guidance_provider: Any = None,
        **observation: Any,
    ) -> None:
        if int(n_envs) < 1:
            raise ValueError(f"n_envs must be at least 1 (got {n_envs})")
        self.scenario = apply_overrides(scenario, max_cycles, clouds, **observation)
        self.n_envs = int(n_envs)
        self.render_mode = render_mode
        self.info_reward_terms = bool(info_reward_terms)
        self._guidance_provider = guidance_provider
        self.core = EnvCore(self.scenario, self.n_envs, grid=grid, guidance=guidance_provider)
        self.k = self.core.sim.k
        self._slot_attrs: dict[int, dict[str, Any]] = {}
        obs_space = self.core.space
        super().__init__(self.n_envs * self.k, obs_space, spaces.Discrete(N_ACTIONS))
        self._env_seeds: list[int | None] | None = None
        self._seed_base = seed
        self._stage = 0
        self.seed(seed)
        self._actions: np.ndarray | None = None
        shape = (self.n_envs, self.k, *obs_space.shape)
        self._bufs = [np.empty(shape, obs_space.dtype), np.empty(shape, obs_space.dtype)]
        self._buf = 0

    # ------------------------------------------------------------------ convenience
    @property
    def sim(self) -> Any:
        """The batched Sim (read-only for callers)."""
        return self.core.sim

    def _next_buffer(self) -> np.ndarray:
        self._buf ^= 1
        return self._bufs[self._buf]

    def _flat(self, obs: np.ndarray) -> np.ndarray:
        return obs.reshape(self.num_envs, *obs.shape[2:])

    # ------------------------------------------------------------------ VecEnv API
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Env ``e`` is reset with ``seed + e`` at the next :meth:`reset`; returns each slot's env seed."""
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % (2**31))  # type: ignore[operator]
        self._env_seeds = [int(seed) + e for e in range(self.n_envs)]
        self._seed_base = int(seed)
        return [int(seed) + s // self.k for s in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        """Reset every env (with the pending seeds, if any); observations ``[n_envs·k, ...]``."""
        seeds = self._env_seeds
        self._env_seeds = None
        obs = self.core.reset(seeds=seeds, out=self._next_buffer())
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return self._flat(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        acts = self._actions.reshape(self.n_envs, self.k)
        self._actions = None
        sim = self.core.sim
        res, obs = self.core.step(acts, out=self._next_buffer())
        ended = res.terminated | res.truncated
        rewards = res.rewards.reshape(-1)
        dones = np.repeat(ended, self.k)
        infos: list[Any]
        if self.info_reward_terms:
            names = TERM_NAMES
            stacked = res.term_stack.reshape(len(names), -1).T.tolist()
            infos = [{"reward_terms": dict(zip(names, row, strict=True))} for row in stacked]
        else:
            # slots with nothing to report share one read-only empty mapping (2048 fresh dicts per step
            # cost a fifth of a 6×6 batch step); slots of finished envs get their own dicts below
            infos = [_NO_INFO] * self.num_envs
        if ended.any():
            ids = np.flatnonzero(ended)
            coverage = sim.n_covered[ids] / sim.n_free
            steps = sim.t[ids].copy()
            for j, e in enumerate(ids.tolist()):
                trunc = bool(res.truncated[e])
                for i in range(self.k):
                    info = infos[e * self.k + i] = dict(infos[e * self.k + i])
                    info["terminal_observation"] = obs[e, i].copy()
                    info["TimeLimit.truncated"] = trunc
                    info["coverage"] = float(coverage[j])
                    info["episode_steps"] = int(steps[j])
            obs[ids] = self.core.reset(env_ids=ids)
        return self._flat(obs), rewards, dones, infos

    def close(self) -> None:
        return None

    # ------------------------------------------------------------------ attributes and methods
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """A value per slot: what :meth:`set_attr` stored for the slot, else the VecEnv's attribute."""
        out = []
        for s in self._indices(indices):
            own = self._slot_attrs.get(s, {})
            out.append(own[attr_name] if attr_name in own else getattr(self, attr_name))
        return out

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Store ``value`` for the slots (all slots share one Sim, so nothing in it changes)."""
        for s in self._indices(indices):
            self._slot_attrs.setdefault(s, {})[attr_name] = value

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """``render`` gives each slot's frame and ``action_masks`` each slot's mask (as sb3-contrib's
        ``MaskablePPO`` asks for them); other names call the VecEnv's method once per slot."""
        slots = self._indices(indices)
        if method_name == "render":
            return [self._frame(s // self.k) for s in slots]
        if method_name == "action_masks":
            masks = self.action_masks()
            return [masks[s] for s in slots]
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in slots]

    def action_masks(self) -> np.ndarray:
        """``bool[n_envs · k, 5]``: each slot's actions that are not refused for certain, for the
        observations last returned (:meth:`farmcover.sim.Sim.action_mask`)."""
        return self.core.sim.action_mask().reshape(self.num_envs, -1)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One frame per slot (the frame of the slot's env)."""
        frames = [self._frame(e) for e in range(self.n_envs)]
        return [frames[s // self.k] for s in range(self.num_envs)]

    def _frame(self, env: int) -> np.ndarray:
        from farmcover.render import render_rgb

        return render_rgb(self.core.sim, env)

    # ------------------------------------------------------------------ curriculum
    def set_clouds(self, clouds: CloudsSection | dict[str, Any] | str) -> np.ndarray:
        """Switch every env to other clouds (a curriculum stage) and reset them; the new observations.

        The envs are reset with seeds ``seed + 1_000_003 · stage + env`` (stage counts the switches), so a
        run with the same seed and schedule replays exactly. Call ``model._last_obs = ...`` with the result
        (SB3 keeps the last observations between rollouts).
        """
        self.scenario = apply_overrides(self.scenario, None, clouds)
        grid = self.core.sim.grid
        self.core = EnvCore(self.scenario, self.n_envs, grid=grid, guidance=self._guidance_provider)
        self._stage += 1
        base = int(self._seed_base or 0) + 1_000_003 * self._stage
        self._env_seeds = [base + e for e in range(self.n_envs)]
        return self.reset()


def supersuit_vec_env(
    scenario: str | Path | Scenario | None,
    n_envs: int,
    seed: int | None = 0,
    **kwargs: Any,
) -> Any:
    """The SuperSuit route: ``concat_vec_envs_v1(pettingzoo_env_to_vec_env_v1(parallel_env), n_envs)``.

    Returns an SB3 VecEnv of ``n_envs · k`` slots whose first :meth:`reset` resets env ``e`` with
    ``seed + e``; ``PPO(seed=...)`` works on it (the seed is applied at the next reset).
    ``kwargs`` go to :func:`farmcover.env.parallel_env.parallel_env` (``farmcover_v0.parallel_env``).
    """
    import supersuit as ss
    from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

    class SeededSB3VecEnvWrapper(SB3VecEnvWrapper):
        def __init__(self, venv: Any, k: int, seed: int | None) -> None:
            super().__init__(venv)
            self.k = k
            self._pending_seed = seed

        def seed(self, seed: int | None = None) -> list[int | None]:
            self._pending_seed = seed
            return [None if seed is None else seed + s // self.k for s in range(self.num_envs)]

        def reset(self, seed: int | None = None, options: Any = None) -> np.ndarray:
            if seed is not None:
                self._pending_seed = seed
            pending, self._pending_seed = self._pending_seed, None
            observations, self.reset_infos = self.venv.reset(seed=pending, options=options)
            return observations

    par = parallel_env(scenario, **kwargs)
    k = len(par.possible_agents)
    markov = ss.pettingzoo_env_to_vec_env_v1(par)
    concat = ss.concat_vec_envs_v1(markov, n_envs, num_cpus=0, base_class="gymnasium")
    return SeededSB3VecEnvWrapper(concat, k, seed)


def slots_of(envs: Iterable[int], k: int) -> np.ndarray:
    """Slot indices of envs ``envs`` (``env · k + drone``)."""
    e = np.asarray(list(envs), dtype=np.int64)
    return (e[:, None] * k + np.arange(k)[None, :]).reshape(-1)
