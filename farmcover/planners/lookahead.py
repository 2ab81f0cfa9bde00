"""Rollout lookahead over the frontier rule: each drone's target is the one whose greedy future ends first.

After D. P. Bertsekas, J. N. Tsitsiklis and C. Wu, "Rollout algorithms for combinatorial optimization",
Journal of Heuristics 3 (1997): a base heuristic (here the nearest-first frontier rule) is improved by
trying a few first decisions and letting the heuristic play out the rest of the episode from each one;
the decision whose play-out finishes earliest is taken, and the same choice is made again at the next
step. With an exact model, and the previous step's choice among the candidates, the rolled-out policy
never finishes later than its own play-outs predict.

Model of a play-out (:func:`_playout`): the drones move in index order one cell per step, never into a
cell shadowed at the step they would enter it (the forecast is read once per real step, beyond it the
last forecast step repeats), never into a cell another drone holds; a drone covers the cell it stands
on when that cell is unshadowed. Each drone heads for its committed target until it is covered, then
for the uncovered cell it reaches first (by shadow-aware arrival, :func:`farmcover.planners.base._arrivals`)
among those no other drone is heading for; ties go to the cell with most covered or blocked
neighbours (no holes left behind), then to the first in row-major order. A play-out ends when every
cell is covered; its cost is that step (the makespan), ties broken by the sum of the cells' cover steps
(cover early), then by the candidate's own arrival.

Candidates of a drone: its previous target, its ``n_near`` nearest uncovered cells, and the nearest
cell of each of the ``n_parts`` nearest connected pieces of the uncovered cells. The drones choose in
index order, each against the others' latest choices. The real move toward the chosen target is the
shared navigator's (:class:`farmcover.planners.base.PathFollower`): drone collisions, deadlock swaps and
the sweep-up fallback are those of ``frontier``.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from farmcover.planners.base import UNREACHED, _arrivals, _first_cell
from farmcover.planners.frontier import FrontierPlanner

_DR = np.array([-1, 1, 0, 0], dtype=np.int64)
_DC = np.array([0, 0, -1, 1], dtype=np.int64)


@numba.njit(cache=True)
def _walls(free: NDArray[np.bool_], cov: NDArray[np.bool_], r: int, c: int) -> int:
    H, W = free.shape
    n = 0
    for d in range(4):
        nr, nc = r + _DR[d], c + _DC[d]
        if not (0 <= nr < H and 0 <= nc < W) or not free[nr, nc] or cov[nr, nc]:
            n += 1
    return n


@numba.njit(cache=True)
def _shade_from(shade: NDArray[np.bool_], s: int) -> NDArray[np.bool_]:
    """Forecast seen from step offset ``s`` (``[0]`` = shadow at step s+1; the last step repeats)."""
    T = shade.shape[0]
    if T == 0:
        return shade
    return shade[s:] if s < T else shade[T - 1 :]


@numba.njit(cache=True)
def _shaded(shade: NDArray[np.bool_], s: int, r: int, c: int) -> bool:
    """Is (r, c) shadowed at step s+1?"""
    T = shade.shape[0]
    if T == 0:
        return False
    return shade[s if s < T else T - 1, r, c]


@numba.njit(cache=True)
def _playout(
    free: NDArray[np.bool_],
    shade: NDArray[np.bool_],
    cov0: NDArray[np.bool_],
    pos0: NDArray[np.int64],
    tgt0: NDArray[np.int64],
    max_steps: int,
) -> tuple[int, int]:
    """(makespan, sum of cover steps) of the greedy play-out from this state; makespan ``max_steps``
    (and cells left counted at ``max_steps``) when it does not finish."""
    H, W = free.shape
    k = pos0.shape[0]
    cov = cov0.copy()
    pos = pos0.copy()
    tgt = tgt0.copy()
    left = 0
    for r in range(H):
        for c in range(W):
            if free[r, c] and not cov[r, c]:
                left += 1
    total = 0
    no_busy = np.zeros((H, W), dtype=np.bool_)
    busy1 = np.zeros((H, W), dtype=np.bool_)
    goal = np.zeros((H, W), dtype=np.bool_)
    mt = 4 * (H + W) + H * W
    for s in range(max_steps):
        if left == 0:
            return s, total
        sh = _shade_from(shade, s)
        for i in range(k):
            if tgt[i, 0] >= 0 and cov[tgt[i, 0], tgt[i, 1]]:
                tgt[i, 0] = -1
            busy1[:, :] = False
            for j in range(k):
                if j != i:
                    busy1[pos[j, 0], pos[j, 1]] = True
            goal[:, :] = False
            fixed = tgt[i, 0] >= 0
            if fixed:
                goal[tgt[i, 0], tgt[i, 1]] = True
            else:
                any_goal = False
                for r in range(H):
                    for c in range(W):
                        if free[r, c] and not cov[r, c]:
                            goal[r, c] = True
                            any_goal = True
                for j in range(k):
                    if j != i and tgt[j, 0] >= 0:
                        goal[tgt[j, 0], tgt[j, 1]] = False
                if not any_goal:
                    continue
            arr, gt = _arrivals(free, sh, pos[i, 0], pos[i, 1], busy1, no_busy, goal, mt)
            if gt < 0 and not fixed:
                # every unclaimed cell out of reach: any uncovered cell will do
                for r in range(H):
                    for c in range(W):
                        goal[r, c] = free[r, c] and not cov[r, c]
                arr, gt = _arrivals(free, sh, pos[i, 0], pos[i, 1], busy1, no_busy, goal, mt)
            if gt < 0:
                tgt[i, 0] = -1
                continue
            if not fixed:
                best_w = -1
                for r in range(H):
                    for c in range(W):
                        if goal[r, c] and arr[r, c] == gt:
                            w = _walls(free, cov, r, c)
                            if w > best_w:
                                best_w = w
                                tgt[i, 0] = r
                                tgt[i, 1] = c
            nr, nc, a = _first_cell(arr, pos[i, 0], pos[i, 1], tgt[i, 0], tgt[i, 1])
            if a == 1:
                pos[i, 0] = nr
                pos[i, 1] = nc
        for i in range(k):
            r, c = pos[i, 0], pos[i, 1]
            if not cov[r, c] and free[r, c] and not _shaded(shade, s, r, c):
                cov[r, c] = True
                left -= 1
                total += s + 1
    return max_steps, total + left * max_steps


@numba.njit(cache=True)
def _candidates(
    free: NDArray[np.bool_],
    cov: NDArray[np.bool_],
    arr: NDArray[np.int32],
    n_near: int,
    n_parts: int,
) -> NDArray[np.int64]:
    """Candidate targets ``int64[n, 2]``: the ``n_near`` uncovered cells reached first (ties: most walls,
    then row-major), then the nearest cell of each of the ``n_parts`` nearest other pieces."""
    H, W = free.shape
    n = 0
    keys = np.empty(H * W, dtype=np.int64)
    cells = np.empty(H * W, dtype=np.int64)
    for r in range(H):
        for c in range(W):
            if free[r, c] and not cov[r, c] and arr[r, c] != UNREACHED:
                keys[n] = (np.int64(arr[r, c]) * 8 + (4 - _walls(free, cov, r, c))) * (H * W) + r * W + c
                cells[n] = r * W + c
                n += 1
    order = np.argsort(keys[:n])
    out = np.empty((n_near + n_parts, 2), dtype=np.int64)
    m = 0
    for q in range(min(n_near, n)):
        u = cells[order[q]]
        out[m, 0] = u // W
        out[m, 1] = u % W
        m += 1
    # pieces: label the uncovered cells (4-connected) and take each piece's first cell in arrival order
    lab = np.full((H, W), -1, dtype=np.int64)
    stack = np.empty(H * W, dtype=np.int64)
    parts = 0
    for q in range(n):
        u = cells[order[q]]
        r0, c0 = u // W, u % W
        if lab[r0, c0] >= 0:
            continue
        lab[r0, c0] = parts
        top = 1
        stack[0] = u
        while top > 0:
            top -= 1
            v = stack[top]
            r, c = v // W, v % W
            for d in range(4):
                nr, nc = r + _DR[d], c + _DC[d]
                if 0 <= nr < H and 0 <= nc < W and free[nr, nc] and not cov[nr, nc] and lab[nr, nc] < 0:
                    lab[nr, nc] = parts
                    stack[top] = nr * W + nc
                    top += 1
        parts += 1
        if parts > 1 and parts <= n_parts + 1:
            out[m, 0] = r0
            out[m, 1] = c0
            m += 1
    return out[:m]


@numba.njit(cache=True)
def choose_targets(
    free: NDArray[np.bool_],
    shade: NDArray[np.bool_],
    cov: NDArray[np.bool_],
    pos: NDArray[np.int64],
    prev: NDArray[np.int64],
    n_near: int,
    n_parts: int,
    max_steps: int,
) -> NDArray[np.int64]:
    """Targets ``int64[k, 2]`` (−1: nothing left) for drones at ``pos``; ``prev`` their last targets."""
    H, W = free.shape
    k = pos.shape[0]
    tgt = prev.copy()
    for i in range(k):
        if tgt[i, 0] >= 0 and cov[tgt[i, 0], tgt[i, 1]]:
            tgt[i, 0] = -1
            tgt[i, 1] = -1
    none = np.zeros((H, W), dtype=np.bool_)
    busy1 = np.zeros((H, W), dtype=np.bool_)
    for i in range(k):
        busy1[:, :] = False
        for j in range(k):
            if j != i:
                busy1[pos[j, 0], pos[j, 1]] = True
        arr, _ = _arrivals(free, shade, pos[i, 0], pos[i, 1], busy1, none, none, 4 * (H + W) + H * W)
        cand = _candidates(free, cov, arr, n_near, n_parts)
        best = (np.int64(1) << 62, np.int64(0), np.int64(0))
        best_r, best_c = tgt[i, 0], tgt[i, 1]
        n = cand.shape[0]
        for q in range(-1, n):
            if q < 0:
                if tgt[i, 0] < 0:
                    continue
                r, c = tgt[i, 0], tgt[i, 1]
            else:
                r, c = cand[q, 0], cand[q, 1]
                if r == tgt[i, 0] and c == tgt[i, 1]:
                    continue
            taken = False
            for j in range(k):
                if j != i and tgt[j, 0] == r and tgt[j, 1] == c:
                    taken = True
            if taken:
                continue
            t2 = tgt.copy()
            t2[i, 0] = r
            t2[i, 1] = c
            span, total = _playout(free, shade, cov, pos, t2, max_steps)
            key = (np.int64(span), np.int64(total), np.int64(arr[r, c]))
            if key < best:
                best = key
                best_r, best_c = r, c
        tgt[i, 0] = best_r
        tgt[i, 1] = best_c
    return tgt


class LookaheadPlanner(FrontierPlanner):
    """``frontier-rollout``: the target whose greedy play-out to the end of the episode finishes first.

    Args:
        n_near: nearest uncovered cells tried per drone and step.
        n_parts: nearest cells of this many other uncovered pieces tried as well.
        horizon: forecast steps read (at most ``clouds.forecast_horizon``).
        inexact_horizon: forecast steps read for probabilistic forecasts (shadow where p > ½).
        rollout_steps: a play-out stops after this many steps (its makespan counts as this).
        **kwargs: passed to :class:`FrontierPlanner` (its rule moves a drone with no target).
    """

    name = "frontier-rollout"

    def __init__(
        self,
        n_near: int = 4,
        n_parts: int = 3,
        horizon: int = 64,
        inexact_horizon: int = 4,
        rollout_steps: int = 200,
        **kwargs: Any,
    ) -> None:
        kwargs.setdefault("patience", 1000)  # the play-outs already priced in the waits
        super().__init__(horizon=horizon, **kwargs)
        self.n_near = int(n_near)
        self.n_parts = int(n_parts)
        self.inexact_horizon = int(inexact_horizon)
        self.rollout_steps = int(rollout_steps)
        self.nav.inexact_horizon = self.inexact_horizon

    def replan(self, sim: Any, b: int) -> bool:
        super().replan(sim, b)
        shade = np.ascontiguousarray(self.nav.shade(b))
        cov = np.ascontiguousarray(sim.covered[b])
        pos = np.ascontiguousarray(sim.pos[b], dtype=np.int64)
        prev = np.full((sim.k, 2), -1, dtype=np.int64)
        for i in range(sim.k):
            path = self.paths[b][i]
            if len(path) and not cov[path[-1, 0], path[-1, 1]]:
                prev[i] = path[-1]
        tgt = choose_targets(sim.free, shade, cov, pos, prev, self.n_near, self.n_parts, self.rollout_steps)
        for i in range(sim.k):
            if tgt[i, 0] < 0:
                self.paths[b][i] = np.zeros((0, 2), np.int64)
            elif not (prev[i] == tgt[i]).all():
                self.paths[b][i] = tgt[i : i + 1].copy()
            self.ptr[b][i] = 0
            self.deferred[b][i].clear()
        self._paths_changed(b)
        return True
