"""The ``egocentric`` observation preset: a window around the drone and an overview of the field.

Its size does not depend on the field: a ``window``×``window`` view centred on the drone (in-field,
covered, shadow, forecast, other drones and, with ``guidance``, the drone's guidance weight) and an
``overview``×``overview`` view of the whole field, stacked as an image or concatenated flat, in float32
or uint8. The exact layout is on :mod:`farmcover.env.observations`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numba
import numpy as np
from gymnasium import spaces

if TYPE_CHECKING:
    from farmcover.config import ObservationSection
    from farmcover.sim.core import Sim

#: egocentric window channel names, in order (the guidance channel only when enabled)
WINDOW_CHANNELS = ("in_field", "covered", "shadow", "forecast", "other_drones", "guidance")
#: egocentric overview channel names, in order
OVERVIEW_CHANNELS = ("free", "covered", "shadow", "other_drones", "self")


# ------------------------------------------------------------------------------------------ kernels
#
# Each kernel is a per-env body (``_*_env``) and a driver looping over the envs to build. A ``prange``
# driver was tried and dropped: on a busy 2-core machine waking the worker threads cost 30 ms per call
# (60× the serial 6×6 build at B = 1024).


@numba.njit(cache=True)
def _plane_lut(src, pr, pc, half, out, lut, bias):  # type: ignore[no-untyped-def,unused-ignore]
    """``out[y, x] = lut[src[r, c]]`` for the cell at window offset (y, x) from the drone, ``bias`` outside.

    ``src`` holds small whole numbers (a bool mask, or the time available ``0 … horizon``) and ``lut`` the
    channel's value of each, already in the output's dtype. One test per cell and no row views: LLVM
    vectorises this form, which ran 2.4× (masks) to 3.6× (time available) faster than a loop per row
    that clipped the columns first and computed ``scale·v + bias`` per cell.
    """
    H, W = src.shape
    w = 2 * half + 1
    top = lut.shape[0] - 1
    for y in range(w):
        r = pr - half + y
        for x in range(w):
            c = pc - half + x
            if 0 <= r < H and 0 <= c < W:
                out[y, x] = lut[min(np.int64(src[r, c]), top)]
            else:
                out[y, x] = bias


@numba.njit(cache=True)
def _plane_lin(src, pr, pc, half, out, scale, bias):  # type: ignore[no-untyped-def,unused-ignore]
    """``out[y, x] = scale·src[r, c] + bias`` for the cell at window offset (y, x), ``bias`` outside
    (a float source: the next-step shadow probability, a guidance map)."""
    H, W = src.shape
    w = 2 * half + 1
    for y in range(w):
        r = pr - half + y
        for x in range(w):
            c = pc - half + x
            if 0 <= r < H and 0 <= c < W:
                out[y, x] = scale * src[r, c] + bias
            else:
                out[y, x] = bias


def channel_tables(dtype: type, scale: float, bias: float, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The values of a mask channel (``[bias, scale + bias]``) and of the time-available channel
    (``scale·min(v / horizon, 1) + bias`` for ``v = 0 … horizon``), in ``dtype``."""
    masks: np.ndarray = np.array([scale * 0.0 + bias, scale * 1.0 + bias]).astype(dtype)
    v = np.arange(horizon + 1, dtype=np.float64)
    ta: np.ndarray = (scale * np.minimum(v * (1.0 / horizon), 1.0) + bias).astype(dtype)
    return masks, ta


@numba.njit(cache=True)
def _egocentric_env(
    j: int,
    b: int,
    free: np.ndarray,  # bool[H, W]
    covered: np.ndarray,  # bool[B, H, W]
    shadow: np.ndarray,  # bool[B, H, W]
    ta: np.ndarray,  # int32[B, H, W] time available, or dummy
    prob: np.ndarray,  # float32[B, H, W] next-step shadow probability, or dummy
    use_ta: bool,  # the forecast channel is ``time_available`` (``lut_ta``), else ``prob``
    guid: np.ndarray,  # float32[B, k, H, W] or dummy
    use_guid: bool,
    pos: np.ndarray,  # int64[B, k, 2]
    half: int,
    ranges: np.ndarray,  # int64[4, o]: row_lo, row_hi, col_lo, col_hi of each overview pixel
    cell_pix: np.ndarray,  # int64[2, max(H, W)]: the pixel row of each grid row, the pixel col of each col
    win: np.ndarray,  # [n, k, Cw, w, w] (float32 or uint8): ``out`` itself, or a view of its flat rows
    ov: np.ndarray,  # [n, k, Co, o, o]; ``win`` itself (image layout) or a view of the flat rows
    ov_ch0: int,  # first overview channel in ``ov``
    scale: float,
    bias: float,
    acc: np.ndarray,  # scratch float32[3, o, o]
    free_acc: np.ndarray,  # float32[o, o]: free cells per overview pixel (used when the pixels partition)
    lut_mask: np.ndarray,  # the mask channels' two values, in the output dtype
    lut_ta: np.ndarray,  # the time-available channel's value of 0 … horizon, in the output dtype
    inv_area: np.ndarray,  # float64[o, o]: scale / the cells of each overview pixel
    cols: np.ndarray,  # scratch int32[2, W]
) -> None:
    """Write the window and overview channels of env ``b`` into ``win[j]`` / ``ov[j]`` (every drone).

    Kept in one numba kernel because splitting it into calls would cost speed: the overview's three
    shared channels (free, covered, shadow) are summed together in one sweep of the env's cells, once per
    env, and copied to every drone inside the same loop that writes the window planes, where separate
    helpers would sweep the grid once per channel or per drone.
    """
    k = pos.shape[1]
    w = 2 * half + 1
    o = ranges.shape[1]
    one = scale + bias
    row_lo, row_hi, col_lo, col_hi = ranges[0], ranges[1], ranges[2], ranges[3]
    cov_b = covered[b]
    sh_b = shadow[b]
    # overview channels shared by every drone of the env: written for drone 0, copied to the others
    ov0 = ov[j, 0]
    n_rows, n_cols = free.shape
    if n_rows >= o and n_cols >= o:
        # the pixels partition the grid: the free counts are the env-independent ``free_acc``; covered
        # and shadow are summed down each band of rows into column counts, then across each pixel's
        # columns (whole counts, so the sums are exact in any order and equal the cell-by-cell sums)
        acc[0] = free_acc
        for pi in range(o):
            cols[:] = 0
            for r in range(row_lo[pi], row_hi[pi]):
                cov_r = cov_b[r]
                sh_r = sh_b[r]
                for c in range(n_cols):
                    cols[0, c] += cov_r[c]
                    cols[1, c] += sh_r[c]
            for pj in range(o):
                n_cov = 0
                n_sh = 0
                for c in range(col_lo[pj], col_hi[pj]):
                    n_cov += cols[0, c]
                    n_sh += cols[1, c]
                acc[1, pi, pj] = n_cov
                acc[2, pi, pj] = n_sh
    else:
        acc[:] = 0.0
        for pi in range(o):
            for pj in range(o):
                for r in range(row_lo[pi], row_hi[pi]):
                    for c in range(col_lo[pj], col_hi[pj]):
                        acc[0, pi, pj] += free[r, c]
                        acc[1, pi, pj] += cov_b[r, c]
                        acc[2, pi, pj] += sh_b[r, c]
    for ch in range(3):
        for pi in range(o):
            for pj in range(o):
                ov0[ov_ch0 + ch, pi, pj] = acc[ch, pi, pj] * inv_area[pi, pj] + bias
    for i in range(k):
        pr = pos[b, i, 0]
        pc = pos[b, i, 1]
        _plane_lut(free, pr, pc, half, win[j, i, 0], lut_mask, bias)
        _plane_lut(cov_b, pr, pc, half, win[j, i, 1], lut_mask, bias)
        _plane_lut(sh_b, pr, pc, half, win[j, i, 2], lut_mask, bias)
        if use_ta:
            _plane_lut(ta[b], pr, pc, half, win[j, i, 3], lut_ta, bias)
        else:
            _plane_lin(prob[b], pr, pc, half, win[j, i, 3], scale, bias)
        if use_guid:
            _plane_lin(guid[b, i], pr, pc, half, win[j, i, 5], scale, bias)
        others = win[j, i, 4]
        for y in range(w):
            for x in range(w):
                others[y, x] = bias
        ovi = ov[j, i]
        for ch in range(3):
            if i == 0:
                break
            for pi in range(o):
                for pj in range(o):
                    ovi[ov_ch0 + ch, pi, pj] = ov0[ov_ch0 + ch, pi, pj]
        for ch in range(3, 5):
            for pi in range(o):
                for pj in range(o):
                    ovi[ov_ch0 + ch, pi, pj] = bias
        for d in range(k):
            r = pos[b, d, 0]
            c = pos[b, d, 1]
            if d != i:
                y = r - pr + half
                x = c - pc + half
                if 0 <= y < w and 0 <= x < w:
                    others[y, x] = one
            ch = ov_ch0 + (4 if d == i else 3)
            for pi in range(o):
                if row_lo[pi] <= r < row_hi[pi]:
                    for pj in range(o):
                        if col_lo[pj] <= c < col_hi[pj]:
                            ovi[ch, pi, pj] = one


@numba.njit(cache=True)
def _egocentric_serial(
    free,
    covered,
    shadow,
    ta,
    prob,
    use_ta,
    guid,
    use_guid,
    pos,
    ids,
    half,
    ranges,
    cell_pix,
    win,
    ov,
    ov_ch0,
    scale,
    bias,
    free_acc,
    lut_mask,
    lut_ta,
    inv_area,
):  # type: ignore[no-untyped-def,unused-ignore]
    o = ranges.shape[1]
    acc = np.zeros((3, o, o), np.float32)
    cols = np.zeros((2, free.shape[1]), np.int32)
    for j in range(ids.shape[0]):
        _egocentric_env(
            j,
            ids[j],
            free,
            covered,
            shadow,
            ta,
            prob,
            use_ta,
            guid,
            use_guid,
            pos,
            half,
            ranges,
            cell_pix,
            win,
            ov,
            ov_ch0,
            scale,
            bias,
            acc,
            free_acc,
            lut_mask,
            lut_ta,
            inv_area,
            cols,
        )


def _block_ranges(n: int, o: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell ranges ``lo[i] … hi[i]−1`` of ``o`` overview pixels over ``n`` cells.

    ``n ≥ o``: pixel ``i`` averages cells ``⌊i·n/o⌋ … ⌊(i+1)·n/o⌋−1`` (a partition). ``n < o``: pixel ``i``
    samples the single cell ``⌊(i+0.5)·n/o⌋`` (nearest).
    """
    i = np.arange(o)
    if n >= o:
        lo = (i * n) // o
        hi = ((i + 1) * n) // o
    else:
        lo = np.floor((i + 0.5) * n / o).astype(np.int64)
        hi = lo + 1
    return lo.astype(np.int64), hi.astype(np.int64)


class EgocentricObservation:
    """Builds the ``egocentric`` preset for every drone of every env (see the module docstring).

    Args:
        cfg: the scenario's ``observation`` section.
        sim: a Sim of the scenario (only its static attributes are read here).
    """

    def __init__(self, cfg: ObservationSection, sim: Sim) -> None:
        self.cfg = cfg
        self.H, self.W, self.k = int(sim.H), int(sim.W), int(sim.k)
        self.free = np.ascontiguousarray(sim.free, dtype=bool)
        self._dummy3 = np.zeros((1, 1, 1), np.float32)
        self._dummy3i = np.zeros((1, 1, 1), np.int32)
        self._dummy4 = np.zeros((1, 1, 1, 1), np.float32)
        self._ta: np.ndarray | None = None
        w, o = cfg.window, cfg.overview
        self.window, self.overview = w, o
        self.n_window_channels = 6 if cfg.guidance else 5
        self.n_overview_channels = len(OVERVIEW_CHANNELS)
        self.dtype: type = np.uint8 if cfg.dtype == "uint8" else np.float32
        self._ranges = np.stack([*_block_ranges(self.H, o), *_block_ranges(self.W, o)])
        # pixel of each grid row / col when the pixels partition the grid (H, W ≥ overview)
        n = max(self.H, self.W)
        self._cell_pix = np.zeros((2, n), np.int64)
        for axis, size in ((0, self.H), (1, self.W)):
            lo = self._ranges[2 * axis]
            self._cell_pix[axis, :size] = np.searchsorted(lo, np.arange(size), side="right") - 1
        # free cells per overview pixel (the field does not change; the kernel adds covered and shadow)
        self._free_acc = np.zeros((o, o), np.float32)
        if min(self.H, self.W) >= o:
            pix = self._cell_pix
            np.add.at(self._free_acc, (pix[0, : self.H, None], pix[1, None, : self.W]), self.free)
        n_win = self.n_window_channels * w * w
        n_ov = self.n_overview_channels * o * o
        if cfg.layout == "image":
            self.shape: tuple[int, ...] = (self.n_window_channels + self.n_overview_channels, w, w)
        else:
            self.shape = (n_win + n_ov,)
        scale, bias = (255.0, 0.5) if self.dtype == np.uint8 else (1.0, 0.0)
        self._lut_mask, self._lut_ta = channel_tables(self.dtype, scale, bias, int(cfg.horizon))
        r_lo, r_hi, c_lo, c_hi = self._ranges
        self._inv_area = scale / ((r_hi - r_lo)[:, None] * (c_hi - c_lo)[None, :])
        high = 255 if self.dtype == np.uint8 else 1.0
        self.space = spaces.Box(low=0, high=high, shape=self.shape, dtype=self.dtype)

    @staticmethod
    def uses_guidance(cfg: ObservationSection) -> bool:
        """The guidance channel is there when ``observation.guidance`` is true."""
        return bool(cfg.guidance)

    def build(
        self,
        sim: Sim,
        ids: np.ndarray,
        out: np.ndarray,
        covered: np.ndarray,
        guidance: Callable[[], np.ndarray],
    ) -> np.ndarray:
        """Write the observations of envs ``ids`` into ``out`` (``[n, k, *shape]``) and return it.

        ``covered`` is ``bool[B, H, W]`` with transit cells marked covered; ``guidance()`` gives the
        clipped guidance maps ``float32[B, k, H, W]`` (called only with the guidance channel).
        """
        n, k, cfg = ids.size, self.k, self.cfg
        if cfg.forecast == "time_available":
            if self._ta is None or self._ta.shape[0] != sim.B:
                self._ta = np.empty((sim.B, self.H, self.W), np.int32)  # kept: one array, not one per step
            ta = sim.time_available(cfg.horizon, out=self._ta, near=self.window // 2)  # the windows read it
            prob, use_ta = self._dummy3, True
        else:
            ta, use_ta = self._dummy3i, False
            prob = np.ascontiguousarray(sim.shadow_forecast(1)[:, 0], dtype=np.float32)
        guid = guidance() if cfg.guidance else self._dummy4
        w, o = self.window, self.overview
        cw, co = self.n_window_channels, self.n_overview_channels
        scale, bias = (255.0, 0.5) if self.dtype == np.uint8 else (1.0, 0.0)
        image = cfg.layout == "image"
        if image:
            win = ov = out
            ov_ch0 = cw
        else:
            # views of the flat rows (splitting the last axis needs no copy): the kernel writes into out
            nw = cw * w * w
            win = out[:, :, :nw].reshape(n, k, cw, w, w)
            ov = out[:, :, nw:].reshape(n, k, co, o, o)
            ov_ch0 = 0
        _egocentric_serial(
            self.free, covered, sim.shadow, ta, prob, use_ta, guid, bool(cfg.guidance), sim.pos,
            ids, w // 2, self._ranges, self._cell_pix, win, ov, ov_ch0, scale, bias, self._free_acc,
            self._lut_mask, self._lut_ta, self._inv_area,
        )  # fmt: skip
        return out
