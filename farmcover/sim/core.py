"""The batched simulation core: drones, cloud shadows, coverage, rewards and episode ends.

All state has a leading batch axis ``B``; one :meth:`Sim.step` advances every environment at once (numba
kernels loop over the batch, Python never does). The PettingZoo env is the ``B = 1`` case.

Rules of one step (environment ``b`` at step ``t``, actions ``UP, DOWN, LEFT, RIGHT, STAY`` of
:mod:`farmcover.sim.actions`):

1. **Clouds move first**: the cloud model draws and makes its move to step ``t + 1`` and writes
   ``shadow[b]``, the shadow the drones see while they move. The move is drawn here, after every decision
   of step ``t``: a decision knows of it only what the scenario's ``forecast`` section allows
   (:mod:`farmcover.sim.forecast`).
2. **Drones move in index order** ``0 … k−1``. ``STAY`` keeps the cell. A move outside the grid, onto a
   no-fly cell, or onto a shadowed cell leaves the drone in place and counts a *collision*
   (``rewards.collision``); a shadowed target also counts a *shadow hit*. A move onto a cell held by another
   drone — an earlier drone's new cell or a later drone's current cell — leaves the mover in place and
   counts a *drone collision* (``rewards.drone_collision``): the later mover stays, so swaps and
   "follow the leader" moves into a cell being vacated by a later drone are refused.
3. **Revisits**: a successful move onto a cell already entered ``W ≥ 1`` times (start cells count as
   entered) adds ``rewards.revisit · W``; then the cell's visit count grows by one.
4. **Coverage**: the cell a flying drone stands on after its move is covered if it is coverable and not
   shadowed now;
   a newly covered cell adds ``rewards.new_cell`` (when drones share a cell, the lower index gets it).
   Coverage is never credited in shadow. At reset each drone's start cell is covered if not shadowed.
5. **Step cost and battery**: every flying drone adds ``rewards.step`` and uses one step of battery. With
   ``fleet.battery_s`` a drone flies ``floor(battery_s · speed_mps / cell_size_m)`` steps (one step is the
   time to cross one cell); then it is *landed*: it keeps its cell (and still blocks it), ignores actions,
   covers nothing and gets no reward.
6. **Episode end**: ``terminated`` when every free cell is covered; otherwise ``truncated`` when ``t + 1``
   reaches ``max_steps`` or every battery is empty. Never both. ``max_steps`` is ``episode.max_steps``, else
   ``max(50, ceil(episode.max_steps_factor × lower_bound))`` with ``lower_bound = ceil((n_free − k) / k)``.
   A finished environment has ``done[b]`` set and is frozen (state, clouds and random stream untouched,
   rewards 0, flags False) until ``reset(env_ids=...)``.

Start cells: ``fleet.start`` when given; else with ``fleet.launch_lonlat`` every drone starts on the free
cell whose centre is nearest to the launch point (drones then share that cell; ties go to the first cell in
row-major order); else drone ``i`` starts on free cell number ``floor(i · n_free / k)`` in row-major order
(north-west first), which spreads the fleet evenly over the field.

Three kinds of cell (:class:`farmcover.field.grid.FieldGrid`): field cells are imaged, transit cells
(outside the field, holes, land between the fields of a farm) are flown over, no-fly cells are walls.
``Sim.passable`` holds the cells a drone may enter (field and transit). Coverable cells (``Sim.free``,
counted by ``Sim.n_free``) are the field cells minus cells under a ``static`` shadow: a static shadow spoils
the imagery but does not stop a drone, so it is transit too (``Sim.skip`` holds every passable cell with
nothing to image). Termination, the lower bound and coverage fractions count coverable cells only; a step
a drone ends on a ``skip`` cell is counted in ``Sim.transit_steps``. A part of the field that no start cell
connects to over passable cells (only no-fly cells can cut one off) is refused with a
:class:`~farmcover.errors.ScenarioError` naming the part.

Reward terms are reported per drone in ``StepResult.terms`` under ``new_cell``, ``collision``, ``revisit``,
``step``, ``drone_collision`` and ``shaping`` (always 0 here: guidance shaping is added by the environment
facades, which know the guidance path); ``rewards`` is their sum.

Randomness: environment ``b`` draws only from its own generator ``np.random.default_rng(seed)`` made at
``reset(seeds=[..., seed, ...])``; a ``None`` seed continues the stream (an environment never seeded
gets a generator from OS entropy). The same seed and actions give the
same trajectory whatever the batch size and the other environments (see :mod:`farmcover.sim.rng`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from farmcover.config import CloudsSection, Scenario, coerce_scenario, lower_bound_steps
from farmcover.errors import ScenarioError
from farmcover.field.corridors import bridge_parts
from farmcover.field.grid import FieldGrid
from farmcover.sim.forecast import Forecaster
from farmcover.sim.kernels import action_mask, reset_drones, step_drones, step_prelude
from farmcover.sim.registry import make_cloud_model
from farmcover.sim.rng import BatchRng

#: reward terms, in the order of the kernel's term axis (``shaping`` is appended, always 0 in the core)
TERM_NAMES = ("new_cell", "collision", "revisit", "step", "drone_collision", "shaping")
#: battery of a drone without ``fleet.battery_s`` (never runs out in practice)
NO_BATTERY = np.iinfo(np.int64).max // 4


@dataclass
class StepResult:
    """What one :meth:`Sim.step` returns (fresh arrays every step).

    Attributes:
        rewards: ``float32[B, k]`` sum of the reward terms.
        terminated: ``bool[B]`` every free cell covered at this step.
        truncated: ``bool[B]`` max_steps reached or all batteries empty at this step, and not terminated.
        new_cells: ``int64[B, k]`` cells newly covered by each drone at this step (0 or 1).
        collided: ``bool[B, k]`` the drone's move was refused (boundary, blocked, shadow or drone).
        term_stack: ``float32[n_terms, B, k]``, the reward terms in the order of ``TERM_NAMES``.
    """

    rewards: NDArray[np.float32]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    new_cells: NDArray[np.int64]
    collided: NDArray[np.bool_]
    term_stack: NDArray[np.float32]

    @property
    def terms(self) -> dict[str, NDArray[np.float32]]:
        """Reward term name → ``float32[B, k]``, each a view of :attr:`term_stack` (writes go through)."""
        return dict(zip(TERM_NAMES, self.term_stack, strict=True))


class Sim:
    """B independent copies of one scenario, stepped together.

    Args:
        scenario: a Scenario, a scenario file path, or None (``scenarios/two_drones.yaml``).
        batch_size: number of environments B.
        grid: the field grid from :func:`farmcover.field.build_grid` (static shadow polygons rasterised on
            it); built from the scenario when omitted, which imports the field file again: callers that
            build many Sims of one field pass the grid they built once.
        clouds: a CloudsSection replacing ``scenario.clouds`` (curriculum stages).

    Call :meth:`reset` before the first :meth:`step`. State arrays are documented in the module docstring of
    the package and must be treated as read-only outside the core.
    """

    def __init__(
        self,
        scenario: Scenario | str | Path | None,
        batch_size: int = 1,
        grid: FieldGrid | None = None,
        clouds: CloudsSection | None = None,
    ) -> None:
        scenario = coerce_scenario(scenario)
        if batch_size < 1:
            raise ValueError(f"batch_size must be at least 1 (got {batch_size})")
        self.clouds_cfg = clouds if clouds is not None else scenario.clouds
        if grid is None:
            grid = _grid_of(scenario, clouds)
        self.scenario = scenario
        self.grid = grid
        self.H, self.W = grid.shape
        self.k = int(scenario.fleet.count)
        self.B = B = int(batch_size)
        self.shadow = np.zeros((B, self.H, self.W), dtype=bool)
        self.clouds = make_cloud_model(self.clouds_cfg, grid, B, self.shadow, scenario)
        self._cells(grid)
        self.starts = self._start_cells()
        _check_reachable(grid, self.passable, self.free, self.starts)
        self.n_free = int(self.free.sum())
        self.lower_bound = lower_bound_steps(self.n_free, self.k)
        self._limits(scenario, grid)
        self._state_arrays()
        self.clouds.place(self.starts)
        need = max(self.clouds.rng_step, self.clouds.rng_reset, 1)
        # a block of at least 8 worst-case steps: refills stay rare, memory stays small (4 KiB per env)
        self.rng = BatchRng(B, block=max(512, 8 * need))
        #: what decisions may know of the shadows to come (the scenario's ``forecast`` section)
        self.forecast = Forecaster(
            scenario.forecast, self.clouds, self.rng, int(self.clouds_cfg.forecast_horizon)
        )
        self._all = np.arange(B, dtype=np.int64)
        self._ids = np.empty(B, dtype=np.int64)  # filled by each step with the envs not done
        self._no_shadow = np.zeros((1, 1, 1), dtype=bool)  # action_mask's stand-in when shadows are unknown
        self._plan_mask: NDArray[np.bool_] | None = None
        self._was_reset = False

    # ------------------------------------------------------------------ set-up
    def _cells(self, grid: FieldGrid) -> None:
        """``passable``, ``free`` (coverable) and ``skip``: the three static masks."""
        #: cells a drone may enter: field and transit cells (no-fly cells and the grid's edge are walls)
        self.passable = np.ascontiguousarray(grid.passable)
        self.passable.setflags(write=False)
        # Coverable cells: field cells not under a permanent (static) shadow; a static shadow is transit
        free = grid.free.copy()
        if self.clouds.mask is not None:
            free &= ~self.clouds.mask
        if not free.any():
            raise ScenarioError(f"field {grid.name}: the grid has no free cell to cover")
        free.setflags(write=False)
        self.free = free
        #: cells a drone may fly over with nothing to image there (transit cells and static shadows)
        self.skip = self.passable & ~free
        self.skip.setflags(write=False)

    def _limits(self, scenario: Scenario, grid: FieldGrid) -> None:
        """``max_steps``, ``battery_steps`` and the reward weights of the kernel."""
        ep = scenario.episode
        if ep.max_steps is not None:
            self.max_steps = int(ep.max_steps)
        else:
            self.max_steps = max(50, math.ceil(ep.max_steps_factor * self.lower_bound))
        fleet = scenario.fleet
        if fleet.battery_s is not None:
            self.battery_steps = math.floor(fleet.battery_s * fleet.speed_mps / grid.cell_size_m + 1e-9)
            if self.battery_steps < 1:
                raise ScenarioError(
                    f"fleet.battery_s: {fleet.battery_s} s is less than one step "
                    f"({grid.cell_size_m / fleet.speed_mps:.3g} s at {fleet.speed_mps} m/s)"
                )
        else:
            self.battery_steps = int(NO_BATTERY)
        rw = scenario.rewards
        self._weights = np.array(
            [rw.new_cell, rw.collision, rw.revisit, rw.step, rw.drone_collision], dtype=np.float64
        )

    def _state_arrays(self) -> None:
        """The per-environment state (every environment done until its first reset)."""
        B, H, W, k = self.B, self.H, self.W, self.k
        self.pos = np.zeros((B, k, 2), dtype=np.int64)
        self.pos[:] = self.starts
        self.covered = np.zeros((B, H, W), dtype=bool)
        self.visits = np.zeros((B, H, W), dtype=np.int32)
        self.t = np.zeros(B, dtype=np.int64)
        self.battery = np.full((B, k), self.battery_steps, dtype=np.int64)
        self.done = np.ones(B, dtype=bool)
        self.n_covered = np.zeros(B, dtype=np.int64)
        self.collisions = np.zeros((B, k), dtype=np.int64)
        self.shadow_hits = np.zeros((B, k), dtype=np.int64)
        self.revisits = np.zeros((B, k), dtype=np.int64)
        self.drone_collisions = np.zeros((B, k), dtype=np.int64)
        #: steps each drone ended on a cell with nothing to image (flying between field parts)
        self.transit_steps = np.zeros((B, k), dtype=np.int64)

    def _start_cells(self) -> NDArray[np.int64]:
        fleet = self.scenario.fleet
        k = self.k
        free = self.free
        if fleet.start is not None:
            starts = np.asarray(fleet.start, dtype=np.int64).reshape(k, 2)
            for r, c in starts.tolist():
                if not (0 <= r < self.H and 0 <= c < self.W) or not self.passable[r, c]:
                    raise ScenarioError(
                        f"fleet.start: cell [{r}, {c}] is outside the {self.H}×{self.W} grid of "
                        f"{self.grid.name} or a no-fly cell"
                    )
            return starts
        cells = np.argwhere(free).astype(np.int64)  # row-major order
        if fleet.launch_lonlat is not None:
            if self.grid.crs is None:
                raise ScenarioError(
                    "fleet.launch_lonlat: the field has no geographic reference; give the inline grid an "
                    "'origin_lonlat' or use fleet.start"
                )
            x, y = self.grid.lonlat_to_xy(*fleet.launch_lonlat)
            cx, cy = self.grid.cell_to_xy(cells[:, 0], cells[:, 1])
            nearest = int(np.argmin((cx - float(x)) ** 2 + (cy - float(y)) ** 2))
            return np.repeat(cells[nearest : nearest + 1], k, axis=0)
        if k > len(cells):
            raise ScenarioError(
                f"fleet.count: {k} drones need {k} distinct start cells, the field {self.grid.name} has "
                f"{len(cells)} free cells"
            )
        idx = (np.arange(k) * len(cells)) // k
        return cells[idx].copy()

    # ------------------------------------------------------------------ episode control
    def reset(
        self,
        seeds: Sequence[int | None] | NDArray[Any] | None = None,
        env_ids: Sequence[int] | NDArray[Any] | None = None,
    ) -> None:
        """Start new episodes in ``env_ids`` (all when None).

        Args:
            seeds: one seed per reset environment (aligned with ``env_ids``); ``None`` entries, or
                ``seeds=None``, continue each environment's random stream.
            env_ids: indices of the environments to reset.
        """
        ids = self._all if env_ids is None else np.asarray(env_ids, dtype=np.int64).reshape(-1)
        if ids.size and (ids.min() < 0 or ids.max() >= self.B):
            raise IndexError(f"env_ids must lie in 0..{self.B - 1}")
        if seeds is not None:
            seed_list = list(seeds)
            if len(seed_list) != len(ids):
                raise ValueError(f"reset got {len(seed_list)} seeds for {len(ids)} environments")
            for b, s in zip(ids.tolist(), seed_list, strict=True):
                self.rng.seed(b, None if s is None else int(s))
        else:
            for b in ids.tolist():
                self.rng.seed(b, None)
        self.rng.ensure(ids, max(self.clouds.rng_reset, 1))
        self.clouds.reset(ids, self.rng, self.starts)
        self.forecast.reset(ids, None if seeds is None else seed_list)
        reset_drones(
            ids, self.starts, self.pos, self.covered, self.visits, self.shadow, self.free, self.battery,
            self.battery_steps, self.t, self.n_covered, self.collisions, self.shadow_hits, self.revisits,
            self.drone_collisions, self.transit_steps, self.done,
        )  # fmt: skip
        self._was_reset = True

    def step(self, actions: NDArray[Any] | Sequence[Sequence[int]]) -> StepResult:
        """Advance every environment that is not done by one step with ``actions[B, k]``."""
        if not self._was_reset:
            raise RuntimeError("call Sim.reset() before Sim.step()")
        acts = actions if type(actions) is np.ndarray else np.asarray(actions)
        B, k = self.B, self.k
        if acts.shape != (B, k):
            raise ValueError(f"actions must have shape ({B}, {k}), got {acts.shape}")
        if acts.dtype != np.int64:
            acts = acts.astype(np.int64)
        need = int(self.clouds.rng_step)
        rng = self.rng
        valid, n, refill = step_prelude(acts, self.done, self._ids, rng.pos, rng.block - need)
        if not valid:
            raise ValueError("actions must lie in 0..4 (UP, DOWN, LEFT, RIGHT, STAY)")
        ids = self._ids[:n].copy()
        # two fresh blocks per step (not six arrays): the terms and the reward sum, then the flags
        values = np.zeros((len(TERM_NAMES) + 1, B, k), dtype=np.float32)
        terms, rewards = values[:-1], values[-1]
        flags = np.zeros(B * (k + 2), dtype=bool)
        collided = flags[: B * k].reshape(B, k)
        terminated, truncated = flags[B * k : B * (k + 1)], flags[B * (k + 1) :]
        new_cells = np.zeros((B, k), dtype=np.int64)
        if n:
            if need and refill:
                rng.ensure(ids, need)
            self.clouds.advance(ids, self.t, rng)
            step_drones(
                ids, acts, self.pos, self.covered, self.visits, self.shadow, self.passable, self.free,
                self.battery, self.t, self.n_covered, self.n_free, self.max_steps, self.collisions,
                self.shadow_hits, self.revisits, self.drone_collisions, self.transit_steps, self._weights,
                terms, rewards, new_cells, collided, terminated, truncated, self.done,
            )  # fmt: skip
        return StepResult(
            rewards=rewards,
            terminated=terminated,
            truncated=truncated,
            new_cells=new_cells,
            collided=collided,
            term_stack=terms,
        )

    # ------------------------------------------------------------------ forecast
    def shadow_forecast(self, steps: int) -> NDArray[np.float32]:
        """``float32[B, steps, H, W]``: probability that each cell is shadowed at ``t+1 … t+steps``, as the
        scenario's ``forecast`` section allows (:mod:`farmcover.sim.forecast`). No random number is drawn.
        """
        steps = int(steps)
        if steps < 0:
            raise ValueError(f"steps must be non-negative (got {steps})")
        return self.forecast.shadow_forecast(steps, self.t)

    def time_available(
        self, horizon: int | None = None, out: NDArray[np.int32] | None = None, near: int | None = None
    ) -> NDArray[np.int32]:
        """``int32[B, H, W]``: steps from now until each cell is next shadowed, under the forecast.

        0 where shadowed now, ``horizon`` (default ``clouds.forecast_horizon``) where not shadowed within
        ``horizon − 1`` steps; the expected value (floored) for probabilistic forecasts. ``out``
        (``int32[B, H, W]``, C-contiguous), when given, receives the result and is returned, so a caller
        that asks at every step can keep one array instead of a new one per call. ``near`` (with ``out``)
        promises that only the cells within ``near`` cells (Chebyshev) of a drone will be read, as an
        egocentric window does: a map solved afresh at every step (``wind`` under a forecast wind) is then
        solved only there, and the other cells may hold ``horizon``.
        """
        h = int(self.clouds_cfg.forecast_horizon if horizon is None else horizon)
        if h < 1:
            raise ValueError(f"horizon must be at least 1 (got {h})")
        if out is not None and (out.shape != (self.B, self.H, self.W) or out.dtype != np.int32):
            raise ValueError(f"out must be int32[{self.B}, {self.H}, {self.W}]")
        if near is not None and out is not None:
            return self.forecast.time_available(h, self.t, out=out, near=(self.pos, int(near)))
        return self.forecast.time_available(h, self.t, out=out)

    def action_mask(self) -> NDArray[np.bool_]:
        """``bool[B, k, 5]``: false for the actions that will be refused whatever the other drones do.

        What a decision may know, and nothing more: a move off the grid or onto a no-fly cell, and a move
        onto the current cell of a later drone (drones move in index order, so it is still there when this
        one moves), are refused for certain. A move onto a cell shadowed at the next step is masked only
        where the scenario's forecast of that step is certain (``sim.forecast.exact``: no clouds or a
        static mask, ``forecast: model`` of the exact ``wind`` model, or the labelled oracle); under any
        other forecast such a move may still succeed and stays allowed. A move onto the cell an earlier
        drone moves into is refused too but cannot be known before the actions are chosen. ``STAY`` is
        always allowed. A drone with an empty battery ignores its action (every entry is true).
        """
        out = np.empty((self.B, self.k, 5), dtype=bool)
        if self.forecast.exact and not self.clouds.always_clear:
            nxt = np.ascontiguousarray(self.forecast.shadow_forecast(1, self.t)[:, 0] > 0.5)
            action_mask(self.pos, self.passable, nxt, True, out)
        else:
            action_mask(self.pos, self.passable, self._no_shadow, False, out)
        return out

    # ------------------------------------------------------------------ planning views
    def settled(self, b: int) -> NDArray[np.bool_]:
        """``bool[H, W]`` of env ``b``: cells with nothing left to image (covered, transit, static shadow).

        With :attr:`passable` as the walls, this is the view planners take: ``passable & ~settled`` are the
        cells still to image. Do not write into the result (it may be ``covered[b]`` itself).
        """
        if not self.skip.any():
            return self.covered[b]
        return self.covered[b] | self.skip

    @property
    def plan_mask(self) -> NDArray[np.bool_]:
        """``bool[H, W]``: the cells to image joined into one 4-connected piece with the start cells.

        On a field of one part this is :attr:`free`. Parts apart (a field cut by a track, the fields of a
        farm) are linked by shortest corridors of transit cells along a minimum spanning tree between the
        parts (:func:`farmcover.field.corridors.bridge_parts`), so coverage walks (STC, partitions) that
        need one connected region span every part; corridor cells are flown over, not imaged.
        """
        if self._plan_mask is None:
            mask = bridge_parts(self.free, self.passable, self.starts)
            mask.setflags(write=False)
            self._plan_mask = mask
        return self._plan_mask

    # ------------------------------------------------------------------ summaries
    @property
    def coverage(self) -> NDArray[np.float64]:
        """``float64[B]``: fraction of the free cells covered."""
        return self.n_covered / self.n_free


def _grid_of(scenario: Scenario, clouds: CloudsSection | None) -> FieldGrid:
    """The scenario's field grid, built by the field pipeline (for callers that pass no grid)."""
    from farmcover.field import build_grid

    return build_grid(scenario if clouds is None else scenario.with_updates(clouds=clouds))


def _check_reachable(
    grid: FieldGrid, passable: NDArray[np.bool_], free: NDArray[np.bool_], starts: NDArray[np.int64]
) -> None:
    """Refuse a field part that no drone can reach over passable cells (only no-fly cells can cut one off)."""
    from scipy import ndimage

    labels, _ = ndimage.label(passable)
    keep = np.unique(labels[starts[:, 0], starts[:, 1]])
    lost = free & ~np.isin(labels, keep)
    if not lost.any():
        return
    parts, n = ndimage.label(lost)
    sizes = np.bincount(parts.ravel())[1:]
    big = int(np.argmax(sizes)) + 1
    r, c = (int(v) for v in np.argwhere(parts == big)[0])
    where = f"cell [{r}, {c}]"
    if grid.crs is not None:
        lon, lat = grid.cell_to_lonlat(r, c)
        where += f" (lon {float(lon):.6f}, lat {float(lat):.6f})"
    more = f" and {n - 1} other part(s), {int(lost.sum())} cells in all," if n > 1 else ""
    raise ScenarioError(
        f"field {grid.name}: the part of {int(sizes[big - 1])} cells to image at {where}{more} cannot be "
        "reached by any drone: no-fly cells (field.no_fly, or field.holes: no_fly) enclose it; start a drone "
        "there (fleet.start) or remove the enclosing no-fly zone"
    )
