"""Readers per format; :func:`read_source` picks one from the path (extension, then contents)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from farmcover.errors import FieldImportError
from farmcover.field.limits import check_regular_file, rmtree_quiet, safe_zip_members
from farmcover.field.model import RawSource

SUPPORTED = (
    "GeoJSON (.geojson/.json), Shapefile (.shp or .zip), KML/KMZ, ISOXML (TASKDATA.XML, folder, zip), "
    "WKT (.wkt), GeoPackage (.gpkg)"
)


def read_source(path: Path, *, layer: str | None = None) -> RawSource:
    """Read any supported field file into raw features in its own CRS."""
    from farmcover.field.readers.isoxml import find_taskdata, read_isoxml
    from farmcover.field.readers.kml import read_kml, read_kmz
    from farmcover.field.readers.ogr import read_ogr
    from farmcover.field.readers.wkt import read_wkt

    if not path.exists():
        raise FieldImportError(f"{path}: field file not found")
    check_regular_file(path)
    if path.is_dir():
        if find_taskdata(path) is not None:
            return read_isoxml(path)
        shps = sorted(path.glob("*.shp")) + sorted(path.glob("*.SHP"))
        if len(shps) == 1:
            return read_ogr(shps[0], fmt="Shapefile", layer=layer)
        raise FieldImportError(f"{path}: folder holds neither TASKDATA.XML nor exactly one .shp")
    ext = path.suffix.lower()
    if ext in (".geojson", ".json"):
        return read_ogr(path, fmt="GeoJSON", layer=layer)
    if ext == ".shp":
        return read_ogr(path, fmt="Shapefile", layer=layer)
    if ext == ".gpkg":
        return read_ogr(path, fmt="GeoPackage", layer=layer)
    if ext == ".kml":
        return read_kml(path, layer=layer)
    if ext == ".kmz":
        return read_kmz(path, layer=layer)
    if ext in (".wkt", ".txt"):
        return read_wkt(path)
    if ext == ".xml":
        return read_isoxml(path)
    if ext == ".zip":
        return _read_zip(path, layer)
    raise FieldImportError(
        f"{path}: unknown field file type {ext or '(no extension)'!r}; supported: {SUPPORTED}"
    )


def _read_zip(path: Path, layer: str | None) -> RawSource:
    from farmcover.field.limits import extract_zip
    from farmcover.field.readers.isoxml import read_isoxml
    from farmcover.field.readers.kml import read_kmz
    from farmcover.field.readers.ogr import read_ogr

    names = [i.filename for i in safe_zip_members(path) if not i.is_dir()]
    lower = [n.lower() for n in names]
    if any(n.rsplit("/", 1)[-1] == "taskdata.xml" for n in lower):
        return read_isoxml(path)
    shps = [n for n, lo in zip(names, lower, strict=True) if lo.endswith(".shp")]
    if len(shps) > 1:
        raise FieldImportError(
            f"{path}: the zip holds {len(shps)} Shapefiles ({', '.join(shps[:5])}); zip one"
        )
    if shps:
        tmp = Path(tempfile.mkdtemp(prefix="farmcover-shp-"))
        try:
            extract_zip(path, tmp)
            src = read_ogr(tmp.joinpath(*shps[0].split("/")), fmt="Shapefile", layer=layer)
        except FieldImportError as exc:
            raise FieldImportError(str(exc).replace(str(tmp), f"{path}!")) from None
        finally:
            rmtree_quiet(tmp)
        src.path = path
        return src
    if any(n.endswith(".kml") for n in lower):
        return read_kmz(path, layer=layer)
    raise FieldImportError(f"{path}: the zip holds no .shp, TASKDATA.XML or .kml")
