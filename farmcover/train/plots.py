"""The learning-curve PNG of a run, drawn from its ``metrics.csv``."""

from __future__ import annotations

import csv
from pathlib import Path

from farmcover.atomic import atomic_path


def _column(rows: list[dict[str, str]], key: str) -> tuple[list[float], list[float]]:
    xs, ys = [], []
    for row in rows:
        if row.get(key):
            xs.append(float(row["timesteps"]))
            ys.append(float(row[key]))
    return xs, ys


def learning_curve(metrics_csv: Path, png: Path) -> Path:
    """Plot mean episode reward per drone and evaluation completion rate against agent-steps.

    Every row is drawn as a marker (a quick run has a handful of rows, and a line through one point is
    invisible); the evaluation of the imitated policy before PPO, when the run had a warm-start, is the
    first point of the completion curve.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with metrics_csv.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    xs, ys = _column(rows, "ep_rew_mean")
    ax.plot(xs, ys, ".-", color="tab:blue", label="episode reward per drone")
    ax.set_xlabel("agent-steps")
    ax.set_ylabel("episode reward per drone", color="tab:blue")
    ax2 = ax.twinx()
    ex, ey = _column(rows, "eval_completion_rate")
    ax2.plot(ex, ey, "o-", color="tab:green", label="evaluation completion rate")
    ax2.set_ylim(-0.02, 1.02)
    ax2.set_ylabel("evaluation completion rate", color="tab:green")
    ax.set_title(f"learning curve: {metrics_csv.parent.name}")
    fig.tight_layout()
    try:
        with atomic_path(png, suffix=".png") as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return png
