"""The information boundary: what a decision may know of the shadows to come.

Every planner, guidance source and observation reads the shadow forecast through :class:`Forecaster`
(``Sim.shadow_forecast`` and ``Sim.time_available`` delegate to it), and the scenario's ``forecast`` section
chooses what it holds. A decision at step ``t`` reads the current state (drones, coverage, the shadow now,
the obstacles' cells now) plus this forecast, and never a random draw that has not yet taken effect: the
cloud models draw the move into step ``t + 1`` inside ``Sim.step``, after every decision of step ``t``.

Modes (``forecast.mode``):

``none``
    The shadow now, assumed to persist (the source study's ``moving`` task: the agent sees where the
    obstacles are, nothing of where they go).
``model``
    The cloud model's statistics from the current state: the exact mask for ``none`` and ``static``; the
    marginal occupancy of the random walk started from the obstacles' cells now for ``grid``; today's
    ellipses moved on by the episode's wind for ``wind`` (exact within ``clouds.forecast_horizon``, since
    every cloud that can reach the field by then already exists); the mean path blurred by the drift's
    spread for ``stochastic``. The default for every model except ``wind`` and ``stochastic``.
``noisy``
    ``model`` under a forecast wind that errs: each episode draws a direction error
    ``N(0, wind_dir_error_deg)`` and a relative speed error ``N(0, wind_speed_error)`` (speed factor
    ``max(0, 1 + e)``) from its own generator, ``default_rng([seed, 0x46435354])`` for a reset seed (a stream
    apart from the simulator's, so the episode itself is unchanged). The forecast then moves today's
    clouds with the erring wind. The default for ``wind`` and ``stochastic``; for the other models it is
    ``model`` (they have no wind to err about).
``oracle``
    The true future: a copy of the cloud state and of its random stream is played forward, so the first
    ``oracle_steps`` steps (all when unset) are what will happen, and the model's statistics follow from
    the copy's state after them. This reads draws that have not yet taken effect: it is allowed only where a
    scenario says so, and every table labels it ``oracle`` (``oracle-1`` for one step, the one-step forecast
    the source study gave its ``memory`` agent).

``binary`` is True where the forecast holds only 0/1 values (planners may then read its whole horizon as
certain); ``exact`` is True where it equals the future within ``clouds.forecast_horizon``.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from farmcover.config import ForecastSection
from farmcover.sim.clouds import CloudModel, expected_time_available
from farmcover.sim.rng import BatchRng

#: second entropy word of the forecast-error generator (``default_rng([seed, FORECAST_STREAM])``)
FORECAST_STREAM = 0x46435354  # "FCST"

MODES = ("none", "model", "noisy", "oracle")


class Forecaster:
    """The shadow forecast a scenario's ``forecast`` section allows (see the module docstring).

    Args:
        section: the scenario's ``forecast`` section.
        clouds: the Sim's cloud model (read, never advanced).
        rng: the Sim's random streams (copied, never drawn from, by the ``oracle`` mode only).
        horizon: ``clouds.forecast_horizon``.
    """

    def __init__(self, section: ForecastSection, clouds: CloudModel, rng: BatchRng, horizon: int) -> None:
        self.section = section
        self.clouds = clouds
        self.rng = rng
        self.horizon = int(horizon)
        self.mode = section.resolved_mode(clouds.default_forecast)
        self.label = section.label(clouds.default_forecast)
        fixed = clouds.always_clear
        # the wind's own forecast needs a wind: elsewhere ``noisy`` is the model's statistics
        self._wind = clouds.has_wind and self.mode == "noisy"
        if self.mode == "oracle":
            self.binary = fixed or section.oracle_steps is None or bool(clouds.exact)
        elif self.mode == "none":
            self.binary = fixed  # the shadow now, persisting: certain only where it never moves
        else:
            self.binary = bool(clouds.exact)
        self.exact = fixed or self.mode == "oracle" or (self.mode == "model" and bool(clouds.exact))
        B = clouds.B
        self.dir_err_rad = np.zeros(B, dtype=np.float64)
        self.speed_factor = np.ones(B, dtype=np.float64)
        self._gens: list[np.random.Generator | None] = [None] * B
        #: :meth:`forecast_wind` of the episodes running (the wind and its error are fixed per episode)
        self._wind_cache: NDArray[np.float64] | None = None

    # ------------------------------------------------------------------ episodes
    def reset(self, ids: NDArray[np.int64], seeds: Sequence[int | None] | None) -> None:
        """Draw each reset episode's forecast error (``noisy``) from the forecast's own stream."""
        if not self._wind:
            return
        self._wind_cache = None
        sec = self.section
        for n, b in enumerate(ids.tolist()):
            seed = None if seeds is None else seeds[n]
            if seed is not None:
                self._gens[b] = np.random.default_rng([int(seed), FORECAST_STREAM])
            elif self._gens[b] is None:
                self._gens[b] = np.random.default_rng()
            gen = self._gens[b]
            assert gen is not None
            e_dir, e_speed = gen.standard_normal(2)
            self.dir_err_rad[b] = math.radians(sec.wind_dir_error_deg) * float(e_dir)
            self.speed_factor[b] = max(0.0, 1.0 + sec.wind_speed_error * float(e_speed))

    def forecast_wind(self) -> NDArray[np.float64] | None:
        """``float64[B, 3]``: the wind ``(vx, vy, speed)`` in cells/step the ``noisy`` forecast assumes.

        Kept from one call to the next until a reset (read it, do not write into it).
        """
        if not self._wind:
            return None
        if self._wind_cache is None:  # made anew after every reset, which draws the winds and errors
            vel = self.clouds.vel  # type: ignore[attr-defined]
            c, s = np.cos(self.dir_err_rad), np.sin(self.dir_err_rad)
            vx = (vel[:, 0] * c - vel[:, 1] * s) * self.speed_factor
            vy = (vel[:, 0] * s + vel[:, 1] * c) * self.speed_factor
            self._wind_cache = np.stack([vx, vy, np.hypot(vx, vy)], axis=1)
        return self._wind_cache

    # ------------------------------------------------------------------ what a decision reads
    def shadow_forecast(self, steps: int, t: NDArray[np.int64]) -> NDArray[np.float32]:
        """``float32[B, steps, H, W]``: the probability of shadow at ``t + 1 … t + steps``."""
        if self.mode == "none":
            out = np.empty((self.clouds.B, steps, self.clouds.H, self.clouds.W), dtype=np.float32)
            out[:] = self.clouds.shadow[:, None]
            return out
        if self.mode == "oracle":
            return self._oracle(steps, t)
        vel = self.forecast_wind()
        if vel is not None:
            return self.clouds.shadow_forecast(steps, t, vel=vel)  # type: ignore[call-arg]
        return self.clouds.shadow_forecast(steps, t)

    def time_available(
        self,
        horizon: int,
        t: NDArray[np.int64],
        out: NDArray[np.int32] | None = None,
        near: tuple[NDArray[np.int64], int] | None = None,
    ) -> NDArray[np.int32]:
        """``int32[B, H, W]``: steps until each cell is next shadowed under this forecast.

        ``out`` (C-contiguous), when given, receives the result and is returned. ``near = (pos, half)``
        promises that only the cells within ``half`` of a drone are read (see
        :meth:`farmcover.sim.wind.WindClouds.time_available`); a model may then leave the others at
        ``horizon``.
        """
        if out is not None:
            if self.clouds.has_wind and self.mode in ("model", "noisy"):
                kw: dict[str, Any] = {"vel": self.forecast_wind()} if self._wind else {}
                if near is not None:
                    kw["near"] = near
                return self.clouds.time_available(horizon, t, out=out, **kw)  # type: ignore[call-arg]
            np.copyto(out, self.time_available(horizon, t))
            return out
        if self.mode == "none":
            return np.where(self.clouds.shadow, 0, horizon).astype(np.int32)
        if self.mode == "oracle":
            if horizon <= 1:
                return np.where(self.clouds.shadow, 0, horizon).astype(np.int32)
            return expected_time_available(self.clouds.shadow, self._oracle(horizon - 1, t), horizon)
        vel = self.forecast_wind()
        if vel is not None:
            return self.clouds.time_available(horizon, t, vel=vel)  # type: ignore[call-arg]
        return self.clouds.time_available(horizon, t)

    def _oracle(self, steps: int, t: NDArray[np.int64]) -> NDArray[np.float32]:
        """Play a copy of the clouds and of their random stream forward (reads future draws: labelled)."""
        clouds = self.clouds
        out = np.zeros((clouds.B, steps, clouds.H, clouds.W), dtype=np.float32)
        if steps <= 0:
            return out
        n = steps if self.section.oracle_steps is None else min(steps, int(self.section.oracle_steps))
        twin = clouds.clone()
        rng = _clone_rng(self.rng)
        ids = np.arange(clouds.B, dtype=np.int64)
        tt = np.asarray(t, dtype=np.int64).copy()
        for s in range(n):
            if twin.rng_step:
                rng.ensure(ids, twin.rng_step)
            twin.advance(ids, tt, rng)
            tt += 1
            out[:, s] = twin.shadow
        if n < steps:
            out[:, n:] = twin.shadow_forecast(steps - n, tt)
        return out


def _clone_rng(rng: BatchRng) -> BatchRng:
    twin = copy.copy(rng)
    twin.buf = rng.buf.copy()
    twin.pos = rng.pos.copy()
    twin.gens = [None if g is None else copy.deepcopy(g) for g in rng.gens]
    return twin
