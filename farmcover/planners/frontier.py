"""Frontier baseline: each drone heads for the nearest uncovered cell that no other drone claims.

After B. Yamauchi, "A frontier-based approach for autonomous exploration", IEEE CIRA 1997, with the
frontier taken as the uncovered cells and "nearest" measured as the earliest *arrival* under the shadow
forecast (:class:`farmcover.planners.base.Navigator`): a drone goes around a shadow or waits for it to
pass, whichever reaches a cell first, and never tries to enter a cell that will be shadowed when it gets
there. Claims: a cell another drone is heading for (or will enter at the next step) is not a candidate.
Tie-breaks among cells reached at the same step: the drone's previous target (no dithering), then a
first move that keeps its heading (straight runs), then the cell with most covered or blocked neighbours
(so no single uncovered cells are left behind as holes).

It uses no plan at all, so it adapts at once to any shadow; its weakness is the greedy order, which
leaves small pockets that cost return trips late in the episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from farmcover.planners.base import PathFollower


class FrontierPlanner(PathFollower):
    """``frontier``: nearest unclaimed uncovered cell by shadow-aware arrival time."""

    name = "frontier"

    def plan(self, sim: Any, b: int) -> list[NDArray[np.int64]]:
        return [np.zeros((0, 2), np.int64) for _ in range(sim.k)]
