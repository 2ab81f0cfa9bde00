"""Frontier baseline: each drone heads for the nearest uncovered cell that no other drone claims.

After B. Yamauchi, "A frontier-based approach for autonomous exploration", IEEE CIRA 1997, with the
frontier taken as the uncovered cells and "nearest" measured as the earliest *arrival* under the shadow
forecast (:class:`farmcover.planners.base.Navigator`): a drone goes around a shadow or waits for it to
pass, whichever reaches a cell first, and never tries to enter a cell that will be shadowed when it gets
there. Claims: a cell another drone is heading for (or will enter at the next step) is not a candidate.

Among the cells reached within ``slack`` (0) steps of the earliest, the goal is the one of lowest score
(:func:`_score_pick`): arrival, minus bonuses (``weights``) for the drone's previous target (2.0: no
dithering), for each covered or blocked neighbour (0.3: no single uncovered cells left behind as holes),
for a first move that keeps the heading (0.1: straight runs) and for the shadow *risk* of the cell (0.15 ×
the mean forecast probability that a moving shadow covers it over the next ``risk_horizon`` (4) steps:
cover it while it is free, or it may have to be waited for at the end). Holes count for more than the
heading: with the heading first, the drone ran straight past cells it later came back for.

It uses no plan at all, so it adapts at once to any shadow; its weakness is the greedy order, which
leaves small pockets that cost return trips late in the episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from farmcover.planners.base import UNREACHED, Navigator, PathFollower, _first_cell, _score_pick
from farmcover.sim.actions import STAY, action_towards


class _RiskNavigator(Navigator):
    """The shared navigator plus the scored goal choice of the frontier planner."""

    def __init__(self, horizon: int, risk_horizon: int, slack: int, weights: tuple[float, ...]) -> None:
        super().__init__(horizon=horizon)
        self.risk_horizon = int(risk_horizon)
        self.slack = int(slack)
        self.weights = np.asarray(weights, dtype=np.float64)
        self._risk: NDArray[np.float32] | None = None

    def prepare(self, sim: Any) -> None:
        super().prepare(sim)
        if sim.clouds_cfg.model == "none" or self.risk_horizon <= 0:
            self._risk = np.zeros((sim.B, sim.H, sim.W), dtype=np.float32)
        else:
            steps = max(1, min(self.risk_horizon, int(sim.clouds_cfg.forecast_horizon)))
            self._risk = sim.shadow_forecast(steps).sum(axis=1, dtype=np.float32) / np.float32(steps)

    def nearest(
        self,
        free: NDArray[np.bool_],
        covered: NDArray[np.bool_],
        b: int,
        pos: tuple[int, int],
        goal: NDArray[np.bool_],
        busy1: NDArray[np.bool_],
        heading: tuple[int, int] = (0, 0),
        prev: tuple[int, int] = (-1, -1),
        wall: NDArray[np.bool_] | None = None,
    ) -> tuple[int, tuple[int, int] | None, int]:
        if not goal.any():
            return STAY, None, -1
        none = np.zeros_like(goal)  # no early stop: arrivals of every cell (within slack) are needed
        gt = -1
        arr = np.zeros(free.shape, np.int32)
        for blocked in ([wall] if wall is not None and wall.any() else []) + [None]:
            arr, _ = self.arrivals(free, b, pos, none, busy1, busy=blocked)
            reach = goal & (arr != UNREACHED)
            if reach.any():
                gt = int(arr[reach].min())
                break
        if gt < 0:
            return STAY, None, -1
        assert self._risk is not None
        gr, gc = _score_pick(
            arr, goal, gt, free, covered, self._risk[b], int(pos[0]), int(pos[1]),
            int(heading[0]), int(heading[1]), int(prev[0]), int(prev[1]), self.slack, self.weights,
        )  # fmt: skip
        nr, nc, a = _first_cell(arr, int(pos[0]), int(pos[1]), gr, gc)
        act = int(action_towards(np.array(pos), np.array([nr, nc]))) if a == 1 else STAY
        return act, (gr, gc), int(arr[gr, gc])


class FrontierPlanner(PathFollower):
    """``frontier``: nearest unclaimed uncovered cell by shadow-aware arrival time, scored."""

    name = "frontier"

    def __init__(
        self,
        patience: int = 10,
        horizon: int = 32,
        risk_horizon: int = 4,
        slack: int = 0,
        weights: tuple[float, float, float, float] = (2.0, 0.1, 0.3, 0.15),
    ) -> None:
        super().__init__(patience=patience, horizon=horizon)
        self.nav = _RiskNavigator(horizon, risk_horizon, slack, weights)

    def plan(self, sim: Any, b: int) -> list[NDArray[np.int64]]:
        return [np.zeros((0, 2), np.int64) for _ in range(sim.k)]
