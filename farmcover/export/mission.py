"""From a drone's cell path to a flyable mission: turn points in lon/lat, takeoff, speed, return to launch.

A cell path is an ``int[N, 2]`` array of ``[row, col]`` cells, each 4-adjacent to the one before (or equal
to it: a drone that waits in place, e.g. for a shadow to pass). :func:`mission_from_path` keeps only the
cells where the path turns, plus the first and the last cell, so a straight run of cells becomes one leg::

    (0,0) (0,1) (0,2) (1,2) (2,2)   ->   waypoints (0,0) (0,2) (2,2), 2 legs

A cell where the drone waits ``n`` steps is kept as a waypoint with a hold of ``n`` step times
(``cell_size_m / speed_mps`` seconds each), so a rolled-out trajectory keeps its timing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from farmcover.errors import ExportError
from farmcover.field.grid import FieldGrid
from farmcover.flight.legs import mission_waypoints

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Mission:
    """One drone's mission: waypoints at the turn points of its cell path.

    Attributes:
        drone: drone index (``drone_<i>``).
        cells: ``int64[M, 2]`` waypoint cells ``[row, col]``; the first is the takeoff (launch) cell.
        lon, lat: ``float64[M]`` WGS84 waypoint coordinates (cell centres).
        hold_s: ``float64[M]`` seconds to hover at each waypoint (0 except where the path waits).
        altitude_m: flight altitude relative to the launch point (home), metres.
        speed_mps: horizontal speed, m/s.
        path_cells: number of cells in the path the mission was made from (waits removed).
        length_m: horizontal length of the survey from the first to the last waypoint, metres.
        return_m: straight-line distance from the last waypoint back to launch, metres.
    """

    drone: int
    cells: IntArray
    lon: FloatArray
    lat: FloatArray
    hold_s: FloatArray
    altitude_m: float
    speed_mps: float
    path_cells: int
    length_m: float
    return_m: float

    @property
    def n_waypoints(self) -> int:
        return int(self.cells.shape[0])

    @property
    def legs(self) -> int:
        """Straight legs flown between waypoints (the return to launch not counted)."""
        return max(0, self.n_waypoints - 1)

    @property
    def est_time_s(self) -> float:
        """Survey plus return at ``speed_mps``, plus holds; takeoff, landing and turn slow-downs excluded."""
        return (self.length_m + self.return_m) / self.speed_mps + float(self.hold_s.sum())

    @property
    def home_lonlat(self) -> tuple[float, float]:
        """Launch point: the centre of the first cell."""
        return float(self.lon[0]), float(self.lat[0])


def check_path(grid: FieldGrid, path: object, drone: int = 0) -> IntArray:
    """The path as ``int64[N, 2]``, checked: non-empty, inside the grid, on free cells, 4-connected steps.

    Raises:
        ExportError: the path breaks one of these rules (the message names the drone and the step).
    """
    cells = np.asarray(path, dtype=np.int64)
    if cells.ndim != 2 or cells.shape[1] != 2 or cells.shape[0] == 0:
        raise ExportError(f"drone {drone}: a path must be a non-empty [N, 2] array of [row, col] cells")
    rows, cols = grid.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < rows) & (cells[:, 1] >= 0) & (cells[:, 1] < cols)
    if not inside.all():
        i = int(np.argmin(inside))
        raise ExportError(
            f"drone {drone}: path cell {i} {cells[i].tolist()} lies outside the {rows}×{cols} grid"
        )
    on_free = grid.free[cells[:, 0], cells[:, 1]]
    if not on_free.all():
        i = int(np.argmin(on_free))
        raise ExportError(f"drone {drone}: path cell {i} {cells[i].tolist()} is not a free cell of the field")
    step = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    if (step > 1).any():
        i = int(np.argmax(step > 1))
        raise ExportError(
            f"drone {drone}: path steps from {cells[i].tolist()} to {cells[i + 1].tolist()}, "
            "which are not 4-adjacent"
        )
    return cells


def merge_waits(cells: IntArray) -> tuple[IntArray, IntArray]:
    """Merge repeated consecutive cells of a path.

    Returns:
        ``(unique int64[M, 2], waits int64[M])``: the path without repeats, and how many extra steps the
        drone spent on each of its cells.
    """
    moved = np.ones(cells.shape[0], dtype=bool)
    moved[1:] = (np.diff(cells, axis=0) != 0).any(axis=1)
    starts = np.flatnonzero(moved)
    ends = np.append(starts[1:], cells.shape[0])
    return cells[starts], (ends - starts - 1).astype(np.int64)


def collapse_path(cells: IntArray) -> tuple[IntArray, IntArray]:
    """Waypoint cells of a path and the wait steps at each.

    A cell is a waypoint when it is the first or last of the path, when the direction of travel changes
    there, or when the drone waits there.

    Returns:
        ``(waypoints int64[M, 2], waits int64[M])``.
    """
    index, waits = mission_waypoints(cells)
    return cells[index], waits


def mission_from_path(
    grid: FieldGrid, path: object, *, altitude_m: float, speed_mps: float, drone: int = 0
) -> Mission:
    """Build the mission of one drone from its cell path.

    Args:
        grid: the field grid; it must have a geographic reference (``grid.crs``).
        path: ``int[N, 2]`` cells ``[row, col]``, 4-adjacent or repeated (waiting) steps.
        altitude_m: flight altitude above the launch point, metres.
        speed_mps: horizontal speed, m/s.
        drone: drone index, for names and messages.

    Raises:
        ExportError: the grid has no geographic anchor, or the path is not a valid cell path.
    """
    if grid.crs is None:
        raise ExportError(
            f"{grid.name}: the grid has no geographic reference; give the inline grid an "
            "'origin_lonlat' or use a field file"
        )
    if not speed_mps > 0:
        raise ExportError(f"drone {drone}: speed_mps must be positive (got {speed_mps})")
    if not altitude_m > 0:
        raise ExportError(f"drone {drone}: altitude_m must be positive (got {altitude_m})")
    cells = check_path(grid, path, drone)
    wp, waits = collapse_path(cells)
    lon, lat = grid.cell_to_lonlat(wp[:, 0], wp[:, 1])
    s = grid.cell_size_m
    moves = int(np.abs(np.diff(wp, axis=0)).sum())
    back = (wp[-1] - wp[0]).astype(np.float64)
    return Mission(
        drone=drone,
        cells=wp,
        lon=np.atleast_1d(lon).astype(np.float64),
        lat=np.atleast_1d(lat).astype(np.float64),
        hold_s=waits.astype(np.float64) * (s / speed_mps),
        altitude_m=float(altitude_m),
        speed_mps=float(speed_mps),
        path_cells=int(cells.shape[0] - int(waits.sum())),
        length_m=moves * s,
        return_m=float(np.hypot(back[0], back[1]) * s),
    )


def format_duration(seconds: float) -> str:
    """``"42 s"``, ``"12:05 min"`` or ``"1:02:05 h"``."""
    s = round(seconds)
    if s < 120:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60}:{s % 60:02d} min"
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d} h"
