"""``farmcover train SCENARIO``: train the shared PPO policy into a run folder (see docs/training.md)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from farmcover.config import load_scenario


def train(
    scenario: Path = typer.Argument(..., help="Scenario YAML file."),
    out: Path | None = typer.Option(None, "--out", help="Run folder (default runs/<scenario stem>)."),
    timesteps: int | None = typer.Option(
        None, "--timesteps", min=1, help="Total agent-steps (training.timesteps)."
    ),
    quick: bool = typer.Option(False, "--quick", help="Use the short budget training.quick_timesteps."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Seed (training.seed)."),
    resume: bool = typer.Option(
        False, "--resume", help="Continue from the newest checkpoint in --out that loads."
    ),
    vec: str | None = typer.Option(
        None, "--vec", help="native (batched VecEnv) or supersuit (PettingZoo route)."
    ),
    no_progress: bool = typer.Option(
        False, "--no-progress", help="No progress (neither bars nor periodic lines)."
    ),
    progress_every: float = typer.Option(
        15.0,
        "--progress-every",
        min=0.1,
        help="Seconds between progress lines when stdout or stderr is not a terminal.",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the run summary as one JSON object."),
) -> None:
    """Train one PPO policy shared by all drones; checkpoints, metrics and the final model go to --out."""
    from farmcover.errors import ScenarioError
    from farmcover.train import TrainingInterrupted
    from farmcover.train import train as run_training
    from farmcover.train.progress import Progress

    if vec not in (None, "native", "supersuit"):
        raise ScenarioError(f"--vec: expected 'native' or 'supersuit' (got {vec!r})")
    sc = load_scenario(scenario)
    run_dir = out if out is not None else Path("runs") / scenario.stem
    try:
        result = run_training(
            sc,
            run_dir,
            timesteps=timesteps,
            quick=quick,
            seed=seed,
            resume=resume,
            vec=vec,  # type: ignore[arg-type]
            progress=Progress(enabled=not no_progress, interval_s=progress_every),
        )
    except TrainingInterrupted as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(128 + int(exc.signum)) from None
    if as_json:
        summary = {
            "run_dir": str(result.run_dir),
            "model": str(result.model_path),
            "timesteps": result.timesteps,
            "wall_s": round(result.wall_s, 3),
            "agent_steps_per_s": round(result.agent_steps_per_s, 1),
            "resumed_from": result.resumed_from,
            "evaluation": result.evaluation,
            "imitation": result.imitation,
            "phases_s": result.phases_s,
        }
        typer.echo(json.dumps(summary))


def register(app: typer.Typer) -> None:
    app.command("train")(train)
