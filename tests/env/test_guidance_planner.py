"""observation.guidance_planner: guidance from any planner's next action."""

from __future__ import annotations

import numpy as np
import pytest

from farmcover.config import scenario_from_dict
from farmcover.env.guidance import NextStepGuidance, PlannerGuidance, default_guidance
from farmcover.env.observations import ObservationBuilder
from farmcover.errors import ScenarioError
from farmcover.planners import get_planner
from farmcover.sim import Sim
from farmcover.sim.actions import DELTAS


def _scenario(**observation):
    return scenario_from_dict(
        {
            "name": "g",
            "field": {"grid": {"rows": 5, "cols": 6}},
            "fleet": {"count": 2, "start": [[0, 0], [4, 5]]},
            "clouds": {"model": "grid", "count": 2, "move_every": 2},
            "observation": {"preset": "egocentric", "window": 5, "overview": 5, **observation},
        }
    )


def test_next_step_guidance_marks_the_cell_the_planner_moves_to() -> None:
    sc = _scenario(guidance_planner="frontier")
    provider = default_guidance(sc)
    assert isinstance(provider, PlannerGuidance) and isinstance(provider.planner, NextStepGuidance)
    sim = Sim(sc, batch_size=3)
    sim.reset(seeds=[0, 1, 2])
    builder = ObservationBuilder(sc, sim, guidance=provider)
    teacher = get_planner("frontier")
    teacher.reset(sim)
    for _ in range(12):
        obs = builder.build(sim)
        acts = teacher.act(sim)
        # the guidance channel (5) of the drone-centred 5×5 window holds a single 1.0 at the offset of the
        # planner's next move (the centre when it stays)
        g = obs[:, :, 5]
        assert np.all(g.reshape(3, 2, -1).sum(axis=2) == 1.0)
        for b in range(3):
            for i in range(2):
                dr, dc = DELTAS[acts[b, i]]
                r, c = sim.pos[b, i]
                if not (0 <= r + dr < sim.H and 0 <= c + dc < sim.W):
                    dr, dc = 0, 0
                assert g[b, i, 2 + dr, 2 + dc] == 1.0
        sim.step(acts)


def test_default_keeps_the_guided_planner_and_the_digest() -> None:
    plain = _scenario()
    same = _scenario(guidance_planner="guided")
    other = _scenario(guidance_planner="frontier")
    assert plain.digest() == same.digest() != other.digest()
    from farmcover.planners.guided import GuidedPlanner

    assert isinstance(default_guidance(plain).planner, GuidedPlanner)  # type: ignore[attr-defined]


def test_unknown_guidance_planner_names_the_key() -> None:
    with pytest.raises(ScenarioError, match=r"observation.*guidance_planner: unknown planner 'oracle'"):
        _scenario(guidance_planner="oracle")
