"""Helpers that write small field files for the import tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).resolve().parent.parent / "data"

#: a 100 m × 100 m square near Wageningen, NL (lon, lat); about 1.0 ha
LON0, LAT0 = 5.6650, 51.9850
DLON, DLAT = 100 / (111_320 * np.cos(np.radians(LAT0))), 100 / 111_320


def square_lonlat(size_m: float = 100.0, lon0: float = LON0, lat0: float = LAT0) -> list[list[float]]:
    k = size_m / 100.0
    return [
        [lon0, lat0],
        [lon0 + k * DLON, lat0],
        [lon0 + k * DLON, lat0 + k * DLAT],
        [lon0, lat0 + k * DLAT],
        [lon0, lat0],
    ]


def write_geojson(path: Path, obj: Any) -> Path:
    path.write_text(json.dumps(obj))
    return path


def feature(coords: Any, name: str = "f", gtype: str = "Polygon") -> dict[str, Any]:
    return {
        "type": "Feature",
        "properties": {"name": name},
        "geometry": {"type": gtype, "coordinates": coords},
    }


def write_shapefile(
    folder: Path,
    polys_wkt: list[str],
    names: list[str],
    crs: str | None = "EPSG:32632",
    encoding: str | None = None,
) -> Path:
    import shapely
    from pyogrio import raw

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "fields.shp"
    geoms = shapely.to_wkb(shapely.from_wkt(polys_wkt))
    raw.write(
        path,
        geoms,
        [np.array(names, dtype=object)],
        ["name"],
        driver="ESRI Shapefile",
        geometry_type="Polygon",
        crs=crs,
        encoding=encoding,
    )
    return path
