"""Ellipse cloud shadows moved by the wind: the ``wind`` and ``stochastic`` models.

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
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from farmcover.config import CloudsSection
from farmcover.field.grid import FieldGrid
from farmcover.sim.clouds import CloudModel
from farmcover.sim.rng import BatchRng, next_normal_pair, next_uniform, poisson_from_uniform

# parameter vector layout (one float64 array passed to every kernel)
_VX, _VY, _UX, _UY, _SLO, _SHI, _QLO, _QHI, _R, _RMIN, _RMAX, _AMIN, _AMAX = range(13)
_MUPOP, _MUSPAWN, _SPEED, _RHO, _SIGE, _SIG, _STOCH, _LAMW, _VMIN, _VMAX, _RANDV = range(13, 24)


class WindClouds(CloudModel):
    """``wind`` and ``stochastic`` ellipse shadows (see the module docstring).

    Attributes:
        x0, y0, age, ox, oy: centre at spawn (cell frame), steps since spawn, accumulated drift offset;
            the centre now is ``(x0 + age·vx + ox, y0 + age·vy + oy)``. ``float64[B, C]``.
        a, b: semi-axes in cells; ``ct``, ``st``: cosine and sine of the major axis angle in the cell frame.
        dvx, dvy: drift velocity in cells/step (``stochastic``). ``alive``: ``bool[B, C]``.
        velocity: wind of ``wind_speed_mps`` in cells/step ``(vx, vy)``; ``vel``: ``float64[B, 3]`` each
            environment's wind ``(vx, vy, speed)`` in cells/step (drawn per episode with
            ``wind_speed_range_mps``); ``step_s``: seconds per step.
    """

    def __init__(
        self,
        cfg: CloudsSection,
        grid: FieldGrid,
        batch_size: int,
        shadow: NDArray[np.bool_],
        speed_mps: float,
    ) -> None:
        super().__init__(cfg, grid, batch_size, shadow)
        self.stochastic = cfg.model == "stochastic"
        self.exact = not self.stochastic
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
        corners = np.array([[0, 0], [self.W, 0], [0, self.H], [self.W, self.H]], dtype=np.float64)
        s_c = corners[:, 0] * ux + corners[:, 1] * uy
        q_c = corners[:, 0] * -uy + corners[:, 1] * ux
        s_lo = s_c.min() - rmax - (cfg.forecast_horizon + 1) * vmax
        s_hi = s_c.max() + rmax
        q_lo, q_hi = q_c.min() - rmax, q_c.max() + rmax
        mu_pop = lam * (s_hi - s_lo) * (q_hi - q_lo)
        mu_spawn = lam * (q_hi - q_lo) * speed
        sig = cfg.drift_mps / speed_mps
        rho = math.exp(-self.step_s / cfg.drift_tau_s)
        self.params = np.array(
            [
                vx, vy, ux, uy, s_lo, s_hi, q_lo, q_hi, rmax, rmin, rmax, amin, amax,
                mu_pop, mu_spawn, speed, rho, sig * math.sqrt(1.0 - rho * rho), sig, float(self.stochastic),
                lam * (q_hi - q_lo), vmin, vmax, float(cfg.wind_speed_range_mps is not None),
            ],
            dtype=np.float64,
        )  # fmt: skip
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
        self.vel = np.tile(np.array([vx, vy, speed], dtype=np.float64), (batch_size, 1))
        # cloud steps since reset, and a counter of resets, to keep time_available up to date cheaply
        self.tick = np.zeros(batch_size, dtype=np.int64)
        self.epoch = np.zeros(batch_size, dtype=np.int64)
        self._ta_cache: dict[int, tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.int64]]] = {}

    def _state(self) -> tuple[Any, ...]:
        return (self.x0, self.y0, self.age, self.ox, self.oy, self.dvx, self.dvy,
                self.a, self.b, self.ct, self.st, self.alive, self.vel)  # fmt: skip

    # ------------------------------------------------------------------ dynamics
    def reset(self, ids: NDArray[np.int64], rng: BatchRng, starts: NDArray[np.int64]) -> None:
        _wind_reset(ids, self.params, *self._state(), rng.buf, rng.pos, self.shadow)  # type: ignore[call-arg]
        self.tick[ids] = 0
        self.epoch[ids] += 1

    def advance(self, ids: NDArray[np.int64], t: NDArray[np.int64], rng: BatchRng) -> None:
        _wind_advance(ids, self.params, *self._state(), rng.buf, rng.pos, self.shadow)  # type: ignore[call-arg]
        self.tick[ids] += 1

    # ------------------------------------------------------------------ forecast
    def _state_under(self, vel: NDArray[np.float64] | None) -> tuple[Any, ...]:
        """The state as a forecaster assuming wind ``vel[b] = (vx, vy, speed)`` sees it: today's centres,
        moved on by ``vel`` instead of the true wind (spawn points shifted by ``age · (v − vel)``)."""
        if vel is None:
            return self._state()
        x0 = self.x0 + self.age * (self.vel[:, 0:1] - vel[:, 0:1])
        y0 = self.y0 + self.age * (self.vel[:, 1:2] - vel[:, 1:2])
        return (x0, y0, self.age, self.ox, self.oy, self.dvx, self.dvy,
                self.a, self.b, self.ct, self.st, self.alive, np.ascontiguousarray(vel))  # fmt: skip

    def shadow_forecast(
        self, steps: int, t: NDArray[np.int64], vel: NDArray[np.float64] | None = None
    ) -> NDArray[np.float32]:
        """The model forecast; ``vel`` (``float64[B, 3]``, cells/step) replaces the true wind."""
        out = np.zeros((self.B, steps, self.H, self.W), dtype=np.float32)
        if steps > 0:
            kernel = _stochastic_forecast if self.stochastic else _wind_forecast
            kernel(self.params, *self._state_under(vel), out)  # type: ignore[call-arg]
        return out

    def time_available(
        self, horizon: int, t: NDArray[np.int64], vel: NDArray[np.float64] | None = None
    ) -> NDArray[np.int32]:
        """First shadowed step per cell, solved per cloud (constant velocity: a quadratic in s).

        Within ``forecast_horizon + 1`` steps the result is exact, so it is kept per horizon and brought
        forward by one step at a time (counts down, the new last step painted, cells whose shadow just
        ended solved again); any other case is solved from scratch. Both give the same numbers.
        ``stochastic``: ``floor(Σ_s Π_{j≤s} (1 − p_j))`` over the blurred forecast ``p`` (the expected first
        shadowed step, capped at ``horizon``), computed without storing the forecast. With ``vel`` (a
        forecast wind) every environment is solved afresh.
        """
        if vel is not None:
            h = int(horizon)
            out = np.full((self.B, self.H, self.W), h, dtype=np.int32)
            state = self._state_under(vel)
            if self.stochastic:
                _stochastic_ta(self.params, *state, self.shadow, h, out)  # type: ignore[call-arg]
            else:
                _wind_ta(np.full(self.B, 2, dtype=np.int64), self.params, *state, self.shadow, h, out)  # type: ignore[call-arg]
            return out
        h = int(horizon)
        if self.stochastic:
            out = np.empty((self.B, self.H, self.W), dtype=np.int32)
            _stochastic_ta(self.params, *self._state(), self.shadow, h, out)  # type: ignore[call-arg]
            return out
        if h > self.cfg.forecast_horizon + 1:
            out = np.full((self.B, self.H, self.W), h, dtype=np.int32)
            _wind_ta(np.full(self.B, 2, dtype=np.int64), self.params, *self._state(), self.shadow, h, out)  # type: ignore[call-arg]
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
        _wind_ta_cached(self.tick, self.epoch, tick, epoch, self.params, *self._state(), self.shadow, h, ta)  # type: ignore[call-arg]
        return ta.copy()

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
        _wind_paint(np.array([b], dtype=np.int64), *self._state(), self.shadow)  # type: ignore[call-arg]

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


# ---------------------------------------------------------------------------------------------- kernels


@numba.njit(cache=True, inline="always")
def _inside(x: float, y: float, px: float, py: float, ia: float, ib: float, ct: float, st: float) -> bool:
    """Centre ``(x, y)`` inside the ellipse at ``(px, py)`` with ``ia = 1/a²``, ``ib = 1/b²``."""
    dx = x - px
    dy = y - py
    u = dx * ct + dy * st
    w = dy * ct - dx * st
    return u * u * ia + w * w * ib <= 1.0


@numba.njit(cache=True)
def _cell_box(x_lo, x_hi, y_lo, y_hi, a, bb, ct, st, H, W):
    """Rows ``r0..r1`` and cols ``c0..c1`` of the cells whose centre may lie inside the ellipse (semi-axes
    ``a``, ``bb``, heading cos/sin ``ct``, ``st``) with its centre anywhere in ``[x_lo, x_hi] × [y_lo, y_hi]``
    (a cloud swept along its path, or one position when lo == hi), clipped to the grid."""
    ex = math.sqrt((a * ct) ** 2 + (bb * st) ** 2)
    ey = math.sqrt((a * st) ** 2 + (bb * ct) ** 2)
    c0 = max(0, math.ceil(x_lo - ex - 0.5 - 1e-9))
    c1 = min(W - 1, math.floor(x_hi + ex - 0.5 + 1e-9))
    r0 = max(0, math.ceil(y_lo - ey - 0.5 - 1e-9))
    r1 = min(H - 1, math.floor(y_hi + ey - 0.5 + 1e-9))
    return r0, r1, c0, c1


@numba.njit(cache=True)
def _paint_ellipse(mask, px, py, a, bb, ct, st):
    H, W = mask.shape
    r0, r1, c0, c1 = _cell_box(px, px, py, py, a, bb, ct, st, H, W)
    ia = 1.0 / (a * a)
    ib = 1.0 / (bb * bb)
    for r in range(r0, r1 + 1):
        y = r + 0.5
        for c in range(c0, c1 + 1):
            if not mask[r, c] and _inside(c + 0.5, y, px, py, ia, ib, ct, st):
                mask[r, c] = True


@numba.njit(cache=True)
def _wind_paint(ids, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow):
    """Shadow of ``ids`` for clouds set by hand (velocity-free: uses the stored centres)."""
    for n in range(ids.shape[0]):
        b = ids[n]
        shadow[b] = False
        for c in range(x0.shape[1]):
            if alive[b, c]:
                _paint_ellipse(
                    shadow[b], x0[b, c] + ox[b, c], y0[b, c] + oy[b, c], a[b, c], b_[b, c], ct[b, c], st[b, c]
                )


@numba.njit(cache=True)
def _spawn(b, s, q, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, buf, pos):
    ru = next_uniform(buf, pos, b)
    au = next_uniform(buf, pos, b)
    hu = next_uniform(buf, pos, b)
    n1 = 0.0
    n2 = 0.0
    if p[_STOCH] > 0.0:
        n1, n2 = next_normal_pair(buf, pos, b)
    slot = -1
    for c in range(alive.shape[1]):
        if not alive[b, c]:
            slot = c
            break
    if slot < 0:
        return
    ux = p[_UX]
    uy = p[_UY]
    x0[b, slot] = s * ux - q * uy
    y0[b, slot] = s * uy + q * ux
    age[b, slot] = 0.0
    ox[b, slot] = 0.0
    oy[b, slot] = 0.0
    ra = p[_RMIN] + ru * (p[_RMAX] - p[_RMIN])
    a[b, slot] = ra
    b_[b, slot] = ra * (p[_AMIN] + au * (p[_AMAX] - p[_AMIN]))
    theta = hu * math.pi
    ct[b, slot] = math.cos(theta)
    st[b, slot] = math.sin(theta)
    dvx[b, slot] = p[_SIG] * n1
    dvy[b, slot] = p[_SIG] * n2
    alive[b, slot] = True


@numba.njit(cache=True)
def _paint_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow):
    shadow[b] = False
    vx = vel[b, 0]
    vy = vel[b, 1]
    for c in range(x0.shape[1]):
        if alive[b, c]:
            px = x0[b, c] + age[b, c] * vx + ox[b, c]
            py = y0[b, c] + age[b, c] * vy + oy[b, c]
            _paint_ellipse(shadow[b], px, py, a[b, c], b_[b, c], ct[b, c], st[b, c])


@numba.njit(cache=True)
def _wind_reset(ids, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, buf, pos, shadow):
    C = x0.shape[1]
    for n in range(ids.shape[0]):
        b = ids[n]
        alive[b] = False
        if p[_RANDV] > 0.0:
            sp = p[_VMIN] + next_uniform(buf, pos, b) * (p[_VMAX] - p[_VMIN])
            vel[b, 0] = sp * p[_UX]
            vel[b, 1] = sp * p[_UY]
            vel[b, 2] = sp
        count = poisson_from_uniform(next_uniform(buf, pos, b), p[_MUPOP], C)
        for _ in range(count):
            s = p[_SLO] + next_uniform(buf, pos, b) * (p[_SHI] - p[_SLO])
            q = p[_QLO] + next_uniform(buf, pos, b) * (p[_QHI] - p[_QLO])
            _spawn(b, s, q, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, buf, pos)
        _paint_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow)


@numba.njit(cache=True)
def _wind_advance(ids, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, buf, pos, shadow):
    C = x0.shape[1]
    ux = p[_UX]
    uy = p[_UY]
    R = p[_R]
    stoch = p[_STOCH] > 0.0
    rho = p[_RHO]
    sige = p[_SIGE]
    for n in range(ids.shape[0]):
        b = ids[n]
        vx = vel[b, 0]
        vy = vel[b, 1]
        for c in range(C):
            if not alive[b, c]:
                continue
            if stoch:
                n1, n2 = next_normal_pair(buf, pos, b)
                dvx[b, c] = rho * dvx[b, c] + sige * n1
                dvy[b, c] = rho * dvy[b, c] + sige * n2
                ox[b, c] += dvx[b, c]
                oy[b, c] += dvy[b, c]
            age[b, c] += 1.0
            px = x0[b, c] + age[b, c] * vx + ox[b, c]
            py = y0[b, c] + age[b, c] * vy + oy[b, c]
            s = px * ux + py * uy
            q = py * ux - px * uy
            if s > p[_SHI] or s < p[_SLO] - R or q < p[_QLO] - R or q > p[_QHI] + R:
                alive[b, c] = False
        count = poisson_from_uniform(next_uniform(buf, pos, b), p[_LAMW] * vel[b, 2], C)
        for _ in range(count):
            s = p[_SLO] + next_uniform(buf, pos, b) * vel[b, 2]
            q = p[_QLO] + next_uniform(buf, pos, b) * (p[_QHI] - p[_QLO])
            _spawn(b, s, q, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, buf, pos)
        _paint_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow)


@numba.njit(cache=True)
def _wind_forecast(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, out):
    """0/1 shadow of the clouds moved on by the wind, at steps 1 … steps."""
    B, steps = out.shape[0], out.shape[1]
    for b in range(B):
        vx = vel[b, 0]
        vy = vel[b, 1]
        for c in range(x0.shape[1]):
            if not alive[b, c]:
                continue
            for s in range(1, steps + 1):
                px = x0[b, c] + (age[b, c] + s) * vx + ox[b, c]
                py = y0[b, c] + (age[b, c] + s) * vy + oy[b, c]
                _paint_ellipse(out[b, s - 1], px, py, a[b, c], b_[b, c], ct[b, c], st[b, c])


@numba.njit(cache=True)
def _drift_spread(p, steps):
    """``σ_s`` (spread of a centre around its mean path) and the drift gain ``ρ(1 − ρ^s)/(1 − ρ)``."""
    rho = p[_RHO]
    sige = p[_SIGE]
    sig = np.zeros(steps + 1)
    gain = np.zeros(steps + 1)
    acc = 0.0
    for s in range(1, steps + 1):
        if rho < 1.0:
            acc += (1.0 - rho**s) ** 2
            sig[s] = sige / (1.0 - rho) * math.sqrt(acc)
            gain[s] = rho * (1.0 - rho**s) / (1.0 - rho)
        else:
            acc += float(s) ** 2
            sig[s] = sige * math.sqrt(acc)
            gain[s] = float(s)
    return sig, gain


@numba.njit(cache=True)
def _blur_cloud(q, px, py, A, Bb, cth, sth, sg):
    """Multiply the no-shadow probability ``q`` by ``1 − P`` of an ellipse whose centre is spread by ``sg``.

    Tails beyond 4 ``sg`` are dropped: cells outside the ellipse grown by 4 ``sg`` on both axes are left
    alone, cells inside the one shrunk by 4 ``sg`` are shadowed for sure (errors below 3e-5).
    """
    H, W = q.shape
    ia = 1.0 / (A * A)
    ib = 1.0 / (Bb * Bb)
    if sg < 1e-9:  # no spread: the exact 0/1 test of the step
        r0, r1, c0, c1 = _cell_box(px, px, py, py, A, Bb, cth, sth, H, W)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                if _inside(c + 0.5, r + 0.5, px, py, ia, ib, cth, sth):
                    q[r, c] = 0.0
        return
    ex = math.sqrt((A * cth) ** 2 + (Bb * sth) ** 2) + 4.0 * sg
    ey = math.sqrt((A * sth) ** 2 + (Bb * cth) ** 2) + 4.0 * sg
    c0 = max(0, math.ceil(px - ex - 0.5))
    c1 = min(W - 1, math.floor(px + ex - 0.5))
    r0 = max(0, math.ceil(py - ey - 0.5))
    r1 = min(H - 1, math.floor(py + ey - 0.5))
    scale = 1.0 / (sg * math.sqrt(2.0))
    m = 4.0 * sg
    oa = 1.0 / ((A + m) * (A + m))
    ob = 1.0 / ((Bb + m) * (Bb + m))
    core = min(A, Bb) > m
    na = 1.0 / ((A - m) * (A - m)) if core else 0.0
    nb = 1.0 / ((Bb - m) * (Bb - m)) if core else 0.0
    for r in range(r0, r1 + 1):
        dy = r + 0.5 - py
        for c in range(c0, c1 + 1):
            if q[r, c] == 0.0:
                continue
            dx = c + 0.5 - px
            u = dx * cth + dy * sth
            w = dy * cth - dx * sth
            uu = u * u
            ww = w * w
            if uu * oa + ww * ob > 1.0:  # far outside
                continue
            if core and uu * na + ww * nb < 1.0:  # deep inside
                q[r, c] = 0.0
                continue
            rn = math.sqrt(uu * ia + ww * ib)
            d = math.sqrt(dx * dx + dy * dy)
            rdir = d / rn if rn > 1e-12 else Bb
            # signed distance along the ray, less the curvature term σ²/(2 r) that keeps the blurred
            # shadow's area equal to the ellipse's (exact to first order for a disk)
            z = (rdir - d - sg * sg / (2.0 * rdir)) * scale
            if z > 4.0:  # Φ is 1 to within 1e-8
                q[r, c] = 0.0
            elif z > -4.0:
                q[r, c] *= 0.5 * (1.0 - math.erf(z))


@numba.njit(cache=True)
def _stochastic_no_shadow(b, s, sig, gain, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, q):
    """``q`` = probability that each cell of env ``b`` is not shadowed ``s`` steps ahead."""
    q[:] = 1.0
    vx = vel[b, 0]
    vy = vel[b, 1]
    for k in range(x0.shape[1]):
        if alive[b, k]:
            px = x0[b, k] + (age[b, k] + s) * vx + ox[b, k] + dvx[b, k] * gain[s]
            py = y0[b, k] + (age[b, k] + s) * vy + oy[b, k] + dvy[b, k] * gain[s]
            _blur_cloud(q, px, py, a[b, k], b_[b, k], ct[b, k], st[b, k], sig[s])


@numba.njit(cache=True)
def _stochastic_forecast(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, out):
    """Shadow probability: each ellipse at its expected centre, blurred by the spread of its centre.

    After ``s`` steps a centre is Gaussian around the mean path with standard deviation
    ``σ_s = σ_e / (1 − ρ) · sqrt(Σ_{m=1..s} (1 − ρ^m)²)`` per axis; a cell at signed distance ``d`` from
    the outline (measured along the ray from the centre, positive inside, local radius ``r``) is in shadow
    with probability ``Φ((d − σ_s²/(2r)) / σ_s)``; clouds are combined as independent: ``1 − Π (1 − P_k)``.
    """
    B, steps, H, W = out.shape
    sig, gain = _drift_spread(p, steps)
    q = np.empty((H, W))
    for b in range(B):
        for s in range(1, steps + 1):
            _stochastic_no_shadow(
                b, s, sig, gain, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, q
            )
            for r in range(H):
                for c in range(W):
                    out[b, s - 1, r, c] = 1.0 - q[r, c]


@numba.njit(cache=True)
def _stochastic_ta(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow, horizon, out):
    """``floor(Σ_{s<horizon} Π_{j≤s} (1 − p_j))`` from the blurred forecast, without storing it."""
    B, H, W = out.shape
    sig, gain = _drift_spread(p, horizon - 1)
    q = np.empty((H, W))
    surv = np.empty((H, W))
    total = np.empty((H, W))
    for b in range(B):
        for r in range(H):
            for c in range(W):
                surv[r, c] = 0.0 if shadow[b, r, c] else 1.0
        total[:] = surv
        for s in range(1, horizon):
            _stochastic_no_shadow(
                b, s, sig, gain, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, q
            )
            for r in range(H):
                for c in range(W):
                    surv[r, c] *= q[r, c]
                    total[r, c] += surv[r, c]
        for r in range(H):
            for c in range(W):
                out[b, r, c] = min(horizon, int(total[r, c] + 1e-9))


@numba.njit(cache=True)
def _ta_full_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, horizon, out):
    """First step s in [0, horizon) at which each cell centre of env ``b`` is inside a moving ellipse.

    Solves |M(p − c − s v)|² ≤ 1 for the interval of s on the cells of each cloud's swept bounding box,
    then confirms the integer candidate with the very test the step uses, so the result agrees with
    stepping exactly. ``out[b]`` must hold ``horizon`` (or smaller earlier results) on entry.
    """
    H, W = out.shape[1], out.shape[2]
    vx = vel[b, 0]
    vy = vel[b, 1]
    last = horizon - 1
    for k in range(x0.shape[1]):
        if not alive[b, k]:
            continue
        A = a[b, k]
        Bb = b_[b, k]
        cth = ct[b, k]
        sth = st[b, k]
        px = x0[b, k] + age[b, k] * vx + ox[b, k]
        py = y0[b, k] + age[b, k] * vy + oy[b, k]
        qx = px + last * vx
        qy = py + last * vy
        x_lo, x_hi = min(px, qx), max(px, qx)
        r0, r1, c0, c1 = _cell_box(x_lo, x_hi, min(py, qy), max(py, qy), A, Bb, cth, sth, H, W)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                best = out[b, r, c]
                if best > 0:
                    out[b, r, c] = _hit_time(
                        c + 0.5, r + 0.5, b, k, 0, best, vx, vy, x0, y0, age, ox, oy, A, Bb, cth, sth
                    )


@numba.njit(cache=True, inline="always")
def _hit_time(xc, yc, b, k, lo, best, vx, vy, x0, y0, age, ox, oy, A, Bb, cth, sth):
    """Smallest integer s in [lo, best) with the centre inside cloud k at step s; ``best`` if none."""
    ia = 1.0 / (A * A)
    ib = 1.0 / (Bb * Bb)
    dx = xc - (x0[b, k] + age[b, k] * vx + ox[b, k])
    dy = yc - (y0[b, k] + age[b, k] * vy + oy[b, k])
    U = dx * cth + dy * sth
    V = dy * cth - dx * sth
    gamma = U * U * ia + V * V * ib - 1.0
    vu = vx * cth + vy * sth
    vw = vy * cth - vx * sth
    alpha = vu * vu * ia + vw * vw * ib
    if alpha < 1e-18:
        if gamma > 1e-9:
            return best
        cand = 0
    else:
        beta = U * vu * ia + V * vw * ib
        disc = beta * beta - alpha * gamma
        if disc < -1e-9:
            return best
        root = math.sqrt(max(disc, 0.0))
        if beta + root < -1e-4 * alpha:  # the whole crossing lies in the past
            return best
        # ceil of the entry time, with a margin for rounding near tangency
        cand = max(0, math.ceil((beta - root) / alpha - 1e-4))
    for s in range(max(cand, lo), min(cand + 2, best)):
        qx = x0[b, k] + (age[b, k] + s) * vx + ox[b, k]
        qy = y0[b, k] + (age[b, k] + s) * vy + oy[b, k]
        if _inside(xc, yc, qx, qy, ia, ib, cth, sth):
            return s
    return best


@numba.njit(cache=True)
def _ta_step_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow, horizon, ta):
    """Bring env ``b``'s exact time-available map forward by one cloud step (see ``time_available``)."""
    H, W = ta.shape[1], ta.shape[2]
    vx = vel[b, 0]
    vy = vel[b, 1]
    last = horizon - 1
    redo = False
    for r in range(H):
        for c in range(W):
            v = ta[b, r, c]
            if shadow[b, r, c]:
                ta[b, r, c] = 0
            elif v <= 1:
                ta[b, r, c] = -(horizon + 1)  # its shadow just ended: when is the next one?
                redo = True
            elif v < horizon:
                ta[b, r, c] = v - 1
    if last >= 1:
        # the step that just came into view: cells still at `horizon` shadowed then get `last`
        for k in range(x0.shape[1]):
            if not alive[b, k]:
                continue
            A = a[b, k]
            Bb = b_[b, k]
            cth = ct[b, k]
            sth = st[b, k]
            ia = 1.0 / (A * A)
            ib = 1.0 / (Bb * Bb)
            px = x0[b, k] + (age[b, k] + last) * vx + ox[b, k]
            py = y0[b, k] + (age[b, k] + last) * vy + oy[b, k]
            r0, r1, c0, c1 = _cell_box(px, px, py, py, A, Bb, cth, sth, H, W)
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    if ta[b, r, c] == horizon and _inside(c + 0.5, r + 0.5, px, py, ia, ib, cth, sth):
                        ta[b, r, c] = last
    if redo:
        # cells marked −(best + 1): solve them cloud by cloud, only inside each cloud's swept box
        for k in range(x0.shape[1]):
            if not alive[b, k]:
                continue
            A = a[b, k]
            Bb = b_[b, k]
            cth = ct[b, k]
            sth = st[b, k]
            px = x0[b, k] + age[b, k] * vx + ox[b, k]
            py = y0[b, k] + age[b, k] * vy + oy[b, k]
            qx = px + last * vx
            qy = py + last * vy
            x_lo, x_hi = min(px, qx), max(px, qx)
            r0, r1, c0, c1 = _cell_box(x_lo, x_hi, min(py, qy), max(py, qy), A, Bb, cth, sth, H, W)
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    v = ta[b, r, c]
                    if v < 0:
                        hit = _hit_time(
                            c + 0.5, r + 0.5, b, k, 1, -v - 1, vx, vy, x0, y0, age, ox, oy, A, Bb, cth, sth
                        )
                        ta[b, r, c] = -(hit + 1)
        for r in range(H):
            for c in range(W):
                if ta[b, r, c] < 0:
                    ta[b, r, c] = -ta[b, r, c] - 1


@numba.njit(cache=True)
def _wind_ta(mode, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow, horizon, ta):
    """Time available of every env: ``mode[b]`` 0 keeps, 1 steps forward by one, 2 solves afresh."""
    for b in range(ta.shape[0]):
        if mode[b] == 1 and horizon > 1:
            _ta_step_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow, horizon, ta)
        elif mode[b] != 0:
            ta[b] = horizon
            _ta_full_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, horizon, ta)


@numba.njit(cache=True)
def _wind_ta_cached(tick, epoch, seen_tick, seen_epoch, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st,
                    alive, vel, shadow, horizon, ta):  # fmt: skip
    """Bring the kept map ``ta`` (last computed at ``seen_tick``/``seen_epoch``) up to date, env by env."""
    for b in range(ta.shape[0]):
        if seen_epoch[b] == epoch[b] and seen_tick[b] == tick[b]:
            continue
        if seen_epoch[b] == epoch[b] and seen_tick[b] == tick[b] - 1 and horizon > 1:
            _ta_step_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow, horizon, ta)
        else:
            ta[b] = horizon
            _ta_full_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, horizon, ta)
        seen_tick[b] = tick[b]
        seen_epoch[b] = epoch[b]
