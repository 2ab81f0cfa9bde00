"""``survey``: lawnmower transects, hand-checked on small fields, property-tested on random ones."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from planner_strategies import grid_and_starts
from test_policies import run, scenario

from farmcover.planners import get_planner, partition_stc_paths
from farmcover.planners.gridpaths import components, count_turns, is_walk
from farmcover.planners.survey import line_runs, survey_direction, survey_paths
from farmcover.sim import Sim


def test_one_drone_on_a_rectangle_flies_a_boustrophedon() -> None:
    free = np.ones((3, 4), dtype=bool)
    (path,) = survey_paths(free, [(0, 0)])
    expected = [
        (0, 0),
        (0, 1),
        (0, 2),
        (0, 3),
        (1, 3),
        (1, 2),
        (1, 1),
        (1, 0),
        (2, 0),
        (2, 1),
        (2, 2),
        (2, 3),
    ]
    assert [tuple(c) for c in path.tolist()] == expected
    assert count_turns(path) == 4  # two turnarounds of two turns each


def test_direction_minimises_turnarounds() -> None:
    tall = np.ones((9, 3), dtype=bool)
    assert survey_direction(tall) == "ns"
    (path,) = survey_paths(tall, [(0, 0)])
    assert count_turns(path) == 4  # three columns: two turnarounds
    (ew,) = survey_paths(tall, [(0, 0)], direction="ew")
    assert count_turns(ew) == 16  # nine rows: eight turnarounds


def test_runs_of_a_field_with_a_hole() -> None:
    free = np.ones((3, 5), dtype=bool)
    free[1, 2] = False
    assert line_runs(free) == [(0, 0, 4), (1, 0, 1), (1, 3, 4), (2, 0, 4)]


def test_two_drones_split_the_lines_in_balanced_bands() -> None:
    free = np.ones((6, 8), dtype=bool)
    paths = survey_paths(free, [(5, 7), (0, 0)])
    rows = [set(p[1:, 0].tolist()) for p in paths]
    assert rows[1] == {0, 1, 2} and rows[0] == {3, 4, 5}  # the drone starting north takes the north band
    assert [len(p) for p in paths] == [24, 24]


def test_fewer_turns_than_partition_stc_on_a_rectangle() -> None:
    free = np.ones((8, 12), dtype=bool)
    starts = np.array([[0, 0], [7, 11]])
    survey = sum(count_turns(p) for p in survey_paths(free, starts))
    stc = sum(count_turns(p) for p in partition_stc_paths(free, starts))
    assert survey == 2 * 2 * 3  # each drone: 4 lines, 3 turnarounds
    assert survey < stc


@settings(max_examples=60, deadline=None)
@given(grid_and_starts(max_side=12, max_k=5))
def test_walks_cover_every_cell_of_the_drones_components(case: tuple[np.ndarray, np.ndarray]) -> None:
    free, starts = case
    paths = survey_paths(free, starts)
    labels, _ = components(free)
    seen = np.zeros_like(free)
    for p, s in zip(paths, starts, strict=True):
        assert tuple(p[0]) == tuple(s)
        assert is_walk(p, free)
        seen[p[:, 0], p[:, 1]] = True
    reached = np.isin(labels, labels[starts[:, 0], starts[:, 1]]) & free
    assert (seen == reached).all()


@pytest.mark.parametrize("k", [1, 3])
def test_policy_completes_a_shadow_free_grid_with_holes(k: int) -> None:
    sim = Sim(scenario(7, 9, k, blocked=[(2, 2), (2, 3), (3, 2), (5, 6), (0, 8)]), batch_size=2)
    run(sim, get_planner("survey"), [0, 1])
    assert (sim.n_covered == sim.n_free).all()
    assert (sim.collisions == 0).all()
