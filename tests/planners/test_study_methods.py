"""The study's graph methods: longest path under the time-available function, islands."""

from __future__ import annotations

import numpy as np

from farmcover.planners.gridpaths import count_turns, is_walk
from farmcover.planners.islands import islands_plan
from farmcover.planners.longest_path import longest_path
from farmcover.planners.replan import replan_step


def test_longest_path_covers_a_free_grid_with_few_turns() -> None:
    free = np.ones((3, 4), dtype=bool)
    covered = np.zeros_like(free)
    covered[0, 0] = True
    p = longest_path(free, covered, np.full((3, 4), 99, np.int32), (0, 0))
    assert len(p) == 12 and is_walk(p, free)  # a Hamiltonian path exists: it is found
    assert count_turns(p) == 4  # boustrophedon: the fewest turns of any Hamiltonian path from a corner


def test_longest_path_respects_time_available() -> None:
    free = np.ones((1, 6), dtype=bool)
    covered = np.zeros_like(free)
    covered[0, 2] = True
    avail = np.array([[99, 99, 99, 0, 99, 99]], np.int32)  # (0, 3) is shadowed now
    p = longest_path(free, covered, avail, (0, 2))
    np.testing.assert_array_equal(p, [[0, 2], [0, 1], [0, 0]])
    # a cell shadowed from step 2 on can be entered at step 1 but not at step 2
    avail = np.array([[99, 99, 99, 2, 2, 99]], np.int32)
    p = longest_path(free, covered, avail, (0, 2))
    assert [tuple(c) for c in p[:2]] in ([(0, 2), (0, 1)], [(0, 2), (0, 3)])
    assert len(p) == 3


def test_islands_are_components_left_by_the_first_path() -> None:
    free = np.ones((4, 4), dtype=bool)
    covered = np.zeros_like(free)
    covered[0, 0] = True
    avail = np.full((4, 4), 99, np.int32)
    avail[:, 2] = 0  # a shadow wall: the first path cannot cross column 2
    walks, n, first = islands_plan(free, covered, avail, np.array([[0, 0]]))
    assert first == 7  # the two west columns, all but the start
    assert n == 1  # the east part (columns 2-3) is one island, covered by STC
    seen = np.zeros_like(free)
    seen[walks[0][:, 0], walks[0][:, 1]] = True
    assert seen.all()


def test_replan_step_follows_stc_over_the_remainder() -> None:
    free = np.ones((2, 2), dtype=bool)
    remaining = free.copy()
    remaining[0, 0] = False
    assert replan_step(free, remaining, (0, 0)) == (0, 1)
    assert replan_step(free, np.zeros_like(free), (0, 0)) is None
