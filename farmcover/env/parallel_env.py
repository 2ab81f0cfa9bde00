"""
# farmcover_v0

A fleet of drones covers a farm field cell by cell while cloud shadows drift across it. A cell counts as
covered when a drone stands on it while it is not shadowed; shadowed cells cannot be entered.

| Import               | `from farmcover import farmcover_v0`                        |
|----------------------|-------------------------------------------------------------|
| Actions              | Discrete                                                    |
| Parallel API         | Yes                                                         |
| Manual control       | No                                                          |
| Agents               | `agents = ['drone_0', ..., 'drone_{k-1}']` (`fleet.count`)  |
| Agents               | k (1–256; the study presets take at most 16)                |
| Action shape         | (1,)                                                        |
| Action values        | Discrete(5)                                                 |
| Observation shape    | preset-dependent (see below), the same for every agent      |
| Observation values   | float32 in [−1, 2] (study presets), [0, 1] or uint8 [0, 255] (egocentric) |
| State shape          | ((3 + k)·H·W,)                                              |
| State values         | float32 in [0, 1]                                           |

The environment is a thin facade over the batched core :class:`farmcover.sim.Sim` with ``B = 1``;
:class:`farmcover.env.vector.FarmcoverVecEnv` steps B copies of the same core at once and gives the
same trajectories. The full page, with the cloud models and the benchmark, is ``docs/environment.md``.

### Actions

| Value | Meaning                   |
|-------|---------------------------|
| 0     | up (north, row − 1)       |
| 1     | down (south, row + 1)     |
| 2     | left (west, col − 1)      |
| 3     | right (east, col + 1)     |
| 4     | stay                      |

A move off the grid, onto a cell that is not part of the field, or onto a shadowed cell leaves the drone
where it is and counts a collision; a move onto another drone's cell is refused (the later mover stays).
Agents missing from the action dict stay.

### Observations

`observation.preset` of the scenario (or the `preset=` argument):

| Preset         | Shape                                     | Values                        |
|----------------|-------------------------------------------|-------------------------------|
| `study`        | (2 + 3K + 2(k−1) + (2H−1)(2W−1) + 1,)     | float32 [−1, 1]               |
| `study_memory` | (2 + 3K + 2(k−1) + 2(2H−1)(2W−1) + 1,)    | float32 [−1, 1]               |
| `study_guided` | same as `study`                           | float32 [−1, 2]               |
| `egocentric`   | (C, w, w), C = 10, or 11 with guidance    | float32 [0, 1] or uint8 [0, 255] |

See :mod:`farmcover.env.observations` for the exact layout of each preset.

### Rewards

Per drone, each step: `rewards.new_cell` (+10) for a newly covered cell, `rewards.collision` (−1) for a
refused move, `rewards.revisit`·W (−0.1·W) for entering a cell already entered W times, `rewards.step`,
`rewards.drone_collision`, and the guidance shaping term. Each term is reported in
`infos[agent]["reward_terms"]`.

### Episode end

All agents end together. *Terminated* when every free cell is covered; *truncated* at `max_cycles`
(default `episode.max_steps`, else a multiple of the coverage lower bound) or when every battery is empty;
`infos[agent]["TimeLimit.truncated"]` is true exactly then.

### Arguments

``` python
farmcover_v0.parallel_env(scenario=None, render_mode=None, max_cycles=None, **kwargs)
```

`scenario`: a scenario file path or a `Scenario` (default `scenarios/two_drones.yaml`).

`render_mode`: `"rgb_array"` (uint8 H×W×3 frames) or `"human"` (a matplotlib window when a display exists).

`max_cycles`: step limit of an episode, overriding `episode.max_steps`.

`clouds`: a `CloudsSection`, a mapping of its keys, or a model name, replacing the scenario's clouds.

`grid`: a prebuilt `FieldGrid` (skips importing the field file again).

`guidance_provider`: where guidance maps come from (default: the planners' `GuidedPlanner`, or zeros).

`copy`: True (default) gives every step fresh observation arrays. False gives views of one array the
env keeps and rewrites at the next step or reset (as gymnasium's vector envs with `copy=False`): copy an
observation to keep it; a step then allocates nothing that grows with the drones.

`action_masks`: True adds `infos[agent]["action_mask"]` at every reset and step: an `int8` array of the
five actions, 0 for a move that will be refused whatever the other drones do, as far as the scenario's
information tells (`farmcover.sim.Sim.action_mask`: walls, later drones' cells, and shadows only where
the forecast of the next step is certain). False by default.

`infos`: True (default) fills `infos[agent]` with the reward terms, `new_cells`, `collided` and
`TimeLimit.truncated` each step (a :class:`StepInfo`: a dict whose reward terms are made when it is
first read). False gives the same empty dicts every step (nothing built or allocated for them).

Any key of the `observation` section (`preset`, `window`, `overview`, `guidance`, `dtype`, `layout`,
`forecast`, `horizon`) overrides that key.

### Version History

* v0: initial release (farmcover 0.1.0).
* v0, forecast section: what the forecast channels and guidance show of the shadows to come is the
  scenario's ``forecast`` (``none``, ``model``, ``noisy`` — the new default for ``wind``/``stochastic`` —
  or the labelled ``oracle``); the ``grid`` obstacles' next move is no longer visible a step early
  (``forecast: {mode: oracle, oracle_steps: 1}`` shows it, labelled). Dynamics, rewards, random draws
  and so every episode are unchanged, which is why the name keeps its version.
* v0, action masks: `action_masks=True` adds `infos[agent]["action_mask"]`; the infos' reward terms are
  made when first read (`StepInfo`, the same dict). Off by default, episodes unchanged.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec, wrappers

from farmcover.config import CloudsSection, Scenario
from farmcover.env.batch import EnvCore
from farmcover.env.overrides import apply_overrides
from farmcover.errors import ScenarioError
from farmcover.sim.actions import N_ACTIONS, STAY
from farmcover.sim.core import TERM_NAMES, StepResult

__all__ = ["FarmcoverParallelEnv", "StepInfo", "env", "has_display", "parallel_env", "raw_env"]

#: how many past positions per drone the rendered trails show
TRAIL_STEPS = 64


class FarmcoverParallelEnv(ParallelEnv):
    """The farmcover_v0 parallel environment (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "farmcover_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 8,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | Path | Scenario | None = None,
        render_mode: str | None = None,
        max_cycles: int | None = None,
        *,
        clouds: CloudsSection | dict[str, Any] | str | None = None,
        grid: Any = None,
        guidance_provider: Any = None,
        copy: bool = True,
        infos: bool = True,
        action_masks: bool = False,
        **observation: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ScenarioError(
                f"farmcover_v0: render_mode {render_mode!r} is not one of {self.metadata['render_modes']}"
            )
        self.scenario = apply_overrides(scenario, max_cycles, clouds, **observation)
        self.render_mode = render_mode
        self.core = EnvCore(self.scenario, 1, grid=grid, guidance=guidance_provider)
        self.sim = self.core.sim
        self.k = self.sim.k
        self.max_cycles = self.sim.max_steps
        self.possible_agents = [f"drone_{i}" for i in range(self.k)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        base = self.core.space
        self._observation_spaces = {
            a: spaces.Box(base.low, base.high, dtype=base.dtype) for a in self.possible_agents
        }
        self._action_spaces: dict[str, spaces.Discrete] = {
            a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents
        }
        H, W = self.sim.H, self.sim.W
        self.state_space = spaces.Box(0.0, 1.0, shape=((3 + self.k) * H * W,), dtype=np.float32)
        self._actions = np.full((1, self.k), STAY, dtype=np.int64)
        self._infos = bool(infos)
        self._masks = bool(action_masks)
        self._no_infos: dict[str, dict[str, Any]] = {a: {} for a in self.possible_agents}
        # copy=False: every observation is a view of one kept array, rewritten by the next step
        self._obs_buf = None if copy else np.empty((1, self.k, *base.shape), base.dtype)
        self._obs_views = [] if self._obs_buf is None else list(self._obs_buf[0])
        self._trail: list[np.ndarray] = []
        self._figure: Any = None
        self._warned_display = False

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_spaces[agent]

    # ------------------------------------------------------------------ API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode; ``seed`` makes the env's generator anew, None continues its stream."""
        obs = self.core.reset(seeds=[seed], out=self._obs_buf)
        self.agents = self.possible_agents[:]
        self._trail = [self.sim.pos[0].copy()] if self.render_mode else []
        views = self._obs_views or obs[0]
        if self._masks:
            masks = zip(self.possible_agents, self._action_masks(), strict=True)
            infos = {a: {"action_mask": m} for a, m in masks}
        else:
            infos = {a: {} for a in self.possible_agents} if self._infos else self._no_infos
        return dict(zip(self.possible_agents, views, strict=True)), infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("farmcover_v0: step() after the episode ended; call reset()")
        acts = self._actions
        acts.fill(STAY)
        index = self._index
        for agent, a in actions.items():
            i = index.get(agent)
            if i is not None and a is not None:
                acts[0, i] = int(a)
        res, obs = self.core.step(acts, out=self._obs_buf)
        terminated = bool(res.terminated[0])
        truncated = bool(res.truncated[0])
        agents = self.possible_agents
        observations = dict(zip(agents, self._obs_views or obs[0], strict=True))
        rewards = dict(zip(agents, res.rewards[0].tolist(), strict=True))
        terms_out = dict.fromkeys(agents, terminated)
        truncs = dict.fromkeys(agents, truncated)
        infos = self._step_infos(res, truncated) if self._infos else self._no_infos
        if self._masks:
            if not self._infos:
                infos = {a: {} for a in agents}
            for a, m in zip(agents, self._action_masks(), strict=True):
                dict.__setitem__(infos[a], "action_mask", m)  # stored as it is (a StepInfo stays unread)
        if self.render_mode:
            self._trail.append(self.sim.pos[0].copy())
            del self._trail[:-TRAIL_STEPS]
            if self.render_mode == "human":
                self.render()
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terms_out, truncs, infos

    def _step_infos(self, res: StepResult, truncated: bool) -> dict[str, dict[str, Any]]:
        """Each agent's reward terms, new cells, refused move and truncation flag of this step.

        Each agent's dict is a :class:`StepInfo`, filled from this step's result arrays (fresh arrays
        every step) the first time anything reads it.
        """
        return StepInfo.of_step(res, truncated, self.possible_agents)

    def _action_masks(self) -> np.ndarray:
        """``int8[k, 5]``: 1 for the actions :meth:`farmcover.sim.Sim.action_mask` allows (PettingZoo's
        ``action_mask`` convention), a fresh array each call."""
        return self.sim.action_mask()[0].astype(np.int8)

    def state(self) -> np.ndarray:
        """``float32[(3 + k)·H·W]``: free, covered and shadow masks, then one position mask per drone."""
        sim = self.sim
        H, W, k = sim.H, sim.W, self.k
        s = np.zeros((3 + k, H, W), dtype=np.float32)
        s[0] = sim.free
        s[1] = sim.covered[0]
        s[2] = sim.shadow[0]
        s[3 + np.arange(k), sim.pos[0, :, 0], sim.pos[0, :, 1]] = 1.0
        return s.reshape(-1)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warnings.warn("farmcover_v0: render() called without a render_mode", stacklevel=2)
            return None
        from farmcover.render import render_rgb

        trail = np.stack(self._trail) if self._trail else None
        frame = render_rgb(self.sim, 0, trail=trail)
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _show(self, frame: np.ndarray) -> None:
        if not has_display():
            if not self._warned_display:
                warnings.warn(
                    "farmcover_v0: render_mode='human' needs a display; none found, frames are not shown "
                    "(use render_mode='rgb_array')",
                    stacklevel=3,
                )
                self._warned_display = True
            return
        import matplotlib.pyplot as plt

        if self._figure is None:
            plt.ion()
            self._figure = plt.figure(self.metadata["name"])
            self._image = self._figure.gca().imshow(frame)
            self._figure.gca().set_axis_off()
        else:
            self._image.set_data(frame)
        self._figure.canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_figure"] = None
        state.pop("_image", None)
        return state


class StepInfo(dict[str, Any]):
    """One agent's infos of one step, a dict whose ``reward_terms`` entry is made when first read.

    Building the reward-term dict of every agent at every step took about a quarter of a
    ``farmcover_v0`` step on the 32×32 benchmark scenario, and most callers never read it. The dict holds
    ``new_cells``, ``collided`` and ``TimeLimit.truncated`` from the start; every dict method and the
    mapping protocol add ``reward_terms`` first, in its place at the front, so the dict reads, compares,
    copies and serialises as the plain dict ``{"reward_terms": {...}, "new_cells": n, "collided": c,
    "TimeLimit.truncated": t}``. Copies and pickles are plain dicts. Only code that reads the dict's
    storage directly (``dict.get(info, key)`` called unbound, or C code doing the same) can see it before
    ``reward_terms`` is added.
    """

    __slots__ = ("_i", "_res")
    _res: StepResult | None
    _i: int

    @classmethod
    def of_step(cls, res: StepResult, truncated: bool, agents: list[str]) -> dict[str, dict[str, Any]]:
        """The infos of every agent of a ``B = 1`` step (agent ``i`` is drone ``i``)."""
        out: dict[str, dict[str, Any]] = {}
        rows = zip(agents, res.new_cells[0].tolist(), res.collided[0].tolist(), strict=True)
        for i, (agent, n, c) in enumerate(rows):
            info = cls({"new_cells": n, "collided": c, "TimeLimit.truncated": truncated})  # dict's own init
            info._res = res
            info._i = i
            out[agent] = info
        return out

    def _fill(self) -> None:
        res = getattr(self, "_res", None)
        if res is None:
            return
        self._res = None
        rest = dict(dict.items(self))
        dict.clear(self)
        terms = res.term_stack[:, 0, self._i].tolist()
        dict.__setitem__(self, "reward_terms", dict(zip(TERM_NAMES, terms, strict=True)))
        dict.update(self, rest)

    def __reduce_ex__(self, protocol: Any) -> tuple[Any, ...]:
        self._fill()
        return (dict, (dict(dict.items(self)),))

    def __reduce__(self) -> tuple[Any, ...]:
        return self.__reduce_ex__(2)


def _filled(name: str) -> Any:
    method = getattr(dict, name)

    def call(self: StepInfo, *args: Any, **kwargs: Any) -> Any:
        if getattr(self, "_res", None) is not None:
            self._fill()
        for other in args:  # the other side of ==, |, update(): dict's C code reads its storage directly
            if type(other) is StepInfo and getattr(other, "_res", None) is not None:
                other._fill()
        return method(self, *args, **kwargs)

    call.__name__ = name
    call.__qualname__ = f"StepInfo.{name}"
    call.__doc__ = method.__doc__
    return call


for _name in (
    "__getitem__", "__setitem__", "__delitem__", "__contains__", "__iter__", "__len__", "__reversed__",
    "__repr__", "__eq__", "__ne__", "__or__", "__ror__", "__ior__", "__sizeof__", "get", "keys", "values",
    "items", "pop", "popitem", "setdefault", "update", "clear", "copy",
):  # fmt: skip
    setattr(StepInfo, _name, _filled(_name))
StepInfo.__hash__ = None


#: the PettingZoo name of the class (``raw_env`` in every PettingZoo env module)
raw_env = FarmcoverParallelEnv


def has_display() -> bool:
    """True when a GUI window can be opened (an X11/Wayland display on Linux; always elsewhere)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def parallel_env(
    scenario: str | Path | Scenario | None = None,
    render_mode: str | None = None,
    max_cycles: int | None = None,
    **kwargs: Any,
) -> FarmcoverParallelEnv:
    """The farmcover_v0 ParallelEnv (see the module docstring for the arguments)."""
    return FarmcoverParallelEnv(scenario, render_mode=render_mode, max_cycles=max_cycles, **kwargs)


def env(
    scenario: str | Path | Scenario | None = None,
    render_mode: str | None = None,
    max_cycles: int | None = None,
    **kwargs: Any,
) -> Any:
    """The AEC version: ``parallel_to_aec`` with PettingZoo's out-of-bounds and order-enforcing wrappers."""
    aec = parallel_to_aec(parallel_env(scenario, render_mode=render_mode, max_cycles=max_cycles, **kwargs))
    aec = wrappers.AssertOutOfBoundsWrapper(aec)
    return wrappers.OrderEnforcingWrapper(aec)
