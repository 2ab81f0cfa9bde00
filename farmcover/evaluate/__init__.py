"""Rollouts on fixed seeds and their metrics, for planners and trained policies alike.

:func:`rollout` plays ``episodes`` episodes of a scenario with any policy that implements
``reset(sim, env_ids)`` / ``act(sim) -> int64[B, k]`` (:class:`farmcover.planners.base.Policy`). Episode
``e`` is played by a Sim environment reset with seed ``seed + e``, so the PettingZoo env reset with the
same seed plays the same episode, and every policy and planner meets the same clouds.
:func:`summarize` aggregates the per-episode :class:`EpisodeMetrics` into the keys of
``farmcover evaluate --json``.
"""

from __future__ import annotations

from farmcover.evaluate.metrics import EpisodeMetrics, summarize
from farmcover.evaluate.rollout import rollout

__all__ = ["EpisodeMetrics", "rollout", "summarize"]
