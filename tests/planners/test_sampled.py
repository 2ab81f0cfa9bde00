"""``sampled-rollout``: the cost it gives a candidate, the pairs before a quiet step, and the race."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from farmcover.config import load_scenario
from farmcover.planners.sampled import SampledRolloutPlanner, _pairs, _Race, score_samples
from farmcover.sim import Sim
from farmcover.sim.actions import DOWN, LEFT, RIGHT, STAY, UP

REPO = Path(__file__).resolve().parents[2]


def _strip() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 1×3 field, the drone on (0, 0) (covered), (0, 1) and (0, 2) to cover."""
    free = np.ones((1, 3), dtype=np.bool_)
    cov = np.zeros((1, 3), dtype=np.bool_)
    cov[0, 0] = True
    return free, cov, np.array([[0, 0]], dtype=np.int64)


def test_the_cost_is_the_makespan_plus_the_weighted_mean_cover_step() -> None:
    free, cov, pos = _strip()
    samples = np.zeros((2, 6, 1, 3), dtype=np.bool_)  # no obstacle anywhere
    seqs = np.array([[[RIGHT]], [[STAY]]], dtype=np.int64)
    cost = score_samples(free, samples, cov, pos, seqs, 50, 1.5)
    # RIGHT: (0, 1) at step 1, (0, 2) at step 2 -> makespan 2, cover steps 1 + 2 over 3 free cells
    # STAY: (0, 1) at step 2, (0, 2) at step 3 -> makespan 3, cover steps 2 + 3
    tie = 1e-12  # the sum of cover steps breaks ties even at cover_weight 0
    np.testing.assert_allclose(cost[0], 2 + 1.5 * 3 / 3 + tie * 3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cost[1], 3 + 1.5 * 5 / 3 + tie * 5, rtol=0, atol=1e-12)


def test_a_move_into_a_cell_the_obstacle_enters_is_refused_on_that_future_only() -> None:
    free, cov, pos = _strip()
    samples = np.zeros((2, 6, 1, 3), dtype=np.bool_)
    samples[0, 0, 0, 1] = True  # future 0: an obstacle enters (0, 1) at step 1 and leaves again
    cost = score_samples(free, samples, cov, pos, np.array([[[RIGHT]]], dtype=np.int64), 50, 0.0)
    assert cost[0, 1] == pytest.approx(2.0, abs=1e-9)  # the clear future: two steps
    # refused at step 1 (a step lost, and the collision's tie-break), then two steps
    assert cost[0, 0] == pytest.approx(3.0 + 1e-6, abs=1e-9)
    assert cost[0, 0] - 3.0 > 5e-7


def test_a_pair_starts_its_second_move_where_the_first_really_leaves_the_drone() -> None:
    free = np.ones((3, 3), dtype=np.bool_)
    pos = np.array([[1, 1]], dtype=np.int64)
    cells = np.array([[0, 1]], dtype=np.int64)  # an obstacle just above the drone
    firsts = np.array([[UP], [DOWN], [STAY]], dtype=np.int64)
    pairs = _pairs(firsts, pos, free, cells, 25)
    assert pairs is not None
    ups = pairs[pairs[:, 0, 0] == UP][:, 1, 0]
    downs = pairs[pairs[:, 0, 0] == DOWN][:, 1, 0]
    # UP is refused (the cell is shadowed now and the obstacles cannot move first): all five second moves
    # from the centre; after DOWN the drone is on the bottom row, where DOWN is off the grid
    assert sorted(ups.tolist()) == [UP, DOWN, LEFT, RIGHT, STAY]
    assert sorted(downs.tolist()) == [UP, LEFT, RIGHT, STAY]
    assert pairs.shape[1:] == (2, 1)
    assert _pairs(firsts, pos, free, cells, len(pairs) - 1) is None  # over the limit: none built


def _race(planner: SampledRolloutPlanner, sim: Sim) -> _Race:
    cells = np.ascontiguousarray(sim.clouds.cells[0], dtype=np.int64)  # type: ignore[attr-defined]
    return _Race(
        planner, np.ascontiguousarray(sim.passable), np.ascontiguousarray(sim.settled(0)),
        np.ascontiguousarray(sim.pos[0], dtype=np.int64), cells, int(sim.t[0]),
        np.ascontiguousarray(sim.clouds.free), int(sim.clouds_cfg.move_every), 40, 7,
    )  # fmt: skip


def test_the_race_draws_more_futures_only_while_the_lead_is_unclear(monkeypatch: pytest.MonkeyPatch) -> None:
    races: list[tuple[int, int, float]] = []  # (rounds drawn, winner, its mean cost minus the best mean)
    best = _Race.best

    def recorded(self: _Race, seqs: np.ndarray) -> int:
        win = best(self, seqs)
        futures = np.concatenate(self.rounds, axis=0)
        cost = score_samples(
            self.free, futures, self.cov, self.pos, seqs, int(self.p.rollout_steps), self.p.cover_weight
        )
        mean = cost.mean(axis=1)
        se = (cost - cost[int(np.argmin(mean))]).std(axis=1) / np.sqrt(cost.shape[1])
        races.append((len(self.rounds), win, float((mean[win] - mean.min()) / max(se[win], 1e-9))))
        return win

    monkeypatch.setattr(_Race, "best", recorded)
    sc = load_scenario(REPO / "scenarios" / "study_6x6_moving.yaml")
    sim = Sim(sc, batch_size=1)
    sim.reset(seeds=[3])
    planner = SampledRolloutPlanner(n_samples=64, max_samples=512)
    planner.reset(sim)
    for _ in range(24):
        sim.step(planner.act(sim))
    rounds = [r for r, _, _ in races]
    assert max(rounds) <= 512 // 64
    assert rounds.count(1) >= 1  # clear choices: one round
    assert max(rounds) >= 2  # close ones: more futures
    # the winner is the best candidate over every future drawn, or within the race's z of it
    assert all(gap <= planner.z + 1e-9 for _, _, gap in races)
    # with the cap at one round, or no play-out work to spend beyond it, there is no race
    for capped in (
        SampledRolloutPlanner(n_samples=64, max_samples=64),
        SampledRolloutPlanner(n_samples=64, max_samples=512, max_work=1),
    ):
        races.clear()
        sim.reset(seeds=[3])
        capped.reset(sim)
        for _ in range(8):
            sim.step(capped.act(sim))
        assert {r for r, _, _ in races} == {1}
    # a candidate against itself is tied on every future: decided in one round, the first one kept
    race = _race(planner, sim)
    assert race.best(np.array([[[RIGHT]], [[RIGHT]]], dtype=np.int64)) == 0


def test_decisions_do_not_depend_on_the_batch() -> None:
    sc = load_scenario(REPO / "scenarios" / "study_6x6_moving.yaml")
    seeds = [11, 12, 13]
    together = Sim(sc, batch_size=3)
    together.reset(seeds=seeds)
    planner = SampledRolloutPlanner(max_samples=512)
    planner.reset(together)
    alone = []
    for s in seeds:
        one = Sim(sc, batch_size=1)
        one.reset(seeds=[s])
        alone.append(one)
    for _ in range(6):
        acts = planner.act(together)
        for b, one in enumerate(alone):
            a = planner.act(one)
            assert acts[b].tolist() == a[0].tolist()
            one.step(a)
        together.step(acts)
