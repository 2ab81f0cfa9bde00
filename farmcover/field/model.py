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

    @property
    def area_ha(self) -> float:
        """Geodesic area of the union of the features, hectares."""
        import shapely

        from farmcover.field.project import geodesic_area_m2

        return geodesic_area_m2(shapely.union_all([f.geometry_wgs84 for f in self.features])) / 1e4

    def geometry(self) -> Any:
        """Union of the features in the source CRS."""
        import shapely

        return shapely.union_all([f.geometry for f in self.features])

    def geometry_wgs84(self) -> Any:
        """Union of the features in WGS84 lon/lat."""
        import shapely

        return shapely.union_all([f.geometry_wgs84 for f in self.features])


def feature_name(props: dict[str, Any], index: int) -> str:
    """The feature's name from its attributes, or ``feature <index>``."""
    lower = {str(k).lower(): v for k, v in props.items()}
    for key in NAME_KEYS:
        v = lower.get(key)
        if v is not None and str(v).strip():
            return str(v).strip()
    return f"feature {index}"
