"""The source study's grid obstacles and their forecast."""

from __future__ import annotations

import numpy as np
import pytest

from farmcover.config import scenario_from_dict
from farmcover.sim import Sim
from farmcover.sim.actions import STAY


def make(move_every: int, batch: int = 4, count: int = 5) -> Sim:
    sc = scenario_from_dict(
        {
            "field": {"grid": {"rows": 5, "cols": 6, "blocked": [[1, 1], [1, 2], [3, 4]]}},
            "fleet": {"count": 1, "start": [[0, 0]]},
            "clouds": {"model": "grid", "count": count, "move_every": move_every},
            "episode": {"max_steps": 1000},
        }
    )
    return Sim(sc, batch_size=batch)


@pytest.mark.parametrize("move_every", [1, 2, 3])
def test_obstacles_stay_on_free_cells_and_move_only_every_move_every_steps(move_every: int) -> None:
    sim = make(move_every)
    sim.reset(seeds=[0, 1, 2, 3])
    cells = sim.clouds.cells  # type: ignore[attr-defined]
    assert not (cells == 0).all(axis=2).any()  # never placed on the drone's start [0,0]
    moved_at = set()
    prev = cells.copy()
    for _ in range(60):
        sim.step(np.full((4, 1), STAY))
        now = sim.clouds.cells.copy()  # type: ignore[attr-defined]
        assert sim.free[now[..., 0], now[..., 1]].all()
        step = np.abs(now - prev).sum(axis=2)
        assert (step <= 1).all()  # one 4-neighbour move at most
        if (step > 0).any():
            moved_at.add(int(sim.t[0]))
        # the shadow mask is exactly the obstacle cells
        for b in range(4):
            mask = np.zeros_like(sim.free)
            mask[now[b, :, 0], now[b, :, 1]] = True
            assert (sim.shadow[b] == mask).all()
        prev = now
    assert moved_at and all(t % move_every == 0 for t in moved_at)
    assert len(moved_at) > 60 // move_every // 2


def test_model_forecast_starts_from_the_cells_now_and_the_oracle_from_the_next() -> None:
    sim = make(1, batch=3)
    sim.reset(seeds=[5, 6, 7])
    assert sim.forecast.mode == "model" and not sim.forecast.binary
    fc = sim.shadow_forecast(6)
    assert fc.shape == (3, 6, 5, 6) and fc.dtype == np.float32
    # the move into the next step is not drawn yet: its forecast is the walk's, not 0/1
    assert ((fc[:, 0] > 0) & (fc[:, 0] < 1)).any()
    assert ((fc >= 0) & (fc <= 1)).all()
    assert not fc[:, :, ~sim.free].any()  # obstacles never reach a non-free cell
    oracle = make(1, batch=3)
    oracle.forecast.mode = "oracle"
    oracle.reset(seeds=[5, 6, 7])
    ofc = oracle.shadow_forecast(6)
    assert (oracle.shadow_forecast(6) == ofc).all()  # reading it draws nothing
    for s in range(6):
        oracle.step(np.full((3, 1), STAY))
        assert (ofc[:, s] == oracle.shadow).all()  # the oracle is the true future


def test_forecast_matches_the_random_walk_by_hand() -> None:
    # one obstacle in the middle of a 1×3 strip now; it moves every step: up/down leave the grid (stay),
    # left/right move: P = [1/4, 1/2, 1/4] after one move
    sc = scenario_from_dict(
        {
            "field": {"grid": {"rows": 1, "cols": 3}},
            "fleet": {"count": 1, "start": [[0, 0]]},
            "clouds": {"model": "grid", "count": 1, "move_every": 1},
        }
    )
    sim = Sim(sc)
    sim.reset(seeds=[0])
    sim.clouds.cells[0, 0] = (0, 1)  # type: ignore[attr-defined]
    sim.shadow[0] = [[False, True, False]]
    fc = sim.shadow_forecast(3)
    assert fc[0, 0, 0].tolist() == pytest.approx([0.25, 0.5, 0.25])
    # two moves: from the ends a move outward or up/down stays (3/4), inward 1/4
    assert fc[0, 1, 0].tolist() == pytest.approx(
        [0.25 * 0.75 + 0.5 * 0.25, 0.25 * 0.25 * 2 + 0.5 * 0.5, 0.3125]
    )
    assert fc[0, 2, 0].tolist() == pytest.approx([0.328125, 0.34375, 0.328125])
    ta = sim.time_available(4)
    # cell 1 is shadowed now → 0; cells 0 and 2: E[min(T,4)] = 1 + 0.75 + 0.75·0.6875 + 0.75·0.6875·0.671875
    # = 2.61 → floor 2
    assert ta[0, 0].tolist() == [2, 0, 2]
    assert sim.time_available(2)[0, 0].tolist() == [1, 0, 1]
    sim.forecast.mode = "none"  # the shadow now, persisting
    assert sim.shadow_forecast(2)[0, :, 0].tolist() == [[0.0, 1.0, 0.0]] * 2
    assert sim.time_available(4)[0, 0].tolist() == [4, 0, 4]


def test_time_available_is_zero_in_shadow() -> None:
    sim = make(2)
    sim.reset(seeds=[0, 1, 2, 3])
    ta = sim.time_available(10)
    assert ta.dtype == np.int32 and ta.shape == (4, 5, 6)
    assert (ta[sim.shadow] == 0).all()
    assert (ta[~sim.shadow] >= 1).all() and ta.max() == 10
