"""GeoJSON, ESRI Shapefile and GeoPackage through pyogrio (GDAL/OGR).

GDAL's drivers are mature and fuzzed; what is added here are the checks GDAL leaves to the caller: a
Shapefile needs its ``.prj`` (or ``assume_crs``), a truncated ``.shp`` is named as such, attribute tables
without a ``.cpg`` are decoded as UTF-8 and then Latin-1, unclosed rings are closed and reported.
"""

from __future__ import annotations

import json
import struct
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from farmcover.errors import FieldImportError
from farmcover.field.limits import check_file_size, check_regular_file
from farmcover.field.model import RawFeature, RawSource, feature_name


def _read_raw(path: Path, layer: str | None, encoding: str | None) -> tuple[Any, Any, list[str]]:
    import pyogrio
    from pyogrio import raw
    from pyogrio.errors import DataLayerError, DataSourceError

    notes: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            meta, _fids, geoms, fields = raw.read(path, layer=layer, encoding=encoding)
    except UnicodeDecodeError:
        raise
    except pyogrio.errors.CRSError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown"
        where = "its .prj file" if path.suffix.lower() == ".shp" else "the file"
        raise FieldImportError(f"{path}: the coordinate system in {where} cannot be read ({first})") from None
    except (DataSourceError, DataLayerError, pyogrio.errors.FieldError, pyogrio.errors.GeometryError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        first = first.split(";")[0].replace(f"'{path}' ", "").replace(str(path), "the file")
        raise FieldImportError(f"{path}: cannot be read ({first})") from None
    except (ValueError, OSError, RuntimeError) as exc:
        raise FieldImportError(f"{path}: cannot be read ({str(exc).splitlines()[0]})") from None
    for w in caught:
        msg = str(w.message).split(".")[0]
        if "closed ring" in msg:
            continue  # reported per feature below
        notes.append(f"GDAL: {msg}")
    names = [str(n) for n in meta["fields"]]
    columns = dict(zip(names, fields, strict=False))
    meta["_columns"] = columns
    return meta, geoms, notes


def _shapefile_checks(path: Path) -> None:
    size = check_file_size(path)
    for ext in (".shx", ".dbf", ".prj", ".cpg"):  # GDAL opens these too: no FIFO may hide among them
        for cand in (path.with_suffix(ext), path.with_suffix(ext.upper())):
            check_regular_file(cand, f"Shapefile's {ext} file")
    with open(path, "rb") as fh:
        header = fh.read(100)
    if len(header) < 100:
        raise FieldImportError(
            f"{path}: truncated Shapefile ({size} bytes, shorter than the 100-byte header)"
        )
    code = struct.unpack(">i", header[0:4])[0]
    if code != 9994:
        raise FieldImportError(f"{path}: not a Shapefile (file code {code}, expected 9994)")
    declared = struct.unpack(">i", header[24:28])[0] * 2
    if size < declared:
        raise FieldImportError(
            f"{path}: truncated Shapefile: the header declares {declared:,} bytes but the file has {size:,}"
        )
    if not path.with_suffix(".shx").is_file() and not path.with_suffix(".SHX").is_file():
        raise FieldImportError(f"{path}: the Shapefile's index {path.with_suffix('.shx').name} is missing")


def _companion(path: Path, ext: str) -> Path | None:
    for cand in (path.with_suffix(ext), path.with_suffix(ext.upper())):
        if cand.is_file():
            return cand
    return None


def _dbf_ldid(path: Path) -> int:
    dbf = _companion(path, ".dbf")
    if dbf is None:
        return 0
    with open(dbf, "rb") as fh:
        head = fh.read(32)
    return head[29] if len(head) >= 30 else 0


def read_ogr(path: Path, *, fmt: str, layer: str | None = None) -> RawSource:
    """Read a GeoJSON, Shapefile or GeoPackage file into raw features (geometry in the source CRS)."""
    import shapely

    notes: list[str] = []
    declared_crs = True
    if fmt == "Shapefile":
        _shapefile_checks(path)
        if _companion(path, ".cpg") is None and _companion(path, ".dbf") is not None:
            try:
                meta, geoms, n = _read_raw(path, layer, "UTF-8")
            except UnicodeDecodeError:
                # no .cpg and not UTF-8: GDAL's reading of the DBF language id, else Latin-1
                enc = None if _dbf_ldid(path) else "latin1"
                meta, geoms, n = _read_raw(path, layer, enc)
                notes.append(
                    "attribute table has no .cpg and is not UTF-8: decoded as "
                    + ("the DBF language id says" if enc is None else "Latin-1")
                )
        else:
            meta, geoms, n = _read_raw(path, layer, None)
        if _companion(path, ".prj") is None:
            declared_crs = False
    else:
        check_file_size(path)
        try:
            meta, geoms, n = _read_raw(path, layer, None)
        except UnicodeDecodeError:
            raise FieldImportError(f"{path}: text is not UTF-8") from None
        if fmt == "GeoJSON":
            declared_crs = _geojson_declares_crs(path)
    notes.extend(n)

    crs = meta.get("crs") if declared_crs else None
    if declared_crs and crs is None:
        what = "its .prj file names" if fmt == "Shapefile" else "the file declares"
        raise FieldImportError(f"{path}: {what} a coordinate system that cannot be read")
    columns: dict[str, Any] = meta["_columns"]
    features: list[RawFeature] = []
    for i, wkb in enumerate(geoms):
        props = {k: _plain(v[i]) for k, v in columns.items()}
        name = feature_name(props, i)
        fnotes: list[str] = []
        geom = None
        if wkb is not None:
            with np.errstate(invalid="ignore"):  # NaN vertices are refused with a message by read_field
                try:
                    geom = shapely.from_wkb(wkb)
                except shapely.errors.GEOSException:
                    geom = shapely.from_wkb(wkb, on_invalid="fix")
                    fnotes.append("closed an unclosed ring")
        features.append(RawFeature(index=i, name=name, geometry=geom, properties=props, notes=fnotes))
    default = "EPSG:4326" if fmt == "GeoJSON" else None  # RFC 7946: GeoJSON is WGS84 unless it says otherwise
    return RawSource(path=path, format=fmt, features=features, crs=crs, notes=notes, default_crs=default)


def _geojson_declares_crs(path: Path) -> bool:
    """True unless the GeoJSON has no (legacy) ``crs`` member, in which case WGS84 is implied.

    GDAL reads a ``crs`` member it does not know (``EPSG:99999999``) as WGS84 without a word, so the
    member is parsed here too.

    Raises:
        FieldImportError: the member names a coordinate system that pyproj does not know.
    """
    raw = path.read_bytes()
    if b'"crs"' not in raw:
        return False
    try:
        data = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        return True
    if not isinstance(data, dict) or data.get("crs") is None:
        return False
    _check_crs_member(data["crs"], path)
    return True


def _check_crs_member(member: Any, path: Path) -> None:
    """Refuse a GeoJSON 2008 ``crs`` member whose name or code pyproj cannot resolve."""
    from farmcover.field.project import parse_crs

    props = member.get("properties") if isinstance(member, dict) else None
    kind = member.get("type") if isinstance(member, dict) else None
    if not isinstance(props, dict):
        raise FieldImportError(f"{path}: the 'crs' member {str(member)[:80]!r} is not a named CRS")
    if kind == "name" and isinstance(props.get("name"), str):
        text = props["name"]
    elif kind == "EPSG" and isinstance(props.get("code"), int | str):
        text = f"EPSG:{props['code']}"
    else:
        raise FieldImportError(
            f"{path}: the 'crs' member of type {kind!r} is not supported (give {{'type': 'name', "
            "'properties': {'name': 'EPSG:xxxx'}}, or drop it for WGS84)"
        )
    parse_crs(text, f"{path}: 'crs' member")


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float) and np.isnan(v):
        return None
    return v
