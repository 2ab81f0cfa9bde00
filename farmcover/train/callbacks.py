"""The run's stable-baselines3 callback: checkpoints, metrics.csv, evaluations, curriculum, progress,
signals."""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from farmcover.atomic import write_text_atomic
from farmcover.config import Scenario
from farmcover.train.checkpoints import save_checkpoint, save_model_atomic
from farmcover.train.curriculum import Stage
from farmcover.train.evaluation import TRAIN_EVAL_SEED, QuickEval, quick_evaluate

METRICS_COLUMNS = [
    "timesteps",
    "wall_s",
    "stage",
    "agent_steps_per_s",
    "ep_rew_mean",
    "ep_len_mean",
    "eval_completion_rate",
    "eval_steps_mean",
    "eval_coverage_mean",
    "eval_ratio_to_lower_bound",
]


class MetricsLog:
    """Append-only ``metrics.csv``; flushed after every row so a killed run keeps it.

    One row per PPO update (the last update of a ``learn`` call included), and one at the step count where
    the imitation warm-start ended, with the imitated policy's evaluation.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        new = not path.is_file() or path.stat().st_size == 0
        self._fh = path.open("a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._fh, fieldnames=METRICS_COLUMNS)
        if new:
            self._writer.writeheader()
            self._fh.flush()

    def write(self, row: dict[str, Any]) -> None:
        self._writer.writerow({k: _fmt(row.get(k)) for k in METRICS_COLUMNS})
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return str(value)


class RunCallback(BaseCallback):
    """Everything a run does between PPO updates.

    A metrics row is written after every PPO update: at the start of the next rollout, and when ``learn``
    ends (so its last update is recorded too). Evaluations go with the row when the step count has crossed
    the next multiple of ``eval_every``; checkpoints at the start of a rollout past ``checkpoint_every``
    (the runner checkpoints the end of ``learn`` itself). ``stop_requested`` (set by the SIGINT/SIGTERM
    handler) ends ``learn`` at the next step; ``advance`` is set when the stage's completion threshold is
    met, which also ends ``learn`` so the runner can switch to the next stage. ``phase`` (a progress
    phase) is advanced by every agent-step; evaluations show their own phase of ``progress``.
    """

    def __init__(
        self,
        *,
        scenario: Scenario,
        stage: Stage,
        checkpoint_dir: Path,
        checkpoint_every: int,
        keep: int,
        eval_every: int,
        eval_episodes: int,
        metrics: MetricsLog,
        wall_offset_s: float,
        on_checkpoint: Callable[[int], None],
        progress: Any = None,
        log: Callable[[str], None] = print,
        best_score: tuple[float, float, float] | None = None,
    ) -> None:
        super().__init__()
        self.scenario = scenario
        self.stage = stage
        self.checkpoint_dir = checkpoint_dir
        self.checkpoint_every = checkpoint_every
        self.keep = keep
        self.eval_every = eval_every
        self.eval_episodes = eval_episodes
        self.metrics = metrics
        self.wall_offset_s = wall_offset_s
        self.on_checkpoint = on_checkpoint
        self.progress = progress
        self.log = log
        self.phase: Any = None
        self.stop_requested = False
        self.advance = False
        self.last_eval: QuickEval | None = None
        #: the step count of ``last_eval``
        self.last_eval_steps: int | None = None
        #: seconds spent in evaluations (the runner keeps them out of PPO's agent-steps/s)
        self.eval_s = 0.0
        self.best_score: tuple[float, float, float] | None = best_score
        self.best_steps: int | None = None
        self._t0 = time.perf_counter()
        self._start_steps = 0
        self._last_row_steps = 0
        self._last_row_time = 0.0
        self._next_ckpt = 0
        self._next_eval = 0

    def _on_training_start(self) -> None:
        steps = int(self.model.num_timesteps)
        # the wall clock runs from the callback's creation (the warm-start before learn() counts)
        self._start_steps = steps
        self._last_row_steps = steps
        self._last_row_time = time.perf_counter()
        self._next_ckpt = (steps // self.checkpoint_every + 1) * self.checkpoint_every
        self._next_eval = (steps // self.eval_every + 1) * self.eval_every

    def wall_s(self) -> float:
        return self.wall_offset_s + (time.perf_counter() - self._t0)

    def _on_rollout_start(self) -> None:
        steps = int(self.model.num_timesteps)
        if steps == self._last_row_steps:
            return  # first rollout of this learn() call: nothing new to record
        self._record(steps)
        if steps >= self._next_ckpt:
            self._next_ckpt = (steps // self.checkpoint_every + 1) * self.checkpoint_every
            self.save(steps)

    def _on_training_end(self) -> None:
        steps = int(self.model.num_timesteps)
        if steps != self._last_row_steps and not self.stop_requested:
            self._record(steps)

    def _record(self, steps: int) -> None:
        """The metrics row of the update that ended at ``steps``, with an evaluation when one is due."""
        now = time.perf_counter()
        row: dict[str, Any] = {
            "timesteps": steps,
            "wall_s": round(self.wall_s(), 3),
            "stage": self.stage.name,
            "agent_steps_per_s": (steps - self._last_row_steps) / max(now - self._last_row_time, 1e-9),
            "ep_rew_mean": _mean_of(self.model.ep_info_buffer, "r"),
            "ep_len_mean": _mean_of(self.model.ep_info_buffer, "l"),
        }
        if steps >= self._next_eval:
            self._next_eval = (steps // self.eval_every + 1) * self.eval_every
            row.update(self._evaluate_row(steps))
        self.metrics.write(row)
        self._last_row_steps = steps
        self._last_row_time = time.perf_counter()

    def record_warm_start(self, model: Any, steps: int) -> None:
        """The row of the imitated ``model`` (before PPO, so before ``learn`` gave the callback its model):
        its evaluation, no episode reward yet."""
        self.model = model
        self.metrics.write(
            {
                "timesteps": steps,
                "wall_s": round(self.wall_s(), 3),
                "stage": self.stage.name,
                **self._evaluate_row(steps),
            }
        )

    def _evaluate_row(self, steps: int) -> dict[str, Any]:
        ev = self.evaluate(steps)
        self._keep_if_best(ev, steps)
        if stage_done(self.stage, ev, steps, self.log):
            self.advance = True
        return evaluation_columns(ev)

    def _keep_if_best(self, ev: QuickEval, steps: int) -> None:
        """Save ``best_model.zip`` when the evaluation beats the best so far (PPO can collapse late)."""
        score = keep_if_best(
            self.checkpoint_dir.parent, self.model, ev, steps, self.stage.name, self.wall_s(), self.best_score
        )
        if score is not None:
            self.best_score, self.best_steps = score, steps

    def evaluate(self, steps: int | None = None) -> QuickEval:
        """Play ``eval_episodes`` held-out episodes of the stage with the current policy."""
        steps = int(self.model.num_timesteps) if steps is None else steps
        name = f"evaluation at {steps:,} steps"
        t0 = time.perf_counter()
        with self._phase(name, self.eval_episodes, "episodes") as phase:
            ev = quick_evaluate(
                self.scenario,
                self.model,  # type: ignore[arg-type]
                self.eval_episodes,
                TRAIN_EVAL_SEED,
                clouds=self.stage.clouds,
                grid=self.stage.grid,
                on_episodes=phase.update,
            )
        self.last_eval = ev
        self.last_eval_steps = steps
        self.eval_s += time.perf_counter() - t0
        return ev

    def _phase(self, name: str, total: int, unit: str) -> Any:
        from farmcover.train.progress import Progress

        progress = self.progress if self.progress is not None else Progress(enabled=False)
        return progress.phase(name, total, unit)

    def save(self, steps: int) -> Path:
        path = save_checkpoint(self.model, self.checkpoint_dir, steps, self.keep)  # type: ignore[arg-type]
        self.on_checkpoint(steps)
        return path

    def _on_step(self) -> bool:
        if self.phase is not None:
            self.phase.update(int(self.training_env.num_envs))
        return not (self.stop_requested or self.advance)


def stage_done(stage: Stage, ev: QuickEval, steps: int, log: Callable[[str], None]) -> bool:
    """True (and said) when ``ev`` meets the completion threshold of a stage that is not the last."""
    thr = stage.completion_threshold
    if stage.last or thr is None or ev.completion_rate < thr:
        return False
    log(f"stage {stage.name}: completion {ev.completion_rate:.2f} ≥ {thr:.2f} at {steps} steps; advancing")
    return True


def evaluation_columns(ev: QuickEval) -> dict[str, Any]:
    """The ``metrics.csv`` columns of an evaluation."""
    return {
        "eval_completion_rate": ev.completion_rate,
        "eval_steps_mean": ev.steps_mean,
        "eval_coverage_mean": ev.coverage_mean,
        "eval_ratio_to_lower_bound": ev.ratio_to_lower_bound_mean,
    }


def keep_if_best(
    run_dir: Path,
    model: Any,
    ev: QuickEval,
    steps: int,
    stage: str,
    wall_s: float,
    best: tuple[float, float, float] | None,
) -> tuple[float, float, float] | None:
    """Write ``best_model.zip`` (``model``) and ``best_model.json`` in ``run_dir`` when ``ev`` beats ``best``;
    the new best score, or None when ``ev`` does not beat it."""
    score = _score(ev)
    if best is not None and score <= best:
        return None
    save_model_atomic(model, run_dir / "best_model.zip")
    info = {"timesteps": steps, "stage": stage, "wall_s": round(wall_s, 3), **ev.as_dict()}
    write_text_atomic(run_dir / "best_model.json", json.dumps(info, indent=2))
    return score


def _score(ev: QuickEval) -> tuple[float, float, float]:
    """Order of evaluations: completion rate, then fewer steps, then coverage (higher is better)."""
    steps = ev.steps_mean if not math.isnan(ev.steps_mean) else float("inf")
    return (ev.completion_rate, -steps, ev.coverage_mean)


def _mean_of(buffer: Any, key: str) -> float | None:
    if not buffer:
        return None
    return float(np.mean([ep[key] for ep in buffer]))
