"""Straight legs: a cell path compressed into waypoints only where its heading changes, and the turn angles.

A cell path is ``int[N, 2]`` of ``[row, col]`` cells, each 4-adjacent to the one before or equal to it (a
wait). :func:`straight_legs` keeps the first cell, the last cell and every cell where the direction of
travel changes; repeated cells (waits) are merged into one. Flying straight from waypoint to waypoint
passes over every cell centre of the path, in order::

    (0,0) (0,1) (0,2) (1,2) (2,2)   ->   (0,0) (0,2) (2,2)

A path that reverses (``(0,0) (0,1) (0,0)``) keeps the reversal cell: it is a 180° turn.
:func:`mission_waypoints` also keeps the cells where the drone waits, with the number of steps it waits
there (the holds of a mission flown from a rolled-out trajectory).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def straight_legs(path: object) -> IntArray:
    """Indices into ``path`` of its waypoints: first, last, and each cell where the heading changes.

    Waits (a cell repeated) count as one cell: the index kept is that of its first occurrence in the run.

    >>> straight_legs([(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)]).tolist()
    [0, 2, 4]
    >>> straight_legs([(3, 3)]).tolist()
    [0]
    """
    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    n = cells.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    moved = np.ones(n, dtype=bool)
    moved[1:] = (np.diff(cells, axis=0) != 0).any(axis=1)
    starts = np.flatnonzero(moved)  # first index of each run of equal cells
    unique = cells[starts]
    m = unique.shape[0]
    keep = np.zeros(m, dtype=bool)
    keep[0] = keep[-1] = True
    if m > 2:
        d = np.diff(unique, axis=0)
        keep[1:-1] = (d[1:] != d[:-1]).any(axis=1)
    return starts[keep]


def mission_waypoints(path: object) -> tuple[IntArray, IntArray]:
    """Waypoints of a cell path flown as a mission, and the wait steps at each.

    A waypoint is a cell :func:`straight_legs` keeps (first, last, heading change) or a cell where the drone
    waits (stays one or more steps). Each waypoint is named by the index of its first occurrence in ``path``;
    its waits are the extra steps spent there before moving on (a hold of ``waits × step time``).

    >>> idx, waits = mission_waypoints([(0, 0), (0, 1), (0, 1), (0, 2), (1, 2)])
    >>> idx.tolist(), waits.tolist()
    ([0, 1, 3, 4], [0, 1, 0, 0])

    Returns:
        ``(index int64[M], waits int64[M])``; both empty for an empty path.
    """
    cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    n = cells.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    moved = np.ones(n, dtype=bool)
    moved[1:] = (np.diff(cells, axis=0) != 0).any(axis=1)
    starts = np.flatnonzero(moved)  # first index of each run of equal cells
    waits = np.diff(np.append(starts, n)) - 1
    keep = waits > 0
    keep[np.searchsorted(starts, straight_legs(cells))] = True
    return starts[keep].astype(np.int64), waits[keep].astype(np.int64)


def cells_to_xy(cells: IntArray, cell_size_m: float) -> FloatArray:
    """``float64[N, 2]`` ``(x east, y north)`` metres of cell centres, relative to cell ``[0, 0]``."""
    c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([c[:, 1] * cell_size_m, -c[:, 0] * cell_size_m])


def turn_angles_deg(xy: FloatArray) -> FloatArray:
    """Heading change at each interior waypoint of a polyline, degrees in ``[0, 180]``.

    ``float64[M - 2]`` for ``M`` waypoints (none for two or fewer). A zero-length leg counts as no turn.

    >>> turn_angles_deg(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])).tolist()
    [90.0, 90.0]
    """
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] < 3:
        return np.zeros(0, dtype=np.float64)
    d = np.diff(p, axis=0)
    a, b = d[:-1], d[1:]
    na, nb = np.hypot(a[:, 0], a[:, 1]), np.hypot(b[:, 0], b[:, 1])
    dot = (a * b).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.where((na > 0) & (nb > 0), dot / (na * nb), 1.0)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
