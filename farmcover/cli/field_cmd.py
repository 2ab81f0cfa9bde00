"""``farmcover field info FILE``: what a field file holds, how it was repaired, and its grid."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from farmcover.errors import FarmcoverError

field_app = typer.Typer(help="Inspect field boundary files.", no_args_is_help=True)


@field_app.command("info")
def info(
    file: Path = typer.Argument(
        ..., help="Field file: GeoJSON, Shapefile (.shp/.zip), KML/KMZ, ISOXML, WKT."
    ),
    feature: str | None = typer.Option(None, "--feature", help="Feature index, name, or attribute=value."),
    layer: str | None = typer.Option(None, "--layer", help="KML Document/Folder or GeoPackage layer."),
    cell_size: float = typer.Option(10.0, "--cell-size", help="Cell edge in metres."),
    assume_crs: str | None = typer.Option(None, "--assume-crs", help="CRS of a file that declares none."),
    crs: str | None = typer.Option(
        None, "--crs", help="Metric CRS to work in (default: UTM zone of the centroid)."
    ),
    cell_rule: str = typer.Option("centre", "--cell-rule", help="centre or fraction."),
    min_fraction: float = typer.Option(0.5, "--min-fraction", help="Threshold of the fraction rule."),
    max_cells: int = typer.Option(4_000_000, "--max-cells", help="Refuse grids larger than this."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    png: Path | None = typer.Option(None, "--png", help="Draw the field, holes and grid to this PNG."),
) -> None:
    """Features with names and areas, CRS in and out, UTM zone, cells at the cell size, repairs made."""
    from farmcover.field.pipeline import grid_from_file, parse_feature_option

    if cell_rule not in ("centre", "fraction"):
        raise FarmcoverError(f"--cell-rule {cell_rule!r}: use 'centre' or 'fraction'")
    if not 0 < min_fraction <= 1:
        raise FarmcoverError(f"--min-fraction {min_fraction}: must be in (0, 1]")
    grid = grid_from_file(
        file,
        feature=parse_feature_option(feature),
        layer=layer,
        assume_crs=assume_crs,
        crs=crs,
        cell_size_m=cell_size,
        cell_rule=cell_rule,  # type: ignore[arg-type]
        min_fraction=min_fraction,
        max_cells=max_cells,
    )
    i = grid.info
    summary: dict[str, Any] = {
        "source": i["source"],
        "format": i["format"],
        "features": i["features"],
        "dropped": i["dropped"],
        "total_area_ha": i["area_ha"],
        "sum_area_ha": round(sum(f["area_ha"] for f in i["features"]), 4),
        "area_projected_ha": i["area_projected_ha"],
        "crs_in": i["crs_in"],
        "crs": i["crs_out"],
        "utm_epsg": i["utm_epsg"],
        "cells": i["free_cells"],
        "grid": {
            "rows": i["rows"],
            "cols": i["cols"],
            "cell_size_m": cell_size,
            "cell_rule": cell_rule,
            "free": i["free_cells"],
            "blocked": i["blocked_cells"],
            "x0_m": grid.x0_m,
            "y0_m": grid.y0_m,
        },
        "repairs": i["repairs"],
        "area_change_pct": i["area_change_pct"],
        "notes": i["notes"],
    }
    if png is not None:
        from farmcover.field.plot import save_field_png

        save_field_png(grid, png)
        summary["png"] = str(png)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(f"{file}: {i['format']}, {len(i['features'])} feature(s)")
    for f in i["features"]:
        typer.echo(f"  #{f['index']:<4d} {f['name'][:40]:40s} {f['area_ha']:12.4f} ha")
        for r in f["repairs"]:
            typer.echo(f"         repaired: {r}")
    for d in i["dropped"]:
        typer.echo(f"  #{d['index']:<4d} {d['name'][:40]:40s} dropped: {d['why']}")
    zone = ""
    if i["utm_epsg"]:
        e = int(i["utm_epsg"])
        zone = f" (UTM zone {e % 100}{'N' if e < 32700 else 'S'})"
    typer.echo(
        f"  total area     {i['area_ha']:.4f} ha (geodesic), {i['area_projected_ha']:.4f} ha projected"
    )
    typer.echo(f"  crs in         {i['crs_in']}")
    typer.echo(f"  crs out        {i['crs_out']}{zone}")
    typer.echo(
        f"  cells          {i['rows']}×{i['cols']} of {cell_size:g} m ({cell_rule}): "
        f"{i['free_cells']} to cover, {i['blocked_cells']} blocked"
    )
    if i["area_change_pct"] > 0.1:
        typer.echo(f"  repair changed the area by up to {i['area_change_pct']:.2f}%")
    for n in i["notes"]:
        typer.echo(f"  note: {n}")
    if png is not None:
        typer.echo(f"  wrote {png}")


def register(app: typer.Typer) -> None:
    app.add_typer(field_app, name="field")
