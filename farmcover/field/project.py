"""Coordinate systems: reading the source CRS, WGS84 lon/lat, and the metric CRS the grid is built in.

All transforms use pyproj with ``always_xy=True`` (x = easting/longitude first, whatever the axis order).
By default the field is projected to the WGS84 UTM zone of its centroid (a field spanning two zones uses the
centroid's), where scale error is at most about 0.1% over a zone.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from farmcover.errors import FieldImportError
from farmcover.field.grid import utm_epsg


@lru_cache(maxsize=64)
def parse_crs(text: str, where: str = "") -> Any:
    """A pyproj CRS from user or file text (``EPSG:4326``, WKT, PROJ JSON); 3-D geographic CRSs become 2-D."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_user_input(text)
    except CRSError:
        raise FieldImportError(f"{where}{': ' if where else ''}unknown coordinate system {text!r}") from None
    if crs.is_geographic and len(crs.axis_info) == 3:
        crs = crs.to_2d()
    return crs


def crs_label(crs: Any) -> str:
    """``EPSG:xxxx`` when the CRS has an EPSG code, else its name."""
    epsg = crs.to_epsg()
    if epsg is not None:
        return f"EPSG:{epsg}"
    auth = crs.to_authority()
    return f"{auth[0]}:{auth[1]}" if auth else crs.name


@lru_cache(maxsize=64)
def transformer(src: Any, dst: Any) -> Any:
    from pyproj import Transformer

    return Transformer.from_crs(src, dst, always_xy=True)


def transform_geom(geom: Any, src: Any, dst: Any) -> Any:
    """``geom`` from CRS ``src`` to ``dst`` (both pyproj CRSs)."""
    import shapely

    if src == dst:
        return geom
    tr = transformer(src, dst)

    def fn(x: Any, y: Any) -> Any:
        return tr.transform(x, y, errcheck=True)

    try:
        return shapely.transform(geom, lambda xy: _stack(fn(xy[:, 0], xy[:, 1])))
    except Exception as exc:  # pyproj raises ProjError for points it cannot transform
        raise FieldImportError(
            f"cannot transform coordinates from {crs_label(src)} to {crs_label(dst)}: {exc}"
        ) from None


def _stack(xy: Any) -> Any:
    import numpy as np

    return np.column_stack([np.asarray(xy[0]), np.asarray(xy[1])])


def check_geographic_range(geom: Any, crs: Any, label: str) -> None:
    """Refuse lon/lat outside ±180/±90 in a geographic CRS (usually metres with a wrong or missing CRS)."""
    import shapely

    if not crs.is_geographic:
        return
    minx, miny, maxx, maxy = shapely.bounds(geom)
    if minx < -180 or maxx > 180 or miny < -90 or maxy > 90:
        raise FieldImportError(
            f"{label}: coordinates outside ±180/±90 (x {minx:.6g}…{maxx:.6g}, y {miny:.6g}…{maxy:.6g}) "
            f"in the geographic CRS {crs_label(crs)}; if the file holds projected metres, "
            "give its CRS with --assume-crs"
        )


def geodesic_area_m2(geom_wgs84: Any) -> float:
    """Area on the WGS84 ellipsoid of a lon/lat geometry, m² (holes subtracted)."""
    import shapely

    # pyproj signs each ring's area by its winding: add the parts' magnitudes, so parts wound either way
    # (a merged union keeps each feature's orientation) never cancel out
    geod = _wgs84_geod()
    parts = shapely.get_parts(geom_wgs84) if geom_wgs84.geom_type.startswith("Multi") else [geom_wgs84]
    return float(sum(abs(geod.geometry_area_perimeter(part)[0]) for part in parts))


@lru_cache(maxsize=1)
def _wgs84_geod() -> Any:
    from pyproj import Geod

    return Geod(ellps="WGS84")


def choose_crs(geom_wgs84: Any, crs: str | None) -> tuple[Any, int | None]:
    """The metric CRS to work in: ``crs`` when given (must be projected), else the centroid's UTM zone."""
    if crs is not None:
        out = parse_crs(crs, "--crs")
        if not out.is_projected:
            raise FieldImportError(f"--crs {crs}: not a projected (metric) coordinate system")
        return out, None
    lon, lat = centroid_lonlat(geom_wgs84)
    epsg = utm_epsg(lon, lat)
    return parse_crs(f"EPSG:{epsg}"), epsg


def centroid_lonlat(geom_wgs84: Any) -> tuple[float, float]:
    """Centroid of a lon/lat geometry, with longitudes unwrapped across the antimeridian.

    A field with vertices at 179.9° and −179.9° is 0.2° wide, not 359.8°: when adding 360° to the
    negative longitudes narrows the extent, the centroid is taken there and wrapped back to [−180, 180).

    >>> import shapely
    >>> ring = [(179.9, -17.0), (-179.7, -17.0), (-179.7, -16.9), (179.9, -16.9)]
    >>> [round(v, 6) for v in centroid_lonlat(shapely.Polygon(ring))]
    [-179.9, -16.95]
    """
    import numpy as np
    import shapely

    xy = shapely.get_coordinates(geom_wgs84)
    if len(xy) and (xy[:, 0] < 0).any():
        x = xy[:, 0]
        shifted = np.where(x < 0, x + 360.0, x)
        if np.ptp(shifted) < np.ptp(x):
            geom = shapely.transform(
                geom_wgs84,
                lambda a: np.column_stack([np.where(a[:, 0] < 0, a[:, 0] + 360.0, a[:, 0]), a[:, 1]]),
            )
            c = shapely.centroid(geom)
            return (float(c.x) + 180.0) % 360.0 - 180.0, float(c.y)
    c = shapely.centroid(geom_wgs84)
    return float(c.x), float(c.y)
