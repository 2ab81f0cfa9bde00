"""``farmcover benchmark ...``: timings of the environments and planners (medians of repeats).

Other modules add subcommands with ``@benchmark_app.command("name")`` in :func:`register`-time imports, or
by calling ``benchmark_app.command(...)`` on :data:`benchmark_app`.
"""

from __future__ import annotations

import json

import typer

benchmark_app = typer.Typer(
    name="benchmark",
    help="Time the environments and planners (medians of repeats).",
    no_args_is_help=True,
)


@benchmark_app.command("env")
def env(
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
    repeats: int = typer.Option(3, "--repeats", min=1, help="Timed repeats per case (after a warm-up)."),
    scale: float = typer.Option(1.0, "--scale", min=0.01, help="Multiply the steps timed per repeat."),
) -> None:
    """Agent-steps/s of farmcover_v0 and of the batched VecEnv (B = 1024), with a toy dict-API reference."""
    from farmcover.benchmark.env import results_json, results_table, run_env_benchmark

    results = run_env_benchmark(repeats=repeats, scale=scale, progress=True)
    if as_json:
        typer.echo(json.dumps(results_json(results, repeats)))
    else:
        typer.echo(results_table(results))


@benchmark_app.command("planners")
def planners(
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
) -> None:
    """Timings and coverage quality of the planners on synthetic grids."""
    from farmcover.benchmark.planners import run

    run(json_out=as_json)


@benchmark_app.command("shadows")
def shadows(
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
    out: str | None = typer.Option(None, "--out", help="Folder for shadows.json and the PNG figures."),
    seeds: int = typer.Option(8, "--seeds", min=1, help="Simulated hours (seeds 0..N-1)."),
    no_tune: bool = typer.Option(False, "--no-tune", help="Skip the radius/aspect grid search."),
) -> None:
    """The wind shadow model against the HOPE-Melpitz 1 Hz pyranometer array (durations, KS statistic)."""
    from farmcover.benchmark.shadows import run

    run(out, json_out=as_json, seeds=range(seeds), do_tune=not no_tune)


def register(app: typer.Typer) -> None:
    app.add_typer(benchmark_app, name="benchmark")
