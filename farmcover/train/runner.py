"""``farmcover train``: one shared PPO policy for all drones, in a run folder that can be resumed.

Run folder (``--out``)::

    scenario.yaml          the resolved scenario (paths made absolute), what the run trains on
    run.json               seeds, budget, vec route, library versions, scenario digest, each start/resume
    state.json             curriculum stage and step count of the newest checkpoint
    checkpoints/           model_<steps>.zip, written atomically, the newest ``keep_checkpoints`` kept
    tb/                    TensorBoard logs (``tensorboard --logdir <out>/tb``)
    metrics.csv            one row per PPO update: steps, wall time, throughput, episode reward, evaluations
    model.zip              the final policy (load it with ``farmcover evaluate --policy``)
    eval.json              its quick evaluation on ``training.eval_episodes`` held-out seeds
    learning_curve.png     reward and evaluation completion against steps
    eval.gif               one evaluation episode
    best_model.zip         the best evaluated policy so far, and best_model.json its evaluation
    imitation.json         the imitation warm-start's report (when the scenario has one)

:class:`~farmcover.train.run_folder.RunFolder` checks the folder and writes its files;
:class:`StageLoop` runs the imitation warm-start and the curriculum stages of one start of the run.

Steps are agent-steps: one step of ``n_envs`` environments with ``k`` drones counts ``n_envs · k``.
"""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from farmcover.config import Scenario
from farmcover.errors import FarmcoverError, ScenarioError
from farmcover.train.callbacks import MetricsLog, RunCallback
from farmcover.train.checkpoints import load_newest, save_checkpoint, save_model_atomic
from farmcover.train.curriculum import Stage, stages_of
from farmcover.train.evaluation import TRAIN_EVAL_SEED, QuickEval, quick_evaluate
from farmcover.train.model import build_ppo, ppo_kwargs, training_scenario
from farmcover.train.progress import Progress
from farmcover.train.run_folder import RunFolder, RunFolderError, library_versions, resolved_scenario
from farmcover.train.vec import VecKind, make_vec_env

__all__ = [
    "RunFolderError",
    "StageLoop",
    "TrainResult",
    "TrainingInterrupted",
    "check_training",
    "library_versions",
    "resolved_scenario",
    "scaled_eval_every",
    "train",
]


class TrainingInterrupted(FarmcoverError):
    """SIGINT/SIGTERM stopped training; a checkpoint was written first."""

    def __init__(self, message: str, checkpoint: Path, signum: int) -> None:
        super().__init__(message)
        self.checkpoint = checkpoint
        self.signum = signum


@dataclass
class TrainResult:
    """What a finished (or interrupted) run left behind."""

    run_dir: Path
    model_path: Path
    timesteps: int
    wall_s: float
    agent_steps_per_s: float
    resumed_from: int | None
    evaluation: dict[str, Any] = field(default_factory=dict)
    #: the imitation warm-start of this start of the run (None when there was none)
    imitation: dict[str, Any] | None = None
    #: seconds of each phase of this start of the run (numba kernels, imitation rounds, PPO with the
    #: evaluations inside it, each evaluation), by name
    phases_s: dict[str, float] = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------- train


def check_training(scenario: Scenario, *, with_field: bool = False) -> None:
    """The checks :func:`train` makes before it touches the run folder (``farmcover validate`` runs them too).

    PPO keys and values, the network's size and the imitation teacher; with ``with_field`` also that every
    curriculum stage gives observations of the same shape (builds one Sim per stage, trains nothing).

    Raises:
        ScenarioError: naming the key at fault.
    """
    ppo_kwargs(scenario)
    _check_imitation(scenario)
    stages = stages_of(scenario)
    if with_field and len(stages) > 1:
        _check_stage_spaces(scenario, stages)


def train(
    scenario: Scenario,
    out: str | Path,
    *,
    timesteps: int | None = None,
    quick: bool = False,
    seed: int | None = None,
    resume: bool = False,
    vec: VecKind | None = None,
    progress: bool | Progress = True,
    log: Any = None,
) -> TrainResult:
    """Train (or resume training) the shared policy of ``scenario`` into the run folder ``out``.

    Args:
        scenario: the scenario; ``training`` gives the PPO settings, budget, curriculum and checkpointing.
        out: run folder (created).
        timesteps: total agent-steps; ``training.timesteps`` (or ``training.quick_timesteps`` with ``quick``).
        quick: use the short budget of ``make train``.
        seed: overrides ``training.seed``.
        resume: continue from the newest checkpoint of ``out`` that loads (weights, optimizer, step count).
        vec: ``native`` (default from the scenario) or ``supersuit``.
        progress: show each phase's progress (numba kernels, imitation rounds, PPO, evaluations): bars on
            a terminal, a line every 15 s otherwise (:mod:`farmcover.train.progress`); a
            :class:`~farmcover.train.progress.Progress` to choose the display.
        log: a ``print``-like function for status lines (default: stderr; progress lines without a
            terminal go there too).

    Raises:
        RunFolderError: ``out`` already holds a run (without ``resume``) or another scenario's run.
        TrainingInterrupted: SIGINT/SIGTERM arrived; a checkpoint was written before raising.
    """
    prog = progress if isinstance(progress, Progress) else Progress(enabled=bool(progress), write=log)
    with prog:  # an exception marks the open phases stopped; the progress timer thread always ends
        return _train(
            scenario,
            Path(out),
            timesteps=timesteps,
            quick=quick,
            seed=seed,
            resume=resume,
            vec=vec,
            prog=prog,
            say=log if log is not None else prog.say,
        )


def _train(
    scenario: Scenario,
    run_dir: Path,
    *,
    timesteps: int | None,
    quick: bool,
    seed: int | None,
    resume: bool,
    vec: VecKind | None,
    prog: Progress,
    say: Any,
) -> TrainResult:
    t_start = time.perf_counter()
    torch.set_num_threads(1)
    tr = scenario.training
    seed = tr.seed if seed is None else int(seed)
    vec_kind: VecKind = vec if vec is not None else tr.vec
    total = int(timesteps if timesteps is not None else (tr.quick_timesteps if quick else tr.timesteps))
    check_training(scenario)  # validate before touching the folder
    folder = RunFolder(run_dir)
    if resume:
        info = folder.reopen(scenario)
        seed = int(info.get("seed", seed))
        vec_kind = vec if vec is not None else info.get("vec", vec_kind)
    else:
        info = folder.create(scenario, seed=seed, vec=vec_kind)
    from farmcover.field import build_grid

    # the one grid of the run: every stage's environments and evaluations are played on it
    stages = stages_of(scenario, build_grid(scenario))
    if len(stages) > 1:
        _check_stage_spaces(scenario, stages)
    state = folder.read_state() if resume else {}

    from farmcover.train.warmup import warm_up

    say(warm_up(scenario, prog, grid=stages[0].grid).describe())
    loop = StageLoop(scenario, folder, stages, state, seed=seed, vec=vec_kind, progress=prog, say=say)
    resumed_from = loop.resume(state) if resume else None
    folder.record_start(info, resumed_from, total)
    loop.imitation_done = tr.imitation is None or (
        resumed_from is not None and bool(state.get("imitation_done", resumed_from > 0))
    )
    loop.run(total, t_start)
    return _finish(loop, resumed_from)


class StageLoop:
    """One start of a run: the imitation warm-start when it is due, then PPO stage by stage.

    A stage ends at its ``max_timesteps`` or when an evaluation meets its ``completion_threshold``
    (the callback's ``advance``); the next one gets fresh envs seeded ``seed + steps`` and a new callback.
    The curriculum position (``stage_idx``, ``stage_start``) lives here, so the ``state.json`` written at
    each checkpoint and the signal handler always see the current stage and callback.

    Args:
        scenario: the run's scenario; stages: its curriculum (:func:`~farmcover.train.curriculum.stages_of`).
        folder: the run folder; state: its ``state.json`` (empty for a new run).
        seed: the run's seed; vec: the vec route.
        progress: the progress display; say: the status line writer.
    """

    def __init__(
        self,
        scenario: Scenario,
        folder: RunFolder,
        stages: list[Stage],
        state: dict[str, Any],
        *,
        seed: int,
        vec: VecKind,
        progress: Progress,
        say: Any,
    ) -> None:
        self.scenario, self.folder, self.stages = scenario, folder, stages
        self.seed, self.vec, self.prog, self.say = seed, vec, progress, say
        self.stage_idx = min(int(state.get("stage", 0)), len(stages) - 1)
        self.stage_start = int(state.get("stage_started_at", 0))
        self.wall_offset = float(state.get("wall_s", 0.0))
        self.imitation_done = False
        self.imitation: dict[str, Any] | None = None
        #: PPO's own seconds (evaluations inside ``learn`` excluded)
        self.learn_s = 0.0
        self.env = _make_env(scenario, stages[self.stage_idx], seed, vec)
        self.model = build_ppo(
            scenario,
            self.env,
            seed=seed if vec == "native" else None,
            tensorboard_log=str(folder.path / "tb"),
        )
        if vec != "native":
            # PPO(seed=...) calls env.seed(), which SuperSuit's ConcatVecEnv lacks: seed the libraries here
            # and let the vec env be reset with the seed (its constructor does).
            set_random_seed(seed)
            self.model.action_space.seed(seed)
        self.steps_start = int(self.model.num_timesteps)

    @property
    def stage(self) -> Stage:
        return self.stages[self.stage_idx]

    def resume(self, state: dict[str, Any]) -> int | None:
        """Load the newest checkpoint that loads; its step count (None: none loads, the run starts over)."""
        loaded = load_newest(self.model, self.folder.checkpoints)
        if loaded is None:
            self.say(f"{self.folder.path}: no checkpoint loads; starting from step 0")
            self.stage_idx, self.stage_start, self.wall_offset = 0, 0, 0.0
            return None
        resumed_from = loaded[0]
        state_steps = int(state.get("timesteps", resumed_from))
        if state_steps != resumed_from:  # state.json belongs to a newer checkpoint that did not load
            self.wall_offset = self.wall_offset * resumed_from / max(state_steps, 1)
            self.stage_start = min(self.stage_start, resumed_from)
        self.say(f"resuming from {loaded[1].name} at {resumed_from} steps (stage {self.stage.name})")
        # fresh episodes, seeded from the step count so a resumed run is reproducible
        self._new_env(self.seed + resumed_from)
        self.steps_start = int(self.model.num_timesteps)
        return resumed_from

    def run(self, total: int, t_start: float) -> None:
        """Train to ``total`` agent-steps and checkpoint; ``t_start``: when this start of the run began."""
        tr = self.scenario.training
        self.metrics = MetricsLog(self.folder.path / "metrics.csv")
        self.rollout = int(self.model.n_steps) * int(self.env.num_envs)
        self.eval_every = scaled_eval_every(tr.eval_every, total - self.steps_start, self.rollout)
        self.cb = self._callback()
        self.cb.wall_offset_s += time.perf_counter() - t_start  # numba kernels, environments, model
        old_handlers = _install_signal_handlers(lambda: self.cb)
        try:
            if not self.imitation_done:
                self.imitation = self._imitate()
            self._ppo(total)
            steps = int(self.model.num_timesteps)
            save_checkpoint(self.model, self.folder.checkpoints, steps, tr.keep_checkpoints)
            self.record_state(steps)
        finally:
            _restore_signal_handlers(old_handlers)
            self.metrics.close()
            self.env.close()

    def record_state(self, steps: int) -> None:
        """Write ``state.json`` for the checkpoint at ``steps``."""
        self.folder.write_state(run_state(self, steps, self.cb.wall_s()))

    def _ppo(self, total: int) -> None:
        remaining = _rounded_up(total - int(self.model.num_timesteps), self.rollout)
        ppo = self.prog.phase("PPO", remaining, unit="agent-steps")
        self.cb.phase = ppo
        while int(self.model.num_timesteps) < total:
            stage = self.stage
            self._learn(stage, total, ppo)
            steps = int(self.model.num_timesteps)
            if self.cb.stop_requested:
                raise self._interrupted(f"at {steps} steps", "continue with")
            if self.cb.advance or (
                not stage.last
                and stage.max_timesteps is not None
                and steps >= self.stage_start + stage.max_timesteps
            ):
                self._next_stage(steps, ppo)
        ppo.set_total(ppo.n)  # a stage that ended early left less to do than estimated
        ppo.close()

    def _learn(self, stage: Stage, total: int, ppo: Any) -> None:
        """One ``learn`` call: to the end of the stage's budget or of the run, whichever comes first."""
        budget = total - int(self.model.num_timesteps)
        if not stage.last and stage.max_timesteps is not None:
            budget = min(budget, self.stage_start + stage.max_timesteps - int(self.model.num_timesteps))
        if budget <= 0:
            return
        # learn() runs whole rollouts: this call does budget rounded up, the rest of the run after it
        this_call = _rounded_up(budget, self.rollout)
        later = _rounded_up(total - int(self.model.num_timesteps) - this_call, self.rollout)
        ppo.set_total(ppo.n + this_call + later)
        t_learn, eval_s = time.perf_counter(), self.cb.eval_s
        self.model.learn(
            budget, callback=self.cb, reset_num_timesteps=False, tb_log_name="ppo", progress_bar=False
        )
        self.learn_s += time.perf_counter() - t_learn - (self.cb.eval_s - eval_s)  # PPO's own time

    def _next_stage(self, steps: int, ppo: Any) -> None:
        if not self.cb.advance:
            self.say(
                f"stage {self.stage.name}: step budget {self.stage.max_timesteps} spent at {steps} steps; "
                "advancing"
            )
        self.stage_idx += 1
        self.stage_start = steps
        self.wall_offset = self.cb.wall_s()
        self._new_env(self.seed + steps)
        self.cb = self._callback()
        self.cb.phase = ppo
        self.say(f"stage {self.stage.name} from {steps} steps")

    def _new_env(self, seed: int) -> None:
        self.env.close()
        self.env = _make_env(self.scenario, self.stage, seed, self.vec)
        self.model.set_env(self.env)

    def _callback(self) -> RunCallback:
        tr = self.scenario.training
        return RunCallback(
            scenario=self.scenario,
            stage=self.stage,
            checkpoint_dir=self.folder.checkpoints,
            checkpoint_every=tr.checkpoint_every,
            keep=tr.keep_checkpoints,
            eval_every=self.eval_every,
            eval_episodes=tr.eval_episodes,
            metrics=self.metrics,
            wall_offset_s=self.wall_offset,
            on_checkpoint=self.record_state,
            progress=self.prog,
            log=self.say,
            best_score=self.folder.best_score(self.stage.name),
        )

    def _imitate(self) -> dict[str, Any]:
        """The imitation warm-start, checkpointed; its seconds count in the run's wall time. A stop request
        checkpoints and ends the run."""
        from farmcover.train.imitation import ImitationInterrupted

        cb = self.cb
        try:
            report = warm_start(self, self.model, lambda: cb.stop_requested)
        except ImitationInterrupted:
            raise self._interrupted("during the imitation warm-start", "repeat the warm-start with") from None
        imitation = report.as_dict()
        self.imitation_done = True
        steps = int(self.model.num_timesteps)
        save_checkpoint(self.model, self.folder.checkpoints, steps, self.scenario.training.keep_checkpoints)
        self.record_state(steps)
        self.folder.write_json("imitation.json", imitation)
        cb.record_warm_start(self.model, steps)  # the imitated policy's evaluation: the curve's first point
        return imitation

    def _interrupted(self, where: str, then: str) -> TrainingInterrupted:
        """Checkpoint the model after a stop request and return the exception that ends the run."""
        steps = int(self.model.num_timesteps)
        path = save_checkpoint(
            self.model, self.folder.checkpoints, steps, self.scenario.training.keep_checkpoints
        )
        self.record_state(steps)
        return interrupted(path, getattr(self.cb, "signum", signal.SIGINT), where, then)


def run_state(loop: Any, steps: int, wall_s: float) -> dict[str, Any]:
    """``state.json`` of a loop (SB3's or RLlib's) for the checkpoint at ``steps``."""
    return {
        "timesteps": steps,
        "imitation_done": loop.imitation_done,
        "stage": loop.stage_idx,
        "stage_name": loop.stage.name,
        "stage_started_at": loop.stage_start,
        "wall_s": round(wall_s, 3),
    }


def warm_start(loop: Any, model: Any, should_stop: Any) -> Any:
    """The imitation warm-start of a loop into ``model`` (SB3's PPO, or the RLlib route's SB3 mirror), its
    status line said; :class:`~farmcover.train.imitation.ImitationInterrupted` on a stop request."""
    from farmcover.train.imitation import pretrain

    report = pretrain(
        loop.scenario,
        model,
        loop.seed,
        say=loop.say,
        should_stop=should_stop,
        progress=loop.prog,
        grid=loop.stages[0].grid,
    )
    loop.say(
        f"imitation warm-start from {report.teacher}: {report.samples:,} samples in "
        f"{report.seconds:.0f} s, accuracy {report.final_accuracy:.1%}"
    )
    return report


def interrupted(path: Path, signum: int, where: str, then: str) -> TrainingInterrupted:
    """The exception that ends a run stopped by ``signum`` after its checkpoint ``path`` was written."""
    return TrainingInterrupted(
        f"interrupted by {signal.Signals(signum).name} {where}; checkpoint {path} ({then} --resume)",
        path,
        int(signum),
    )


def outcome_text(ev: QuickEval) -> str:
    """``completion …, coverage …, steps/lower bound …`` of a run's final evaluation."""
    ratio = ev.ratio_to_lower_bound_mean
    ratio_text = f"{ratio:.3f}" if math.isfinite(ratio) else "– (no episode completed)"
    cover = f"completion {ev.completion_rate:.2f}, coverage {ev.coverage_mean:.3f}"
    return f"{cover}, steps/lower bound {ratio_text}"


def _finish(loop: StageLoop, resumed_from: int | None) -> TrainResult:
    """Save model.zip, evaluate it (or reuse the evaluation at the last update), write the artifacts."""
    run_dir, say = loop.folder.path, loop.say
    steps = int(loop.model.num_timesteps)
    wall = loop.cb.wall_s()
    model_path = save_model_atomic(loop.model, run_dir / "model.zip")
    frames: list[np.ndarray] = []
    ev = _final_evaluation(loop, steps, frames)
    evaluation = {**ev.as_dict(), "stage": loop.stage.name, "seed": TRAIN_EVAL_SEED}
    loop.folder.write_json("eval.json", evaluation)
    _finish_artifacts(run_dir, frames, say)
    rate = (steps - loop.steps_start) / max(loop.learn_s, 1e-9)
    say(
        f"trained {steps} steps in {wall:.1f} s ({rate:,.0f} agent-steps/s); {outcome_text(ev)} "
        f"→ {model_path}"
    )
    timings = dict(loop.prog.timings)
    return TrainResult(
        run_dir, model_path, steps, wall, rate, resumed_from, evaluation, loop.imitation, timings
    )


def _final_evaluation(loop: StageLoop, steps: int, frames: list[np.ndarray]) -> QuickEval:
    """The final model's evaluation on the last stage; episode 0's frames go to ``frames``."""
    scenario, model, stage = loop.scenario, loop.model, loop.stage
    cb = loop.cb
    if cb.last_eval is not None and cb.last_eval_steps == steps:
        # the evaluation at the last PPO update: same model, seeds and episodes; episode 0 again for the GIF
        # (episodes play alone as in a batch)
        quick_evaluate(
            scenario, model, 1, TRAIN_EVAL_SEED, clouds=stage.clouds, grid=stage.grid, frames=frames
        )
        return cb.last_eval
    episodes = scenario.training.eval_episodes
    with loop.prog.phase("evaluation", episodes, unit="episodes") as phase:
        return quick_evaluate(
            scenario,
            model,
            episodes,
            TRAIN_EVAL_SEED,
            clouds=stage.clouds,
            grid=stage.grid,
            frames=frames,
            on_episodes=phase.update,
        )


def _check_imitation(scenario: Scenario) -> None:
    from farmcover.planners import check_planner

    im = scenario.training.imitation
    if im is not None:
        where = str(scenario.source) if scenario.source is not None else scenario.display_name
        check_planner(im.planner, f"{where}: training.imitation.planner", error=ScenarioError)


def _make_env(scenario: Scenario, stage: Stage, seed: int, vec: VecKind) -> VecEnv:
    scenario = training_scenario(scenario)
    clouds = None if stage.clouds == scenario.clouds else stage.clouds
    env = make_vec_env(scenario, scenario.training.n_envs, seed, vec=vec, clouds=clouds, grid=stage.grid)
    return VecMonitor(env)


def _check_stage_spaces(scenario: Scenario, stages: list[Stage]) -> None:
    """Refuse a curriculum whose stages give observations of different shapes (one policy must fit all)."""
    from farmcover.env.observations import ObservationBuilder
    from farmcover.field import build_grid
    from farmcover.sim import Sim

    grid = stages[0].grid if stages[0].grid is not None else build_grid(scenario)
    shapes = []
    for st in stages:
        sim = Sim(scenario, batch_size=1, grid=grid, clouds=st.clouds)
        shapes.append(tuple(ObservationBuilder(scenario.with_updates(clouds=st.clouds), sim).space.shape))
    for st, shape in zip(stages[1:], shapes[1:], strict=True):
        if shape != shapes[0]:
            where = str(scenario.source) if scenario.source is not None else scenario.display_name
            raise ScenarioError(
                f"{where}: training.curriculum[{st.index}] ({st.name}): observations of shape {shape} differ "
                f"from stage {stages[0].name}'s {shapes[0]}; the study presets size their obstacle slots "
                "from the clouds, so use the egocentric preset or the same obstacle count in every stage"
            )


def _rounded_up(steps: int, rollout: int) -> int:
    """Agent-steps ``learn(steps)`` runs: whole rollouts of ``rollout`` agent-steps (0 for no budget)."""
    return max(0, -(-int(steps) // rollout) * rollout)


def scaled_eval_every(eval_every: int, budget: int, rollout: int) -> int:
    """``training.eval_every``, shortened so a run of ``budget`` agent-steps evaluates at least twice.

    Evaluations happen after whole PPO updates, so the result is a multiple of the ``rollout``; with
    ``eval_every`` at most half the budget (the scenario's full budgets) it is unchanged. ``make train``
    runs 8,192 steps of two_drones, whose ``eval_every`` is 20,480: without this its learning curve had no
    evaluation and one reward point.
    """
    if budget <= 0:
        return eval_every
    return min(int(eval_every), max(rollout, _rounded_up(-(-budget // 2), rollout)))


def _install_signal_handlers(get_cb: Any) -> dict[int, Any]:
    """SIGINT/SIGTERM ask the running callback to stop (a second signal stops at once)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}

    def handler(signum: int, frame: FrameType | None) -> None:
        cb = get_cb()
        if cb.stop_requested:
            raise KeyboardInterrupt
        cb.stop_requested = True
        cb.signum = signum

    old: dict[int, Any] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, handler)
    return old


def _restore_signal_handlers(old: dict[int, Any]) -> None:
    for sig, h in old.items():
        signal.signal(sig, h)


def _finish_artifacts(run_dir: Path, frames: list[np.ndarray], say: Any) -> None:
    from farmcover.render import save_gif
    from farmcover.train.plots import learning_curve

    try:
        learning_curve(run_dir / "metrics.csv", run_dir / "learning_curve.png")
    except Exception as exc:  # a plot must never lose a trained model
        say(f"learning curve not written: {exc}")
    if frames:
        try:
            save_gif(frames, run_dir / "eval.gif")
        except Exception as exc:
            say(f"evaluation GIF not written: {exc}")
