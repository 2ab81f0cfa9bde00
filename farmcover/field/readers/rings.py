"""Rings from text coordinates (KML, ISOXML, WKT): close unclosed rings, drop degenerate ones."""

from __future__ import annotations

from typing import Any

import numpy as np

from farmcover.errors import FieldImportError


def check_finite(coords: Any, where: str) -> None:
    """Refuse a NaN or infinite coordinate: dropping the vertex would silently change the field's area.

    Args:
        coords: ``(N, 2)`` (or ``(N, 3)``) array of coordinates.
        where: the file and feature, for the message.

    Raises:
        FieldImportError: naming the first bad vertex (0-based, in the order the file lists them).
    """
    arr = np.asarray(coords, dtype=np.float64)
    bad = ~np.isfinite(arr).all(axis=1) if arr.ndim == 2 else np.zeros(0, dtype=bool)
    if bad.any():
        i = int(np.argmax(bad))
        shown = ", ".join(f"{v:g}" for v in arr[i])
        raise FieldImportError(
            f"{where}: vertex {i} ({shown}) is not a finite number; "
            f"{int(bad.sum())} non-finite coordinate(s) in all, refused instead of dropped"
        )


def ring_array(
    coords: list[tuple[float, float]] | np.ndarray, where: str = "ring"
) -> tuple[np.ndarray | None, str | None]:
    """``(N, 2)`` closed ring, or None with the reason when it has fewer than 3 distinct points.

    Returns:
        ``(ring, note)``: note is "closed" when the ring had to be closed, or the reason it was dropped.

    Raises:
        FieldImportError: a coordinate is NaN or infinite (see :func:`check_finite`).
    """
    arr = np.asarray(coords, dtype=np.float64).reshape(-1, 2) if len(coords) else np.zeros((0, 2))
    check_finite(arr, where)
    if np.unique(arr, axis=0).shape[0] < 3:
        return None, f"ring with {np.unique(arr, axis=0).shape[0]} distinct point(s)"
    if not np.array_equal(arr[0], arr[-1]):
        return np.vstack([arr, arr[:1]]), "closed"
    return arr, None


def polygon(shell: np.ndarray, holes: list[np.ndarray]) -> Any:
    import shapely

    return shapely.Polygon(shell, holes)
