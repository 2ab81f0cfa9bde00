"""KML and KMZ (Google Earth) polygons, parsed with defusedxml.

GDAL's KML driver skips ``MultiGeometry`` members and offers no protection against entity expansion of
its own, and libkml is not part of the pyogrio wheels; KML's polygon subset is small, so it is read here:
every ``Placemark`` with ``Polygon`` (also inside ``MultiGeometry``), ``outerBoundaryIs`` and
``innerBoundaryIs`` rings, ``lon,lat[,alt]`` tuples. Unclosed rings are closed and reported.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from farmcover.errors import FieldImportError
from farmcover.field.limits import local_name, parse_xml, read_bytes, read_zip_member, safe_zip_members
from farmcover.field.model import RawFeature, RawSource
from farmcover.field.readers.rings import polygon, ring_array

_COMMA_SPACE = re.compile(r"\s*,\s*")


def read_kmz(path: Path, *, layer: str | None = None) -> RawSource:
    """A KMZ: the zip is size-checked, then its main ``.kml`` (``doc.kml`` or the first one) is read."""
    infos = safe_zip_members(path)
    kmls = [i for i in infos if i.filename.lower().endswith(".kml") and not i.is_dir()]
    if not kmls:
        raise FieldImportError(f"{path}: the KMZ holds no .kml document")
    main = next((i for i in kmls if i.filename.lower() == "doc.kml"), kmls[0])
    data = read_zip_member(path, main)
    src = _read_kml_bytes(data, f"{path}!{main.filename}", path, layer)
    src.format = "KMZ"
    return src


def read_kml(path: Path, *, layer: str | None = None) -> RawSource:
    return _read_kml_bytes(read_bytes(path), str(path), path, layer)


def _children(el: Any, name: str) -> list[Any]:
    return [c for c in el if local_name(c.tag) == name]


def _text_of(el: Any, name: str) -> str | None:
    for c in el:
        if local_name(c.tag) == name:
            return (c.text or "").strip()
    return None


def _parse_coords(text: str, where: str) -> list[tuple[float, float]]:
    out = []
    for tup in _COMMA_SPACE.sub(",", text.strip()).split():
        parts = tup.split(",")
        try:
            lon, lat = float(parts[0]), float(parts[1])
        except (ValueError, IndexError):
            raise FieldImportError(
                f"{where}: bad KML coordinate {tup[:40]!r} (expected lon,lat[,alt])"
            ) from None
        out.append((lon, lat))
    return out


def _ring(boundary: Any, where: str, notes: list[str]) -> np.ndarray | None:
    for lr in boundary.iter():
        if local_name(lr.tag) == "LinearRing":
            coords = _parse_coords(_text_of(lr, "coordinates") or "", where)
            ring, why = ring_array(coords, where)
            if why == "closed":
                notes.append("closed an unclosed ring")
            elif why is not None:
                notes.append(f"dropped a {why}")
            return ring
    return None


def _polygons(el: Any, where: str, notes: list[str], kinds: set[str]) -> list[Any]:
    polys: list[Any] = []
    for node in el.iter():
        tag = local_name(node.tag)
        if tag in ("Point", "LineString", "Model", "Track"):
            kinds.add(tag)
        if tag != "Polygon":
            continue
        kinds.add("Polygon")
        outer = _children(node, "outerBoundaryIs")
        shell = _ring(outer[0], where, notes) if outer else None
        if shell is None:
            continue
        holes = [h for b in _children(node, "innerBoundaryIs") if (h := _ring(b, where, notes)) is not None]
        polys.append(polygon(shell, holes))
    return polys


def _read_kml_bytes(data: bytes, where: str, path: Path, layer: str | None) -> RawSource:
    import shapely

    root = parse_xml(data, where)
    if local_name(root.tag) != "kml":
        raise FieldImportError(f"{where}: not a KML document (root element <{local_name(root.tag)}>)")
    features: list[RawFeature] = []
    layers_seen: list[str] = []

    def walk(el: Any, containers: list[str]) -> None:
        for child in el:
            tag = local_name(child.tag)
            if tag in ("Document", "Folder"):
                name = _text_of(child, "name") or ""
                if name:
                    layers_seen.append(name)
                walk(child, [*containers, name])
            elif tag == "Placemark":
                if layer is not None and layer not in containers:
                    continue
                idx = len(features)
                name = _text_of(child, "name") or f"feature {idx}"
                notes: list[str] = []
                kinds: set[str] = set()
                polys = _polygons(child, f"{where}: placemark {name!r}", notes, kinds)
                if not kinds:
                    continue  # a placemark without geometry (a label, a style holder)
                geom: Any = None
                if polys:
                    geom = polys[0] if len(polys) == 1 else shapely.MultiPolygon(polys)
                elif kinds:
                    geom = shapely.GeometryCollection()
                    notes.append(f"not polygonal ({', '.join(sorted(kinds))})")
                props = {"name": name, "layer": containers[-1] if containers else ""}
                desc = _text_of(child, "description")
                if desc:
                    props["description"] = desc
                features.append(
                    RawFeature(index=idx, name=name, geometry=geom, properties=props, notes=notes)
                )

    walk(root, [])
    if layer is not None and layer not in layers_seen:
        shown = ", ".join(repr(x) for x in layers_seen[:10]) or "none"
        raise FieldImportError(f"{where}: no Document or Folder named {layer!r} (layers: {shown})")
    return RawSource(path=path, format="KML", features=features, crs="EPSG:4326", default_crs="EPSG:4326")
