"""Guided mode: guidance maps, next cells, and plans that change only on events."""

from __future__ import annotations

import numpy as np

from farmcover.config import CloudsSection, FieldSection, FleetSection, InlineGrid, Scenario
from farmcover.planners.gridpaths import is_walk
from farmcover.planners.guided import GuidedPlanner, plan_remaining
from farmcover.sim import Sim


def make(rows: int, cols: int, k: int, **clouds: object) -> Sim:
    sc = Scenario(
        field=FieldSection(grid=InlineGrid(rows=rows, cols=cols)),
        fleet=FleetSection(count=k, start=[(0, 0), (rows - 1, cols - 1)][:k]),
        clouds=CloudsSection(**clouds),  # type: ignore[arg-type]
    )
    return Sim(sc, batch_size=2)


def test_guidance_map_by_hand() -> None:
    sim = make(2, 4, 1)
    sim.reset(seeds=[0, 1])
    g = GuidedPlanner(decay=0.5, length=3)
    g.reset(sim)
    # STC on 2x4 from (0, 0), rows preferred: (0,0) (0,1) (0,2) (0,3) (1,3) ...; (0,0) is covered at reset
    np.testing.assert_array_equal(g.next_cells(sim)[0, 0], [0, 1])
    m = g.guidance_map(sim)
    assert m.shape == (2, 1, 2, 4) and m.dtype == np.float32
    np.testing.assert_allclose(m[0, 0], [[0, 1, 0.5, 0.25], [0, 0, 0, 0]])


def test_plan_is_stable_without_events() -> None:
    sim = make(8, 8, 2)
    sim.reset(seeds=[0, 1])
    g = GuidedPlanner()
    g.reset(sim)
    first = [p.copy() for p in g.paths[0]]
    nexts = []
    while not sim.done.all():
        sim.step(g.act(sim))
        g.update(sim)
        nexts.append(g.next_cells(sim)[0].copy())
    assert (g.replans == 0).all()  # no shadow, balanced start: the first plan is flown to the end
    assert all(np.array_equal(a, b) for a, b in zip(first, g.paths[0], strict=True))
    assert int(sim.t[0]) == sim.lower_bound == 31


def test_event_replans_when_region_exhausted() -> None:
    sim = make(6, 6, 2)
    sim.reset(seeds=[0, 1])
    g = GuidedPlanner(min_interval=1)
    g.reset(sim)
    # pretend drone 1's region got covered by someone else: its walk is used up
    sim.covered[0][g.paths[0][1][:, 0], g.paths[0][1][:, 1]] = True
    sim.n_covered[0] = int(sim.covered[0].sum())
    sim.step(g.act(sim))
    g.update(sim)
    assert g.replans[0] == 1 and g.replans[1] == 0


def test_plan_remaining_covers_fragments() -> None:
    free = np.ones((5, 7), dtype=bool)
    covered = np.zeros_like(free)
    covered[:, 3] = True  # uncovered cells in two pieces
    walks = plan_remaining(free, covered, np.array([[0, 0]]))
    seen = np.zeros_like(free)
    for w in walks:
        seen[w[:, 0], w[:, 1]] = True
    np.testing.assert_array_equal(seen | covered, free)
    assert is_walk(walks[0][:15], free)
