"""``farmcover validate SCENARIO``: check a scenario file and print a summary."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from farmcover.config import load_scenario, lower_bound_steps


def validate(
    scenario: Path = typer.Argument(..., help="Scenario YAML file."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
    no_field: bool = typer.Option(False, "--no-field", help="Check the YAML only; do not import the field."),
) -> None:
    """Validate a scenario: schema, field import and rasterisation; print a summary or the error."""
    sc = load_scenario(scenario)
    summary: dict[str, object] = {
        "scenario": str(scenario),
        "name": sc.display_name,
        "digest": sc.digest(),
        "drones": sc.fleet.count,
        "cell_size_m": round(sc.cell.cell_size_m, 4),
        "clouds": sc.clouds.model,
        "observation": sc.observation.preset,
    }
    if not no_field:
        from farmcover.field import build_grid

        grid = build_grid(sc)
        rows, cols = grid.shape
        summary.update(
            rows=rows,
            cols=cols,
            free_cells=grid.n_free,
            lower_bound_steps=lower_bound_steps(grid.n_free, sc.fleet.count),
            crs=grid.crs,
        )
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(f"{scenario}: valid")
    for key, value in summary.items():
        if key != "scenario":
            typer.echo(f"  {key:18s} {value}")


def register(app: typer.Typer) -> None:
    app.command("validate")(validate)
