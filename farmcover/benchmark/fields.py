"""``farmcover benchmark fields``: every planner (and a shipped policy) on real fields with cloud shadows.

Each scenario in ``scenarios/fields_bench/`` names a real field boundary from ``../shared/data`` (read in
place, not copied) and a camera whose footprint at 60 m sets the cell size. The benchmark plays each field
with 2 and 4 drones (``fleet.count`` replaced, start cells spread over the field by the fleet's rule) and
with two shadow models: ``wind`` (ellipses carried by a westerly 8 m/s wind, 15 % of the field shaded)
and ``stochastic`` (the same, plus an Ornstein–Uhlenbeck drift of 2 m/s around the wind per cloud).

Reported per case and method: completion rate, makespan (steps until every cell is covered) against the
lower bound ``ceil((free − k) / k)``, revisits, shadow hits (refused moves into shadow) and coverage at the
end. A learned policy joins the rows when ``<policy_dir>/two_drones/model.zip`` exists: its
``egocentric`` observations do not depend on the field's size, so the two_drones policy plays every field
with the observation and training sections of ``scenarios/two_drones.yaml``.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from farmcover.benchmark.study import (
    evaluate_method,
    format_value,
    merged_meta,
    scenarios_dir,
    wall_line,
    write_report,
)
from farmcover.config import CloudsSection, Scenario, load_scenario
from farmcover.errors import FarmcoverError

#: field scenario stems under scenarios/fields_bench
FIELD_SCENARIOS: tuple[str, ...] = ("iso_25ha_holes", "bg_19ha_holes", "dk_9ha_hole")
DRONES: tuple[int, ...] = (2, 4)
#: the policy tried on every field (egocentric observations, size independent)
POLICY_STEM = "two_drones"


def shadow_models(base: CloudsSection) -> dict[str, CloudsSection]:
    """The two shadow models of the benchmark, derived from the scenario's wind settings."""
    wind = base.model_copy(update={"model": "wind"})
    stochastic = base.model_copy(update={"model": "stochastic", "drift_mps": 2.0, "drift_tau_s": 30.0})
    return {"wind": wind, "stochastic": stochastic}


def field_cases(scenario: Scenario, drones: Sequence[int] = DRONES) -> list[tuple[str, int, Scenario]]:
    """(shadow model, drones, scenario) for every case of one field scenario."""
    out = []
    for model, clouds in shadow_models(scenario.clouds).items():
        for k in drones:
            fleet = scenario.fleet.model_copy(update={"count": k, "start": None})
            out.append((model, k, scenario.with_updates(fleet=fleet, clouds=clouds)))
    return out


def _policy_scenario(case: Scenario, policy_scenario: Scenario) -> Scenario:
    """The case with the observations and network of the scenario the policy was trained on."""
    return case.with_updates(
        observation=policy_scenario.observation,
        training=policy_scenario.training,
        rewards=policy_scenario.rewards,
    )


def run_fields(
    episodes: int = 100,
    seed: int = 0,
    *,
    planners: Sequence[str] | None = None,
    policy_dir: str | Path | None = "policies",
    fields: Sequence[str] | None = None,
    drones: Sequence[int] = DRONES,
    models: Sequence[str] = ("wind", "stochastic"),
    scenario_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    play: Callable[..., dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Play every field case with every planner (and the two_drones policy when shipped).

    ``play`` plays one row, with :func:`evaluate_method`'s signature (that function when None; ``--ray``
    passes :func:`farmcover.distributed.evaluate.run_rows_on_ray`'s).

    Returns a JSON-ready dict: ``meta`` and ``cases`` (one entry per field, shadow model and drone count,
    with the grid size, the lower bound and one row per method).
    """
    from farmcover.field import build_grid
    from farmcover.planners import PLANNER_NAMES, check_planner

    if episodes < 1:
        raise FarmcoverError(f"--episodes must be at least 1 (got {episodes})")
    names = list(planners) if planners is not None else list(PLANNER_NAMES)
    for n in names:
        check_planner(n, "--planners")
    sdir = Path(scenario_dir) if scenario_dir is not None else scenarios_dir()
    say = progress or (lambda _line: None)
    play_row = play or evaluate_method
    policy_path, policy_sc = _shipped_policy(policy_dir, sdir)
    t_start = time.perf_counter()
    cases: list[dict[str, Any]] = []
    for stem in fields if fields is not None else FIELD_SCENARIOS:
        path = sdir / "fields_bench" / f"{stem}.yaml"
        base = load_scenario(path)
        grid = build_grid(base)
        for model, k, sc in field_cases(base, drones):
            if model not in models:
                continue
            rows: dict[str, dict[str, Any]] = {}
            for n in names:
                rows[n] = play_row(sc, n, episodes, seed, grid=grid)
                say(_case_line(stem, model, k, n, rows[n]))
            if policy_path is not None and policy_sc is not None:
                psc = _policy_scenario(sc, policy_sc)
                rows["ppo"] = play_row(psc, "ppo", episodes, seed, policy_path=policy_path, grid=grid)
                rows["ppo"]["policy"] = str(policy_path)
                say(_case_line(stem, model, k, "ppo", rows["ppo"]))
            cases.append(_case(stem, path, base, grid, model, k, rows))
    return {
        "meta": {
            "episodes": episodes,
            "seed": seed,
            "seeds": f"{seed}..{seed + episodes - 1}",
            "planners": names,
            "policy": str(policy_path) if policy_path is not None else None,
            "wall_s": round(time.perf_counter() - t_start, 1),
            "cpu_count": os.cpu_count(),
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        },
        "cases": cases,
    }


def _shipped_policy(policy_dir: str | Path | None, sdir: Path) -> tuple[Path | None, Scenario | None]:
    """The two_drones policy and its scenario, when ``policy_dir`` holds it; else (None, None)."""
    pdir = Path(policy_dir) if policy_dir is not None else None
    policy_path = pdir / POLICY_STEM / "model.zip" if pdir is not None else None
    if policy_path is not None and policy_path.is_file():
        return policy_path, load_scenario(sdir / f"{POLICY_STEM}.yaml")
    return None, None


def _case(
    stem: str, path: Path, base: Scenario, grid: Any, model: str, k: int, rows: dict[str, dict[str, Any]]
) -> dict[str, Any]:
    """One entry of ``cases``: the field, shadow model and fleet, the grid and one row per method."""
    return {
        "field": stem,
        "scenario": str(path),
        "file": str(base.resolve(base.field.path or "")),
        "feature": base.field.selector,
        "shadows": model,
        "drones": k,
        "cell_size_m": grid.cell_size_m,
        "grid_shape": list(grid.shape),
        "free_cells": int(grid.n_free),
        "lower_bound": next(iter(rows.values()))["lower_bound_mean"] if rows else None,
        "rows": rows,
    }


def _case_line(stem: str, model: str, k: int, name: str, r: dict[str, Any]) -> str:
    return (
        f"{stem:16s} {model:10s} k={k} {name:14s} completion {r['completion_rate']:.3f}  "
        f"makespan {format_value(r['steps_mean'])}  "
        f"/LB {format_value(r['ratio_to_lower_bound_mean'], 3)}  "
        f"revisits {format_value(r['revisits_mean'], 1)}  "
        f"shadow hits {format_value(r['shadow_hits_mean'], 1)}  "
        f"({r['wall_s']:.1f} s)"
    )


def results_markdown(results: dict[str, Any]) -> str:
    """One Markdown table of all cases."""
    meta = results["meta"]
    out = [
        f"Real fields, {meta['episodes']} episodes per row (seeds {meta['seeds']}).",
        "",
        "| field | cells | shadows | drones | LB | method | completion | makespan | / LB | max / LB | "
        "revisits | shadow hits | coverage |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in results["cases"]:
        ranked = [n for n, r in c["rows"].items() if r["steps_mean"] is not None]
        best = min(
            ranked, key=lambda n: (-c["rows"][n]["completion_rate"], c["rows"][n]["steps_mean"]), default=None
        )
        for name, r in c["rows"].items():
            label = f"**{name}**" if name == best else name
            out.append(
                f"| {c['field']} | {c['free_cells']} | {c['shadows']} | {c['drones']} | "
                f"{format_value(c['lower_bound'], 0)} | {label} | {r['completion_rate'] * 100:.1f} % | "
                f"{format_value(r['steps_mean'], 1)} | {format_value(r['ratio_to_lower_bound_mean'], 3)} | "
                f"{format_value(r['ratio_max'], 3)} | {format_value(r['revisits_mean'], 1)} | "
                f"{format_value(r['shadow_hits_mean'], 1)} | {format_value(r['coverage_mean'], 3)} |"
            )
    out.append("")
    out.append(wall_line(meta))
    return "\n".join(out) + "\n"


def merge_results(parts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One result from runs on the same seeds (e.g. one field each): their cases in field order."""
    meta = merged_meta(parts)
    cases = [c for p in parts for c in p["cases"]]
    order = {f: i for i, f in enumerate(FIELD_SCENARIOS)}
    cases.sort(key=lambda c: order.get(c["field"], len(order)))
    return {"meta": meta, "cases": cases}


def write_results(results: dict[str, Any], out_dir: str | Path, stem: str = "fields") -> list[Path]:
    """Write ``<stem>.json`` and ``<stem>.md`` into ``out_dir`` atomically."""
    return write_report(results, results_markdown(results), out_dir, stem)
