"""Ellipse cloud shadows moved by the wind: the ``wind`` and ``stochastic`` models.

The classes are here; their numba kernels (motion, painting, forecasts) in :mod:`farmcover.sim.wind_kernels`.

Units and frames. Configuration is in metres, m/s, seconds and degrees; inside, clouds live in the *cell
frame*: ``x`` = column coordinate (east), ``y`` = row coordinate (south), one unit = one cell, cell
``[r, c]`` has its centre at ``(c + 0.5, r + 0.5)``. One step lasts ``cell_size_m / speed_mps`` seconds
(the time a drone needs to cross one cell), so a wind of ``w`` m/s moves a cloud by ``w / speed_mps`` cells
per step. ``wind_from_deg`` is meteorological: the direction the wind blows *from*, clockwise from north
(270 = a westerly, clouds move east). With ``wind_speed_range_mps`` each episode draws its own speed
uniformly from the range at reset (one uniform of the environment's stream, before the clouds); the spawn
rectangle below is sized for the fastest speed, so forecasts stay exact.

Shadows. A cloud's shadow is an ellipse (centre, semi-major axis ``a``, semi-minor axis ``b``, heading of
the major axis). A cell is shadowed when its centre lies inside (or on) any ellipse. Each ellipse is only
tested on the cells of its bounding box (half-widths ``sqrt(a²cos²θ + b²sin²θ)`` and
``sqrt(a²sin²θ + b²cos²θ)``), never on the whole grid.

Sizes. ``a`` is uniform in ``radius_m`` and ``b = a · aspect`` with ``aspect`` uniform in ``aspect``; the
heading is uniform. When the field is smaller than the clouds — the largest radius exceeds half the
field's longer side ``L`` — both radius bounds are multiplied by ``(L / 2) / radius_max`` (kept in
``radius_scale``), so a small field sees several shadows instead of all-or-nothing.

Spawning. Clouds live in a rectangle aligned with the wind: the field's extent widened by the largest
radius on every side, and extended upwind by ``(forecast_horizon + 1)`` steps of wind travel. Shadow
centres form a Poisson process of density ``λ = −ln(1 − shadow_fraction) / E[π a b]`` per cell², so every
point is shadowed with probability ``shadow_fraction`` on average. At reset the whole rectangle is filled
(Poisson count, uniform positions); at every step, after the clouds move, the band of one step's travel
at the upwind edge is refilled with Poisson(``λ · width · |v|``) new clouds, and clouds past the downwind
edge are dropped. Because every cloud that can reach the field within ``forecast_horizon`` steps already
exists, the ``wind`` forecast is exact: :meth:`WindClouds.shadow_forecast` and
:meth:`WindClouds.time_available` move today's clouds forward analytically (centre = spawn point +
age × velocity, the same expression the step uses, so forecasts match the future shadow bit for bit) and
draw no random number. Beyond ``forecast_horizon`` steps clouds not yet spawned are missing. The cloud
capacity per environment is ``ceil(μ + 6√μ + 8)`` for a mean count ``μ``; spawns beyond it are dropped.

``stochastic``. Each cloud's velocity is the wind plus its own drift ``d``, an Ornstein–Uhlenbeck process
with stationary standard deviation ``drift_mps`` per axis and correlation time ``drift_tau_s``: per step
``d ← ρ d + σ √(1 − ρ²) ε`` with ``ρ = exp(−step_s / drift_tau_s)`` and ``ε`` standard normal, the new drift
applied before the move; new clouds draw ``d`` from the stationary law. Clouds leaving the rectangle on
any side are dropped. The forecast is an expectation: the drift's conditional mean decays as ``ρ^s d``, so
the expected centre ``s`` steps ahead is ``centre + s·wind + d·ρ(1 − ρ^s)/(1 − ρ)`` (the mean path), and
the centre is Gaussian around it with standard deviation ``σ_s = σ√(1 − ρ²)/(1 − ρ) · √(Σ_{m≤s}(1 − ρ^m)²)``
per axis. A cell at signed distance ``d`` from the outline (along the ray from the centre, positive inside,
local radius ``r``) is shadowed with probability ``Φ((d − σ_s²/(2r)) / σ_s)`` — the curvature term keeps
the expected shadow area equal to the ellipse's — and clouds combine as independent,
``1 − Π(1 − P_k)``. With ``drift_mps = 0`` this is the exact 0/1 forecast of ``wind``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from farmcover.config import CloudsSection
from farmcover.field.grid import FieldGrid
from farmcover.sim.clouds import CloudModel
from farmcover.sim.rng import BatchRng
from farmcover.sim.wind_kernels import (
    pack_params,
    shifted_spawns,
    stochastic_forecast,
    stochastic_ta,
    wind_advance,
    wind_forecast,
    wind_paint,
    wind_reset,
    wind_ta,
    wind_ta_cached,
    wind_ta_near,
)

if TYPE_CHECKING:
    from farmcover.config import Scenario


class WindClouds(CloudModel):
    """``wind`` ellipse shadows, the base of ``stochastic`` (see the module docstring).

    Attributes:
        x0, y0, age, ox, oy: centre at spawn (cell frame), steps since spawn, accumulated drift offset;
            the centre now is ``(x0 + age·vx + ox, y0 + age·vy + oy)``. ``float64[B, C]``.
        a, b: semi-axes in cells; ``ct``, ``st``: cosine and sine of the major axis angle in the cell frame.
        dvx, dvy: drift velocity in cells/step (``stochastic``). ``alive``: ``bool[B, C]``.
        velocity: wind of ``wind_speed_mps`` in cells/step ``(vx, vy)``; ``vel``: ``float64[B, 3]`` each
            environment's wind ``(vx, vy, speed)`` in cells/step (drawn per episode with
            ``wind_speed_range_mps``); ``step_s``: seconds per step.
    """

    name = "wind"
    has_wind = True
    exact = True
    default_forecast = "noisy"
    #: each cloud's velocity drifts around the wind (``stochastic``)
    stochastic = False

    def __init__(
        self,
        cfg: CloudsSection,
        grid: FieldGrid,
        batch_size: int,
        shadow: NDArray[np.bool_],
        scenario: Scenario,
    ) -> None:
        super().__init__(cfg, grid, batch_size, shadow, scenario)
        speed_mps = scenario.fleet.speed_mps
        s_m = grid.cell_size_m
        self.step_s = s_m / speed_mps
        to = math.radians(cfg.wind_from_deg + 180.0)
        ux, uy = math.sin(to), -math.cos(to)  # downwind unit vector in the cell frame (y = south)
        vx = cfg.wind_speed_mps * ux / speed_mps
        vy = cfg.wind_speed_mps * uy / speed_mps
        self.velocity = (vx, vy)
        if cfg.wind_speed_range_mps is not None:
            vmin, vmax = (v / speed_mps for v in cfg.wind_speed_range_mps)
        else:
            vmin = vmax = cfg.wind_speed_mps / speed_mps
        rmin, rmax = cfg.radius_m[0] / s_m, cfg.radius_m[1] / s_m
        half = max(self.H, self.W) / 2.0
        self.radius_scale = min(1.0, half / rmax)
        rmin, rmax = rmin * self.radius_scale, rmax * self.radius_scale
        amin, amax = cfg.aspect
        ea2 = rmin * rmin if rmax - rmin < 1e-12 else (rmax**3 - rmin**3) / (3.0 * (rmax - rmin))
        mean_area = math.pi * ea2 * 0.5 * (amin + amax)
        lam = -math.log(1.0 - cfg.shadow_fraction) / mean_area
        speed = math.hypot(vx, vy)
        s_lo, s_hi, q_lo, q_hi = self._spawn_box(ux, uy, rmax, (cfg.forecast_horizon + 1) * vmax)
        mu_pop = lam * (s_hi - s_lo) * (q_hi - q_lo)
        sig = cfg.drift_mps / speed_mps
        rho = math.exp(-self.step_s / cfg.drift_tau_s)
        self.params = pack_params(
            vx=vx, vy=vy, ux=ux, uy=uy, s_lo=s_lo, s_hi=s_hi, q_lo=q_lo, q_hi=q_hi, r=rmax, r_min=rmin,
            r_max=rmax, a_min=amin, a_max=amax, mu_pop=mu_pop, mu_spawn=lam * (q_hi - q_lo) * speed,
            speed=speed, rho=rho, sig_e=sig * math.sqrt(1.0 - rho * rho), sig=sig,
            stochastic=float(self.stochastic), lam_w=lam * (q_hi - q_lo), v_min=vmin, v_max=vmax,
            random_speed=float(cfg.wind_speed_range_mps is not None),
        )  # fmt: skip
        self._allocate(batch_size, mu_pop, (vx, vy, speed))

    def _spawn_box(
        self, ux: float, uy: float, rmax: float, upwind: float
    ) -> tuple[float, float, float, float]:
        """The spawn rectangle ``(s_lo, s_hi, q_lo, q_hi)`` along (s) and across (q) the wind: the grid
        widened by ``rmax`` on every side and by ``upwind`` more upwind."""
        corners = np.array([[0, 0], [self.W, 0], [0, self.H], [self.W, self.H]], dtype=np.float64)
        s_c = corners[:, 0] * ux + corners[:, 1] * uy
        q_c = corners[:, 0] * -uy + corners[:, 1] * ux
        return (
            float(s_c.min() - rmax - upwind),
            float(s_c.max() + rmax),
            float(q_c.min() - rmax),
            float(q_c.max() + rmax),
        )

    def _allocate(self, batch_size: int, mu_pop: float, wind: tuple[float, float, float]) -> None:
        """The state arrays of ``batch_size`` environments for a mean cloud count ``mu_pop``."""
        self.mean_clouds = mu_pop
        C = math.ceil(mu_pop + 6.0 * math.sqrt(mu_pop) + 8.0)
        self.capacity = C
        per_spawn = 7 if self.stochastic else 5
        self.rng_step = 1 + per_spawn * C + (2 * C if self.stochastic else 0)
        self.rng_reset = 2 + per_spawn * C
        shape = (batch_size, C)
        self.x0 = np.zeros(shape)
        self.y0 = np.zeros(shape)
        self.age = np.zeros(shape)
        self.ox = np.zeros(shape)
        self.oy = np.zeros(shape)
        self.dvx = np.zeros(shape)
        self.dvy = np.zeros(shape)
        self.a = np.ones(shape)
        self.b = np.ones(shape)
        self.ct = np.ones(shape)
        self.st = np.zeros(shape)
        self.alive = np.zeros(shape, dtype=bool)
        self.vel = np.tile(np.array(wind, dtype=np.float64), (batch_size, 1))
        # cloud steps since reset, and a counter of resets, to keep time_available up to date cheaply
        self.tick = np.zeros(batch_size, dtype=np.int64)
        self.epoch = np.zeros(batch_size, dtype=np.int64)
        self._ta_cache: dict[int, tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.int64]]] = {}
        # the spawn points under a forecast wind (:meth:`_state_under`), rewritten at every call
        self._solve_all: NDArray[np.int64] | None = None
        self._under: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def _state(self) -> tuple[Any, ...]:
        return (self.x0, self.y0, self.age, self.ox, self.oy, self.dvx, self.dvy,
                self.a, self.b, self.ct, self.st, self.alive, self.vel)  # fmt: skip

    # ------------------------------------------------------------------ dynamics
    def reset(self, ids: NDArray[np.int64], rng: BatchRng, starts: NDArray[np.int64]) -> None:
        wind_reset(ids, self.params, *self._state(), rng.buf, rng.pos, self.shadow)  # type: ignore[call-arg]
        self.tick[ids] = 0
        self.epoch[ids] += 1

    def advance(self, ids: NDArray[np.int64], t: NDArray[np.int64], rng: BatchRng) -> None:
        wind_advance(ids, self.params, *self._state(), rng.buf, rng.pos, self.shadow, self.tick)  # type: ignore[call-arg]

    # ------------------------------------------------------------------ forecast
    def _state_under(self, vel: NDArray[np.float64] | None) -> tuple[Any, ...]:
        """The state as a forecaster assuming wind ``vel[b] = (vx, vy, speed)`` sees it: today's centres,
        moved on by ``vel`` instead of the true wind (spawn points shifted by ``age · (v − vel)``)."""
        if vel is None:
            return self._state()
        if self._under is None or self._under[0].shape != self.x0.shape:
            self._under = (np.empty_like(self.x0), np.empty_like(self.y0))
        x0, y0 = self._under
        shifted_spawns(self.x0, self.y0, self.age, self.vel, np.ascontiguousarray(vel), x0, y0)
        return (x0, y0, self.age, self.ox, self.oy, self.dvx, self.dvy,
                self.a, self.b, self.ct, self.st, self.alive, np.ascontiguousarray(vel))  # fmt: skip

    def shadow_forecast(
        self, steps: int, t: NDArray[np.int64], vel: NDArray[np.float64] | None = None
    ) -> NDArray[np.float32]:
        """The model forecast; ``vel`` (``float64[B, 3]``, cells/step) replaces the true wind."""
        out = np.zeros((self.B, steps, self.H, self.W), dtype=np.float32)
        if steps > 0:
            kernel = stochastic_forecast if self.stochastic else wind_forecast
            kernel(self.params, *self._state_under(vel), out)  # type: ignore[call-arg]
        return out

    def time_available(
        self,
        horizon: int,
        t: NDArray[np.int64],
        vel: NDArray[np.float64] | None = None,
        out: NDArray[np.int32] | None = None,
        near: tuple[NDArray[np.int64], int] | None = None,
    ) -> NDArray[np.int32]:
        """First shadowed step per cell, solved per cloud (constant velocity: a quadratic in s).

        Within ``forecast_horizon + 1`` steps the result is exact, so it is kept per horizon and brought
        forward by one step at a time (counts down, the new last step painted, cells whose shadow just
        ended solved again); any other case is solved from scratch. Both give the same numbers.
        ``stochastic``: ``floor(Σ_s Π_{j≤s} (1 − p_j))`` over the blurred forecast ``p`` (the expected first
        shadowed step, capped at ``horizon``), computed without storing the forecast. With ``vel`` (a
        forecast wind) every environment is solved afresh. ``out`` (``int32[B, H, W]``, C-contiguous), when
        given, receives the result and is returned (no array is allocated). ``near = (pos, half)``
        (``pos``: ``int64[B, k, 2]``) says that only the cells within ``half`` cells (Chebyshev) of a drone
        will be read: where the map is solved afresh for ``wind`` (a forecast wind), only those are solved
        and the others hold ``horizon``; the cells near the drones get the same values either way.
        """
        h = int(horizon)
        if out is None:
            out = np.empty((self.B, self.H, self.W), dtype=np.int32)
        if self._solve_all is None:
            self._solve_all = np.full(self.B, 2, dtype=np.int64)  # wind_ta's mode: solve every env afresh
        if vel is not None:
            state = self._state_under(vel)
            if self.stochastic:
                stochastic_ta(self.params, *state, self.shadow, h, out)  # type: ignore[call-arg]
            elif near is not None:
                wind_ta_near(self.params, *state, self.shadow, h, near[0], int(near[1]), out)  # type: ignore[call-arg]
            else:
                wind_ta(self._solve_all, self.params, *state, self.shadow, h, out)  # type: ignore[call-arg]
            return out
        if self.stochastic:
            stochastic_ta(self.params, *self._state(), self.shadow, h, out)  # type: ignore[call-arg]
            return out
        if h > self.cfg.forecast_horizon + 1:
            wind_ta(self._solve_all, self.params, *self._state(), self.shadow, h, out)  # type: ignore[call-arg]
            return out
        if h not in self._ta_cache:
            if len(self._ta_cache) >= 4:
                self._ta_cache.pop(next(iter(self._ta_cache)))
            self._ta_cache[h] = (
                np.full((self.B, self.H, self.W), h, dtype=np.int32),
                np.full(self.B, -2, dtype=np.int64),
                np.full(self.B, -1, dtype=np.int64),
            )
        ta, tick, epoch = self._ta_cache[h]
        wind_ta_cached(self.tick, self.epoch, tick, epoch, self.params, *self._state(), self.shadow, h, ta)  # type: ignore[call-arg]
        np.copyto(out, ta)
        return out

    # ------------------------------------------------------------------ metres in and out
    def set_clouds(
        self,
        b: int,
        x_m: Any,
        y_m: Any,
        semi_major_m: Any,
        semi_minor_m: Any,
        heading_deg: Any,
    ) -> None:
        """Replace the clouds of environment ``b`` (centres in the grid's metres, heading of the major axis
        in degrees clockwise from north) and recompute its shadow. Drift is set to zero."""
        x, y, a, bb, h = (np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in
                          (x_m, y_m, semi_major_m, semi_minor_m, heading_deg))  # fmt: skip
        n = len(x)
        if n > self.capacity:
            raise ValueError(f"{n} clouds exceed the capacity of {self.capacity}")
        s = self.grid.cell_size_m
        self.alive[b] = False
        self.x0[b, :n] = (x - self.grid.x0_m) / s
        self.y0[b, :n] = (self.grid.y0_m - y) / s
        self.age[b, :n] = 0.0
        self.ox[b, :n] = self.oy[b, :n] = self.dvx[b, :n] = self.dvy[b, :n] = 0.0
        self.a[b, :n] = a / s
        self.b[b, :n] = bb / s
        rad = np.radians(h)
        self.ct[b, :n] = np.sin(rad)
        self.st[b, :n] = -np.cos(rad)
        self.alive[b, :n] = True
        self.epoch[b] += 1
        wind_paint(np.array([b], dtype=np.int64), *self._state(), self.shadow)  # type: ignore[call-arg]

    def clouds_m(self, b: int) -> dict[str, NDArray[np.float64]]:
        """The live clouds of environment ``b`` in metres: ``x_m, y_m, semi_major_m, semi_minor_m,
        heading_deg`` (major axis, clockwise from north, in [0, 180))."""
        m = self.alive[b]
        s = self.grid.cell_size_m
        vx, vy = self.vel[b, 0], self.vel[b, 1]
        cx = self.x0[b, m] + self.age[b, m] * vx + self.ox[b, m]
        cy = self.y0[b, m] + self.age[b, m] * vy + self.oy[b, m]
        return {
            "x_m": self.grid.x0_m + cx * s,
            "y_m": self.grid.y0_m - cy * s,
            "semi_major_m": self.a[b, m] * s,
            "semi_minor_m": self.b[b, m] * s,
            "heading_deg": np.degrees(np.arctan2(self.ct[b, m], -self.st[b, m])) % 180.0,
        }


class StochasticClouds(WindClouds):
    """``stochastic``: ``wind`` clouds whose velocities drift around the wind (see the module docstring)."""

    name = "stochastic"
    exact = False
    stochastic = True
