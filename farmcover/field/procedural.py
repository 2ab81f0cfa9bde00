"""Procedural fields: random field boundaries of a chosen shape and area, reproducible from a seed.

A field is drawn in metres around the origin of a local frame, then placed at ``origin_lonlat`` in the UTM
zone there and written in longitude/latitude, so it goes through the same import pipeline (repair,
projection, rasterisation) as a file an agronomist hands over. Shapes (``kind``):

* ``blob``: a star-shaped polygon, 24 vertices at jittered angles with radii ``exp(σ · smooth noise)``
  (three random harmonics, so the outline bulges and dents but never crosses itself);
* ``strip``: a long strip, length 4 to 10 times its width, its long sides bowed by up to a quarter of
  the width;
* ``l``: an L, a rectangle with a random corner rectangle cut out (30 to 60 % of each side);
* ``rect``: a rectangle of aspect 1 to 3.

Every shape is turned by a random heading. ``holes`` ellipses (ponds, farmyards, tree islands), each 1 to
4 % of the field, are placed inside it at least ``margin_m`` from the outline and from each other; they
become the polygon's interior rings, which a scenario treats as ``field.holes`` says (``transit`` or
``no_fly``). ``no_fly`` ellipses of the same sizes are drawn in the same way but returned apart (a power
line mast, a neighbour's buildings): a scenario lists their file under ``field.no_fly``. Last, the whole
drawing is scaled so that the field's area, holes removed, is ``area_ha`` on the plane of its UTM zone.
Everything random comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from farmcover.errors import FarmcoverError

KINDS = ("blob", "strip", "l", "rect")
#: the largest field drawn (the import's cell guard would refuse most grids of larger ones anyway)
MAX_AREA_HA = 10_000.0
#: the most holes and no-fly areas one field may hold
MAX_ZONES = 20


@dataclass
class ProceduralField:
    """A drawn field: its outline with holes, and the no-fly areas, both in lon/lat (shapely geometries)."""

    kind: str
    seed: int
    field: Any
    no_fly: list[Any] = field(default_factory=list)
    crs: str = ""
    #: area of the field (holes removed) on the plane of ``crs``, hectares
    area_ha: float = 0.0


def _outline(kind: str, rng: np.random.Generator) -> Any:
    """The shape of ``kind`` in the local frame, about 100 m across, turned by a random heading."""
    import shapely
    from shapely import affinity

    if kind == "blob":
        n = 24
        angles = np.sort((np.arange(n) + rng.uniform(-0.3, 0.3, n)) * (2 * math.pi / n))
        noise = np.zeros(n)
        for harmonic in (2, 3, 5):
            phase = rng.uniform(0, 2 * math.pi)
            noise += rng.normal(0, 1) * np.cos(harmonic * angles + phase) / harmonic
        radii = 50.0 * np.exp(0.35 * noise)
        poly = shapely.Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    elif kind == "strip":
        length = 100.0
        width = length / rng.uniform(4.0, 10.0)
        x = np.linspace(-length / 2, length / 2, 9)
        bow = rng.uniform(-0.25, 0.25) * width * (1 - (2 * x / length) ** 2)
        top = np.column_stack([x, width / 2 + bow])
        bottom = np.column_stack([x[::-1], -width / 2 + bow[::-1]])
        poly = shapely.Polygon(np.vstack([top, bottom]))
    elif kind == "l":
        w, h = 100.0, 100.0 * float(rng.uniform(0.6, 1.0))
        cw, ch = w * rng.uniform(0.3, 0.6), h * rng.uniform(0.3, 0.6)
        poly = shapely.Polygon([(0, 0), (w, 0), (w, h - ch), (w - cw, h - ch), (w - cw, h), (0, h)])
        poly = affinity.translate(poly, -w / 2, -h / 2)
    elif kind == "rect":
        w = 100.0
        poly = shapely.box(-w / 2, -w / (2 * rng.uniform(1.0, 3.0)), w / 2, w / (2 * rng.uniform(1.0, 3.0)))
    else:
        raise FarmcoverError(f"kind {kind!r}: use one of {', '.join(KINDS)}")
    return affinity.rotate(poly, float(rng.uniform(0, 180)), origin=(0, 0))


def _ellipses(
    inside: Any, taken: list[Any], count: int, margin: float, area: float, rng: np.random.Generator, what: str
) -> list[Any]:
    """``count`` ellipses of 1–4 % of ``area`` inside ``inside`` (shrunk by ``margin``), apart from
    ``taken`` and each other by ``margin``."""
    import shapely
    from shapely import affinity

    room = inside.buffer(-margin)
    out: list[Any] = []
    minx, miny, maxx, maxy = room.bounds
    for _ in range(count):
        for _attempt in range(0 if room.is_empty else 200):  # nothing left inside the margin: none fits
            a_m2 = area * rng.uniform(0.01, 0.04)
            aspect = rng.uniform(0.4, 1.0)
            a = math.sqrt(a_m2 / (math.pi * aspect))
            centre = shapely.Point(rng.uniform(minx, maxx), rng.uniform(miny, maxy))
            disc = centre.buffer(1.0, 16)
            e = affinity.rotate(affinity.scale(disc, a, a * aspect), float(rng.uniform(0, 180)))
            if room.contains(e) and all(e.distance(t) > margin for t in taken + out):
                out.append(e)
                break
        else:
            raise FarmcoverError(
                f"could not place {count} {what} of 1–4 % of the field at least {margin:g} m apart; "
                f"ask for fewer, or a larger field"
            )
    return out


def random_field(
    seed: int,
    kind: str = "blob",
    area_ha: float = 20.0,
    holes: int = 0,
    no_fly: int = 0,
    origin_lonlat: tuple[float, float] = (5.0, 52.0),
    margin_m: float = 20.0,
) -> ProceduralField:
    """Draw one field (see the module docstring); the same arguments give the same field."""
    import shapely
    from shapely import affinity

    from farmcover.field.grid import utm_epsg
    from farmcover.field.project import parse_crs, transform_geom

    if kind not in KINDS:
        raise FarmcoverError(f"kind {kind!r}: use one of {', '.join(KINDS)}")
    if not 0 < area_ha <= MAX_AREA_HA:
        raise FarmcoverError(f"area {area_ha:g} ha: must be above 0 and at most {MAX_AREA_HA:g} ha")
    if not (0 <= holes <= MAX_ZONES and 0 <= no_fly <= MAX_ZONES):
        raise FarmcoverError(f"holes {holes}, no-fly areas {no_fly}: each must be 0 to {MAX_ZONES}")
    lon, lat = origin_lonlat
    if not (-180 <= lon <= 180 and -80 <= lat <= 84):
        raise FarmcoverError(f"origin {lon:g}, {lat:g}: longitude in ±180, latitude in −80…84 (UTM)")
    rng = np.random.default_rng(int(seed))
    outline = _outline(kind, rng)
    # the drawing is about 100 m across: scale it first, so margins are metres of the real field
    scale = math.sqrt(area_ha * 10_000.0 / outline.area)
    outline = affinity.scale(outline, scale, scale, origin=(0, 0))
    pond = _ellipses(outline, [], holes, margin_m, outline.area, rng, "holes")
    fly = _ellipses(outline, pond, no_fly, margin_m, outline.area, rng, "no-fly areas")
    poly = shapely.Polygon(outline.exterior.coords, [e.exterior.coords for e in pond])
    # holes took area: scale once more so that the area to cover is area_ha
    s2 = math.sqrt(area_ha * 10_000.0 / poly.area)
    poly = affinity.scale(poly, s2, s2, origin=(0, 0))
    fly = [affinity.scale(e, s2, s2, origin=(0, 0)) for e in fly]
    epsg = utm_epsg(lon, lat)
    utm, wgs = parse_crs(f"EPSG:{epsg}"), parse_crs("EPSG:4326")
    x0, y0 = transform_geom(shapely.Point(lon, lat), wgs, utm).coords[0]
    placed = affinity.translate(poly, x0, y0)
    area = placed.area / 10_000.0
    to_ll = [shapely.geometry.polygon.orient(transform_geom(g, utm, wgs)) for g in [placed] + [
        affinity.translate(e, x0, y0) for e in fly]]  # fmt: skip
    return ProceduralField(kind, int(seed), to_ll[0], to_ll[1:], f"EPSG:{epsg}", area)


def feature_collection(geoms: list[Any], props: list[dict[str, Any]]) -> dict[str, Any]:
    """A GeoJSON FeatureCollection (RFC 7946: lon/lat, exterior rings counter-clockwise)."""
    import shapely

    feats = [
        {"type": "Feature", "properties": p, "geometry": json.loads(shapely.to_geojson(g))}
        for g, p in zip(geoms, props, strict=True)
    ]
    return {"type": "FeatureCollection", "features": feats}


def write_field(f: ProceduralField, out_dir: Path, drones: int = 2, cell_size_m: float = 10.0) -> list[Path]:
    """Write ``field.geojson``, ``no_fly.geojson`` (when there are no-fly areas) and a ``scenario.yaml``
    that flies ``drones`` drones over it, into ``out_dir`` (each file atomically); the paths written."""
    from farmcover.atomic import write_text_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    name = f"procedural-{f.kind}-{f.seed}"
    props = {"name": name, "kind": f.kind, "seed": f.seed, "area_ha": round(f.area_ha, 4)}
    written = [out_dir / "field.geojson"]
    write_text_atomic(written[0], json.dumps(feature_collection([f.field], [props])) + "\n")
    no_fly_line = ""
    if f.no_fly:
        written.append(out_dir / "no_fly.geojson")
        zones = [{"name": f"{name}-no-fly-{i}"} for i in range(len(f.no_fly))]
        write_text_atomic(written[-1], json.dumps(feature_collection(f.no_fly, zones)) + "\n")
        no_fly_line = "  no_fly: [no_fly.geojson]\n"
    scenario = (
        f"# a procedural field: farmcover field random --kind {f.kind} --seed {f.seed}\n"
        f"name: {name}\n"
        f"description: A procedural {f.kind} field of {f.area_ha:.2f} ha, {drones} drones, wind shadows.\n"
        "field:\n  path: field.geojson\n  holes: transit\n" + no_fly_line
        + f"cell:\n  size_m: {cell_size_m:g}\n"
        f"fleet:\n  count: {drones}\n"
        "clouds:\n  model: wind\n"
    )  # fmt: skip
    written.append(out_dir / "scenario.yaml")
    write_text_atomic(written[-1], scenario)
    return written
