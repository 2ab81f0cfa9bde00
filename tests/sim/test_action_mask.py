"""Action masks: a masked move is always refused, an allowed one is not refused for a reason known before
the actions are chosen, and the mask reads no random draw that has not happened."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from farmcover.config import CloudsSection, ForecastSection, load_scenario, scenario_from_dict
from farmcover.sim import Sim
from farmcover.sim.actions import DELTAS, STAY

REPO = Path(__file__).resolve().parents[2]


def _walls_and_drones(sim: Sim) -> np.ndarray:
    """The mask without shadows, written out: off the grid, a no-fly cell, a later drone's cell."""
    out = np.ones((sim.B, sim.k, 5), dtype=bool)
    for b in range(sim.B):
        for i in range(sim.k):
            for a in range(4):
                r, c = sim.pos[b, i] + DELTAS[a]
                inside = 0 <= r < sim.H and 0 <= c < sim.W
                later = any(tuple(sim.pos[b, j]) == (r, c) for j in range(i + 1, sim.k))
                out[b, i, a] = inside and bool(sim.passable[r, c]) and not later
    return out


def _cases() -> dict[str, Any]:
    fleet3 = {"count": 3, "start": [[0, 0], [0, 1], [1, 0]], "speed_mps": 10}
    blocked = [[2, 2], [2, 3], [3, 2]]
    wind = {"model": "wind", "wind_speed_mps": 9, "wind_from_deg": 240.0, "shadow_fraction": 0.4,
            "radius_m": (15, 40)}  # fmt: skip

    def grid(clouds: dict[str, Any], forecast: str) -> Any:
        return scenario_from_dict({
            "field": {"grid": {"rows": 8, "cols": 9, "blocked": blocked}}, "cell": {"size_m": 10},
            "fleet": fleet3, "clouds": clouds, "forecast": {"mode": forecast}, "episode": {"max_steps": 500},
        })  # fmt: skip

    return {
        "wind, exact model forecast": grid(wind, "model"),
        "wind, noisy forecast": grid(wind, "noisy"),
        "grid obstacles, no forecast": load_scenario(REPO / "scenarios" / "study_6x6_moving_4drones.yaml"),
        "no clouds": grid({"model": "none"}, "model"),
    }


@pytest.mark.parametrize("name", list(_cases()))
def test_masked_moves_are_refused_and_allowed_ones_are_not_for_known_reasons(name: str) -> None:
    sc = _cases()[name]
    sim = Sim(sc, batch_size=3)
    sim.reset(seeds=[1, 2, 3])
    rng = np.random.default_rng(0)
    masked_refused = masked = allowed = 0
    for _ in range(30):
        mask = sim.action_mask()
        assert mask.shape == (3, sim.k, 5) and mask[..., STAY].all()
        if not sim.forecast.exact:
            np.testing.assert_array_equal(mask, _walls_and_drones(sim))  # shadows are not known: not masked
        for b in range(3):
            for i in range(sim.k):
                for a in range(4):
                    target = tuple(sim.pos[b, i] + DELTAS[a])
                    empty = all(tuple(sim.pos[b, j]) != target for j in range(sim.k))
                    if mask[b, i, a] and not (sim.forecast.exact and empty):
                        continue
                    twin = copy.deepcopy(sim)
                    acts = np.full((3, sim.k), STAY)
                    acts[b, i] = a
                    res = twin.step(acts)
                    if mask[b, i, a]:  # certain forecast, free target, the others stay: it succeeds
                        allowed += 1
                        assert not res.collided[b, i], (name, b, i, a)
                    else:
                        masked += 1
                        masked_refused += int(res.collided[b, i])
        sim.step(rng.integers(0, 5, (3, sim.k)))
        if sim.done.any():
            sim.reset(env_ids=np.flatnonzero(sim.done))
    assert masked > 0 and masked_refused == masked
    if sim.forecast.exact:
        assert allowed > 0


def test_an_exact_forecast_masks_the_shadow_of_the_next_step() -> None:
    sc = _cases()["wind, exact model forecast"]
    sim = Sim(sc, batch_size=4)
    sim.reset(seeds=[5, 6, 7, 8])
    rng = np.random.default_rng(1)
    seen = 0
    for _ in range(60):
        mask, walls = sim.action_mask(), _walls_and_drones(sim)
        assert not (mask & ~walls).any()
        seen += int((walls & ~mask).sum())  # moves masked only for the shadow to come
        sim.step(rng.integers(0, 5, (4, sim.k)))
        if sim.done.any():
            sim.reset(env_ids=np.flatnonzero(sim.done))
    assert seen > 0


@pytest.mark.parametrize(("model", "oracle"), [("grid", False), ("wind", False), ("stochastic", False),
                                               ("grid", True)])  # fmt: skip
def test_the_mask_reads_only_the_past(model: str, oracle: bool) -> None:
    # the causality check of tests/sim/test_causality.py: a twin with every undrawn random value replaced
    if model == "grid":
        sc = load_scenario(REPO / "scenarios" / "study_6x6_moving_4drones.yaml")
    else:
        sc = load_scenario(REPO / "scenarios" / "two_drones.yaml").with_updates(
            clouds=CloudsSection(
                model=model, wind_speed_mps=8, shadow_fraction=0.3, radius_m=(20.0, 60.0), forecast_horizon=24
            )
        )
    if oracle:
        sc = sc.with_updates(forecast=ForecastSection(mode="oracle", oracle_steps=1))
    sim = Sim(sc, batch_size=1)
    sim.reset(seeds=[11])
    rng = np.random.default_rng(2)
    differ = 0
    for t in range(40):
        if sim.done[0]:
            break
        twin = copy.deepcopy(sim)
        twin.rng.perturb(500 + t)
        differ += int(not np.array_equal(sim.action_mask(), twin.action_mask()))
        sim.step(rng.integers(0, 5, (1, sim.k)))
    if oracle:
        assert differ > 0  # the labelled oracle reads the next move: the check sees it
    else:
        assert differ == 0
