"""Data passed between the stages of field import: raw features from a reader, then a repaired Field."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Names of attributes that commonly hold a field's name, tried in this order (case-insensitive).
NAME_KEYS = ("name", "field_name", "fieldname", "feldname", "title", "label", "designator", "id", "fid")


@dataclass
class RawFeature:
    """One feature as a reader found it: geometry in the source CRS, possibly invalid."""

    index: int
    name: str
    geometry: Any  # shapely geometry or None
    properties: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class RawSource:
    """Everything a reader returns: features, the declared CRS (None when the file declares none), notes."""

    path: Path
    format: str
    features: list[RawFeature]
    crs: str | None
    notes: list[str] = field(default_factory=list)
    #: CRS to use when the file declares none and no ``assume_crs`` is given (None: the CRS is required)
    default_crs: str | None = None


@dataclass
class FieldFeature:
    """A repaired polygonal feature."""

    index: int
    name: str
    geometry: Any  # shapely Polygon/MultiPolygon in the source CRS, valid, rings oriented
    geometry_wgs84: Any  # the same in WGS84 lon/lat
    area_ha: float  # geodesic area on the WGS84 ellipsoid
    properties: dict[str, Any] = field(default_factory=dict)
    repairs: list[str] = field(default_factory=list)
    #: relative area change made by repair (planar, source CRS)
    area_change: float = 0.0


@dataclass
class Field:
    """A field file read and repaired: features with names, the source CRS, and what import changed."""

    source: Path
    format: str
    crs_in: str
    features: list[FieldFeature]
    notes: list[str] = field(default_factory=list)
    #: features present in the file but dropped (empty, not polygonal, zero area), as ``(index, name, why)``
    dropped: list[tuple[int, str, str]] = field(default_factory=list)

    #: unions computed once (see :meth:`geometry`); the features are not changed after import
    _unions: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def area_ha(self) -> float:
        """Geodesic area of the union of the features (overlaps counted once), hectares."""
        from farmcover.field.project import geodesic_area_m2

        if "area_ha" not in self._unions:
            self._unions["area_ha"] = geodesic_area_m2(self.geometry_wgs84()) / 1e4
        return float(self._unions["area_ha"])

    def geometry(self) -> Any:
        """Union of the features in the source CRS."""
        if "source" not in self._unions:
            self._unions["source"] = merge_polygons([f.geometry for f in self.features])
        return self._unions["source"]

    def geometry_wgs84(self) -> Any:
        """Union of the features in WGS84 lon/lat."""
        if "wgs84" not in self._unions:
            self._unions["wgs84"] = merge_polygons([f.geometry_wgs84 for f in self.features])
        return self._unions["wgs84"]


def merge_polygons(geoms: list[Any]) -> Any:
    """Union of valid polygonal geometries, in about O(n log n) when most of them are apart.

    ``shapely.union_all`` of 10,000 disjoint squares took 1.3 s and grew faster than linearly; here only
    the groups of features that touch or overlap (found with an STR tree) are unioned, and the others are
    kept as they are: 100,000 disjoint squares merge in well under a second.

    >>> import shapely
    >>> m = merge_polygons([shapely.box(0, 0, 2, 2), shapely.box(1, 1, 3, 3), shapely.box(5, 5, 6, 6)])
    >>> m.geom_type, m.area
    ('MultiPolygon', 8.0)
    """
    import numpy as np
    import shapely

    if len(geoms) < 32:
        return shapely.union_all(geoms)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    arr = np.asarray(geoms, dtype=object)
    i, j = shapely.STRtree(arr).query(arr, predicate="intersects")
    apart = i < j
    n = len(arr)
    graph = coo_matrix((np.ones(int(apart.sum()), dtype=np.int8), (i[apart], j[apart])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    order = np.argsort(labels, kind="stable")
    groups = np.split(order, np.flatnonzero(np.diff(labels[order])) + 1)
    merged = [arr[g[0]] if len(g) == 1 else shapely.union_all(arr[g]) for g in groups]
    parts = shapely.get_parts(np.asarray(merged, dtype=object))
    parts = parts[shapely.get_type_id(parts) == 3]  # polygons only (a union of polygons holds nothing else)
    # one winding for all parts, as union_all gives: exteriors counter-clockwise
    parts = shapely.orient_polygons(parts, exterior_cw=False)
    return parts[0] if len(parts) == 1 else shapely.multipolygons(parts)


def feature_name(props: dict[str, Any], index: int) -> str:
    """The feature's name from its attributes, or ``feature <index>``."""
    lower = {str(k).lower(): v for k, v in props.items()}
    for key in NAME_KEYS:
        v = lower.get(key)
        if v is not None and str(v).strip():
            return str(v).strip()
    return f"feature {index}"
