"""``farmcover benchmark ...``: timings of the environments, planners and training (medians of repeats).

Other modules add subcommands with ``@benchmark_app.command("name")`` in :func:`register`-time imports, or
by calling ``benchmark_app.command(...)`` on :data:`benchmark_app`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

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
    peers: bool = typer.Option(
        False, "--peers", help="Time farmcover beside DSSE, VMAS and MPE2 (from .venv-peers: make peers)."
    ),
    rounds: int = typer.Option(
        5, "--rounds", min=1, help="With --peers: interleaved rounds (after a warm-up)."
    ),
    peers_python: Path | None = typer.Option(
        None, "--peers-python", help="With --peers: the peers' python (default .venv-peers/bin/python)."
    ),
    profile: bool = typer.Option(
        False, "--profile", help="Print where a step's time goes, by function (cProfile), instead."
    ),
    memory_envs: int = typer.Option(
        4096,
        "--memory-envs",
        min=0,
        help="With --peers: envs of the memory case, 64×64 cells (0: skip).",
    ),
    out: Path | None = typer.Option(
        None, "--out", help="Also write the results as JSON to this file (its folder is made if missing)."
    ),
) -> None:
    """Agent-steps/s of farmcover_v0 and of the batched VecEnv (B = 1024), with a toy dict-API reference.

    With --peers: beside DSSE, VMAS and MPE2 in interleaved rounds, with the core's cost exponent, the
    roofline and the peak memory beside VMAS's (farmcover.benchmark.peers, farmcover.benchmark.memory)."""
    from farmcover.atomic import check_writable, write_text_atomic

    if out is not None:
        if not out.parent.exists():  # a fresh checkout has no results/ folder yet
            out.parent.mkdir(parents=True)
        check_writable(out, "--out file")
    if profile:
        from farmcover.benchmark.env import profile_cases

        typer.echo(profile_cases(scale=scale))
        return
    if peers:
        from farmcover.benchmark.peers import report_markdown, run_peers_benchmark

        report = run_peers_benchmark(
            rounds, scale=scale, peers_python=peers_python, progress=lambda s: typer.echo(s, err=True),
            memory_envs=memory_envs,
        )  # fmt: skip
        text = json.dumps(report) if as_json else report_markdown(report)
    else:
        from farmcover.benchmark.env import results_json, results_table, run_env_benchmark

        results = run_env_benchmark(repeats=repeats, scale=scale, progress=True)
        report = results_json(results, repeats)
        text = json.dumps(report) if as_json else results_table(results)
    if out is not None:
        write_text_atomic(out, json.dumps(report, indent=2) + "\n")
        typer.echo(f"wrote {out}", err=True)
    typer.echo(text)


@benchmark_app.command("train")
def train(
    scenario: Path | None = typer.Argument(
        None, help="Scenario to train (default scenarios/bench/two_drones_noguide.yaml)."
    ),
    timesteps: int = typer.Option(16384, "--timesteps", min=1, help="Agent-steps of every training run."),
    peers: bool = typer.Option(
        False, "--peers", help="Beside SB3 PPO on DSSE via SuperSuit (from .venv-peers: make peers)."
    ),
    rounds: int = typer.Option(3, "--rounds", min=1, help="Interleaved rounds (after a warm-up)."),
    warmup: bool = typer.Option(True, "--warmup/--no-warmup", help="One untimed run of each first."),
    peers_python: Path | None = typer.Option(
        None, "--peers-python", help="With --peers: the peers' python (default .venv-peers/bin/python)."
    ),
    baseline_tree: Path | None = typer.Option(
        None, "--baseline-tree", help="Also time farmcover train from this source tree (PYTHONPATH)."
    ),
    floor: bool = typer.Option(
        True, "--floor/--no-floor", help="Also time the policy network's arithmetic alone."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
    out: Path | None = typer.Option(
        None, "--out", help="Also write the results as JSON to this file (its folder is made if missing)."
    ),
) -> None:
    """Agent-steps/s of `farmcover train` (the whole command and PPO's learn()) in interleaved rounds.

    With --peers: beside stable-baselines3's PPO on DSSE through SuperSuit with the scenario's PPO
    settings (farmcover.benchmark.train_peers)."""
    from farmcover.atomic import check_writable, write_text_atomic
    from farmcover.benchmark.train_peers import DEFAULT_SCENARIO, run_train_benchmark, train_report_markdown

    if out is not None:
        if not out.parent.exists():
            out.parent.mkdir(parents=True)
        check_writable(out, "--out file")
    report = run_train_benchmark(
        rounds, scenario=scenario or DEFAULT_SCENARIO, timesteps=timesteps, peers=peers,
        peers_python=peers_python, baseline_tree=baseline_tree, floor=floor, warmup=warmup,
        progress=lambda s: typer.echo(s, err=True),
    )  # fmt: skip
    if out is not None:
        write_text_atomic(out, json.dumps(report, indent=2) + "\n")
        typer.echo(f"wrote {out}", err=True)
    typer.echo(json.dumps(report) if as_json else train_report_markdown(report))


@benchmark_app.command("core")
def core(
    scenarios: list[Path] | None = typer.Argument(
        None, help="Scenario files (default: the reference cases of farmcover.sim.bench)."
    ),
    batch: int = typer.Option(1024, "--batch", min=1, help="Environments stepped together."),
    steps: int = typer.Option(200, "--steps", min=1, help="Steps timed per repeat."),
    repeats: int = typer.Option(5, "--repeats", min=1, help="Timed repeats (after a warm-up)."),
    as_json: bool = typer.Option(False, "--json", help="Print the results as a JSON list."),
) -> None:
    """Agent-steps/s of the batched core alone (random actions, resets included, no observations)."""
    from farmcover.sim.bench import bench_core, reference_scenarios, results_table

    cases = [str(p) for p in scenarios] if scenarios else list(reference_scenarios().values())
    rows = [bench_core(sc, batch, steps, repeats=repeats) for sc in cases]
    typer.echo(json.dumps(rows, indent=2) if as_json else results_table(rows))


@benchmark_app.command("planners")
def planners(
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
    parts: str = typer.Option(
        "stc,partition,study,fleet,core",
        "--parts",
        help="Comma-separated parts: stc, partition, study, fleet, core.",
    ),
    fleet_planners: str | None = typer.Option(
        None, "--fleet-planners", help="Comma-separated planners of the fleet series (default all)."
    ),
    fleet_sizes: str = typer.Option(
        "4,16,64,256", "--fleet-sizes", help="Fleet sizes of the fleet and core parts."
    ),
    fleet_steps: int = typer.Option(
        40, "--fleet-steps", min=1, help="Steps timed per planner and fleet size."
    ),
    cap: float = typer.Option(
        60.0, "--cap", min=1.0, help="Seconds per planner and fleet size before it is stopped."
    ),
) -> None:
    """Timings and coverage quality of the planners on synthetic grids, and their cost as the fleet grows."""
    from farmcover.benchmark.planners import run
    from farmcover.config import MAX_DRONES
    from farmcover.errors import FarmcoverError
    from farmcover.planners import check_planner

    try:
        sizes = tuple(int(v) for v in fleet_sizes.split(",") if v.strip())
    except ValueError:
        raise FarmcoverError(f"--fleet-sizes: not a list of whole numbers: {fleet_sizes!r}") from None
    if not sizes or min(sizes) < 1 or max(sizes) > MAX_DRONES:
        raise FarmcoverError(f"--fleet-sizes: give fleet sizes from 1 to {MAX_DRONES} (got {fleet_sizes!r})")
    names = _planner_list(fleet_planners)
    fleet = {"sizes": sizes, "steps": fleet_steps, "cap_s": cap}
    if names is not None:
        fleet["planners"] = [check_planner(n, "--fleet-planners") for n in names]
    run(
        json_out=as_json,
        parts=tuple(p.strip() for p in parts.split(",") if p.strip()),
        fleet=fleet,
        progress=lambda line: typer.echo(line, err=True),
    )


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


def _read_json(paths: list[Path]) -> list[dict]:
    """The results files given to ``--merge``."""
    from farmcover.errors import FarmcoverError

    try:
        return [json.loads(Path(p).read_text(encoding="utf-8")) for p in paths]
    except (OSError, ValueError) as exc:
        raise FarmcoverError(f"--merge: cannot read {exc}") from None


RAY_OPTION = typer.Option(
    False,
    "--ray",
    help="Play the rows' episodes as Ray tasks (the same seeds and numbers; the farmcover\\[ray] extra).",
)
ADDRESS_OPTION = typer.Option(
    None,
    "--address",
    help="With --ray: 'auto' or HOST:PORT of a Ray head's GCS; default: a local Ray instance on 127.0.0.1.",
)
RAY_TASKS_OPTION = typer.Option(
    None, "--ray-tasks", help="With --ray: at most this many tasks per row (default: one per wave)."
)


def _on_ray(run: Any, address: str | None, tasks: int | None, say: Any) -> dict[str, Any]:
    """``run(play, progress)`` with every row's episodes on Ray (docs/distributed.md)."""
    from farmcover.distributed.evaluate import run_rows_on_ray

    return run_rows_on_ray(run, address=address, tasks=tasks, say=say)


def _planner_list(text: str | None) -> list[str] | None:
    return [p.strip() for p in text.split(",") if p.strip()] if text else None


@benchmark_app.command("study")
def study(
    episodes: int = typer.Option(1000, "--episodes", min=1, help="Evaluation episodes per method and task."),
    seed: int = typer.Option(0, "--seed", help="First seed (episodes use seed, seed+1, ...)."),
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
    out: str | None = typer.Option(None, "--out", help="Write study.json and study.md into this folder."),
    policy_dir: str = typer.Option("policies", "--policy-dir", help="Folder of <scenario stem>/model.zip."),
    planners: str | None = typer.Option(None, "--planners", help="Comma-separated planners (default all)."),
    multi: bool = typer.Option(True, "--multi/--no-multi", help="Also play the multi-drone tasks."),
    multi_episodes: int | None = typer.Option(
        None, "--multi-episodes", min=1, help="Episodes per multi-drone row (default --episodes)."
    ),
    tasks: str | None = typer.Option(
        None, "--tasks", help="Comma-separated study tasks: static, moving, memory, guided (default all)."
    ),
    variant_planners: str | None = typer.Option(
        None, "--variant-planners", help="Planners also played under forecast model (default --planners)."
    ),
    merge: list[Path] = typer.Option(
        [], "--merge", help="Merge the study.json of earlier runs (same seeds) instead of playing."
    ),
    use_ray: bool = RAY_OPTION,
    address: str | None = ADDRESS_OPTION,
    ray_tasks: int | None = RAY_TASKS_OPTION,
) -> None:
    """The source study's 6×6 experiments (Table 4.1) beside every planner and the shipped policies."""
    from farmcover.benchmark.study import merge_results, results_markdown, run_study, write_results
    from farmcover.distributed.evaluate import check_ray_options

    def say(line: str) -> None:
        typer.echo(line, err=True)

    check_ray_options(use_ray, address, ray_tasks)

    if merge:
        results = merge_results(_read_json(merge))
        if out:
            for p in write_results(results, out, "study"):
                say(f"wrote {p}")
        typer.echo(json.dumps(results, default=str) if as_json else results_markdown(results))
        return

    def run(play: Any, progress: Any) -> dict[str, Any]:
        return run_study(
            episodes,
            seed,
            planners=_planner_list(planners),
            policy_dir=policy_dir,
            tasks=_planner_list(tasks),
            variant_planners=_planner_list(variant_planners),
            multi=multi,
            multi_episodes=multi_episodes,
            progress=progress,
            play=play,
        )

    results = _on_ray(run, address, ray_tasks, say) if use_ray else run(None, say)
    if out:
        for p in write_results(results, out, "study"):
            say(f"wrote {p}")
    typer.echo(json.dumps(results, default=str) if as_json else results_markdown(results))


@benchmark_app.command("fields")
def fields(
    episodes: int = typer.Option(100, "--episodes", min=1, help="Evaluation episodes per method and case."),
    seed: int = typer.Option(0, "--seed", help="First seed (episodes use seed, seed+1, ...)."),
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
    out: str | None = typer.Option(None, "--out", help="Write fields.json and fields.md into this folder."),
    policy_dir: str = typer.Option("policies", "--policy-dir", help="Folder of <scenario stem>/model.zip."),
    planners: str | None = typer.Option(None, "--planners", help="Comma-separated planners (default all)."),
    field_names: str | None = typer.Option(
        None, "--fields", help="Comma-separated field scenarios of scenarios/fields_bench (default all)."
    ),
    merge: list[Path] = typer.Option(
        [], "--merge", help="Merge the fields.json of earlier runs (same seeds) instead of playing."
    ),
    use_ray: bool = RAY_OPTION,
    address: str | None = ADDRESS_OPTION,
    ray_tasks: int | None = RAY_TASKS_OPTION,
) -> None:
    """Real fields (scenarios/fields_bench): 2 and 4 drones, wind and stochastic shadows, every planner."""
    from farmcover.benchmark.fields import merge_results, results_markdown, run_fields, write_results
    from farmcover.distributed.evaluate import check_ray_options

    def say(line: str) -> None:
        typer.echo(line, err=True)

    def run(play: Any, progress: Any) -> dict[str, Any]:
        return run_fields(
            episodes, seed, planners=_planner_list(planners), policy_dir=policy_dir, progress=progress,
            fields=_planner_list(field_names), play=play,
        )  # fmt: skip

    check_ray_options(use_ray, address, ray_tasks)
    if merge:
        results = merge_results(_read_json(merge))
    else:
        results = _on_ray(run, address, ray_tasks, say) if use_ray else run(None, say)
    if out:
        for p in write_results(results, out, "fields"):
            say(f"wrote {p}")
    typer.echo(json.dumps(results, default=str) if as_json else results_markdown(results))


@benchmark_app.command("rllib")
def rllib(
    scenario: Path = typer.Argument(
        Path("scenarios/bench/two_drones_noguide.yaml"), help="Scenario (its PPO settings and train batch)."
    ),
    runners: str = typer.Option("1,2", "--runners", help="Comma-separated env-runner counts to time."),
    rounds: int = typer.Option(5, "--rounds", min=1, help="Timed rounds after one untimed round each."),
    pettingzoo_wrapper: bool = typer.Option(
        True, "--pettingzoo-wrapper/--no-pettingzoo-wrapper", help="Also time RLlib's ParallelPettingZooEnv."
    ),
    address: str | None = ADDRESS_OPTION,
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
) -> None:
    """RLlib's sampling with 1 and 2 env runners beside the SB3 route, and a projection to more runners."""
    import os

    from farmcover.benchmark.rllib import measure, render
    from farmcover.config import load_scenario
    from farmcover.distributed.cluster import connect
    from farmcover.errors import ScenarioError

    try:
        counts = tuple(sorted({int(x) for x in runners.split(",") if x.strip()}))
    except ValueError:
        raise ScenarioError(f"--runners: comma-separated positive integers (got {runners!r})") from None
    if not counts or counts[0] < 1:
        raise ScenarioError(f"--runners: comma-separated positive integers (got {runners!r})")
    sc = load_scenario(scenario)
    # every contender's runners exist at once (interleaved rounds): one CPU each, RLlib's PettingZoo one too
    cpus = sum(counts) + int(pettingzoo_wrapper)
    with connect(address, num_cpus=cpus):
        result = measure(
            sc,
            runners=counts,
            rounds=rounds,
            pettingzoo_wrapper=pettingzoo_wrapper,
            say=lambda line: typer.echo(line, err=True),
        )
    load, cores = os.getloadavg(), os.cpu_count() or 1
    result["meta"] = {"scenario": str(scenario), "rounds": rounds, "load_average": load, "cores": cores}
    if as_json:
        typer.echo(json.dumps(result))
    else:
        typer.echo(render(result, str(scenario), load, cores))


@benchmark_app.command("missions")
def missions(
    episodes: int = typer.Option(4, "--episodes", min=1, help="Seeds of the wind-shadow flights."),
    seed: int = typer.Option(0, "--seed", help="First seed (episodes use seed, seed+1, ...)."),
    field_names: str | None = typer.Option(
        None, "--fields", help="Comma-separated scenarios/fields_bench names."
    ),
    out: str | None = typer.Option(
        None, "--out", help="Write missions.json and missions.md into this folder."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the results as one JSON object."),
) -> None:
    """Missions against the survey: clear-sky flight time and turns; the survey flown blind in wind."""
    from farmcover.benchmark.missions import results_markdown, run_missions, write_results

    results = run_missions(
        episodes, seed, fields=_planner_list(field_names), progress=lambda s: typer.echo(s, err=True)
    )
    for p in write_results(results, out, "missions") if out else []:
        typer.echo(f"wrote {p}", err=True)
    typer.echo(json.dumps(results, default=str) if as_json else results_markdown(results))


def register(app: typer.Typer) -> None:
    app.add_typer(benchmark_app, name="benchmark")
