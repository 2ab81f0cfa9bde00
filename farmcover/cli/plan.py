"""``farmcover plan SCENARIO --out DIR``: one flyable mission per drone (see docs/missions.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from farmcover.export.planning import PlannedPaths


def plan(
    scenario: Path = typer.Argument(..., help="Scenario YAML file."),
    out: Path = typer.Option(..., "--out", help="Output folder (created if missing)."),
    planner: str = typer.Option(
        "partition-stc",
        "--planner",
        help="partition-stc (static, shadow-free plan) or a planner name rolled out for one episode.",
    ),
    formats: str = typer.Option(
        "plan,wpl,kml,geojson,csv,png",
        "--format",
        help="Comma-separated: plan,wpl,kml,geojson,csv,png or all.",
    ),
    seed: int | None = typer.Option(
        None, "--seed", help="Episode seed of a rolled-out planner (evaluation.seed)."
    ),
    firmware: str = typer.Option(
        "px4", "--firmware", help="firmwareType of the .plan: px4, ardupilot, generic."
    ),
    altitude_step: float = typer.Option(
        0.0, "--altitude-step", help="Fly drone i this many metres × i higher (separation where paths cross)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
) -> None:
    """Plan the field's coverage; write missions for QGroundControl, Mission Planner and Google Earth."""
    from farmcover.config import load_scenario
    from farmcover.errors import ExportError
    from farmcover.export import export_missions, parse_formats
    from farmcover.export.files import prepare_out_dir
    from farmcover.export.planning import plan_missions
    from farmcover.export.qgc import FIRMWARE
    from farmcover.field import build_grid

    fmts = parse_formats(formats)  # bad options fail before any planning
    if firmware not in FIRMWARE:
        raise ExportError(f"--firmware: unknown firmware {firmware!r} (choose from {', '.join(FIRMWARE)})")
    if altitude_step < 0:
        raise ExportError(f"--altitude-step: must be 0 or more metres (got {altitude_step:g})")
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out}: --out must be a folder, but it is a file")
    sc = load_scenario(scenario)
    grid = build_grid(sc)
    run_seed = sc.evaluation.seed if seed is None else seed
    missions, planned = plan_missions(sc, grid, planner, run_seed, altitude_step_m=altitude_step)
    written = export_missions(missions, prepare_out_dir(out), fmts, firmware=firmware)

    rows = [
        {
            "drone": m.drone,
            "waypoints": m.n_waypoints,
            "legs": m.legs,
            "length_m": round(m.length_m, 1),
            "est_time_s": round(m.est_time_s, 1),
            "altitude_m": m.altitude_m,
        }
        for m in missions.missions
    ]
    if as_json:
        summary = {
            "scenario": str(scenario),
            "planner": planner,
            "mode": planned.mode,
            "seed": run_seed if planned.mode == "rollout" else None,
            "coverage": round(planned.coverage, 4),
            "altitude_m": sc.altitude_m,
            "speed_mps": sc.fleet.speed_mps,
            "drones": rows,
            "files": [str(p) for p in written],
        }
        typer.echo(json.dumps(summary))
        return
    _print_table(sc.display_name, planned, rows, sc.fleet.speed_mps, written, out)


def _print_table(
    name: str,
    planned: PlannedPaths,
    rows: list[dict[str, float]],
    speed_mps: float,
    written: list[Path],
    out: Path,
) -> None:
    from rich.console import Console
    from rich.table import Table

    from farmcover.export.mission import format_duration

    how = "shadow-free plan" if planned.mode == "static" else f"one episode, seed {planned.info.get('seed')}"
    table = Table(
        title=f"{name}: {planned.planner} ({how}), {speed_mps:g} m/s",
        title_justify="left",
    )
    for col in ("drone", "waypoints", "legs", "length (m)", "altitude (m)", "est. flight time"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(
            f"drone_{r['drone']}",
            str(r["waypoints"]),
            str(r["legs"]),
            f"{r['length_m']:,.0f}",
            f"{r['altitude_m']:g}",
            format_duration(r["est_time_s"]),
        )
    console = Console(soft_wrap=True)
    console.print(table)
    longest = max((r["est_time_s"] for r in rows), default=0.0)
    console.print(
        f"coverage {100 * planned.coverage:.1f} % of the free cells; "
        f"longest mission {format_duration(longest)}; {len(written)} file(s) in {out}"
    )


def register(app: typer.Typer) -> None:
    app.command("plan")(plan)
