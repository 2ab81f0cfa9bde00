"""``farmcover plan SCENARIO --out DIR``: one flyable mission per drone (see docs/missions.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import typer

if TYPE_CHECKING:
    from farmcover.export.planning import PlannedPaths
    from farmcover.flight.config import FlightSection


#: SCENARIO, and the options that go only with a field file as SCENARIO (a scenario sets them itself)
_SCENARIO_ARG = typer.Argument(
    ..., help="Scenario YAML file, or a field file (GeoJSON, Shapefile, KML/KMZ, ISOXML, WKT) to plan as is."
)
_DRONES = typer.Option(
    None, "--drones", min=1, max=256, help="With a field file: the fleet's drones (default 1)."
)
_CELL = typer.Option(
    None, "--cell-size", min=0.01, help="With a field file: the cell edge in metres (default 10)."
)
_FEATURE = typer.Option(
    None, "--feature", help="With a field file: index, name or attribute=value (default all)."
)


def plan(
    scenario: Path = _SCENARIO_ARG,
    out: Path = typer.Option(..., "--out", help="Output folder (created if missing)."),
    drones: int | None = _DRONES,
    cell_size: float | None = _CELL,
    feature: str | None = _FEATURE,
    planner: str | None = typer.Option(
        None,
        "--planner",
        help="partition-stc (default; static, shadow-free plan) or a planner rolled out for one episode.",
    ),
    policy_path: Path | None = typer.Option(
        None,
        "--policy",
        help="Fly one episode of a trained policy zip (loaded weights-only unless --trust-model).",
    ),
    trust_model: bool = typer.Option(
        False, "--trust-model", help="Load --policy with PPO.load (unpickles it: only for your own files)."
    ),
    formats: str = typer.Option(
        "plan,wpl,kml,geojson,csv,png",
        "--format",
        help="Comma-separated: plan,wpl,kml,geojson,csv,png,wpml (DJI KMZ) or all.",
    ),
    seed: int | None = typer.Option(
        None, "--seed", min=0, help="Episode seed of a rolled-out planner (evaluation.seed)."
    ),
    firmware: str = typer.Option(
        "px4", "--firmware", help="firmwareType of the .plan: px4, ardupilot, generic."
    ),
    altitude_step: float = typer.Option(
        0.0, "--altitude-step", help="Fly drone i this many metres × i higher (separation where paths cross)."
    ),
    photo_interval: float | None = typer.Option(
        None,
        "--photo-interval",
        help="WPML: a photo every M metres along the route (default one cell; 0 none).",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
) -> None:
    """Plan the field's coverage; write missions for QGroundControl, Mission Planner and Google Earth.

    SCENARIO may be a field file instead: it is planned with the defaults of a scenario (10 m cells, no
    clouds, the default fleet and flight) and --drones drones, --cell-size and --feature."""
    from farmcover.atomic import remove_stale_partials
    from farmcover.cli.terminal import markup_safe
    from farmcover.export import export_missions, summary_rows
    from farmcover.export.files import prepare_out_dir
    from farmcover.export.planning import plan_missions
    from farmcover.field import build_grid

    planner = _planner_or_policy(planner, policy_path, trust_model)
    fmts = _check_options(planner, formats, firmware, altitude_step, out)  # before any planning
    sc = _load(scenario, drones, cell_size, feature)
    grid = build_grid(sc)
    run_seed = sc.evaluation.seed if seed is None else seed
    policy = _policy(sc, policy_path, trust_model)
    missions, planned = plan_missions(
        sc,
        grid,
        planner,
        run_seed,
        altitude_step_m=altitude_step,
        photo_interval_m=photo_interval,
        policy=policy,
    )
    out_dir = prepare_out_dir(out)
    remove_stale_partials(out_dir)  # what a run killed while writing left behind
    written = export_missions(missions, out_dir, fmts, firmware=firmware)

    rows = summary_rows(missions)
    _add_transit(rows, planned, grid)
    if as_json:
        typer.echo(json.dumps(_summary(scenario, planner, sc, planned, run_seed, missions, rows, written)))
        return
    name = markup_safe(sc.display_name)  # a name like '[/bold]' is text, not rich markup
    _print_table(name, planned, rows, sc.fleet.speed_mps, written, out, missions.flight)


def _policy(sc: Any, policy_path: Path | None, trust_model: bool) -> Any:
    """The ``--policy`` to fly (weights only unless ``--trust-model``), or None."""
    if policy_path is None:
        return None
    from farmcover.train.load import LearnedPolicy

    return LearnedPolicy.from_file(
        sc, policy_path, trust_model=trust_model, deterministic=sc.evaluation.deterministic
    )


def _load(scenario: Path, drones: int | None, cell_size: float | None, feature: str | None) -> Any:
    """The scenario file, or a field file's scenario with the field-file options."""
    from farmcover.config import load_scenario

    if scenario.suffix.lower() not in (".yaml", ".yml"):
        return _scenario_of(scenario, drones, cell_size, feature)
    _only_with_a_field_file(scenario, drones, cell_size, feature)
    return load_scenario(scenario)


def _only_with_a_field_file(
    scenario: Path, drones: int | None, cell_size: float | None, feature: str | None
) -> None:
    from farmcover.errors import ScenarioError

    given = [
        name
        for name, v in (("--drones", drones), ("--cell-size", cell_size), ("--feature", feature))
        if v is not None
    ]
    if given:
        raise ScenarioError(
            f"{scenario}: {', '.join(given)}: only with a field file as SCENARIO; a scenario sets "
            "fleet.count, cell.size_m and field.feature itself"
        )


def _scenario_of(path: Path, drones: int | None, cell_size: float | None, feature: str | None) -> Any:
    """The scenario of a field file planned as is: its features, ``cell_size`` cells, ``drones`` drones."""
    from farmcover.config import scenario_from_dict
    from farmcover.errors import ScenarioError
    from farmcover.field.pipeline import parse_feature_option

    if not path.exists():
        raise ScenarioError(f"{path}: field file not found")
    field: dict[str, Any] = {"path": str(path.resolve())}
    if feature is not None:
        field["feature"] = parse_feature_option(feature)
    data = {
        "name": path.stem,
        "description": f"{path.name} planned as is: {drones or 1} drone(s), {cell_size or 10.0:g} m cells.",
        "field": field,
        "cell": {"size_m": 10.0 if cell_size is None else cell_size},
        "fleet": {"count": 1 if drones is None else drones},
    }
    return scenario_from_dict(data)


def _planner_or_policy(planner: str | None, policy_path: Path | None, trust_model: bool) -> str:
    """The plan's label: the planner (partition-stc by default), or ``policy <path>`` for ``--policy``."""
    from farmcover.errors import PlanningError

    if policy_path is not None and planner is not None:
        raise PlanningError("plan: give either --policy PATH or --planner NAME, not both")
    if trust_model and policy_path is None:
        raise PlanningError("plan: --trust-model is only read with --policy PATH")
    if policy_path is not None:
        return f"policy {policy_path}"
    return "partition-stc" if planner is None else planner


def _check_options(planner: str, formats: str, firmware: str, altitude_step: float, out: Path) -> Any:
    """The export formats asked for; bad options are refused here, before the scenario is read."""
    from farmcover.errors import ExportError
    from farmcover.export import parse_formats
    from farmcover.export.qgc import FIRMWARE
    from farmcover.planners import check_planner

    fmts = parse_formats(formats)
    if not planner.startswith("policy "):
        check_planner(planner, "--planner")
    if firmware not in FIRMWARE:
        raise ExportError(f"--firmware: unknown firmware {firmware!r} (choose from {', '.join(FIRMWARE)})")
    if altitude_step < 0:
        raise ExportError(f"--altitude-step: must be 0 or more metres (got {altitude_step:g})")
    if out.exists() and not out.is_dir():
        raise ExportError(f"{out}: --out must be a folder, but it is a file")
    return fmts


def _add_transit(rows: list[dict[str, Any]], planned: PlannedPaths, grid: Any) -> None:
    """Each drone's steps (and metres) that end over a cell with nothing to image: between the parts of a
    field, between fields."""
    for r, path in zip(rows, planned.paths, strict=True):
        p = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        r["transit_steps"] = int((~grid.free[p[1:, 0], p[1:, 1]]).sum())
        r["transit_m"] = round(r["transit_steps"] * grid.cell_size_m, 1)


def _summary(
    scenario: Path,
    planner: str,
    sc: Any,
    planned: PlannedPaths,
    run_seed: int,
    missions: Any,
    rows: list[dict[str, Any]],
    written: list[Path],
) -> dict[str, Any]:
    """The ``--json`` summary of a plan."""
    return {
        "scenario": str(scenario),
        "planner": planner,
        "mode": planned.mode,
        "seed": run_seed if planned.mode == "rollout" else None,
        "coverage": round(planned.coverage, 4),
        "altitude_m": sc.altitude_m,
        "speed_mps": sc.fleet.speed_mps,
        "airframe": missions.flight.airframe,
        "usable_wh": round(missions.flight.usable_wh, 2),
        "reserve_wh": round(missions.flight.battery_wh * missions.flight.reserve_fraction, 2),
        "swap_s": missions.flight.swap_s,
        "drones": rows,
        "files": [str(p) for p in written],
    }


def _print_table(
    name: str,
    planned: PlannedPaths,
    rows: list[dict[str, Any]],
    speed_mps: float,
    written: list[Path],
    out: Path,
    flight: FlightSection,
) -> None:
    from rich.console import Console
    from rich.table import Table

    from farmcover.export.mission import format_duration

    how = "shadow-free plan" if planned.mode == "static" else f"one episode, seed {planned.info.get('seed')}"
    altitudes = {r["altitude_m"] for r in rows}
    one_altitude = f", {next(iter(altitudes)):g} m" if len(altitudes) == 1 else ""
    table = Table(
        title=f"{name}: {planned.planner} ({how}), {speed_mps:g} m/s{one_altitude}, {flight.airframe}",
        title_justify="left",
    )
    # the altitude gets a column only when drones fly at different ones (--altitude-step)
    cols = ["drone", "waypoints", "turns", "length (m)", "altitude (m)", "flight time", "energy (Wh)"]
    cols += ["battery", "sorties", "transit (m)"]
    if one_altitude:
        cols.remove("altitude (m)")
    for col in cols:
        table.add_column(col, justify="right", no_wrap=col in ("drone", "flight time"))
    for r in rows:
        cells = [
            f"drone_{r['drone']}",
            str(r["waypoints"]),
            str(r["turns"]),
            f"{r['length_m']:,.0f}",
            f"{r['altitude_m']:g}",
            format_duration(r["flight_time_s"]),
            f"{r['energy_wh']:.1f}",
            f"{r['battery_pct']:.0f} %" + ("" if r["within_battery"] else " (over)"),
            str(r["sorties"]),
            f"{r['transit_m']:,.0f}",
        ]
        if one_altitude:
            del cells[4]
        table.add_row(*cells)
    console = Console(soft_wrap=True)
    console.print(table)
    if any(r["sorties"] > 1 for r in rows):
        console.print(_sortie_table(rows, flight))
        low = min(rows, key=lambda r: r["min_landing_wh"])
        reserve = flight.battery_wh * flight.reserve_fraction
        console.print(
            f"least energy left at a landing {low['min_landing_wh']:.2f} Wh (drone_{low['drone']}); "
            f"reserve {reserve:.2f} Wh"
        )
    longest = max((r["flight_time_s"] for r in rows), default=0.0)
    console.print(
        f"coverage {100 * planned.coverage:.1f} % of the free cells; "
        f"longest mission {format_duration(longest)}; {len(written)} file(s) in {out}"
    )
    over = [f"drone_{r['drone']}" for r in rows if not r["within_battery"]]
    if over:
        console.print(
            f"{', '.join(over)}: more than the {flight.usable_wh:.1f} Wh usable "
            f"({flight.battery_wh:g} Wh less {100 * flight.reserve_fraction:g} % reserve); "
            "split the field or add drones"
        )


def _sortie_table(rows: list[dict[str, Any]], flight: FlightSection) -> Any:
    """One row per sortie: waypoints, flight time, energy and the energy left at landing."""
    from rich.table import Table

    from farmcover.export.mission import format_duration

    reserve = flight.battery_wh * flight.reserve_fraction
    table = Table(
        title=f"sorties: {flight.battery_wh:g} Wh battery, {reserve:.2f} Wh reserve, "
        f"{format_duration(flight.swap_s)} per battery swap",
        title_justify="left",
    )
    for col in ("drone", "sortie", "waypoints", "flight time", "energy (Wh)", "landing (Wh)"):
        table.add_column(col, justify="right")
    for r in rows:
        for s in r["sortie_flights"]:
            table.add_row(
                f"drone_{r['drone']}",
                f"{s['sortie']}/{r['sorties']}",
                str(s["waypoints"]),
                format_duration(s["flight_time_s"]),
                f"{s['energy_wh']:.1f}",
                f"{s['landing_wh']:.2f}",
            )
    return table


def register(app: typer.Typer) -> None:
    app.command("plan")(plan)
