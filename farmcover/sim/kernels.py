"""Numba kernels of the drone step and reset (sequential per drone, batched over environments).

The step of one environment, for drones ``i = 0 … k−1`` in index order (see :mod:`farmcover.sim.core` for
the full rule set):

1. A drone whose battery is empty is landed: it keeps its cell, ignores its action and gets no reward.
2. ``STAY`` keeps the cell. A move whose target lies outside the grid, on a no-fly cell, or on a
   cell shadowed *after this step's cloud move* leaves the drone in place and counts a collision
   (a shadowed target also counts a shadow hit). A move onto a cell occupied by another drone (an earlier
   drone's new cell or a later drone's current cell) leaves it in place and counts a drone collision.
3. A successful move onto a cell entered ``W`` times before adds ``revisit · W`` (``W ≥ 1``), then the
   cell's visit count grows by one.
4. The drone's cell, if it is to be imaged (``coverable``), not shadowed now and not yet covered, becomes
   covered (``new_cell``; with shared cells the lower-index drone gets the credit). A flying drone that
   ends its step on a cell with nothing to image (transit) counts a transit step.
5. Every flying drone pays ``step`` and uses one step of battery.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from farmcover.sim.actions import DELTAS

# row and column offset of each action (STAY last)
_DR = np.ascontiguousarray(DELTAS[:, 0])
_DC = np.ascontiguousarray(DELTAS[:, 1])
#: fleets up to this size find a drone on a move's target by comparing with each drone; larger ones count
#: drones per cell (the same answer; 256 drones step at a flat cost per drone)
_SCAN_DRONES = 32


@numba.njit(cache=True)
def step_drones(
    ids: NDArray[np.int64],
    actions: NDArray[np.int64],
    pos: NDArray[np.int64],
    covered: NDArray[np.bool_],
    visits: NDArray[np.int32],
    shadow: NDArray[np.bool_],
    free: NDArray[np.bool_],
    coverable: NDArray[np.bool_],
    battery: NDArray[np.int64],
    t: NDArray[np.int64],
    n_covered: NDArray[np.int64],
    n_free: int,
    max_steps: int,
    collisions: NDArray[np.int64],
    shadow_hits: NDArray[np.int64],
    revisits: NDArray[np.int64],
    drone_collisions: NDArray[np.int64],
    transit_steps: NDArray[np.int64],
    weights: NDArray[np.float64],
    terms: NDArray[np.float32],
    rewards: NDArray[np.float32],
    new_cells: NDArray[np.int64],
    collided: NDArray[np.bool_],
    terminated: NDArray[np.bool_],
    truncated: NDArray[np.bool_],
    done: NDArray[np.bool_],
) -> None:
    """One step of the drones of environments ``ids``; ``terms[j, b, i]`` gets reward term j.

    ``free`` holds the cells a drone may enter (field and transit), ``coverable`` the cells to image.

    ``weights`` = (new_cell, collision, revisit, step, drone_collision); term order is the same (a sixth
    term, shaping, stays 0). ``rewards[b, i]`` gets the sum of the terms.

    Long on purpose, for speed: the step of one environment is one compiled pass over its drones, the rules
    above in the order they apply, with no call per drone (a numba kernel, exempt from the 80-line limit).
    """
    H, W = free.shape
    k = actions.shape[1]
    w_new, w_col, w_rev, w_step, w_dcol = weights[0], weights[1], weights[2], weights[3], weights[4]
    # a large fleet looks a move's target up in a count of drones per cell instead of comparing it with
    # every drone (k² per step); the count is that of the env being stepped, emptied after it
    counted = k > _SCAN_DRONES
    held = np.zeros((H, W) if counted else (1, 1), dtype=np.int32)
    for n in range(ids.shape[0]):
        b = ids[n]
        if counted:
            for j in range(k):
                held[pos[b, j, 0], pos[b, j, 1]] += 1
        for i in range(k):
            if battery[b, i] <= 0:
                continue
            a = actions[b, i]
            r = pos[b, i, 0]
            c = pos[b, i, 1]
            if a != 4:
                nr = r + _DR[a]
                nc = c + _DC[a]
                if nr < 0 or nr >= H or nc < 0 or nc >= W or not free[nr, nc]:
                    collisions[b, i] += 1
                    collided[b, i] = True
                    terms[1, b, i] += w_col
                elif shadow[b, nr, nc]:
                    collisions[b, i] += 1
                    shadow_hits[b, i] += 1
                    collided[b, i] = True
                    terms[1, b, i] += w_col
                else:
                    occupied = counted and held[nr, nc] > 0  # (nr, nc) is not drone i's own cell
                    for j in range(0 if counted else k):
                        if j != i and pos[b, j, 0] == nr and pos[b, j, 1] == nc:
                            occupied = True
                            break
                    if occupied:
                        drone_collisions[b, i] += 1
                        collided[b, i] = True
                        terms[4, b, i] += w_dcol
                    else:
                        before = visits[b, nr, nc]
                        if before > 0:
                            revisits[b, i] += 1
                            terms[2, b, i] += w_rev * before
                        visits[b, nr, nc] = before + 1
                        if counted:
                            held[r, c] -= 1
                            held[nr, nc] += 1
                        pos[b, i, 0] = nr
                        pos[b, i, 1] = nc
                        r = nr
                        c = nc
            if not coverable[r, c]:
                transit_steps[b, i] += 1
            elif not shadow[b, r, c] and not covered[b, r, c]:
                covered[b, r, c] = True
                n_covered[b] += 1
                new_cells[b, i] = 1
                terms[0, b, i] += w_new
            terms[3, b, i] += w_step
            battery[b, i] -= 1
            rewards[b, i] = terms[0, b, i] + terms[1, b, i] + terms[2, b, i] + terms[3, b, i] + terms[4, b, i]
        if counted:
            for j in range(k):
                held[pos[b, j, 0], pos[b, j, 1]] = 0
        t[b] += 1
        flying = False
        for i in range(k):
            if battery[b, i] > 0:
                flying = True
                break
        if n_covered[b] >= n_free:
            terminated[b] = True
            done[b] = True
        elif t[b] >= max_steps or not flying:
            truncated[b] = True
            done[b] = True


@numba.njit(cache=True)
def reset_drones(
    ids: NDArray[np.int64],
    starts: NDArray[np.int64],
    pos: NDArray[np.int64],
    covered: NDArray[np.bool_],
    visits: NDArray[np.int32],
    shadow: NDArray[np.bool_],
    coverable: NDArray[np.bool_],
    battery: NDArray[np.int64],
    battery_steps: int,
    t: NDArray[np.int64],
    n_covered: NDArray[np.int64],
    collisions: NDArray[np.int64],
    shadow_hits: NDArray[np.int64],
    revisits: NDArray[np.int64],
    drone_collisions: NDArray[np.int64],
    transit_steps: NDArray[np.int64],
    done: NDArray[np.bool_],
) -> None:
    """Drones back on their start cells (shadow of the new episode already computed), counters cleared."""
    k = starts.shape[0]
    for n in range(ids.shape[0]):
        b = ids[n]
        covered[b] = False
        visits[b] = 0
        t[b] = 0
        n_covered[b] = 0
        done[b] = False
        for i in range(k):
            r = starts[i, 0]
            c = starts[i, 1]
            pos[b, i, 0] = r
            pos[b, i, 1] = c
            battery[b, i] = battery_steps
            collisions[b, i] = 0
            shadow_hits[b, i] = 0
            revisits[b, i] = 0
            drone_collisions[b, i] = 0
            transit_steps[b, i] = 0
            visits[b, r, c] += 1
            if coverable[r, c] and not shadow[b, r, c] and not covered[b, r, c]:
                covered[b, r, c] = True
                n_covered[b] += 1


@numba.njit(cache=True)
def step_prelude(
    acts: NDArray[np.int64], done: NDArray[np.bool_], ids: NDArray[np.int64], pos: NDArray[np.int64], low: int
) -> tuple[bool, int, bool]:
    """The checks a step makes before it moves anything, in one call instead of a dozen numpy ones.

    Returns ``(actions valid, n, refill)``: whether every action lies in 0..4; the number ``n`` of
    environments not done, written in order to ``ids[:n]``; whether one of them has fewer random values
    left than the step needs (its stream position above ``low``).
    """
    ok = True
    for b in range(acts.shape[0]):
        for i in range(acts.shape[1]):
            if acts[b, i] < 0 or acts[b, i] > 4:
                ok = False
    n = 0
    refill = False
    for b in range(done.size):
        if not done[b]:
            ids[n] = b
            n += 1
            if pos[b] > low:
                refill = True
    return ok, n, refill


@numba.njit(cache=True)
def action_mask(
    pos: NDArray[np.int64],
    passable: NDArray[np.bool_],
    shadow_next: NDArray[np.bool_],
    use_shadow: bool,
    out: NDArray[np.bool_],
) -> None:
    """``out[b, i, a]``: false where drone ``i``'s move ``a`` is refused whatever the others do.

    Refused for certain: a target off the grid or on a no-fly cell, one on the current cell of a later
    drone (drones move in index order, so it is still there), and, with ``use_shadow``, one shadowed at
    the next step in ``shadow_next[b]`` (``bool[B, H, W]``, given only when that is certain). ``STAY`` is
    always true.
    """
    B, k = pos.shape[0], pos.shape[1]
    H, W = passable.shape
    # highest index of a drone on each cell (a shared launch cell holds several), -1 when none
    last = np.full((H, W), -1, np.int64)
    for b in range(B):
        for i in range(k):
            r, c = pos[b, i, 0], pos[b, i, 1]
            last[r, c] = max(last[r, c], i)
        for i in range(k):
            r, c = pos[b, i, 0], pos[b, i, 1]
            for a in range(4):
                rr = r + _DR[a]
                cc = c + _DC[a]
                ok = 0 <= rr < H and 0 <= cc < W
                if ok:
                    ok = passable[rr, cc] and last[rr, cc] <= i
                if ok and use_shadow:
                    ok = not shadow_next[b, rr, cc]
                out[b, i, a] = ok
            out[b, i, 4] = True
        for i in range(k):
            last[pos[b, i, 0], pos[b, i, 1]] = -1
