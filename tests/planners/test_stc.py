"""Spanning Tree Coverage: complete, 4-connected, inside the field; Hamiltonian on whole mega-cells."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planner_strategies import grid_and_start

from farmcover.errors import PlanningError
from farmcover.planners import stc_path
from farmcover.planners.gridpaths import count_turns, is_walk, reachable


@settings(max_examples=150, deadline=None)
@given(grid_and_start())
def test_covers_every_reachable_cell_with_a_walk(case: tuple[np.ndarray, tuple[int, int]]) -> None:
    free, start = case
    path = stc_path(free, start)
    assert tuple(path[0]) == start
    assert is_walk(path, free)  # 4-adjacent steps, never on a blocked cell
    seen = np.zeros_like(free)
    seen[path[:, 0], path[:, 1]] = True
    np.testing.assert_array_equal(seen, reachable(free, start))


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 8), st.integers(1, 8), st.data())
def test_whole_mega_cells_visit_each_cell_once(h2: int, w2: int, data: st.DataObject) -> None:
    free = np.ones((2 * h2, 2 * w2), dtype=bool)
    # knock out whole 2x2 mega-cells, keeping the rest connected through a free first row of mega-cells
    mask = np.random.default_rng(data.draw(st.integers(0, 1000))).random((h2, w2)) < 0.3
    mask[0, :] = False
    free &= ~np.kron(mask, np.ones((2, 2), dtype=bool))
    start = tuple(np.argwhere(free)[data.draw(st.integers(0, int(free.sum()) - 1))])
    path = stc_path(free, start)
    reach = reachable(free, start)
    assert len(path) == int(reach.sum())
    assert len({tuple(p) for p in path.tolist()}) == len(path)
    assert is_walk(path, free)


def test_corridor_and_square_by_hand() -> None:
    np.testing.assert_array_equal(stc_path(np.ones((1, 4), bool), (0, 0)), [[0, 0], [0, 1], [0, 2], [0, 3]])
    # 2x2: the clockwise circumnavigation of one mega-cell
    np.testing.assert_array_equal(stc_path(np.ones((2, 2), bool), (0, 0)), [[0, 0], [0, 1], [1, 1], [1, 0]])


def test_row_preference_gives_long_runs() -> None:
    free = np.ones((8, 16), dtype=bool)
    rows = stc_path(free, (0, 0), prefer="rows")
    cols = stc_path(free, (0, 0), prefer="cols")
    auto = stc_path(free, (0, 0), prefer="auto")
    assert len(rows) == len(cols) == len(auto) == 128
    # comb along the long side: fewer turns than along the short side
    assert count_turns(rows) < count_turns(cols)
    assert count_turns(auto) == min(count_turns(rows), count_turns(cols))


def test_partial_mega_cells_cost_few_repeats() -> None:
    free = np.ones((9, 11), dtype=bool)  # odd sides: a border of partial mega-cells
    free[4, 5] = False
    path = stc_path(free, (0, 0))
    assert is_walk(path, free)
    assert len(set(map(tuple, path.tolist()))) == 98
    assert len(path) <= 98 * 1.15


def test_bad_start_is_a_user_error() -> None:
    free = np.ones((3, 3), dtype=bool)
    free[1, 1] = False
    with pytest.raises(PlanningError, match=r"start cell \[1, 1\] is not a free cell"):
        stc_path(free, (1, 1))
    with pytest.raises(PlanningError, match="outside the 3×3 grid"):
        stc_path(free, (5, 0))
