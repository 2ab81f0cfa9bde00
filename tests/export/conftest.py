"""Fixtures for mission export: small anchored grids and hand-made cell paths."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from farmcover.export import MissionSet, build_missions, export_missions
from farmcover.field import FieldGrid, inline_grid

#: a field near Wageningen (NL): lon ≈ 5.66, lat ≈ 51.99, so a swapped pair is easy to spot
ORIGIN = (5.66, 51.99)


@pytest.fixture(scope="module")
def holed_grid() -> FieldGrid:
    """6 × 7 cells of 10 m with a 2-cell hole in the middle (an interior ring in the outline)."""
    return inline_grid(6, 7, blocked=[(2, 3), (3, 3)], cell_size_m=10.0, origin_lonlat=ORIGIN, name="holed")


@pytest.fixture(scope="module")
def holed_paths() -> list[np.ndarray]:
    """Two drones on the holed grid: west half (cols 0..2) and east half (cols 3..6, around the hole)."""
    west = np.array([(r, c) for r in range(6) for c in (range(3) if r % 2 == 0 else range(2, -1, -1))])
    east = np.array(
        [
            *[(0, 3), (1, 3), (1, 4), (0, 4), (0, 5), (0, 6), (1, 6), (1, 5), (2, 5), (2, 6), (3, 6), (3, 5)],
            *[(3, 4), (2, 4), (3, 4), (4, 4), (5, 4), (5, 3), (4, 3), (4, 4), (4, 5), (4, 6), (5, 6), (5, 5)],
        ]
    )
    return [west, east]


@pytest.fixture(scope="module")
def holed_plan(holed_grid: FieldGrid, holed_paths: list[np.ndarray]) -> MissionSet:
    return build_missions(holed_grid, holed_paths, altitude_m=60.0, speed_mps=8.0, name="holed")


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory, holed_plan: MissionSet) -> Path:
    """Every format of the holed plan written into a fresh folder (read-only use: shared by a module)."""
    out = tmp_path_factory.mktemp("exported") / "missions"
    export_missions(holed_plan, out)
    return out


@pytest.fixture
def qgc_sample(shared_data: Path) -> dict:
    """A mission plan saved by QGroundControl (MAVSDK's test data)."""
    return json.loads((shared_data / "missions" / "mavsdk-qgroundcontrol_sample.plan").read_text())


@pytest.fixture
def mission_planner_sample(shared_data: Path) -> str:
    """A waypoint file saved by Mission Planner (QGroundControl's test data)."""
    return (shared_data / "missions" / "qgc-MissionPlanner.waypoints.txt").read_text()
