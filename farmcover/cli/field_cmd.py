"""``farmcover field info FILE``: what a field file holds, how it was repaired, and its grid; ``farmcover
field random --out DIR``: a procedural field with a scenario that flies it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from farmcover.errors import FarmcoverError

field_app = typer.Typer(help="Inspect field boundary files, or draw random ones.", no_args_is_help=True)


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
    """Features with names and areas, CRS in and out, UTM zone, cells at the cell size, repairs made.

    Every readable file is described; when its features do not fit one grid at the cell size, the grid
    part says why and which cell size would fit (select one feature with --feature to rasterise it).
    """
    from farmcover.atomic import check_writable
    from farmcover.field.describe import describe_file
    from farmcover.field.pipeline import parse_feature_option

    if cell_rule not in ("centre", "fraction"):
        raise FarmcoverError(f"--cell-rule {cell_rule!r}: use 'centre' or 'fraction'")
    if not 0 < min_fraction <= 1:
        raise FarmcoverError(f"--min-fraction {min_fraction}: must be in (0, 1]")
    if png is not None:
        check_writable(png, "--png file")
    described = describe_file(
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
    summary = described.summary
    if png is not None:
        if described.grid is None:
            fit = summary["no_grid"]["fits_cell_size_m"]
            raise FarmcoverError(
                f"--png {png}: {summary['no_grid']['reason']}; draw it with --cell-size {fit:g} "
                "or one feature with --feature"
            )
        from farmcover.field.plot import save_field_png

        save_field_png(described.grid, png)
        summary["png"] = str(png)
    if as_json:
        typer.echo(json.dumps(summary))
        return
    _print_text(file, summary, cell_size, cell_rule)


def _print_text(file: Path, i: dict[str, Any], cell_size: float, cell_rule: str) -> None:
    from farmcover.cli.terminal import plain

    typer.echo(f"{plain(file)}: {i['format']}, {len(i['features'])} feature(s)")
    for f in i["features"]:
        typer.echo(f"  #{f['index']:<4d} {plain(f['name'])[:40]:40s} {f['area_ha']:12.4f} ha")
        for r in f["repairs"]:
            typer.echo(f"         repaired: {plain(r)}")
    for d in i["dropped"]:
        typer.echo(f"  #{d['index']:<4d} {plain(d['name'])[:40]:40s} dropped: {plain(d['why'])}")
    zone = ""
    if i["utm_epsg"]:
        e = int(i["utm_epsg"])
        zone = f" (UTM zone {e % 100}{'N' if e < 32700 else 'S'})"
    typer.echo(
        f"  total area     {i['total_area_ha']:.4f} ha (geodesic, overlaps merged), "
        f"{i['area_projected_ha']:.4f} ha projected"
    )
    if len(i["features"]) > 1:
        typer.echo(f"  sum of areas   {i['sum_area_ha']:.4f} ha")
    typer.echo(f"  crs in         {i['crs_in']}")
    typer.echo(f"  crs out        {i['crs']}{zone}")
    g = i["grid"]
    if g is None:
        ng = i["no_grid"]
        typer.echo(
            f"  cells          no grid: {ng['reason']}; cells of {ng['fits_cell_size_m']:g} m would fit "
            "(--cell-size), or select one feature with --feature"
        )
    else:
        typer.echo(
            f"  cells          {g['rows']}×{g['cols']} of {cell_size:g} m ({cell_rule}): "
            f"{g['free']} to cover, {g['transit']} transit, {g['blocked']} no-fly"
        )
    if i["area_change_pct"] > 0.1:
        typer.echo(f"  repair changed the area by up to {i['area_change_pct']:.2f}%")
    for n in i["notes"]:
        typer.echo(f"  note: {plain(n)}")
    if "png" in i:
        typer.echo(f"  wrote {plain(i['png'])}")


@field_app.command("random")
def random_cmd(
    out: Path = typer.Option(..., "--out", help="Folder for field.geojson, no_fly.geojson, scenario.yaml."),
    kind: str = typer.Option("blob", "--kind", help="blob, strip, l or rect."),
    seed: int = typer.Option(0, "--seed", help="The same seed and options give the same field."),
    area_ha: float = typer.Option(20.0, "--area-ha", help="Area to cover, holes removed (hectares)."),
    holes: int = typer.Option(0, "--holes", min=0, help="Holes in the field (ponds, farmyards)."),
    no_fly: int = typer.Option(0, "--no-fly", min=0, help="No-fly areas inside the field (own file)."),
    origin: str = typer.Option("5.0,52.0", "--origin", help="Where the field lies: LON,LAT in degrees."),
    drones: int = typer.Option(2, "--drones", min=1, max=256, help="fleet.count of the scenario written."),
    cell_size: float = typer.Option(10.0, "--cell-size", min=0.1, help="cell.size_m of the scenario."),
    png: Path | None = typer.Option(None, "--png", help="Also draw the scenario's grid to this PNG."),
) -> None:
    """Draw a random field of a chosen shape and area and write it with a scenario that flies it.

    The field is a GeoJSON polygon in lon/lat (holes as interior rings), the no-fly areas a second
    GeoJSON file, and scenario.yaml refers to both (farmcover.field.procedural)."""
    from farmcover.atomic import check_writable
    from farmcover.field.procedural import random_field, write_field

    try:
        lon, lat = (float(v) for v in origin.split(","))
    except ValueError:
        raise FarmcoverError(f"--origin {origin!r}: give LON,LAT in degrees, e.g. 5.0,52.0") from None
    if out.exists() and not out.is_dir():
        raise FarmcoverError(f"--out {out}: exists and is not a folder")
    if png is not None and png.parent.resolve() != out.resolve():  # one inside --out: checked once it exists
        check_writable(png, "--png file")
    drawn = random_field(seed, kind, area_ha, holes, no_fly, (lon, lat))
    written = write_field(drawn, out, drones=drones, cell_size_m=cell_size)
    for path in written:
        typer.echo(f"wrote {path}")
    typer.echo(
        f"{drawn.kind} field, seed {drawn.seed}: {drawn.area_ha:.2f} ha in {drawn.crs}, "
        f"{len(drawn.field.interiors)} hole(s), {len(drawn.no_fly)} no-fly area(s)"
    )
    if png is not None:
        from farmcover.config import load_scenario
        from farmcover.field import build_grid
        from farmcover.field.plot import save_field_png

        check_writable(png, "--png file")
        save_field_png(build_grid(load_scenario(written[-1])), png)
        typer.echo(f"wrote {png}")


def register(app: typer.Typer) -> None:
    app.add_typer(field_app, name="field")
