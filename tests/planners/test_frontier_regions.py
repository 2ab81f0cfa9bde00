"""``frontier-regions``: balanced regions grown from the drones, the frontier rule inside each."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from farmcover.config import CloudsSection, load_scenario
from farmcover.evaluate.rollout import rollout
from farmcover.planners import PLANNER_NAMES, get_planner
from farmcover.planners.frontier import FrontierPlanner, RegionFrontierPlanner, grow_regions

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CORNERS = np.array([[0, 0], [0, 5], [5, 0], [5, 5]], dtype=np.int64)


def test_four_corners_get_the_four_quadrants() -> None:
    free = np.ones((6, 6), bool)
    lab = grow_regions(free, free, CORNERS)
    want = np.zeros((6, 6), np.int32)
    want[:3, 3:] = 1
    want[3:, :3] = 2
    want[3:, 3:] = 3
    assert (lab == want).all()


def test_regions_are_balanced_and_connected_from_a_shared_start() -> None:
    free = np.ones((5, 7), bool)
    free[2, 3] = False
    lab = grow_regions(free, free, np.array([[0, 0], [0, 0]], dtype=np.int64))
    sizes = np.bincount(lab[free], minlength=2)
    assert sizes.tolist() == [17, 17]
    assert (lab[~free] == -1).all()
    for i in range(2):
        assert ndimage.label(lab == i)[1] == 1


def test_only_todo_cells_are_assigned() -> None:
    free = np.ones((3, 4), bool)
    todo = free.copy()
    todo[:, :2] = False  # covered already: passed through, never assigned
    lab = grow_regions(free, todo, np.array([[0, 0], [2, 0]], dtype=np.int64))
    assert (lab[:, :2] == -1).all()
    assert sorted(np.bincount(lab[todo], minlength=2).tolist()) == [3, 3]


def test_quadrant_snakes_reach_the_bound_without_clouds() -> None:
    # 6×6, 4 corner drones, no obstacles: each 3×3 quadrant is an 8-step walk, 8 = ceil((36 − 4) / 4)
    # is the lower bound, so 8 is optimal; the frontier's nearest-cell Voronoi (recomputed from the
    # drones' current cells) takes 10
    sc = load_scenario(SCENARIOS / "study_6x6_moving_4drones.yaml")
    none = CloudsSection(model="none")
    (m,) = rollout(sc, get_planner("frontier-regions"), episodes=1, clouds=none)
    assert m.completed and m.steps == 8 and m.revisits == 0
    (f,) = rollout(sc, FrontierPlanner(), episodes=1, clouds=none)
    assert f.steps == 10


def test_moving_four_drones_better_than_frontier_and_deterministic() -> None:
    # seeds 0..99, forecast none (the obstacles' cells now only): frontier 13.69 steps (ratio 1.711),
    # frontier-regions 12.86 (1.608); bound 8
    sc = load_scenario(SCENARIOS / "study_6x6_moving_4drones.yaml")
    a = rollout(sc, RegionFrontierPlanner(), episodes=100)
    b = rollout(sc, RegionFrontierPlanner(), episodes=100, batch=7)
    assert all(m.completed for m in a)
    steps = np.array([m.steps for m in a])
    assert steps.tolist() == [m.steps for m in b]  # same episodes whatever the batching
    assert steps.mean() / 8 <= 1.65
    assert steps.mean() < np.mean([m.steps for m in rollout(sc, FrontierPlanner(), episodes=100)])
    assert steps.min() >= 8


def test_one_drone_is_the_frontier() -> None:
    # one drone: its region is the whole field, so the walk is the frontier's step for step
    sc = load_scenario(SCENARIOS / "study_6x6_moving.yaml")
    a = [m.steps for m in rollout(sc, RegionFrontierPlanner(), episodes=20)]
    b = [m.steps for m in rollout(sc, FrontierPlanner(), episodes=20)]
    assert a == b


def test_registered() -> None:
    assert "frontier-regions" in PLANNER_NAMES
    p = get_planner("frontier-regions")
    assert p.name == "frontier-regions" and p.regions
    assert not get_planner("frontier").regions
