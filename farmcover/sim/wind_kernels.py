"""The numba kernels of the ellipse cloud models (:mod:`farmcover.sim.wind`): motion, painting, forecasts.

Every kernel takes the clouds' state arrays (``x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel``,
documented on :class:`farmcover.sim.wind.WindClouds`) and the parameter vector of :func:`pack_params`, and
loops over the batch itself. The geometry, spawning and time-available rules they implement are stated in
the module docstring of :mod:`farmcover.sim.wind`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from farmcover.sim.rng import next_normal_pair, next_uniform, poisson_from_uniform

#: the parameter vector's entries, in order (one float64 array passed to every kernel)
PARAM_NAMES = (
    "vx", "vy", "ux", "uy", "s_lo", "s_hi", "q_lo", "q_hi", "r", "r_min", "r_max", "a_min", "a_max",
    "mu_pop", "mu_spawn", "speed", "rho", "sig_e", "sig", "stochastic", "lam_w", "v_min", "v_max",
    "random_speed",
)  # fmt: skip
_VX, _VY, _UX, _UY, _SLO, _SHI, _QLO, _QHI, _R, _RMIN, _RMAX, _AMIN, _AMAX = range(13)
_MUPOP, _MUSPAWN, _SPEED, _RHO, _SIGE, _SIG, _STOCH, _LAMW, _VMIN, _VMAX, _RANDV = range(13, 24)


def pack_params(**values: float) -> NDArray[np.float64]:
    """The parameter vector of the kernels from its entries by name (every name of :data:`PARAM_NAMES`)."""
    missing = sorted(set(PARAM_NAMES) - set(values))
    extra = sorted(set(values) - set(PARAM_NAMES))
    if missing or extra:
        raise ValueError(f"pack_params: missing {missing}, unknown {extra}")
    return np.array([float(values[n]) for n in PARAM_NAMES], dtype=np.float64)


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
def wind_paint(ids, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow):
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
def wind_reset(ids, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, buf, pos, shadow):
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
def wind_advance(ids, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, buf, pos, shadow, tick):
    """One cloud step of envs ``ids``: drift (``stochastic``), move, drop, spawn, repaint, ``tick += 1``."""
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
        tick[b] += 1


@numba.njit(cache=True)
def wind_forecast(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, out):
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
def stochastic_forecast(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, out):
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
def stochastic_ta(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow, horizon, out):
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
def _ta_full_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, horizon, out, need=None, box=None):
    """First step s in [0, horizon) at which each cell centre of env ``b`` is inside a moving ellipse.

    Solves |M(p − c − s v)|² ≤ 1 for the interval of s on the cells of each cloud's swept bounding box,
    then confirms the integer candidate with the very test the step uses, so the result agrees with
    stepping exactly. ``out[b]`` must hold ``horizon`` (or smaller earlier results) on entry. With
    ``need`` (``bool[H, W]``) and ``box`` (its true cells' rows and cols ``r0, r1, c0, c1``) only the cells
    where ``need`` is true are solved; each gets the same value as in the full solve.
    """
    H, W = out.shape[1], out.shape[2]
    R0, R1, C0, C1 = 0, H - 1, 0, W - 1
    if box is not None:
        R0, R1, C0, C1 = box[0], box[1], box[2], box[3]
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
        hc = _hit_consts(b, k, vx, vy, x0, y0, age, ox, oy, A, Bb, cth, sth)
        x0k, y0k, agek, oxk, oyk = x0[b, k], y0[b, k], age[b, k], ox[b, k], oy[b, k]
        for r in range(max(r0, R0), min(r1, R1) + 1):
            for c in range(max(c0, C0), min(c1, C1) + 1):
                if need is not None and not need[r, c]:
                    continue
                best = out[b, r, c]
                if best > 0:
                    out[b, r, c] = _hit_time(
                        c + 0.5, r + 0.5, 0, best, hc, x0k, y0k, agek, oxk, oyk, vx, vy, cth, sth
                    )


@numba.njit(cache=True, inline="always")
def _hit_consts(b, k, vx, vy, x0, y0, age, ox, oy, A, Bb, cth, sth):
    """The per-cloud terms of :func:`_hit_time`: ``(px, py, ia, ib, vu, vw, alpha)``, computed once per
    cloud instead of once per cell (the same expressions, so the same values)."""
    ia = 1.0 / (A * A)
    ib = 1.0 / (Bb * Bb)
    px = x0[b, k] + age[b, k] * vx + ox[b, k]
    py = y0[b, k] + age[b, k] * vy + oy[b, k]
    vu = vx * cth + vy * sth
    vw = vy * cth - vx * sth
    alpha = vu * vu * ia + vw * vw * ib
    return px, py, ia, ib, vu, vw, alpha


@numba.njit(cache=True, inline="always")
def _hit_time(xc, yc, lo, best, hc, x0k, y0k, agek, oxk, oyk, vx, vy, cth, sth):
    """Smallest integer s in [lo, best) with the centre inside the cloud at step s; ``best`` if none.

    ``hc`` is the cloud's :func:`_hit_consts`; ``x0k … oyk`` its state, for the confirming test.
    """
    px, py, ia, ib, vu, vw, alpha = hc
    dx = xc - px
    dy = yc - py
    U = dx * cth + dy * sth
    V = dy * cth - dx * sth
    gamma = U * U * ia + V * V * ib - 1.0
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
        qx = x0k + (agek + s) * vx + oxk
        qy = y0k + (agek + s) * vy + oyk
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
            hc = _hit_consts(b, k, vx, vy, x0, y0, age, ox, oy, A, Bb, cth, sth)
            x0k, y0k, agek, oxk, oyk = x0[b, k], y0[b, k], age[b, k], ox[b, k], oy[b, k]
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    v = ta[b, r, c]
                    if v < 0:
                        hit = _hit_time(
                            c + 0.5, r + 0.5, 1, -v - 1, hc, x0k, y0k, agek, oxk, oyk, vx, vy, cth, sth
                        )
                        ta[b, r, c] = -(hit + 1)
        for r in range(H):
            for c in range(W):
                if ta[b, r, c] < 0:
                    ta[b, r, c] = -ta[b, r, c] - 1


@numba.njit(cache=True)
def wind_ta(mode, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow, horizon, ta):
    """Time available of every env: ``mode[b]`` 0 keeps, 1 steps forward by one, 2 solves afresh."""
    for b in range(ta.shape[0]):
        if mode[b] == 1 and horizon > 1:
            _ta_step_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, shadow, horizon, ta)
        elif mode[b] != 0:
            ta[b] = horizon
            _ta_full_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, horizon, ta)


@numba.njit(cache=True)
def wind_ta_near(p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st, alive, vel, shadow, horizon, pos, half, ta):
    """Time available of every env solved afresh on the cells within ``half`` cells (Chebyshev) of a
    drone (``pos``: ``int64[B, k, 2]``), ``horizon`` on the others: the cells an egocentric window reads."""
    B, H, W = ta.shape[0], ta.shape[1], ta.shape[2]
    need = np.zeros((H, W), np.bool_)
    box = np.zeros(4, np.int64)
    for b in range(B):
        ta[b] = horizon
        need[:] = False
        box[0], box[1], box[2], box[3] = H, -1, W, -1
        for i in range(pos.shape[1]):
            r0 = max(0, pos[b, i, 0] - half)
            r1 = min(H - 1, pos[b, i, 0] + half)
            c0 = max(0, pos[b, i, 1] - half)
            c1 = min(W - 1, pos[b, i, 1] + half)
            need[r0 : r1 + 1, c0 : c1 + 1] = True
            box[0] = min(box[0], r0)
            box[1] = max(box[1], r1)
            box[2] = min(box[2], c0)
            box[3] = max(box[3], c1)
        _ta_full_env(b, p, x0, y0, age, ox, oy, a, b_, ct, st, alive, vel, horizon, ta, need, box)


@numba.njit(cache=True)
def wind_ta_cached(tick, epoch, seen_tick, seen_epoch, p, x0, y0, age, ox, oy, dvx, dvy, a, b_, ct, st,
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


@numba.njit(cache=True)
def shifted_spawns(
    x0: NDArray[np.float64],
    y0: NDArray[np.float64],
    age: NDArray[np.float64],
    vel: NDArray[np.float64],
    fvel: NDArray[np.float64],
    out_x: NDArray[np.float64],
    out_y: NDArray[np.float64],
) -> None:
    """Spawn points a forecaster assuming the wind ``fvel`` sees: ``x0 + age · (vel − fvel)`` (and y),
    written into ``out_x``/``out_y``, the same operations in the same order as the numpy expression."""
    B, C = x0.shape
    for b in range(B):
        dx = vel[b, 0] - fvel[b, 0]
        dy = vel[b, 1] - fvel[b, 1]
        for c in range(C):
            out_x[b, c] = x0[b, c] + age[b, c] * dx
            out_y[b, c] = y0[b, c] + age[b, c] * dy
