"""Observations built from the batched Sim, for every drone of every env at once.

``ObservationBuilder(scenario, sim).build(sim)`` returns ``array[B, k, *shape]``; ``.space`` is the
gymnasium ``Box`` of one agent (the same for every agent). Presets (``observation.preset``) are built by
one module per family (:mod:`farmcover.env.obs_study`, :mod:`farmcover.env.obs_egocentric`), registered
in :data:`farmcover.env.presets.OBSERVATION_PRESETS`:

``study`` (float32 vector; size fixed by the grid, for replicating the source study), in this order:
    * own position ``(row/(H−1), col/(W−1))`` in [0, 1] — 2 values;
    * ``K`` obstacle slots ``(present, Δrow/(H−1), Δcol/(W−1))`` relative to the drone, in [−1, 1] — 3·K
      values, ``K`` = ``clouds.count`` for ``grid`` clouds (the obstacles in their own order, always
      present), else 0;
      absent slots are ``(0, 0, 0)``;
    * the other drones ``(Δrow/(H−1), Δcol/(W−1))`` in drone order, in [−1, 1] — 2·(k−1) values;
    * the map centred on the drone, ``(2H−1)×(2W−1)`` cells row-major so the whole field is always in view:
      −1 outside the grid or no-fly, −0.5 shadowed, 0 covered or transit (flown over, nothing to image:
      outside the field, holes, static shadows), 1 to image and not yet covered;
    * ``study_memory`` adds the next-step shadow forecast on the same drone-centred window, in [0, 1]
      (0 outside the field);
    * ``study_guided`` adds the drone's guidance weight g ∈ [0, 1] to unshadowed field cells of the map
      (range [−1, 2]);
    * the covered fraction of the field, in [0, 1] — 1 value.

``egocentric`` (size independent of the field): a ``window``×``window`` view centred on the drone with
channels (all 0 outside the grid)

    0 in-field (1 for a cell to image), 1 covered (1 also on transit cells: nothing to image there),
    2 shadow now,
    3 forecast (``time_available``/``horizon`` clipped to [0, 1], or the next-step shadow probability),
    4 other drones (1 where another drone stands), [5 own guidance weight, when ``guidance``]

and an ``overview``×``overview`` view of the whole field, each pixel averaging a block of cells (or
sampling the nearest cell when the field is smaller than the view) with channels

    free fraction, covered fraction (transit cells count as covered), shadowed fraction, other drones
    (1 if any), self (1 at own block).

A no-fly cell is 0 in-field and 0 covered; a transit cell 0 in-field and 1 covered.

``layout: image`` stacks both as ``[C, window, window]`` (C = 10 or 11, needs ``overview == window``);
``layout: flat`` concatenates the flattened window channels and then the overview channels.
``dtype: float32`` gives values in [0, 1]; ``dtype: uint8`` gives ``round(255·value)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

from farmcover.env.guidance import GuidanceProvider, default_guidance
from farmcover.env.obs_egocentric import OVERVIEW_CHANNELS, WINDOW_CHANNELS
from farmcover.env.presets import ObservationPreset, preset_family

if TYPE_CHECKING:
    from farmcover.config import Scenario
    from farmcover.sim.core import Sim


class ObservationBuilder:
    """Builds one preset's observations for every drone of every env of a Sim.

    Args:
        scenario: the scenario (its ``observation`` section picks the preset).
        sim: a Sim of that scenario (only its static attributes are read here).
        guidance: where guidance maps come from; :func:`farmcover.env.guidance.default_guidance` when None.
    """

    def __init__(self, scenario: Scenario, sim: Sim, guidance: GuidanceProvider | None = None) -> None:
        self.scenario = scenario
        self.cfg = scenario.observation
        self.preset = self.cfg.preset
        self.H, self.W, self.k = int(sim.H), int(sim.W), int(sim.k)
        self.free = np.ascontiguousarray(sim.free, dtype=bool)
        self.passable = np.ascontiguousarray(sim.passable, dtype=bool)
        #: passable cells with nothing to image: shown as covered
        self.skip = np.ascontiguousarray(sim.skip, dtype=bool)
        self._has_skip = bool(self.skip.any())
        self._cov: np.ndarray | None = None
        self.n_free = int(sim.n_free)
        self.guidance: GuidanceProvider = guidance if guidance is not None else default_guidance(scenario)
        #: the preset's family, which builds the arrays
        self.family: ObservationPreset = preset_family(self.preset)(self.cfg, sim)
        self.uses_guidance = self.family.uses_guidance(self.cfg)
        self.shape: tuple[int, ...] = self.family.shape
        self.dtype: type = self.family.dtype
        self.space: spaces.Box = self.family.space
        self._all_ids: np.ndarray | None = None

    def reset(self, sim: Sim, env_ids: np.ndarray | None = None) -> None:
        """Tell the guidance provider that envs ``env_ids`` (all when None) were reset."""
        if self.uses_guidance:
            self.guidance.reset(sim, env_ids)

    def build(self, sim: Sim, env_ids: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """Observations ``[n, k, *space.shape]`` of envs ``env_ids`` (all B when None), in their order.

        Args:
            sim: the Sim to read.
            env_ids: the envs to build (e.g. the ones just reset).
            out: an array of the right shape and dtype to write into (avoids a large allocation per
                step); a fresh array when None.
        """
        if env_ids is None:
            if self._all_ids is None or self._all_ids.size != sim.B:
                self._all_ids = np.arange(sim.B, dtype=np.int64)
            ids = self._all_ids
        else:
            ids = np.ascontiguousarray(env_ids, dtype=np.int64).reshape(-1)
        shape = (ids.size, self.k, *self.shape)
        if out is None or out.shape != shape or out.dtype != self.dtype or not out.flags.c_contiguous:
            out = np.empty(shape, self.dtype)
        return self.family.build(sim, ids, out, self._covered(sim), lambda: self._guidance(sim))

    def _covered(self, sim: Sim) -> np.ndarray:
        """``covered``, with transit cells (nothing to image) marked covered too.

        Written into one kept array (every real field has transit cells, those of its bounding box
        outside it: a fresh ``B×H×W`` array per build cost an allocation per step). Read it before the
        next build.
        """
        if not self._has_skip:
            return sim.covered
        if self._cov is None or self._cov.shape != sim.covered.shape:
            self._cov = np.empty(sim.covered.shape, dtype=bool)
        return np.bitwise_or(sim.covered, self.skip, out=self._cov)

    def _guidance(self, sim: Sim) -> np.ndarray:
        g = self.guidance.guidance_map(sim)
        return np.ascontiguousarray(np.clip(g, 0.0, 1.0), dtype=np.float32)


__all__ = ["OVERVIEW_CHANNELS", "WINDOW_CHANNELS", "ObservationBuilder"]
