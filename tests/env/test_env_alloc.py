"""The batched VecEnv allocates no observation-sized array per step (tracemalloc over many steps)."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np

from farmcover.config import load_scenario
from farmcover.env.vector import FarmcoverVecEnv

BENCH = Path(__file__).resolve().parents[2] / "scenarios" / "bench"


def step_peak(
    B: int, steps: int = 120, scenario: Path = BENCH / "egocentric_32x32_wind.yaml", **observation: object
) -> tuple[int, int, bool]:
    """(peak bytes traced above the start while stepping, the observation batch's bytes, whether every
    returned observation array was one of the VecEnv's two kept buffers)."""
    venv = FarmcoverVecEnv(load_scenario(scenario), B, seed=0, **observation)
    venv.reset()
    acts = np.random.default_rng(0).integers(0, 5, (steps + 5, venv.num_envs))
    for a in acts[:5]:
        venv.step(a)
    kept = {id(b) for b in venv._bufs}
    owned = True
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        for a in acts[5:]:
            obs = venv.step(a)[0]
            owned &= id(obs.base if obs.base is not None else obs) in kept
        peak = tracemalloc.get_traced_memory()[1] - start
    finally:
        tracemalloc.stop()
    return peak, venv._bufs[0].nbytes, owned


def test_a_step_allocates_a_small_fraction_of_the_observations_and_reuses_their_buffers() -> None:
    small_peak, small_obs, small_owned = step_peak(8)
    big_peak, big_obs, big_owned = step_peak(128)
    assert small_owned and big_owned
    # 16 × the envs: the observations grow 16 ×, what a step allocates on top of them far less
    assert big_obs == 16 * small_obs
    assert big_peak < 0.05 * big_obs
    assert big_peak < 8 * max(small_peak, 1)


def test_a_real_field_with_transit_cells_allocates_no_cell_sized_array_per_step() -> None:
    # 35 × 25 cells, 501 of them transit (the bounding box outside the field, the holes): the observations
    # mark transit cells covered, and a fresh covered-or-transit array per step would be 128 × 875 bytes,
    # 9 % of the observations
    field = BENCH.parent / "fields_bench" / "bg_19ha_holes.yaml"
    peak, obs, owned = step_peak(128, 60, field, guidance=False)
    assert owned and obs == 128 * 2 * 10 * 11 * 11 * 4
    assert peak < 0.05 * obs


def _pz_step_peak(k: int, copy: bool, steps: int = 150) -> int:
    from farmcover import farmcover_v0

    sc = load_scenario(BENCH / "egocentric_32x32_wind.yaml")
    sc = sc.model_copy(update={"fleet": sc.fleet.model_copy(update={"count": k})})
    env = farmcover_v0.parallel_env(sc, copy=copy, infos=False)
    env.reset(seed=0)
    acts = np.random.default_rng(0).integers(0, 5, (steps + 5, k))
    dicts = [dict(zip(env.possible_agents, row.tolist(), strict=True)) for row in acts]
    for a in dicts[:5]:
        env.step(a)
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        for a in dicts[5:]:
            env.step(a)
            if not env.agents:
                env.reset()
        return tracemalloc.get_traced_memory()[1] - start
    finally:
        tracemalloc.stop()


def test_pettingzoo_without_copies_allocates_nothing_that_grows_with_the_drones() -> None:
    # one drone's observation is 10 × 11 × 11 float32 = 4,840 bytes: 14 more drones would add 68 kB
    few, many = _pz_step_peak(2, copy=False), _pz_step_peak(16, copy=False)
    assert many - few < 4_840
    # with fresh observation arrays (the default) every step allocates them all
    assert _pz_step_peak(16, copy=True) - many > 16 * 4_840 // 2


def test_pettingzoo_views_hold_the_same_observations_as_copies() -> None:
    from pettingzoo.test import parallel_api_test

    from farmcover import farmcover_v0

    path = BENCH / "egocentric_32x32_wind.yaml"
    fresh = farmcover_v0.parallel_env(path)
    views = farmcover_v0.parallel_env(path, copy=False, infos=False)
    a, _ = fresh.reset(seed=3)
    b, info = views.reset(seed=3)
    assert info == {agent: {} for agent in views.possible_agents}
    rng = np.random.default_rng(0)
    for _ in range(40):
        for agent in a:
            np.testing.assert_array_equal(a[agent], b[agent])
        act = {
            agent: int(x) for agent, x in zip(fresh.possible_agents, rng.integers(0, 5, fresh.k), strict=True)
        }
        kept = b["drone_0"]
        a, ra, *_ = fresh.step(act)
        b, rb, _, _, info = views.step(act)
        assert ra == rb and info == {agent: {} for agent in views.possible_agents}
        assert b["drone_0"] is kept  # the same view, rewritten
    parallel_api_test(farmcover_v0.parallel_env(path, copy=False, infos=False), num_cycles=30)
