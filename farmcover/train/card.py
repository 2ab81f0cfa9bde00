"""Ship a trained policy: ``policies/<scenario stem>/model.zip`` and its ``MODEL_CARD.md``.

The card records the scenario and its digest, the seed, the steps and wall time of training, the machine,
and an evaluation table of the policy beside every planner on the same seeds (``evaluation.seed`` onward).

    farmcover card scenarios/two_drones.yaml runs/two_drones --episodes 1000

(``python -m farmcover.train.card ARGS`` runs ``farmcover card ARGS``.)
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
from pathlib import Path
from typing import Any

from farmcover.atomic import write_text_atomic
from farmcover.config import Scenario, load_scenario
from farmcover.errors import FarmcoverError
from farmcover.sim.registry import forecast_label

COLUMNS = [
    ("completion_rate", "completion"),
    ("steps_mean", "steps mean"),
    ("steps_min", "min"),
    ("steps_max", "max"),
    ("steps_std", "std"),
    ("ratio_to_lower_bound_mean", "steps / lower bound"),
    ("coverage_mean", "coverage"),
    ("revisits_mean", "revisits"),
    ("collisions_mean", "collisions"),
    ("shadow_hits_mean", "shadow hits"),
]


def _cell(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def evaluation_table(
    scenario: Scenario, policy: Any, episodes: int, seed: int, planners: list[str] | None = None
) -> list[tuple[str, dict]]:
    """``(name, summary)`` of the policy and the planners (all when None), ``episodes`` from ``seed``."""
    from farmcover.evaluate import rollout, summarize
    from farmcover.planners import PLANNER_NAMES, get_planner

    rows = [("PPO (this policy)", summarize(rollout(scenario, policy, episodes=episodes, seed=seed)))]
    for name in planners if planners is not None else PLANNER_NAMES:
        rows.append((name, summarize(rollout(scenario, get_planner(name), episodes=episodes, seed=seed))))
    return rows


def _check_planners(planners: list[str] | None) -> None:
    """Refuse unknown planner names before any episode is played."""
    from farmcover.planners import check_planner

    for name in planners or []:
        check_planner(name, "--planners")


def _run_file(path: Path) -> dict[str, Any]:
    """A JSON file of a run folder; a missing or unreadable one is an error naming it."""
    if not path.is_file():
        raise FarmcoverError(f"{path}: missing; RUN_DIR must be a run folder of farmcover train")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FarmcoverError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict):
        raise FarmcoverError(f"{path}: not a JSON object")
    return data


def _best_info(run_dir: Path) -> dict[str, Any]:
    """``best_model.json``, or the best evaluation row of ``metrics.csv`` for runs that predate it."""
    path = run_dir / "best_model.json"
    if path.is_file():
        return dict(json.loads(path.read_text(encoding="utf-8")))
    import csv

    best: tuple[float, float, float] | None = None
    row_best: dict[str, Any] = {}
    with (run_dir / "metrics.csv").open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            if not row["eval_completion_rate"]:
                continue
            steps = float(row["eval_steps_mean"]) if row["eval_steps_mean"] else float("inf")
            score = (float(row["eval_completion_rate"]), -steps, float(row["eval_coverage_mean"]))
            if best is None or score > best:
                best, row_best = score, {"timesteps": int(row["timesteps"])}
    return row_best


def _imitation_rows(run_dir: Path, sc: Scenario) -> list[str]:
    """Card rows for the imitation warm-start and the guidance source, when the run had them."""
    from farmcover.env.presets import uses_guidance

    rows = []
    if sc.observation.guidance_planner != "guided" and uses_guidance(sc.observation):
        rows.append(f"| guidance | the `{sc.observation.guidance_planner}` planner's next step |")
    path = run_dir / "imitation.json"
    if path.is_file():
        im = json.loads(path.read_text(encoding="utf-8"))
        rows.append(
            f"| imitation warm-start | {im['rounds']} DAgger rounds from `{im['teacher']}`, "
            f"{im['samples']:,} agent-steps, {im['seconds']:.0f} s (inside the wall time), fit accuracy "
            f"{im['final_accuracy']:.1%}; the timesteps above are PPO's after it |"
        )
    return rows


def write_card(
    scenario_path: Path,
    run_dir: Path,
    out_root: Path,
    episodes: int,
    use_best: bool = False,
    planners: list[str] | None = None,
) -> Path:
    """Copy the run's model.zip (or best_model.zip) to ``out_root/<stem>/`` and write MODEL_CARD.md."""
    from farmcover.train.load import LearnedPolicy

    _check_planners(planners)
    sc = load_scenario(scenario_path)
    info = _run_file(run_dir / "run.json")
    state = _run_file(run_dir / "state.json")
    source = run_dir / ("best_model.zip" if use_best else "model.zip")
    if not source.is_file():
        raise FarmcoverError(f"{source}: missing; the run has not finished (or kept no best model)")
    # a digest differs also when the schema gained keys with defaults since training: the card records both
    trained_digest = str(info.get("scenario_digest"))
    best = _best_info(run_dir) if use_best else None
    dest = out_root / scenario_path.stem
    dest.mkdir(parents=True, exist_ok=True)
    tmp = dest / ".model.zip.tmp"
    shutil.copyfile(source, tmp)
    os.replace(tmp, dest / "model.zip")
    policy = LearnedPolicy.from_file(sc, dest / "model.zip", deterministic=sc.evaluation.deterministic)
    seed = sc.evaluation.seed
    rows = evaluation_table(sc, policy, episodes, seed, planners)
    lines = [
        f"# Model card: {sc.display_name}",
        "",
        f"PPO policy shared by all {sc.fleet.count} drone(s) of `scenarios/{scenario_path.name}`, "
        "trained with "
        "`farmcover train` (see docs/training.md). Load it with "
        f"`farmcover evaluate scenarios/{scenario_path.name} "
        f"--policy policies/{scenario_path.stem}/model.zip` "
        "(weights-only; no pickle is read).",
        "",
        "| | |",
        "| --- | --- |",
        f"| scenario | `scenarios/{scenario_path.name}` |",
        f"| scenario digest (SHA-256) | `{sc.digest()}` |",
        *(
            []
            if trained_digest == sc.digest()
            else [
                f"| digest when trained | `{trained_digest}` "
                "(the scenario schema or its defaults changed since) |"
            ]
        ),
        f"| observation | `{sc.observation.preset}` |",
        f"| clouds | `{sc.clouds.model}` |",
        f"| forecast | `{forecast_label(sc)}` |",
        f"| seed | {info['seed']} |",
        f"| timesteps (agent-steps) | {state['timesteps']:,}"
        + (f" (this is the best evaluated model, at {best['timesteps']:,})" if best else "")
        + " |",
        f"| training wall time | {state['wall_s']:.0f} s on {info['platform']['cpus']} CPU cores, "
        f"{info.get('torch_threads', 1)} torch thread |",
        *_imitation_rows(run_dir, sc),
        *_trainer_rows(info),
        f"| n_envs × drones | {info['n_envs']} × {info['drones']} |",
        f"| PPO settings | `{json.dumps(info['ppo'], sort_keys=True)}` |",
        f"| network | MLP {list(sc.training.net_arch)} {sc.training.activation}"
        + (" after the small CNN" if sc.observation.preset == "egocentric" else "")
        + " |",
        f"| versions | {', '.join(f'{k} {v}' for k, v in info['versions'].items())} |",
        "",
    ]
    reproduce = f"farmcover card scenarios/{scenario_path.name} RUN_DIR"
    lines += _evaluation_lines(sc, scenario_path.name, rows, episodes, seed, planners, reproduce)
    write_text_atomic(dest / "MODEL_CARD.md", "\n".join(lines))
    return dest


def _trainer_rows(info: dict[str, Any]) -> list[str]:
    """The trainer's row: stable-baselines3 (the default), or RLlib with its runners (``--backend rllib``)."""
    if info.get("vec") != "rllib":
        return [f"| trainer | stable-baselines3 PPO, `--vec {info.get('vec', 'native')}` |"]
    ray = info.get("rllib", {})
    return [
        "| trainer | RLlib PPO (`farmcover train --backend rllib`, docs/distributed.md): "
        f"{ray.get('env_runners', 0)} env runner(s) × {ray.get('envs_per_runner', 1)} env(s), "
        f"{ray.get('cluster_cpus', '?')} Ray CPUs |"
    ]


def _evaluation_lines(
    sc: Scenario, scenario_name: str, rows: list[tuple[str, dict]], episodes: int, seed: int,
    planners: list[str] | None, reproduce: str,
) -> list[str]:  # fmt: skip
    lines = [
        f"## Evaluation: {episodes} episodes, seeds {seed}..{seed + episodes - 1}, deterministic actions",
        "",
        "Steps statistics are over completed episodes; the lower bound is ceil((free − k)/k) steps. "
        f"Forecast: `{forecast_label(sc)}` (docs/simulation.md, what a decision may know)."
        + (
            ""
            if planners is None
            else " Planners shown: a selection; docs/results.md has every planner on the same seeds."
        ),
        "",
        "| policy | " + " | ".join(label for _, label in COLUMNS) + " |",
        "| --- | " + " | ".join("---:" for _ in COLUMNS) + " |",
    ]
    for name, summary in rows:
        lines.append(f"| {name} | " + " | ".join(_cell(summary.get(key)) for key, _ in COLUMNS) + " |")
    lines += [
        "",
        f"Lower bound: {rows[0][1]['lower_bound_mean']:.0f} steps. Evaluated on {platform.machine()} with "
        f"{os.cpu_count()} cores. Reproduce: `{reproduce} --episodes {episodes}"
        + (f" --planners {','.join(planners)}" if planners else "")
        + "`.",
        "",
    ]
    return lines


def refresh_card(
    scenario_path: Path, policy_dir: Path, episodes: int, planners: list[str] | None = None
) -> Path:
    """Evaluate a shipped policy again and replace its card's evaluation section (training facts kept).

    The digest row takes the scenario's digest now; the one the card had is kept as "digest when trained".
    """
    from farmcover.train.load import LearnedPolicy

    _check_planners(planners)
    sc = load_scenario(scenario_path)
    card = policy_dir / "MODEL_CARD.md"
    if not card.is_file():
        raise FarmcoverError(f"{card}: missing; --refresh takes the folder of a shipped policy")
    text = card.read_text(encoding="utf-8")
    head, _, rest = text.partition("\n## Evaluation:")
    notes = rest[rest.index("\n## Notes") :] if "\n## Notes" in rest else ""
    out: list[str] = []
    old_digest = None
    for line in head.split("\n"):
        if line.startswith("| scenario digest (SHA-256) |"):
            old_digest = line.split("`")[1]
            line = f"| scenario digest (SHA-256) | `{sc.digest()}` |"
            out.append(line)
            if old_digest != sc.digest() and "| digest when trained |" not in head:
                out.append(f"| digest when trained | `{old_digest}` (the scenario changed since) |")
            continue
        if line.startswith("| forecast |"):
            continue
        out.append(line)
        if line.startswith("| clouds |"):
            out.append(f"| forecast | `{forecast_label(sc)}` |")
    policy = LearnedPolicy.from_file(sc, policy_dir / "model.zip", deterministic=sc.evaluation.deterministic)
    seed = sc.evaluation.seed
    rows = evaluation_table(sc, policy, episodes, seed, planners)
    reproduce = f"farmcover card --refresh scenarios/{scenario_path.name} {policy_dir}"
    lines = _evaluation_lines(sc, scenario_path.name, rows, episodes, seed, planners, reproduce)
    body = "\n".join(out).rstrip("\n") + "\n\n" + "\n".join(lines)
    write_text_atomic(card, body + ("\n" + notes.lstrip("\n") if notes else ""))
    return card


# ``python -m farmcover.train.card`` (the command of earlier versions) is ``farmcover card``
if __name__ == "__main__":
    from farmcover.cli.app import main

    sys.exit(main(["card", *sys.argv[1:]]))
