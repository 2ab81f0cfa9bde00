"""``farmcover benchmark planners``: timings and quality of the planners on synthetic grids."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def blob_field(h: int, w: int, fraction: float, seed: int) -> NDArray[np.bool_]:
    """An ``h``×``w`` grid with round obstacles (radius 2–6 cells) covering about ``fraction`` of it.

    Only the largest 4-connected component is kept free, so every free cell is reachable.
    """
    from farmcover.planners.gridpaths import components

    rng = np.random.default_rng(seed)
    free = np.ones((h, w), dtype=bool)
    yy, xx = np.ogrid[:h, :w]
    while (~free).mean() < fraction:
        r, c = rng.integers(0, h), rng.integers(0, w)
        rad = rng.uniform(2.0, 6.0)
        free[(yy - r) ** 2 + (xx - c) ** 2 <= rad * rad] = False
    labels, n = components(free)
    if n == 0:
        return free
    big = int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
    return np.asarray(labels == big)
