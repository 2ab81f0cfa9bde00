"""``farmcover train SCENARIO``: train the shared PPO policy into a run folder (see docs/training.md)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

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
    backend: str = typer.Option(
        "sb3", "--backend", help="sb3 (stable-baselines3, default) or rllib (Ray RLlib, docs/distributed.md)."
    ),
    address: str | None = typer.Option(
        None, "--address", help="With --backend rllib: 'auto' or HOST:PORT of a Ray cluster (default: local)."
    ),
    env_runners: int = typer.Option(
        0, "--env-runners", min=0, help="With --backend rllib: Ray actors that sample (0: this process)."
    ),
    envs_per_runner: int = typer.Option(
        1, "--envs-per-runner", min=1, help="With --backend rllib: environments each runner steps."
    ),
) -> None:
    """Train one PPO policy shared by all drones; checkpoints, metrics and the final model go to --out."""
    from farmcover.errors import ScenarioError
    from farmcover.train import TrainingInterrupted
    from farmcover.train import train as run_training
    from farmcover.train.progress import Progress

    if vec not in (None, "native", "supersuit"):
        raise ScenarioError(f"--vec: expected 'native' or 'supersuit' (got {vec!r})")
    _check_backend(backend, address, env_runners, envs_per_runner, vec)
    sc = load_scenario(scenario)
    run_dir = out if out is not None else Path("runs") / scenario.stem
    shown = Progress(enabled=not no_progress, interval_s=progress_every)
    options: dict[str, Any] = {
        "timesteps": timesteps,
        "quick": quick,
        "seed": seed,
        "resume": resume,
        "progress": shown,
    }
    try:
        if backend == "rllib":
            from farmcover.train.rllib.runner import train_rllib

            result = train_rllib(
                sc,
                run_dir,
                address=address,
                env_runners=env_runners,
                envs_per_runner=envs_per_runner,
                **options,
            )
        else:
            result = run_training(sc, run_dir, vec=vec, **options)  # type: ignore[arg-type]  # checked above
    except TrainingInterrupted as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(128 + int(exc.signum)) from None
    if as_json:
        typer.echo(json.dumps(_summary(result)))


def _summary(result: Any) -> dict[str, Any]:
    """The ``--json`` summary of a finished run."""
    return {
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


def _check_backend(
    backend: str, address: str | None, env_runners: int, envs_per_runner: int, vec: str | None
) -> None:
    """Refuse options of one backend given to the other."""
    from farmcover.errors import ScenarioError

    if backend not in ("sb3", "rllib"):
        raise ScenarioError(f"--backend: expected 'sb3' or 'rllib' (got {backend!r})")
    if backend == "sb3" and (address is not None or env_runners != 0 or envs_per_runner != 1):
        raise ScenarioError(
            "--address, --env-runners and --envs-per-runner are read with --backend rllib only"
        )
    if backend == "rllib" and vec is not None:
        raise ScenarioError("--vec is read with --backend sb3 only (RLlib steps its own env runners)")


def register(app: typer.Typer) -> None:
    app.command("train")(train)
