"""Random grids for the planner property tests: holes, odd sizes, disconnected parts."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st


@st.composite
def grids(draw: st.DrawFn, max_side: int = 14, min_free: int = 1) -> np.ndarray:
    """A ``bool[H, W]`` grid, odd or even sides, random holes (possibly disconnecting it)."""
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.4]))
    seed = draw(st.integers(0, 2**31 - 1))
    free = np.random.default_rng(seed).random((h, w)) >= density
    if free.sum() < min_free:
        free[:] = True
    return free


@st.composite
def grid_and_start(draw: st.DrawFn, max_side: int = 14) -> tuple[np.ndarray, tuple[int, int]]:
    free = draw(grids(max_side=max_side))
    cells = np.argwhere(free)
    i = draw(st.integers(0, len(cells) - 1))
    return free, (int(cells[i, 0]), int(cells[i, 1]))


@st.composite
def grid_and_starts(draw: st.DrawFn, max_side: int = 14, max_k: int = 16) -> tuple[np.ndarray, np.ndarray]:
    free = draw(grids(max_side=max_side))
    cells = np.argwhere(free)
    k = draw(st.integers(1, max_k))
    idx = draw(st.lists(st.integers(0, len(cells) - 1), min_size=k, max_size=k))
    return free, cells[idx].astype(np.int64)


def blob_field(h: int, w: int, fraction: float, seed: int) -> np.ndarray:
    """Round obstacles until ``fraction`` of the grid is blocked; the largest component is kept."""
    from farmcover.benchmark.planners import blob_field as make

    return make(h, w, fraction, seed)
