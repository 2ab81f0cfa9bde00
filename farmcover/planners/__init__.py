"""Coverage planners: pure grid algorithms and the planner policies built on them.

Pure functions (no simulator needed): :func:`stc_path`, :func:`balanced_partition`,
:func:`partition_stc_paths`. Policies (``reset(sim, env_ids)`` / ``act(sim)``) are made by name with
:func:`get_planner`; ``PLANNER_NAMES`` lists them. See docs/planners.md.
"""

from __future__ import annotations

from typing import Any

from farmcover.errors import PlanningError
from farmcover.planners.base import PlannerPolicy, Policy
from farmcover.planners.partition import balanced_partition, partition_stc_paths
from farmcover.planners.stc import stc_path

#: planner name -> (module, class), imported on first use
_REGISTRY: dict[str, tuple[str, str]] = {
    "stc": ("farmcover.planners.policies", "StcPlanner"),
    "partition-stc": ("farmcover.planners.policies", "PartitionStcPlanner"),
    "stc-replan": ("farmcover.planners.replan", "ReplanStcPlanner"),
    "longest-path": ("farmcover.planners.longest_path", "LongestPathPlanner"),
    "islands-stc": ("farmcover.planners.islands", "IslandsStcPlanner"),
    "frontier": ("farmcover.planners.frontier", "FrontierPlanner"),
    "frontier-regions": ("farmcover.planners.frontier", "RegionFrontierPlanner"),
    "frontier-rollout": ("farmcover.planners.lookahead", "LookaheadPlanner"),
    "sampled-rollout": ("farmcover.planners.sampled", "SampledRolloutPlanner"),
    "guided": ("farmcover.planners.guided", "GuidedPlanner"),
    "survey": ("farmcover.planners.survey", "SurveyPlanner"),
}
PLANNER_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def get_planner(name: str, **kwargs: Any) -> Any:
    """A new planner policy by its CLI name (see ``PLANNER_NAMES``)."""
    if name not in _REGISTRY:
        raise PlanningError(f"unknown planner {name!r}; choose one of: {', '.join(PLANNER_NAMES)}")
    import importlib

    module, cls = _REGISTRY[name]
    return getattr(importlib.import_module(module), cls)(**kwargs)


__all__ = [
    "PLANNER_NAMES",
    "PlannerPolicy",
    "Policy",
    "balanced_partition",
    "get_planner",
    "partition_stc_paths",
    "stc_path",
]
