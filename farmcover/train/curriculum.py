"""Curriculum stages: the cloud model grows harder stage by stage (the source study's future work).

``training.curriculum`` lists stages, each with its own ``clouds`` section overriding the scenario's, e.g.
``none → static → wind → stochastic``. A stage ends when the evaluation completion rate (``eval_episodes``
episodes on held-out seeds, every ``eval_every`` steps) reaches ``completion_threshold``, or when the stage
has used ``max_timesteps`` steps; the last stage runs until the total budget is spent. Without a curriculum
the run is one stage with the scenario's own clouds.
"""

from __future__ import annotations

from dataclasses import dataclass

from farmcover.config import CloudsSection, Scenario


@dataclass(frozen=True)
class Stage:
    """One stage of a run: a name, its clouds, and when it ends."""

    index: int
    name: str
    clouds: CloudsSection
    completion_threshold: float | None
    max_timesteps: int | None
    last: bool


def stages_of(scenario: Scenario) -> list[Stage]:
    """The run's stages: the scenario's curriculum, or one stage with the scenario's clouds."""
    cur = scenario.training.curriculum
    if not cur:
        return [Stage(0, "main", scenario.clouds, None, None, True)]
    n = len(cur)
    return [
        Stage(i, s.name, s.clouds, s.completion_threshold, s.max_timesteps, i == n - 1)
        for i, s in enumerate(cur)
    ]
