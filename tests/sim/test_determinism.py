"""Same seeds and actions give the same trajectory, whatever the batch size and the batch neighbours."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from farmcover.config import scenario_from_dict
from farmcover.sim import Sim

MODELS: list[dict[str, Any]] = [
    {"model": "grid", "count": 4, "move_every": 2},
    {
        "model": "wind",
        "wind_speed_mps": 6,
        "wind_from_deg": 300,
        "shadow_fraction": 0.3,
        "radius_m": [20, 50],
    },
    {
        "model": "stochastic",
        "wind_speed_mps": 6,
        "shadow_fraction": 0.3,
        "radius_m": [20, 50],
        "drift_mps": 2,
    },
]


def make(clouds: dict[str, Any], batch: int) -> Sim:
    sc = scenario_from_dict(
        {
            "field": {"grid": {"rows": 7, "cols": 6, "blocked": [[3, 3]]}},
            "fleet": {"count": 2},
            "clouds": clouds,
            "episode": {"max_steps": 60},
        }
    )
    return Sim(sc, batch_size=batch)


def trajectory(sim: Sim, actions: np.ndarray, seeds: list[int], watch: int) -> list[tuple[Any, ...]]:
    sim.reset(seeds=seeds)
    rows = []
    for a in actions:
        out = sim.step(a)
        rows.append(
            (
                sim.pos[watch].tobytes(), sim.shadow[watch].tobytes(), sim.covered[watch].tobytes(),
                out.rewards[watch].tobytes(), bool(out.terminated[watch]), bool(out.truncated[watch]),
            )
        )  # fmt: skip
        sim.reset(env_ids=np.flatnonzero(sim.done))  # auto-reset continues each env's own stream
    return rows


@pytest.mark.parametrize("clouds", MODELS, ids=[m["model"] for m in MODELS])
def test_500_steps_identical_across_sims_and_batch_sizes(clouds: dict[str, Any]) -> None:
    steps, B = 500, 8
    acts8 = np.random.default_rng(11).integers(0, 5, size=(steps, B, 2))
    seeds = [100 + b for b in range(B)]
    a = trajectory(make(clouds, B), acts8, seeds, watch=5)
    b = trajectory(make(clouds, B), acts8, seeds, watch=5)
    assert a == b
    # env 5 of the batch of 8 plays exactly what a lone env with the same seed and actions plays
    lone = trajectory(make(clouds, 1), acts8[:, 5:6], [105], watch=0)
    assert lone == a
    # and the other envs of the batch do not matter: other seeds and actions around env 5
    acts_other = np.random.default_rng(12).integers(0, 5, size=(steps, B, 2))
    acts_other[:, 5] = acts8[:, 5]
    mixed = trajectory(make(clouds, B), acts_other, [7] * 5 + [105] + [9] * 2, watch=5)
    assert mixed == a
    # several episodes were played, and the shadow did change
    assert sum(r[5] for r in a) >= 3
    assert len({r[1] for r in a}) > 10


def test_different_seeds_differ_and_unseeded_reset_continues_the_stream() -> None:
    sim = make(MODELS[0], 2)
    sim.reset(seeds=[1, 2])
    assert not np.array_equal(sim.clouds.cells[0], sim.clouds.cells[1])  # type: ignore[attr-defined]
    sim.reset(seeds=[1, 1])
    first = sim.clouds.cells.copy()  # type: ignore[attr-defined]
    assert np.array_equal(first[0], first[1])
    sim.reset(env_ids=[0])  # no seed: the stream goes on, a new layout
    sim.reset(seeds=[1], env_ids=[1])  # the same seed again: the same layout as before
    assert np.array_equal(sim.clouds.cells[1], first[1])  # type: ignore[attr-defined]
    assert not np.array_equal(sim.clouds.cells[0], first[0])  # type: ignore[attr-defined]
