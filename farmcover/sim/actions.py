"""The five discrete drone actions shared by the simulator, planners and policies."""

from __future__ import annotations

import numpy as np

UP, DOWN, LEFT, RIGHT, STAY = 0, 1, 2, 3, 4
N_ACTIONS = 5
#: row/col offset of each action; row 0 is the north edge, so UP is row − 1
DELTAS = np.array([[-1, 0], [1, 0], [0, -1], [0, 1], [0, 0]], dtype=np.int64)
NAMES = ("up", "down", "left", "right", "stay")


def action_towards(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Action moving from cells ``src[..., 2]`` to 4-adjacent (or equal) cells ``dst[..., 2]``."""
    d = np.asarray(dst, dtype=np.int64) - np.asarray(src, dtype=np.int64)
    out = np.full(d.shape[:-1], STAY, dtype=np.int64)
    out[(d[..., 0] == -1) & (d[..., 1] == 0)] = UP
    out[(d[..., 0] == 1) & (d[..., 1] == 0)] = DOWN
    out[(d[..., 0] == 0) & (d[..., 1] == -1)] = LEFT
    out[(d[..., 0] == 0) & (d[..., 1] == 1)] = RIGHT
    return out


#: action of each one-cell (drow, dcol) step, for :func:`step_action`
_STEP_ACTION = {(-1, 0): UP, (1, 0): DOWN, (0, -1): LEFT, (0, 1): RIGHT}


def step_action(src: tuple[int, int], dst: tuple[int, int]) -> int:
    """:func:`action_towards` for one pair of cells given as ints (no array overhead in planner loops)."""
    return _STEP_ACTION.get((int(dst[0]) - int(src[0]), int(dst[1]) - int(src[1])), STAY)
