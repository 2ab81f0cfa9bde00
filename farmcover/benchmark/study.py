"""``farmcover benchmark study``: the source study's 6×6 experiments, its Table 4.1 beside farmcover's.

The study trained a shared PPO policy (two layers of 64 tanh units) on a 6×6 grid with one UAV, the
+10 / −1 / −0.1·W reward and single-cell obstacles doing a uniform random walk at half the drone speed.
It does not state the obstacle count; its static minimum of 32 steps on 36 cells implies K = 3, used here.

Tasks (scenario files under ``scenarios/``):

``static``  ``study_6x6_static.yaml``: three static obstacles (no-fly cells the drone flies around;
            33 coverable cells, lower bound 32; the layout admits a 32-step Hamiltonian path).
``moving``  ``study_6x6_moving.yaml``: K = 3 moving obstacles; ``forecast: none`` (decisions see where the
            obstacles are now, nothing of where they go: the study's information).
``memory``  ``study_6x6_memory.yaml``: the same episodes with the one-step forecast the study gave its
            memory agent: ``forecast: oracle`` with ``oracle_steps: 1``, labelled ``oracle-1``.
``guided``  ``study_6x6_guided.yaml``: the same task and information as ``moving``, ``study_guided``
            observations (STC guidance).

The three moving tasks share the simulator, its random streams and so every episode. ``guided`` changes
only what a learned policy observes, so its planner rows are those of ``moving``; ``memory`` changes the
information, so its planners are played again under it. ``moving`` is also played under ``forecast:
model`` (the walk's statistics from the obstacles' cells now): rows ``NAME [model]``. Every row carries the
forecast it was played under (``forecast``).

Every method plays the same episodes: episode ``e`` is reset with seed ``seed + e``
(:func:`farmcover.evaluate.rollout`). Learned policies come from ``<policy_dir>/<scenario stem>/model.zip``
when that file exists (weights-only loading, deterministic actions).

The multi-drone part plays the moving-obstacle task on the 6×6 grid and on a 16×16 grid (21 obstacles,
the study's density) with 2 and 4 drones, and reports makespan against the lower bound
``ceil((free − k) / k)``.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from farmcover.config import load_scenario
from farmcover.errors import FarmcoverError
from farmcover.planners import PLANNERS

#: the study's Table 4.1: mean, min, max, std of the steps to complete coverage
STUDY_PUBLISHED: dict[str, dict[str, float]] = {
    "static": {"mean": 36.934, "min": 32, "max": 47, "std": 2.890},
    "moving": {"mean": 65.147, "min": 37, "max": 205, "std": 21.314},
    "memory": {"mean": 65.760, "min": 38, "max": 237, "std": 22.340},
    "guided": {"mean": 70.548, "min": 37, "max": 308, "std": 26.823},
}

#: task name -> scenario file stem
STUDY_TASKS: dict[str, str] = {
    "static": "study_6x6_static",
    "moving": "study_6x6_moving",
    "memory": "study_6x6_memory",
    "guided": "study_6x6_guided",
}
#: more learned policies per task: row name -> scenario stem (the same simulator and seeds as the task,
#: other observations or training); a row is played when both the scenario and its policy exist
STUDY_VARIANTS: dict[str, dict[str, str]] = {
    "moving": {
        "ppo-plain": "study_6x6_moving_plain",
        "ppo-egocentric": "study_6x6_moving_egocentric",
        "ppo-curriculum": "study_6x6_moving_curriculum",
    },
}
#: tasks whose planner rows are measured on another task's episodes (identical simulator and seeds)
PLANNERS_FROM: dict[str, str] = {"guided": "moving"}
#: tasks also played under other forecast modes: task -> modes (rows ``NAME [mode]``)
FORECAST_VARIANTS: dict[str, tuple[str, ...]] = {"moving": ("model",)}
#: planners not played on the multi-drone tasks: those that score joint first moves (``sampled-rollout``
#: scores 5^k of them, or a sweep of 5 per drone, on every sampled future: seconds per episode on the
#: 16×16 grids)
MULTI_SKIP: tuple[str, ...] = tuple(n for n, e in PLANNERS.items() if e.joint_moves)
#: planners that read no forecast on the ``grid`` model: one measurement serves every forecast mode
FORECAST_BLIND: tuple[str, ...] = tuple(n for n, e in PLANNERS.items() if e.samples_futures)

#: multi-drone scenario stems
MULTI_TASKS: tuple[str, ...] = (
    "study_6x6_moving_2drones",
    "study_6x6_moving_4drones",
    "study_16x16_moving_2drones",
    "study_16x16_moving_4drones",
)

#: targets of the benchmark (steps; ratios to the lower bound)
TARGETS = {
    "moving_best": {"mean": 39.0, "max": 63, "std": 5.0, "completion_rate": 1.0},
    "moving_learned": {"mean": 44.0, "max": 77, "std": 7.0, "completion_rate": 1.0},
    "static_mean": 1.05 * 35,
    "multi_ratio": 1.2,
}

#: keys kept from :func:`farmcover.evaluate.summarize` for each row
ROW_KEYS = (
    "episodes",
    "completion_rate",
    "steps_mean",
    "steps_min",
    "steps_max",
    "steps_std",
    "lower_bound_mean",
    "ratio_to_lower_bound_mean",
    "revisits_mean",
    "collisions_mean",
    "shadow_hits_mean",
    "coverage_mean",
    "wall_s_per_episode",
)


def scenarios_dir() -> Path:
    """The repository's ``scenarios/`` folder (next to the package)."""
    return Path(__file__).resolve().parents[2] / "scenarios"


#: environments a row steps together (the wave size of its rollout; ``--ray`` cuts seeds at its multiples)
ROW_BATCH = 256


def summary_row(summary: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """A row of the tables: the :data:`ROW_KEYS` of ``summary``, the worst ratio and ``wall_s``."""
    row = {k: summary.get(k) for k in ROW_KEYS}
    row["ratio_max"] = (
        row["steps_max"] / row["lower_bound_mean"]
        if row["steps_max"] is not None and row["lower_bound_mean"]
        else None
    )
    row["wall_s"] = round(wall_s, 3)
    return row


def evaluate_method(
    scenario: Any,
    method: str,
    episodes: int,
    seed: int,
    policy_path: Path | None = None,
    *,
    grid: Any = None,
    batch: int = ROW_BATCH,
) -> dict[str, Any]:
    """One row: planner ``method`` (or the learned policy at ``policy_path``) on ``episodes`` seeds."""
    from farmcover.evaluate import rollout, summarize

    if policy_path is not None:
        from farmcover.train import LearnedPolicy

        policy: Any = LearnedPolicy.from_file(scenario, policy_path)
    else:
        from farmcover.planners import get_planner

        policy = get_planner(method)
    t0 = time.perf_counter()
    eps = rollout(scenario, policy, episodes, seed=seed, batch=min(batch, episodes), grid=grid)
    return summary_row(summarize(eps), time.perf_counter() - t0)


def _own(rows: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The rows played under the task's own forecast (not the ``NAME [mode]`` variants)."""
    return {n: r for n, r in rows.items() if "[" not in n}


def _forecast_label(sc: Any) -> str:
    from farmcover.sim.registry import forecast_label

    return forecast_label(sc)


def _blind_copy(study: dict[str, Any], keys: dict[str, str], name: str, sc: Any) -> dict[str, Any] | None:
    """A forecast-blind planner's row of an earlier task with the same episodes (obstacle cells, the
    ``grid`` walk, only); ``keys`` holds each earlier task's :func:`_episodes_key`."""
    from farmcover.sim import cloud_model_class

    if name not in FORECAST_BLIND or not cloud_model_class(sc.clouds.model).obstacle_cells:
        return None
    for task, done in study.items():
        row = done["rows"].get(name)
        if row is not None and keys.get(task) == _episodes_key(sc):
            return dict(row)
    return None


def _episodes_key(sc: Any) -> str:
    """What makes two scenarios play the same episodes for a planner: all but observation, forecast,
    training and evaluation settings."""
    data = sc.model_dump(mode="json")
    for key in ("observation", "forecast", "training", "evaluation", "name", "description"):
        data.pop(key, None)
    return str(sorted(data.items()))


def _policy_for(policy_dir: Path | None, stem: str) -> Path | None:
    if policy_dir is None:
        return None
    p = policy_dir / stem / "model.zip"
    return p if p.is_file() else None


def best_row(rows: dict[str, dict[str, Any]], *, learned: bool | None = None) -> str | None:
    """The method with full completion first, then the lowest mean steps (``learned`` filters by kind)."""
    names = [
        n
        for n, r in rows.items()
        if r.get("steps_mean") is not None and (learned is None or n.startswith("ppo") == learned)
    ]
    if not names:
        return None
    return min(names, key=lambda n: (-rows[n]["completion_rate"], rows[n]["steps_mean"]))


def run_study(
    episodes: int = 1000,
    seed: int = 0,
    *,
    planners: Sequence[str] | None = None,
    policy_dir: str | Path | None = "policies",
    tasks: Sequence[str] | None = None,
    multi: bool = True,
    multi_tasks: Sequence[str] | None = None,
    multi_episodes: int | None = None,
    scenario_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    variant_planners: Sequence[str] | None = None,
    play: Callable[..., dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Play the study's tasks (and the multi-drone ones) with every planner and the shipped policies.

    Args:
        episodes: evaluation episodes per method and task (seeds ``seed .. seed + episodes − 1``).
        seed: first seed.
        planners: planner names (all of ``PLANNER_NAMES`` when None).
        policy_dir: folder holding ``<scenario stem>/model.zip`` learned policies (None: planners only).
        tasks: study tasks to play (all of ``STUDY_TASKS`` when None).
        multi: also play the multi-drone tasks.
        multi_tasks: multi-drone scenario stems (``MULTI_TASKS`` when None).
        multi_episodes: episodes per multi-drone row (``episodes`` when None).
        scenario_dir: where the scenario files are (the repository's ``scenarios/`` when None).
        progress: called with one line per finished row.
        variant_planners: planners also played under the ``FORECAST_VARIANTS`` (``planners`` when None).
        play: plays one row, with :func:`evaluate_method`'s signature (that function when None; ``--ray``
            passes :func:`farmcover.distributed.evaluate.run_rows_on_ray`'s).

    Returns:
        A JSON-ready dict: ``meta``, ``study`` (task -> published values, scenario, rows) and ``multi``
        (scenario stem -> lower bound, rows).
    """
    from farmcover.planners import PLANNER_NAMES, check_planner

    if episodes < 1:
        raise FarmcoverError(f"--episodes must be at least 1 (got {episodes})")
    names = list(planners) if planners is not None else list(PLANNER_NAMES)
    for n in names:
        check_planner(n, "--planners")
    chosen = list(tasks) if tasks is not None else list(STUDY_TASKS)
    for t in chosen:
        if t not in STUDY_TASKS:
            raise FarmcoverError(f"unknown study task {t!r}; choose from {', '.join(STUDY_TASKS)}")
    run = _StudyRun(
        episodes=episodes,
        seed=seed,
        names=names,
        chosen=chosen,
        sdir=Path(scenario_dir) if scenario_dir is not None else scenarios_dir(),
        pdir=Path(policy_dir) if policy_dir is not None else None,
        say=progress or (lambda _line: None),
        variant_planners=variant_planners,
        play=play or evaluate_method,
    )
    t_start = time.perf_counter()
    study = run.study_tasks()
    m_eps = multi_episodes if multi_episodes is not None else episodes
    multi_out = (
        run.multi_tasks(multi_tasks if multi_tasks is not None else MULTI_TASKS, m_eps) if multi else {}
    )
    return {
        "meta": {
            "episodes": episodes,
            "multi_episodes": m_eps if multi else 0,
            "seed": seed,
            "seeds": f"{seed}..{seed + episodes - 1}",
            "planners": names,
            "policy_dir": str(run.pdir) if run.pdir is not None else None,
            "wall_s": round(time.perf_counter() - t_start, 1),
            "cpu_count": os.cpu_count(),
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
            "python": platform.python_version(),
        },
        "study": study,
        "multi": multi_out,
    }


@dataclass
class _StudyRun:
    """What every row of one :func:`run_study` shares: the seeds, the methods and where files are."""

    episodes: int
    seed: int
    names: list[str]
    chosen: list[str]
    sdir: Path
    pdir: Path | None
    say: Callable[[str], None]
    variant_planners: Sequence[str] | None
    play: Callable[..., dict[str, Any]]

    def study_tasks(self) -> dict[str, Any]:
        """The ``study`` part of the result: every chosen task, in order."""
        study: dict[str, Any] = {}
        episode_keys: dict[str, str] = {}  # task -> _episodes_key of its scenario (what blind rows share)
        for task in self.chosen:
            stem = STUDY_TASKS[task]
            path = self.sdir / f"{stem}.yaml"
            sc = load_scenario(path)
            rows = self.policy_rows(task, stem, sc)
            source = PLANNERS_FROM.get(task)
            if source is None or source not in self.chosen:
                for n in self.names:
                    rows[n] = _blind_copy(study, episode_keys, n, sc) or self.row(sc, n)
                    rows[n]["forecast"] = _forecast_label(sc)
                    self.say(_line(task, n, rows[n]))
                planners_on = task
            else:
                for n in self.names:
                    rows[n] = dict(study[source]["rows"][n])
                planners_on = source
            for mode in FORECAST_VARIANTS.get(task, ()):
                self.variant_rows(task, stem, sc, mode, rows)
            study[task] = {
                "scenario": str(path),
                "scenario_digest": sc.digest(),
                "forecast": _forecast_label(sc),
                "published": STUDY_PUBLISHED[task],
                "planners_measured_on": planners_on,
                "rows": rows,
                "best": best_row(_own(rows)),
                "best_learned": best_row(_own(rows), learned=True),
            }
            episode_keys[task] = _episodes_key(sc)
        return study

    def row(
        self, sc: Any, method: str, episodes: int | None = None, policy: Path | None = None
    ) -> dict[str, Any]:
        eps = self.episodes if episodes is None else episodes
        return self.play(sc, method, eps, self.seed, policy_path=policy)

    def policy_rows(self, task: str, stem: str, sc: Any) -> dict[str, dict[str, Any]]:
        """The task's own policy first, then the variants (other observations or training, same episodes)."""
        rows: dict[str, dict[str, Any]] = {}
        for row_name, p_stem in {"ppo": stem, **STUDY_VARIANTS.get(task, {})}.items():
            p_path = self.sdir / f"{p_stem}.yaml"
            pol = _policy_for(self.pdir, p_stem)
            if pol is None or not p_path.is_file():
                continue
            p_sc = sc if p_stem == stem else load_scenario(p_path)
            rows[row_name] = self.row(p_sc, "ppo", policy=pol)
            rows[row_name]["policy"] = str(pol)
            rows[row_name]["forecast"] = _forecast_label(p_sc)
            self.say(_line(task, row_name, rows[row_name]))
        return rows

    def variant_rows(self, task: str, stem: str, sc: Any, mode: str, rows: dict[str, dict[str, Any]]) -> None:
        """Rows ``NAME [mode]``: the policy and the planners under another forecast mode."""
        v_sc = sc.with_updates(forecast=sc.forecast.model_copy(update={"mode": mode}))
        pol = _policy_for(self.pdir, stem)
        if pol is not None:
            key = f"ppo [{mode}]"
            rows[key] = self.row(v_sc, "ppo", policy=pol)
            rows[key].update(policy=str(pol), forecast=mode)
            self.say(_line(task, key, rows[key]))
        chosen = self.names if self.variant_planners is None else self.variant_planners
        for n in [v for v in chosen if v in self.names]:
            key = f"{n} [{mode}]"
            if n in FORECAST_BLIND and n in rows:
                rows[key] = dict(rows[n])
            else:
                rows[key] = self.row(v_sc, n)
            rows[key]["forecast"] = mode
            self.say(_line(task, key, rows[key]))

    def multi_tasks(self, stems: Sequence[str], episodes: int) -> dict[str, Any]:
        """The ``multi`` part of the result: every multi-drone scenario with the planners and its policy."""
        multi_out: dict[str, Any] = {}
        for stem in stems:
            path = self.sdir / f"{stem}.yaml"
            sc = load_scenario(path)
            rows = {}
            pol = _policy_for(self.pdir, stem)
            if pol is not None:
                rows["ppo"] = self.row(sc, "ppo", episodes, policy=pol)
                self.say(_line(stem, "ppo", rows["ppo"]))
            for n in self.names:
                if n in MULTI_SKIP:
                    continue
                rows[n] = self.row(sc, n, episodes)
                self.say(_line(stem, n, rows[n]))
            multi_out[stem] = {
                "scenario": str(path),
                "scenario_digest": sc.digest(),
                "drones": sc.fleet.count,
                "lower_bound": next(iter(rows.values()))["lower_bound_mean"] if rows else None,
                "rows": rows,
                "best": best_row(rows),
            }
        return multi_out


def merged_meta(parts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The ``meta`` of runs on the same seeds taken together (wall times summed, the runs counted)."""
    if not parts:
        raise FarmcoverError("nothing to merge")
    seeds = {p["meta"]["seeds"] for p in parts}
    if len(seeds) != 1:
        raise FarmcoverError(f"the runs played different seeds: {', '.join(sorted(seeds))}")
    meta = dict(parts[0]["meta"])
    meta["wall_s"] = round(sum(p["meta"]["wall_s"] for p in parts), 1)
    meta["runs"] = len(parts)
    return meta


def wall_line(meta: dict[str, Any]) -> str:
    """The closing line of a report: its wall time, and over how many runs it is summed."""
    runs = f", summed over {meta['runs']} runs that shared them" if meta.get("runs", 1) > 1 else ""
    return f"Wall time {meta['wall_s']} s on {meta['cpu_count']} cores ({meta['machine']}){runs}."


def merge_results(parts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One result from several runs of :func:`run_study` on the same seeds (rows of a task are united)."""
    out: dict[str, Any] = {"meta": merged_meta(parts), "study": {}, "multi": {}}
    for part in parts:
        if part["meta"].get("multi_episodes"):
            out["meta"]["multi_episodes"] = part["meta"]["multi_episodes"]
        for task, t in part["study"].items():
            if task in out["study"]:
                out["study"][task]["rows"].update(t["rows"])
            else:
                out["study"][task] = {**t, "rows": dict(t["rows"])}
        out["multi"].update(part["multi"])
    order = [t for t in STUDY_TASKS if t in out["study"]]
    out["study"] = {t: out["study"][t] for t in order}
    for t in out["study"].values():  # planner rows borrowed from another task: all of that task's
        source = out["study"].get(t["planners_measured_on"])
        if source is not None and source is not t:
            for name, row in _own(source["rows"]).items():
                if not name.startswith("ppo"):
                    t["rows"].setdefault(name, dict(row))
    for t in out["study"].values():
        t["best"] = best_row(_own(t["rows"]))
        t["best_learned"] = best_row(_own(t["rows"]), learned=True)
    return out


def cover_walk_exists(free: Any, start: tuple[int, int], steps: int) -> bool:
    """Whether one drone can cover every free cell reachable from ``start`` within ``steps`` moves.

    Exhaustive depth-first search over (cell, covered set) with the bound "moves so far + cells left
    ≤ steps" and a table of failed states; meant for small grids such as the study's 6×6 (it proves
    the static layout's optimum of 32 steps in about a second).
    """
    import numpy as np

    from farmcover.planners.gridpaths import reachable

    mask = np.asarray(reachable(np.asarray(free, dtype=bool), start))
    cells = [tuple(int(v) for v in rc) for rc in np.argwhere(mask)]
    index = {c: i for i, c in enumerate(cells)}
    n = len(cells)
    nbrs = [
        [
            index[(r + dr, c + dc)]
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
            if (r + dr, c + dc) in index
        ]
        for r, c in cells
    ]
    failed: set[tuple[int, int, int]] = set()
    s0 = index[(int(start[0]), int(start[1]))]
    stack: list[tuple[int, int, int, int]] = [(s0, 1 << s0, 0, 0)]  # cell, covered, moves, next child
    # iterative DFS: a frame is retried with its next child until all children failed
    while stack:
        p, cov, t, child = stack.pop()
        left = n - bin(cov).count("1")
        if left == 0:
            return True
        if child == 0 and (t + left > steps or (p, cov, steps - t) in failed):
            continue
        order = sorted(nbrs[p], key=lambda q: (cov >> q) & 1)
        if child < len(order):
            q = order[child]
            stack.append((p, cov, t, child + 1))
            stack.append((q, cov | (1 << q), t + 1, 0))
        else:
            failed.add((p, cov, steps - t))
    return False


def format_value(v: Any, nd: int = 2) -> str:
    """A table cell: ``–`` for None, floats with ``nd`` decimals."""
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def _line(task: str, name: str, r: dict[str, Any]) -> str:
    return (
        f"{task:28s} {name:24s} completion {r['completion_rate']:.3f}  "
        f"mean {format_value(r['steps_mean'])}  min {format_value(r['steps_min'])}  "
        f"max {format_value(r['steps_max'])}  std {format_value(r['steps_std'])}  "
        f"({r['wall_s']:.1f} s)"
    )


def results_markdown(results: dict[str, Any]) -> str:
    """Markdown tables: Table 4.1 beside the study, then the multi-drone makespans."""
    out: list[str] = []
    meta = results["meta"]
    for task, t in results["study"].items():
        pub = t["published"]
        out.append(
            f"### {task} ({Path(t['scenario']).name}, {meta['episodes']} episodes, seeds {meta['seeds']})"
        )
        out.append("")
        if t["planners_measured_on"] != task:
            out.append(
                f"Planner rows: the `{t['planners_measured_on']}` episodes (same simulator and seeds)."
            )
            out.append("")
        out.append("| method | forecast | completion | mean | min | max | std | mean / LB | refused moves |")
        out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        out.append(
            f"| study (published) | – | – | {pub['mean']:.3f} | {pub['min']} | {pub['max']} | "
            f"{pub['std']:.3f} | – | – |"
        )
        for name, r in t["rows"].items():
            label = f"**{name}**" if name == t["best"] else name
            out.append(
                f"| {label} | {r.get('forecast', '–')} | {r['completion_rate'] * 100:.1f} % | "
                f"{format_value(r['steps_mean'], 3)} | {format_value(r['steps_min'])} | "
                f"{format_value(r['steps_max'])} | "
                f"{format_value(r['steps_std'], 3)} | {format_value(r['ratio_to_lower_bound_mean'], 3)} | "
                f"{format_value(r.get('collisions_mean'), 3)} |"
            )
        out.append("")
    if results["multi"]:
        out.append(f"### Multi-drone, moving obstacles ({meta['multi_episodes']} episodes)")
        out.append("")
        out.append(
            "| scenario | drones | LB | method | completion | makespan mean | max | std | "
            "mean / LB | max / LB |"
        )
        out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for stem, m in results["multi"].items():
            for name, r in m["rows"].items():
                label = f"**{name}**" if name == m["best"] else name
                out.append(
                    f"| {stem} | {m['drones']} | {format_value(m['lower_bound'], 0)} | {label} | "
                    f"{r['completion_rate'] * 100:.1f} % | {format_value(r['steps_mean'])} | "
                    f"{format_value(r['steps_max'])} | "
                    f"{format_value(r['steps_std'])} | {format_value(r['ratio_to_lower_bound_mean'], 3)} | "
                    f"{format_value(r['ratio_max'], 3)} |"
                )
        out.append("")
    out.append(wall_line(meta))
    return "\n".join(out) + "\n"


def write_report(results: dict[str, Any], markdown: str, out_dir: str | Path, stem: str) -> list[Path]:
    """Write ``<stem>.json`` (the results) and ``<stem>.md`` (the tables) into ``out_dir`` atomically."""
    import json

    from farmcover.atomic import write_text_atomic

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in (
        (f"{stem}.json", json.dumps(results, indent=1, default=str) + "\n"),
        (f"{stem}.md", markdown),
    ):
        write_text_atomic(d / name, text)
        written.append(d / name)
    return written


def write_results(results: dict[str, Any], out_dir: str | Path, stem: str = "study") -> list[Path]:
    """Write ``<stem>.json`` and ``<stem>.md`` into ``out_dir`` atomically; returns the paths."""
    return write_report(results, results_markdown(results), out_dir, stem)
