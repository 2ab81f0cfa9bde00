"""The source study's graph-method figures on N×N grids: time per episode, revisits, islands, first path.

For every N the task is the study's moving-obstacle one scaled up: an N×N grid, one UAV starting at the
north-west corner, K = max(1, round(N²/12)) single-cell obstacles (the study's density, 3 on 36 cells)
doing a uniform random walk at half the drone speed, episodes capped at 4× the lower bound.

Measured per N over the same seeds for the graph methods ``longest-path`` and ``islands-stc`` (and plain
``stc`` as the reference): wall time per episode, revisited cells (moves onto cells already entered), and,
at the start of each episode, the number of islands that the first longest path leaves and the share of
the field that path covers (:func:`farmcover.planners.islands.islands_plan`, the planner's own first plan).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from farmcover.config import Scenario

#: grid sizes of the figures (N = 4..32)
DEFAULT_SIZES: tuple[int, ...] = (4, 6, 8, 12, 16, 20, 24, 28, 32)
DEFAULT_METHODS: tuple[str, ...] = ("stc", "longest-path", "islands-stc")


def grid_scenario(n: int) -> Scenario:
    """The N×N moving-obstacle scenario of the figures."""
    from farmcover.config import Scenario as _Scenario

    k_obs = max(1, round(n * n / 12))
    return _Scenario.model_validate(
        {
            "name": f"graphs_{n}x{n}",
            "field": {"grid": {"rows": n, "cols": n}},
            "cell": {"size_m": 10},
            "fleet": {"count": 1, "start": [[0, 0]]},
            "clouds": {"model": "grid", "count": k_obs, "move_every": 2},
            "rewards": {"new_cell": 10, "collision": -1, "revisit": -0.1},
            "observation": {"preset": "study"},
            "episode": {"max_steps_factor": 4.0},
        }
    )


def first_plan_stats(sc: Scenario, episodes: int, seed: int) -> dict[str, float]:
    """Mean islands and first-path coverage share of the islands planner's first plan over the seeds."""
    from farmcover.planners.islands import IslandsStcPlanner
    from farmcover.sim import Sim

    sim = Sim(sc, batch_size=episodes)
    sim.reset(seeds=[seed + e for e in range(episodes)])
    planner = IslandsStcPlanner()
    planner.reset(sim)
    start_cov = sim.covered.reshape(episodes, -1).sum(axis=1)
    share = (planner.first_path_cells + start_cov) / sim.n_free
    return {
        "islands_mean": float(np.mean(planner.n_islands)),
        "islands_max": int(np.max(planner.n_islands)),
        "first_path_coverage_mean": float(np.mean(share)),
    }


def run_graphs(
    sizes: Sequence[int] = DEFAULT_SIZES,
    episodes: int = 8,
    seed: int = 0,
    *,
    methods: Sequence[str] = DEFAULT_METHODS,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Per N and method: time per episode, revisits, completion, steps; per N: islands, first path."""
    from farmcover.benchmark.study import evaluate_method

    say = progress or (lambda _line: None)
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for n in sizes:
        sc = grid_scenario(n)
        entry: dict[str, Any] = {"N": n, "obstacles": sc.clouds.count, **first_plan_stats(sc, episodes, seed)}
        for m in methods:
            r = evaluate_method(sc, m, episodes, seed, batch=episodes)
            entry[m] = r
            say(
                f"N={n:2d} {m:13s} time/episode {r['wall_s'] / episodes:.3f} s  revisits "
                f"{r['revisits_mean']:.1f}  completion {r['completion_rate']:.2f}  steps {r['steps_mean']}"
            )
        say(
            f"N={n:2d} islands {entry['islands_mean']:.2f}  "
            f"first path {entry['first_path_coverage_mean']:.3f}"
        )
        rows.append(entry)
    return {
        "meta": {
            "episodes": episodes,
            "seed": seed,
            "methods": list(methods),
            "wall_s": round(time.perf_counter() - t0, 1),
            "cpu_count": os.cpu_count(),
        },
        "rows": rows,
    }


def plot_graphs(results: dict[str, Any], out_dir: str | Path) -> list[Path]:
    """Write the four figures as PNG files into ``out_dir`` (atomic); returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    rows = results["rows"]
    ns = [r["N"] for r in rows]
    methods = results["meta"]["methods"]
    eps = results["meta"]["episodes"]

    def save(fig: Any, name: str) -> Path:
        path = d / name
        tmp = d / f".{name}.tmp{os.getpid()}.png"
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
        plt.close(fig)
        os.replace(tmp, path)
        return path

    out = []
    for key, ylabel, name, log in (
        ("time", "wall time per episode (s)", "graphs_time_per_episode.png", True),
        ("revisits_mean", "revisited cells per episode", "graphs_revisits.png", False),
    ):
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        for m in methods:
            ys = [r[m]["wall_s"] / eps if key == "time" else r[m][key] for r in rows]
            ax.plot(ns, ys, marker="o", label=m)
        ax.set_xlabel("N (N×N grid)")
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
        ax.set_title(f"{ylabel} ({eps} episodes, K = N²/12 moving obstacles)", fontsize=9)
        out.append(save(fig, name))
    for key, ylabel, name in (
        ("first_path_coverage_mean", "share of the field covered by the first longest path",
         "graphs_first_path_coverage.png"),
        ("islands_mean", "islands left after the first longest path", "graphs_islands.png"),
    ):  # fmt: skip
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        ax.plot(ns, [r[key] for r in rows], marker="o", color="tab:green")
        ax.set_xlabel("N (N×N grid)")
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(alpha=0.3)
        ax.set_title(f"{ylabel} (mean of {eps} episodes)", fontsize=9)
        out.append(save(fig, name))
    return out
