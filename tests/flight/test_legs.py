"""Straight legs: waypoints only where the heading changes, and the polyline still passes every cell."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from farmcover.flight.legs import cells_to_xy, mission_waypoints, straight_legs, turn_angles_deg

MOVES = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1), "stay": (0, 0)}


def _walk(start: tuple[int, int], moves: list[str]) -> np.ndarray:
    cells = [start]
    for m in moves:
        dr, dc = MOVES[m]
        cells.append((cells[-1][0] + dr, cells[-1][1] + dc))
    return np.array(cells, dtype=np.int64)


def _on_polyline_in_order(points: np.ndarray, poly: np.ndarray) -> bool:
    """Every point lies on the polyline, at non-decreasing arc length along it."""
    seg = np.diff(poly, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    offsets = np.concatenate([[0.0], np.cumsum(lengths)])
    last = 0.0
    for p in points:
        best = None
        for i in range(len(seg)):
            if lengths[i] == 0:
                continue
            t = float(np.dot(p - poly[i], seg[i]) / lengths[i] ** 2)
            if -1e-9 <= t <= 1 + 1e-9 and np.allclose(poly[i] + t * seg[i], p, atol=1e-9):
                s = offsets[i] + t * lengths[i]
                if s >= last - 1e-9 and (best is None or s < best):
                    best = s
        if best is None:
            if len(poly) == 1 and np.allclose(poly[0], p):
                continue
            return False
        last = best
    return True


def test_l_shape_hand_made() -> None:
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)]
    assert straight_legs(path).tolist() == [0, 2, 4]


def test_u_turn_and_reversal_are_kept() -> None:
    # east 2, south 1, west 2: two 90° corners; then a reversal east: a 180° turn at (1, 0)
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0), (1, 1)]
    idx = straight_legs(path)
    assert idx.tolist() == [0, 2, 3, 5, 6]
    xy = cells_to_xy(np.asarray(path)[idx], 10.0)
    assert turn_angles_deg(xy).tolist() == [90.0, 90.0, 180.0]


def test_waits_merge_into_one_waypoint() -> None:
    path = [(0, 0), (0, 1), (0, 1), (0, 1), (0, 2)]
    assert straight_legs(path).tolist() == [0, 4]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(list(MOVES)), min_size=0, max_size=40))
def test_polyline_passes_every_cell_centre_in_order(moves: list[str]) -> None:
    path = _walk((5, 5), moves)
    idx = straight_legs(path)
    assert idx[0] == 0
    assert (path[idx[-1]] == path[-1]).all()
    assert (np.diff(idx) > 0).all()
    poly = cells_to_xy(path[idx], 10.0)
    assert _on_polyline_in_order(cells_to_xy(path, 10.0), poly)
    # no waypoint is redundant: every interior one is a heading change
    assert (turn_angles_deg(poly) > 0).all()


def test_mission_waypoints_keep_waits_with_their_steps() -> None:
    # east, wait 2 steps at (0, 1) (no turn there), east, south: waypoints (0,0) (0,1) (0,2) (1,2)
    path = [(0, 0), (0, 1), (0, 1), (0, 1), (0, 2), (1, 2)]
    idx, waits = mission_waypoints(path)
    assert idx.tolist() == [0, 1, 4, 5]
    assert waits.tolist() == [0, 2, 0, 0]
    idx, waits = mission_waypoints([(2, 2), (2, 2), (2, 2)])
    assert (idx.tolist(), waits.tolist()) == ([0], [2])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(list(MOVES)), min_size=0, max_size=40))
def test_mission_waypoints_are_the_straight_legs_plus_the_waits(moves: list[str]) -> None:
    path = _walk((5, 5), moves)
    idx, waits = mission_waypoints(path)
    assert set(straight_legs(path).tolist()) <= set(idx.tolist())
    assert (np.diff(idx) > 0).all()
    # every step is a move or a wait at a waypoint
    assert int(waits.sum()) == len(moves) - int((np.abs(np.diff(path, axis=0)).sum(axis=1) > 0).sum())
    assert (waits[~np.isin(idx, straight_legs(path))] > 0).all()
