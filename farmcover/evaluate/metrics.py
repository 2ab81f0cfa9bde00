"""Per-episode metrics and their aggregate (the source study's Table 4.1 quantities and more).

Definitions (one episode, ``k`` drones, ``F`` free cells):

- ``steps``: steps taken when the episode ended (``sim.t``); ``completed``: every free cell covered.
- ``lower_bound``: ``ceil((F − k) / k)``, the fewest steps in which k drones could cover F cells (each
  drone covers its start cell, then at most one new cell a step); ``ratio``: steps / lower bound.
- ``coverage``: covered fraction of the free cells at the end (at truncation for unfinished episodes).
- ``revisits``: moves onto cells already entered; ``collisions``: refused moves (boundary, blocked cell,
  shadow); ``shadow_hits``: refused moves into shadow; ``drone_collisions``: moves refused because another
  drone held the cell. All are totals over the drones.

Aggregates: step statistics (mean, min, max, population std) and the ratio use the completed episodes
only (``None`` when there are none); everything else averages all episodes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class EpisodeMetrics:
    """Outcome of one episode."""

    seed: int
    steps: int
    completed: bool
    coverage: float
    lower_bound: int
    revisits: int
    collisions: int
    shadow_hits: int
    drone_collisions: int
    reward: float
    wall_s: float

    @property
    def ratio(self) -> float:
        """Steps over the lower bound."""
        return self.steps / max(1, self.lower_bound)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ratio"] = self.ratio
        return d


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def summarize(episodes: list[EpisodeMetrics]) -> dict[str, Any]:
    """Aggregate metrics: the keys of ``farmcover evaluate --json`` (see the module docstring)."""
    n = len(episodes)
    done = [e for e in episodes if e.completed]
    steps = [float(e.steps) for e in done]
    mean = _mean(steps)
    std = math.sqrt(sum((s - mean) ** 2 for s in steps) / len(steps)) if mean is not None else None
    return {
        "episodes": n,
        "completed": len(done),
        "completion_rate": len(done) / n if n else 0.0,
        "steps_mean": mean,
        "steps_min": int(min(steps)) if steps else None,
        "steps_max": int(max(steps)) if steps else None,
        "steps_std": std,
        "lower_bound_mean": _mean([float(e.lower_bound) for e in episodes]),
        "ratio_to_lower_bound_mean": _mean([e.ratio for e in done]),
        "coverage_mean": _mean([e.coverage for e in episodes]),
        "revisits_mean": _mean([float(e.revisits) for e in episodes]),
        "collisions_mean": _mean([float(e.collisions) for e in episodes]),
        "shadow_hits_mean": _mean([float(e.shadow_hits) for e in episodes]),
        "drone_collisions_mean": _mean([float(e.drone_collisions) for e in episodes]),
        "reward_mean": _mean([e.reward for e in episodes]),
        "steps_all_mean": _mean([float(e.steps) for e in episodes]),
        "wall_s_per_episode": _mean([e.wall_s for e in episodes]),
    }
