"""Balanced partition: connected regions holding their starts, balanced; per-region STC walks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from planner_strategies import blob_field, grid_and_starts

from farmcover.errors import PlanningError
from farmcover.planners import balanced_partition, partition_stc_paths
from farmcover.planners.gridpaths import components, is_walk, reachable


@settings(max_examples=120, deadline=None)
@given(grid_and_starts())
def test_regions_connected_and_walks_cover(case: tuple[np.ndarray, np.ndarray]) -> None:
    free, starts = case
    lab = balanced_partition(free, starts)
    assert lab.dtype == np.int32
    assert (lab[~free] == -1).all()
    k = len(starts)
    for i in range(k):
        region = lab == i
        if region.any():
            assert components(region)[1] == 1
    # a region holds its start unless an earlier drone starts on the same cell
    for i, (r, c) in enumerate(starts):
        if not any((starts[j] == starts[i]).all() for j in range(i)):
            assert lab[r, c] == i
    reach = np.zeros_like(free)
    for s in starts:
        reach |= reachable(free, tuple(s))
    np.testing.assert_array_equal(lab >= 0, reach)
    paths = partition_stc_paths(free, starts)
    seen = np.zeros_like(free)
    for s, p in zip(starts, paths, strict=True):
        assert tuple(p[0]) == tuple(s)
        assert is_walk(p, free)
        seen[p[:, 0], p[:, 1]] = True
    np.testing.assert_array_equal(seen, reach)


@pytest.mark.parametrize("k", [2, 3, 4, 7, 16])
def test_balanced_where_the_grid_allows(k: int) -> None:
    free = blob_field(60, 60, 0.1, seed=k)
    cells = np.argwhere(free)
    starts = cells[np.random.default_rng(k).choice(len(cells), k, replace=False)]
    sizes = np.bincount(balanced_partition(free, starts).ravel() + 1)[1:]
    assert sizes.max() / sizes.min() <= 1.1
    assert sizes.max() - sizes.min() <= 4


def test_makespan_near_lower_bound() -> None:
    free = blob_field(100, 100, 0.1, seed=3)
    cells = np.argwhere(free)
    starts = cells[np.random.default_rng(0).choice(len(cells), 4, replace=False)]
    paths = partition_stc_paths(free, starts)
    lb = -(-(int(free.sum()) - 4) // 4)
    assert max(len(p) - 1 for p in paths) <= 1.05 * lb


def test_two_drones_on_a_corridor_by_hand() -> None:
    lab = balanced_partition(np.ones((1, 6), bool), np.array([[0, 0], [0, 5]]))
    np.testing.assert_array_equal(lab, [[0, 0, 0, 1, 1, 1]])


def test_disconnected_field_each_part_to_its_drones() -> None:
    free = np.ones((4, 9), dtype=bool)
    free[:, 4] = False  # two 4x4 parts
    lab = balanced_partition(free, np.array([[0, 0], [3, 3], [0, 8]]))
    assert (lab[:, 5:] == 2).all()
    assert set(np.unique(lab[:, :4])) == {0, 1}
    assert (lab[:, :4] == 0).sum() == (lab[:, :4] == 1).sum() == 8


def test_shared_start_gets_two_regions_and_a_lead_in() -> None:
    free = np.ones((4, 4), dtype=bool)
    starts = np.array([[0, 0], [0, 0]])
    sizes = np.bincount(balanced_partition(free, starts).ravel())
    assert sizes.tolist() == [8, 8]
    _, p1 = partition_stc_paths(free, starts)
    assert tuple(p1[0]) == (0, 0) and is_walk(p1, free)


def test_bad_start() -> None:
    with pytest.raises(PlanningError, match=r"partition: start cell \[0, 9\] lies outside"):
        balanced_partition(np.ones((3, 3), bool), np.array([[0, 9]]))


@settings(max_examples=100, deadline=None)
@given(st.integers(8, 24), st.integers(8, 24), st.integers(1, 6), st.integers(0, 10_000))
def test_open_rectangles_balance_within_ten_percent(h: int, w: int, k: int, seed: int) -> None:
    free = np.ones((h, w), dtype=bool)
    cells = np.argwhere(free)
    starts = cells[np.random.default_rng(seed).choice(len(cells), k, replace=False)]
    # "where the grid allows": starts a few cells apart (starts packed into a corner can hem a region in)
    gaps = np.abs(starts[:, None, :] - starts[None, :, :]).sum(axis=2) + 99 * np.eye(k, dtype=np.int64)
    assume(gaps.min() >= 4)
    lab = balanced_partition(free, starts)
    sizes = np.bincount(lab.ravel(), minlength=k)
    assert sizes.max() / sizes.min() <= 1.1
    for i in range(k):
        assert components(lab == i)[1] == 1
