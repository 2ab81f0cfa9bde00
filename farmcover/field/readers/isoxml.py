"""ISO 11783-10 (ISOXML) task data: partfield boundaries, parsed with defusedxml.

The ``isoxml`` PyPI package (0.0.x) was evaluated and not used: it binds the whole schema through xsdata
without refusing DTDs or entities, unpacks zips with ``extractall`` and no size checks, validates with
``assert`` (removed under ``python -O``) and picks the version by searching the first kilobyte for a
string. Boundaries need a small part of the standard, read here:

* each ``PFD`` (partfield; ``C`` is its designator, ``D`` its declared area in m²) is one feature;
* its ``PLN`` children of type ``A=1`` (partfield boundary; ``A=9`` mainfield when there is none) give the
  polygons, ``LSG`` rings of type ``A=1`` are exteriors and ``A=2`` interiors (holes);
  obstacle polygons (``A=3`` water, ``A=4`` building, ``A=6`` obstacle) are cut out as holes;
* ``PNT`` points carry ``C`` = latitude and ``D`` = longitude (WGS84);
* rings are closed implicitly (the standard allows omitting the closing point);
* external files: ``<XFR A="PFD00000" B="1"/>`` refers to ``PFD00000.XML`` whose root is ``XFC``;
* input is a ``TASKDATA.XML`` file, a folder holding one (or a ``TASKDATA/`` subfolder), or a zip.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from farmcover.errors import FieldImportError
from farmcover.field.limits import local_name, parse_xml, read_bytes, read_zip_member, safe_zip_members
from farmcover.field.model import RawFeature, RawSource
from farmcover.field.readers.rings import polygon, ring_array

_XFR_NAME = re.compile(r"^[A-Z]{3}[0-9A-Za-z_\-]{1,16}$")
BOUNDARY, MAINFIELD = "1", "9"
OBSTACLES = {"3": "water surface", "4": "building", "6": "obstacle"}


def find_taskdata(folder: Path) -> Path | None:
    for cand in (folder, folder / "TASKDATA"):
        if cand.is_dir():
            for p in cand.iterdir():
                if p.name.upper() == "TASKDATA.XML" and p.is_file():
                    return p
    return None


def read_isoxml(path: Path) -> RawSource:
    """Read partfields from a TASKDATA.XML file, a folder, or a zip."""
    if path.is_dir():
        td = find_taskdata(path)
        if td is None:
            raise FieldImportError(f"{path}: no TASKDATA.XML in this folder (or in its TASKDATA/ subfolder)")
        return _read_folder(td, path)
    if path.suffix.lower() == ".zip":
        return _read_zip(path)
    return _read_folder(path, path)


def _read_folder(td: Path, source: Path) -> RawSource:
    folder = td.parent
    listing = {p.name.upper(): p for p in folder.iterdir() if p.is_file()}

    def load(name: str) -> bytes | None:
        p = listing.get(name.upper())
        return read_bytes(p) if p is not None else None

    return _parse(read_bytes(td), str(td), source, load)


def _read_zip(path: Path) -> RawSource:
    infos = safe_zip_members(path)
    tds = [i for i in infos if i.filename.replace("\\", "/").rsplit("/", 1)[-1].upper() == "TASKDATA.XML"]
    if not tds:
        raise FieldImportError(f"{path}: the zip holds no TASKDATA.XML")
    td = tds[0]
    prefix = td.filename[: len(td.filename) - len("TASKDATA.XML")]
    members = {i.filename[len(prefix) :].upper(): i for i in infos if i.filename.startswith(prefix)}

    def load(name: str) -> bytes | None:
        info = members.get(name.upper())
        return read_zip_member(path, info) if info is not None else None

    return _parse(read_zip_member(path, td), f"{path}!{td.filename}", path, load)


def _float_attr(el: Any, key: str, where: str) -> float:
    raw = el.get(key)
    try:
        return float(raw)
    except (TypeError, ValueError):
        raise FieldImportError(f"{where}: PNT attribute {key}={raw!r} is not a number") from None


def _lsg_ring(lsg: Any, where: str, notes: list[str]) -> Any:
    pts = [
        (_float_attr(p, "D", where), _float_attr(p, "C", where)) for p in lsg if local_name(p.tag) == "PNT"
    ]  # D = longitude, C = latitude
    ring, why = ring_array(pts, where)
    if ring is None:
        notes.append(f"dropped a {why}")
    return ring


def _pln_polygons(pln: Any, where: str, notes: list[str]) -> list[Any]:
    import shapely

    shells: list[Any] = []
    holes: list[Any] = []
    for lsg in pln:
        if local_name(lsg.tag) != "LSG":
            continue
        kind = lsg.get("A")
        if kind not in ("1", "2"):
            continue
        ring = _lsg_ring(lsg, where, notes)
        if ring is not None:
            (shells if kind == "1" else holes).append(ring)
    if not shells:
        return []
    if len(shells) == 1:
        return [polygon(shells[0], holes)]
    # v3 "quasi multipolygon": several exteriors in one PLN; each hole goes to the shell containing it
    shell_polys = [shapely.Polygon(s) for s in shells]
    assigned: list[list[Any]] = [[] for _ in shells]
    for h in holes:
        pt = shapely.Point(h[0])
        k = next((j for j, sp in enumerate(shell_polys) if sp.covers(pt)), 0)
        assigned[k].append(h)
    return [polygon(s, hs) for s, hs in zip(shells, assigned, strict=True)]


def _parse(data: bytes, where: str, source: Path, load: Callable[[str], bytes | None]) -> RawSource:
    import shapely

    root = parse_xml(data, where)
    if local_name(root.tag) != "ISO11783_TaskData":
        raise FieldImportError(f"{where}: not ISOXML task data (root element <{local_name(root.tag)}>)")
    notes: list[str] = []
    version = root.get("VersionMajor")
    if version not in ("3", "4"):
        notes.append(f"ISOXML VersionMajor={version!r} (3 and 4 are supported); read as version 4")
    pfds = [el for el in root if local_name(el.tag) == "PFD"]
    for xfr in (el for el in root if local_name(el.tag) == "XFR"):
        name = xfr.get("A") or ""
        if not name.upper().startswith("PFD"):
            continue
        if not _XFR_NAME.match(name):
            raise FieldImportError(
                f"{where}: external file reference XFR A={name!r} is not a valid file name"
            )
        blob = load(name + ".XML")
        if blob is None:
            raise FieldImportError(f"{where}: external file {name}.XML (XFR) is missing")
        ext = parse_xml(blob, f"{where} → {name}.XML")
        if local_name(ext.tag) != "XFC":
            raise FieldImportError(
                f"{name}.XML: external file root is <{local_name(ext.tag)}>, expected <XFC>"
            )
        pfds.extend(el for el in ext if local_name(el.tag) == "PFD")

    features: list[RawFeature] = []
    for i, pfd in enumerate(pfds):
        name = pfd.get("C") or pfd.get("A") or f"partfield {i}"
        fwhere = f"{where}: partfield {name!r}"
        fnotes: list[str] = []
        plns = [p for p in pfd if local_name(p.tag) == "PLN"]
        kinds = {p.get("A") for p in plns}
        use = BOUNDARY if BOUNDARY in kinds else MAINFIELD
        polys = [poly for p in plns if p.get("A") == use for poly in _pln_polygons(p, fwhere, fnotes)]
        geom: Any
        if not polys:
            geom = None
            fnotes.append("no boundary polygon (PLN A=1)")
        else:
            geom = polys[0] if len(polys) == 1 else shapely.MultiPolygon(polys)
            cut = [
                (OBSTACLES[p.get("A")], poly)
                for p in plns
                if p.get("A") in OBSTACLES
                for poly in _pln_polygons(p, fwhere, fnotes)
            ]
            if cut:
                geom = shapely.difference(shapely.make_valid(geom), shapely.union_all([c[1] for c in cut]))
                fnotes.append(f"cut out {len(cut)} {'/'.join(sorted({c[0] for c in cut}))} polygon(s)")
        props: dict[str, Any] = {"id": pfd.get("A"), "designator": pfd.get("C")}
        if pfd.get("D"):
            with contextlib.suppress(ValueError):
                props["declared_area_ha"] = float(pfd.get("D")) / 1e4
        features.append(RawFeature(index=i, name=name, geometry=geom, properties=props, notes=fnotes))
    if not pfds:
        raise FieldImportError(f"{where}: the task data holds no partfield (PFD)")
    return RawSource(
        path=source,
        format=f"ISOXML v{version or '?'}",
        features=features,
        crs="EPSG:4326",
        notes=notes,
        default_crs="EPSG:4326",
    )
