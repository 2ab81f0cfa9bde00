"""Rings from text coordinates (KML, ISOXML, WKT): close unclosed rings, drop degenerate ones."""

from __future__ import annotations

from typing import Any

import numpy as np


def ring_array(coords: list[tuple[float, float]] | np.ndarray) -> tuple[np.ndarray | None, str | None]:
    """``(N, 2)`` closed ring, or None with the reason when it has fewer than 3 distinct points.

    Returns:
        ``(ring, note)``: note is "closed" when the ring had to be closed, or the reason it was dropped.
    """
    arr = np.asarray(coords, dtype=np.float64).reshape(-1, 2) if len(coords) else np.zeros((0, 2))
    if arr.shape[0] and not np.isfinite(arr).all():
        return None, "non-numeric or infinite coordinates"
    if np.unique(arr, axis=0).shape[0] < 3:
        return None, f"ring with {np.unique(arr, axis=0).shape[0]} distinct point(s)"
    if not np.array_equal(arr[0], arr[-1]):
        return np.vstack([arr, arr[:1]]), "closed"
    return arr, None


def polygon(shell: np.ndarray, holes: list[np.ndarray]) -> Any:
    import shapely

    return shapely.Polygon(shell, holes)
