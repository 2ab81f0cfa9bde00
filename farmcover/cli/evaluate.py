"""``farmcover evaluate SCENARIO --planner NAME``: roll a planner out on fixed seeds and print its metrics."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from farmcover.distributed.evaluate import ADDRESS_HELP as RAY_ADDRESS_HELP
from farmcover.distributed.evaluate import TASKS_HELP as RAY_TASKS_HELP
from farmcover.distributed.evaluate import check_ray_options


def make_policy(scenario: Any, planner: str | None, **options: Any) -> Any:
    """The policy the command line asks for.

    The one place that turns options into a policy object: a later ``--policy PATH`` adds its branch here
    (a trained policy implementing ``reset(sim, env_ids)`` / ``act(sim)``) and passes it to :func:`report`.
    """
    from farmcover.errors import PlanningError
    from farmcover.planners import check_planner, get_planner

    if options.get("policy") is not None:
        if planner is not None:
            raise PlanningError("evaluate: give either --policy PATH or --planner NAME, not both")
        from farmcover.train.load import LearnedPolicy

        return LearnedPolicy.from_file(
            scenario,
            options["policy"],
            trust_model=bool(options.get("trust_model", False)),
            deterministic=scenario.evaluation.deterministic,
        )
    if planner is None:
        raise PlanningError(
            "evaluate: give --planner NAME or --policy PATH (--planner list prints the names)"
        )
    return get_planner(check_planner(planner, "--planner"))


def with_forecast(scenario: Any, mode: str | None, oracle_steps: int | None) -> Any:
    """The scenario with ``--forecast`` / ``--oracle-steps`` in its forecast section (as it is when unset)."""
    from farmcover.errors import ScenarioError
    from farmcover.sim.forecast import MODES

    if mode is None:
        if oracle_steps is not None:
            raise ScenarioError("--oracle-steps is only read with --forecast oracle")
        return scenario
    if mode not in MODES:
        raise ScenarioError(f"--forecast: unknown mode {mode!r}; choose one of: {', '.join(MODES)}")
    if oracle_steps is not None and mode != "oracle":
        raise ScenarioError("--oracle-steps is only read with --forecast oracle")
    section = scenario.forecast.model_copy(update={"mode": mode, "oracle_steps": oracle_steps})
    return scenario.with_updates(forecast=section)


def report(
    scenario: Any,
    policy: Any,
    label: str,
    episodes: int,
    seed: int,
    as_json: bool,
    play: Callable[[Any, int, int], list[Any]] | None = None,
) -> dict[str, Any]:
    """Roll ``policy`` out and print the summary (JSON object or a table); returns the summary.

    ``play(scenario, episodes, seed)`` plays the episodes instead of a local rollout of ``policy``
    (``--ray``: :func:`farmcover.distributed.evaluate.rollout_on_ray`, the same episodes on Ray tasks).
    """
    from farmcover.evaluate import rollout, summarize

    if play is not None:
        metrics = play(scenario, episodes, seed)
    else:
        metrics = rollout(scenario, policy, episodes=episodes, seed=seed)
    summary = summarize(metrics)
    from farmcover.sim.registry import forecast_label

    forecast = forecast_label(scenario)
    summary = {
        "scenario": scenario.display_name,
        "policy": label,
        "seed": seed,
        "forecast": forecast,
        **summary,
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return summary
    from rich.console import Console
    from rich.table import Table

    from farmcover.cli.terminal import markup_safe

    title = f"{label} on {scenario.display_name}: {episodes} episodes from seed {seed}"
    table = Table(title=markup_safe(title))
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        if key in ("scenario", "policy", "seed", "forecast"):
            continue
        text = "—" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
        table.add_row(key, text)
    Console().print(table)
    return summary


def evaluate(
    scenario: Path = typer.Argument(None, help="Scenario YAML file."),
    planner: str | None = typer.Option(None, "--planner", help="Planner name, or 'list' to print the names."),
    episodes: int | None = typer.Option(None, "--episodes", min=1, help="Episodes (evaluation.episodes)."),
    seed: int | None = typer.Option(
        None, "--seed", min=0, help="Seed of the first episode (evaluation.seed)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the summary as one JSON object."),
    policy_path: Path | None = typer.Option(
        None, "--policy", help="Trained policy zip (loaded weights-only unless --trust-model)."
    ),
    trust_model: bool = typer.Option(
        False, "--trust-model", help="Load --policy with PPO.load (unpickles it: only for your own files)."
    ),
    gif: Path | None = typer.Option(None, "--gif", help="Also write the first episode as an animated GIF."),
    forecast: str | None = typer.Option(
        None, "--forecast", help="Replace the scenario's forecast.mode: none, model, noisy or oracle."
    ),
    oracle_steps: int | None = typer.Option(
        None, "--oracle-steps", min=1, help="With --forecast oracle: steps of the true future shown."
    ),
    use_ray: bool = typer.Option(
        False,
        "--ray",
        help="Play the episodes as Ray tasks (the same seeds and numbers; the farmcover\\[ray] extra).",
    ),
    address: str | None = typer.Option(None, "--address", help=RAY_ADDRESS_HELP),
    ray_tasks: int | None = typer.Option(None, "--ray-tasks", help=RAY_TASKS_HELP),
) -> None:
    """Evaluate a planner or a trained policy on fixed seeds: steps to full coverage, flight time, energy."""
    from farmcover.config import load_scenario
    from farmcover.errors import ScenarioError
    from farmcover.planners import PLANNER_NAMES

    if planner == "list":
        for name in PLANNER_NAMES:
            typer.echo(name)
        return
    if scenario is None:
        raise ScenarioError("evaluate: give a scenario file")
    check_ray_options(use_ray, address, ray_tasks)
    if gif is not None:
        from farmcover.atomic import check_writable

        check_writable(gif, "--gif file")  # before the rollout, not after it
    sc = with_forecast(load_scenario(scenario), forecast, oracle_steps)
    policy = make_policy(sc, planner, policy=policy_path, trust_model=trust_model)
    n = episodes if episodes is not None else sc.evaluation.episodes
    s = seed if seed is not None else sc.evaluation.seed
    label = str(planner) if policy_path is None else f"policy {policy_path}"
    play = None
    if use_ray:
        play = ray_player(planner, policy_path, trust_model, sc.evaluation.deterministic, address, ray_tasks)
    report(sc, policy, label, n, s, as_json, play=play)
    if gif is not None:
        from farmcover.render import save_gif
        from farmcover.render.episode import episode_frames

        save_gif(episode_frames(sc, policy, s), gif)
        if not as_json:
            typer.echo(f"wrote {gif}")


def ray_player(
    planner: str | None,
    policy_path: Path | None,
    trust_model: bool,
    deterministic: bool,
    address: str | None,
    tasks: int | None,
) -> Callable[[Any, int, int], list[Any]]:
    """``play(scenario, episodes, seed)`` on Ray tasks, each making the policy itself (see :func:`report`)."""
    from farmcover.distributed.evaluate import PolicySpec, rollout_on_ray

    if policy_path is not None:
        spec = PolicySpec.of_file(policy_path, trust_model=trust_model, deterministic=deterministic)
    else:
        spec = PolicySpec.of_planner(str(planner))

    def play(scenario: Any, episodes: int, seed: int) -> list[Any]:
        return rollout_on_ray(scenario, spec, episodes, seed, address=address, tasks=tasks)

    return play


def register(app: typer.Typer) -> None:
    app.command("evaluate")(evaluate)
