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
    eval.gif               one evaluation episode (when farmcover.render is available)

Steps are agent-steps: one step of ``n_envs`` environments with ``k`` drones counts ``n_envs · k``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from farmcover.atomic import write_text_atomic
from farmcover.config import Scenario
from farmcover.errors import FarmcoverError, ScenarioError
from farmcover.train.callbacks import MetricsLog, RunCallback
from farmcover.train.checkpoints import list_checkpoints, load_newest, save_checkpoint, save_model_atomic
from farmcover.train.curriculum import Stage, stages_of
from farmcover.train.evaluation import TRAIN_EVAL_SEED, quick_evaluate
from farmcover.train.model import build_ppo, ppo_kwargs, training_scenario
from farmcover.train.progress import Progress
from farmcover.train.vec import VecKind, make_vec_env


class RunFolderError(FarmcoverError):
    """The output folder cannot be used for this run (already holds one, or holds another scenario's)."""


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


# ----------------------------------------------------------------------------------------- run folder


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and :func:`os.replace`."""
    write_text_atomic(path, text)


def resolved_scenario(scenario: Scenario) -> dict[str, Any]:
    """The scenario as a mapping with its file paths made absolute, so the run folder stands on its own."""
    data = scenario.model_dump(mode="json")
    f = data["field"]
    if f.get("path"):
        f["path"] = str(scenario.resolve(f["path"]).resolve())
    f["no_fly"] = [str(scenario.resolve(p).resolve()) for p in f.get("no_fly", [])]
    clouds = [data["clouds"]] + [s["clouds"] for s in data["training"]["curriculum"]]
    for c in clouds:
        c["polygons"] = [str(scenario.resolve(p).resolve()) for p in c.get("polygons", [])]
    data["name"] = scenario.display_name
    return data


def library_versions() -> dict[str, str]:
    """Versions of the libraries a run depends on (written to run.json)."""
    import gymnasium
    import pettingzoo
    import stable_baselines3

    import farmcover

    versions = {
        "farmcover": farmcover.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gymnasium.__version__,
        "pettingzoo": pettingzoo.__version__,
    }
    with contextlib.suppress(Exception):
        import supersuit

        versions["supersuit"] = getattr(supersuit, "__version__", "unknown")
    return versions


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict):
        raise RunFolderError(f"{path}: not a JSON object")
    return data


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


def _make_folder(folder: Path) -> None:
    """Create ``folder`` (and its parents); a read-only place or a file in the way is a RunFolderError."""
    from farmcover.atomic import check_writable

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFolderError(f"{folder}: cannot create the run folder ({exc.strerror or exc})") from None
    try:
        check_writable(folder / "run.json", "run folder file")
    except FarmcoverError as exc:
        raise RunFolderError(str(exc)) from None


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
    ckpt_dir = run_dir / "checkpoints"
    run_json = run_dir / "run.json"
    state_json = run_dir / "state.json"
    digest = scenario.digest()

    if resume:
        if not run_json.is_file():
            raise RunFolderError(
                f"{run_dir}: no run to resume (run.json missing); start one without --resume"
            )
        info = _read_json(run_json)
        if info.get("scenario_digest") != digest:
            raise RunFolderError(
                f"{run_dir}: was started with another scenario "
                f"(digest {str(info.get('scenario_digest'))[:12]}, this one {digest[:12]}); "
                "resume with the same scenario or choose a new --out"
            )
        seed = int(info.get("seed", seed))
        vec_kind = vec if vec is not None else info.get("vec", vec_kind)
    else:
        if run_json.is_file() or list_checkpoints(ckpt_dir):
            raise RunFolderError(
                f"{run_dir}: already holds a run; pass --resume to continue it or choose another --out"
            )
        _make_folder(run_dir)
        info = {
            "scenario": str(scenario.source) if scenario.source is not None else None,
            "scenario_digest": digest,
            "seed": seed,
            "vec": vec_kind,
            "n_envs": tr.n_envs,
            "drones": scenario.fleet.count,
            "ppo": ppo_kwargs(scenario),
            "versions": library_versions(),
            "platform": {"machine": platform.machine(), "system": platform.system(), "cpus": os.cpu_count()},
            "torch_threads": torch.get_num_threads(),
            "starts": [],
        }
        write_atomic(run_dir / "scenario.yaml", yaml.safe_dump(resolved_scenario(scenario), sort_keys=False))
    _make_folder(ckpt_dir)

    stages = stages_of(scenario)
    if len(stages) > 1:
        _check_stage_spaces(scenario, stages)
    state = _read_json(state_json) if (resume and state_json.is_file()) else {}
    stage_idx = min(int(state.get("stage", 0)), len(stages) - 1)
    stage_start = int(state.get("stage_started_at", 0))
    wall_offset = float(state.get("wall_s", 0.0))

    from farmcover.train.warmup import warm_up

    say(warm_up(scenario, prog).describe())
    env = _make_env(scenario, stages[stage_idx], seed, vec_kind)
    model = build_ppo(
        scenario, env, seed=seed if vec_kind == "native" else None, tensorboard_log=str(run_dir / "tb")
    )
    if vec_kind != "native":
        # PPO(seed=...) calls env.seed(), which SuperSuit's ConcatVecEnv lacks: seed the libraries here and
        # let the vec env be reset with the seed (its constructor does).
        set_random_seed(seed)
        model.action_space.seed(seed)
    resumed_from: int | None = None
    if resume:
        loaded = load_newest(model, ckpt_dir)
        if loaded is None:
            say(f"{run_dir}: no checkpoint loads; starting from step 0")
            stage_idx, stage_start, wall_offset = 0, 0, 0.0
        else:
            resumed_from = loaded[0]
            state_steps = int(state.get("timesteps", resumed_from))
            if state_steps != resumed_from:  # state.json belongs to a newer checkpoint that did not load
                wall_offset = wall_offset * resumed_from / max(state_steps, 1)
                stage_start = min(stage_start, resumed_from)
            say(f"resuming from {loaded[1].name} at {resumed_from} steps (stage {stages[stage_idx].name})")
            # fresh episodes, seeded from the step count so a resumed run is reproducible
            env.close()
            env = _make_env(scenario, stages[stage_idx], seed + resumed_from, vec_kind)
            model.set_env(env)
    info["starts"] = [
        *info.get("starts", []),
        {"time": time.time(), "from_timesteps": resumed_from or 0, "total": total},
    ]
    write_atomic(run_json, json.dumps(info, indent=2))

    imitation_done = tr.imitation is None or (
        resumed_from is not None and bool(state.get("imitation_done", resumed_from > 0))
    )
    imitation: dict[str, Any] | None = None

    def record_state(steps: int) -> None:
        write_atomic(
            state_json,
            json.dumps(
                {
                    "timesteps": steps,
                    "imitation_done": imitation_done,
                    "stage": stage_idx,
                    "stage_name": stages[stage_idx].name,
                    "stage_started_at": stage_start,
                    "wall_s": round(cb.wall_s(), 3),
                }
            ),
        )

    metrics = MetricsLog(run_dir / "metrics.csv")
    learn_s = 0.0
    steps_start = int(model.num_timesteps)
    rollout = int(model.n_steps) * int(env.num_envs)
    eval_every = scaled_eval_every(tr.eval_every, total - steps_start, rollout)
    cb = _callback(
        scenario, stages[stage_idx], ckpt_dir, metrics, wall_offset, record_state, prog, say, eval_every
    )
    cb.wall_offset_s += time.perf_counter() - t_start  # numba kernels, environments, model
    old_handlers = _install_signal_handlers(lambda: cb)
    try:
        if not imitation_done:
            imitation = _imitate(scenario, model, seed, cb, ckpt_dir, record_state, say, prog)
            imitation_done = True
            steps = int(model.num_timesteps)
            save_checkpoint(model, ckpt_dir, steps, tr.keep_checkpoints)
            record_state(steps)
            write_atomic(run_dir / "imitation.json", json.dumps(imitation, indent=2))
            cb.record_warm_start(model, steps)  # the imitated policy's evaluation: the curve's first point
        ppo = prog.phase("PPO", _rounded_up(total - int(model.num_timesteps), rollout), unit="agent-steps")
        cb.phase = ppo
        while int(model.num_timesteps) < total:
            stage = stages[stage_idx]
            budget = total - int(model.num_timesteps)
            if not stage.last and stage.max_timesteps is not None:
                budget = min(budget, stage_start + stage.max_timesteps - int(model.num_timesteps))
            if budget > 0:
                # learn() runs whole rollouts: this call does budget rounded up, the rest of the run after it
                this_call = _rounded_up(budget, rollout)
                later = _rounded_up(total - int(model.num_timesteps) - this_call, rollout)
                ppo.set_total(ppo.n + this_call + later)
                t_learn, eval_s = time.perf_counter(), cb.eval_s
                model.learn(
                    budget, callback=cb, reset_num_timesteps=False, tb_log_name="ppo", progress_bar=False
                )
                learn_s += time.perf_counter() - t_learn - (cb.eval_s - eval_s)  # PPO's own time
            steps = int(model.num_timesteps)
            if cb.stop_requested:
                raise _interrupted(
                    model,
                    ckpt_dir,
                    tr.keep_checkpoints,
                    record_state,
                    cb,
                    f"at {steps} steps",
                    "continue with",
                )
            stage_over = cb.advance or (
                not stage.last
                and stage.max_timesteps is not None
                and steps >= stage_start + stage.max_timesteps
            )
            if not stage_over:
                continue
            if not cb.advance:
                say(
                    f"stage {stage.name}: step budget {stage.max_timesteps} spent at {steps} steps; advancing"
                )
            stage_idx += 1
            stage_start = steps
            wall_offset = cb.wall_s()
            env.close()
            env = _make_env(scenario, stages[stage_idx], seed + steps, vec_kind)
            model.set_env(env)
            cb = _callback(
                scenario,
                stages[stage_idx],
                ckpt_dir,
                metrics,
                wall_offset,
                record_state,
                prog,
                say,
                eval_every,
            )
            cb.phase = ppo
            say(f"stage {stages[stage_idx].name} from {steps} steps")
        ppo.set_total(ppo.n)  # a stage that ended early left less to do than estimated
        ppo.close()
        steps = int(model.num_timesteps)
        save_checkpoint(model, ckpt_dir, steps, tr.keep_checkpoints)
        record_state(steps)
    finally:
        _restore_signal_handlers(old_handlers)
        metrics.close()
        env.close()

    wall = cb.wall_s()
    model_path = save_model_atomic(model, run_dir / "model.zip")
    frames: list[np.ndarray] | None = [] if _render_available() else None
    final_stage = stages[stage_idx]
    if cb.last_eval is not None and cb.last_eval_steps == steps:
        ev = cb.last_eval  # the evaluation at the last PPO update: same model, seeds and episodes
        if frames is not None:  # episode 0 again for the GIF (episodes play alone as in a batch)
            quick_evaluate(scenario, model, 1, TRAIN_EVAL_SEED, clouds=final_stage.clouds, frames=frames)
    else:
        with prog.phase("evaluation", tr.eval_episodes, unit="episodes") as phase:
            ev = quick_evaluate(
                scenario,
                model,
                tr.eval_episodes,
                TRAIN_EVAL_SEED,
                clouds=final_stage.clouds,
                frames=frames,
                on_episodes=phase.update,
            )
    evaluation = {**ev.as_dict(), "stage": final_stage.name, "seed": TRAIN_EVAL_SEED}
    write_atomic(run_dir / "eval.json", json.dumps(evaluation, indent=2))
    _finish_artifacts(run_dir, frames, say)
    rate = (steps - steps_start) / max(learn_s, 1e-9)
    ratio = ev.ratio_to_lower_bound_mean
    ratio_text = f"{ratio:.3f}" if math.isfinite(ratio) else "– (no episode completed)"
    say(
        f"trained {steps} steps in {wall:.1f} s ({rate:,.0f} agent-steps/s); completion "
        f"{ev.completion_rate:.2f}, coverage {ev.coverage_mean:.3f}, steps/lower bound {ratio_text} "
        f"→ {model_path}"
    )
    return TrainResult(
        run_dir, model_path, steps, wall, rate, resumed_from, evaluation, imitation, dict(prog.timings)
    )


def _interrupted(
    model: PPO, ckpt_dir: Path, keep: int, record_state: Any, cb: RunCallback, where: str, then: str
) -> TrainingInterrupted:
    """Checkpoint the model after a stop request and return the exception that ends the run."""
    steps = int(model.num_timesteps)
    path = save_checkpoint(model, ckpt_dir, steps, keep)
    record_state(steps)
    signum = getattr(cb, "signum", signal.SIGINT)
    return TrainingInterrupted(
        f"interrupted by {signal.Signals(signum).name} {where}; checkpoint {path} ({then} --resume)",
        path,
        signum,
    )


def _check_imitation(scenario: Scenario) -> None:
    from farmcover.planners import PLANNER_NAMES

    im = scenario.training.imitation
    if im is not None and im.planner not in PLANNER_NAMES:
        where = str(scenario.source) if scenario.source is not None else scenario.display_name
        raise ScenarioError(
            f"{where}: training.imitation.planner: unknown planner {im.planner!r}; "
            f"choose one of: {', '.join(PLANNER_NAMES)}"
        )


def _imitate(
    scenario: Scenario,
    model: PPO,
    seed: int,
    cb: RunCallback,
    ckpt_dir: Path,
    record_state: Any,
    say: Any,
    progress: Progress,
) -> dict[str, Any]:
    """The imitation warm-start; its seconds count in the run's wall time. A stop request checkpoints."""
    from farmcover.train.imitation import ImitationInterrupted, pretrain

    try:
        report = pretrain(
            scenario, model, seed, say=say, should_stop=lambda: cb.stop_requested, progress=progress
        )
    except ImitationInterrupted:
        keep = scenario.training.keep_checkpoints
        where = "during the imitation warm-start"
        raise _interrupted(
            model, ckpt_dir, keep, record_state, cb, where, "repeat the warm-start with"
        ) from None
    say(
        f"imitation warm-start from {report.teacher}: {report.samples:,} samples in {report.seconds:.0f} s, "
        f"accuracy {report.final_accuracy:.1%}"
    )
    return report.as_dict()


def _make_env(scenario: Scenario, stage: Stage, seed: int, vec: VecKind) -> VecEnv:
    scenario = training_scenario(scenario)
    clouds = None if stage.clouds == scenario.clouds else stage.clouds
    env = make_vec_env(scenario, scenario.training.n_envs, seed, vec=vec, clouds=clouds)
    return VecMonitor(env)


def _check_stage_spaces(scenario: Scenario, stages: list[Stage]) -> None:
    """Refuse a curriculum whose stages give observations of different shapes (one policy must fit all)."""
    from farmcover.env.observations import ObservationBuilder
    from farmcover.sim import Sim

    shapes = []
    for st in stages:
        sim = Sim(scenario, batch_size=1, clouds=st.clouds)
        shapes.append(tuple(ObservationBuilder(scenario.with_updates(clouds=st.clouds), sim).space.shape))
    for st, shape in zip(stages[1:], shapes[1:], strict=True):
        if shape != shapes[0]:
            where = str(scenario.source) if scenario.source is not None else scenario.display_name
            raise ScenarioError(
                f"{where}: training.curriculum[{st.index}] ({st.name}): observations of shape {shape} differ "
                f"from stage {stages[0].name}'s {shapes[0]}; the study presets size their obstacle slots "
                "from the clouds, so use the egocentric preset or the same obstacle count in every stage"
            )


def _callback(
    scenario: Scenario,
    stage: Stage,
    ckpt_dir: Path,
    metrics: MetricsLog,
    wall_offset: float,
    on_checkpoint: Any,
    progress: Progress,
    say: Any,
    eval_every: int,
) -> RunCallback:
    tr = scenario.training
    best = ckpt_dir.parent / "best_model.json"
    best_score = None
    if best.is_file():  # a resumed run keeps judging against the best model it already has
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            b = json.loads(best.read_text(encoding="utf-8"))
            if b.get("stage") == stage.name:
                steps = float("inf") if b.get("steps_mean") is None else float(b["steps_mean"])
                best_score = (float(b["completion_rate"]), -steps, float(b["coverage_mean"]))
    return RunCallback(
        scenario=scenario,
        stage=stage,
        checkpoint_dir=ckpt_dir,
        checkpoint_every=tr.checkpoint_every,
        keep=tr.keep_checkpoints,
        eval_every=eval_every,
        eval_episodes=tr.eval_episodes,
        metrics=metrics,
        wall_offset_s=wall_offset,
        on_checkpoint=on_checkpoint,
        progress=progress,
        log=say,
        best_score=best_score,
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


def _render_available() -> bool:
    import importlib

    try:
        mod = importlib.import_module("farmcover.render")
    except ImportError:
        return False
    return hasattr(mod, "render_rgb") and hasattr(mod, "save_gif")


def _finish_artifacts(run_dir: Path, frames: list[np.ndarray] | None, say: Any) -> None:
    from farmcover.train.plots import learning_curve

    try:
        learning_curve(run_dir / "metrics.csv", run_dir / "learning_curve.png")
    except Exception as exc:  # a plot must never lose a trained model
        say(f"learning curve not written: {exc}")
    if frames:
        import importlib

        try:
            importlib.import_module("farmcover.render").save_gif(frames, run_dir / "eval.gif")
        except Exception as exc:
            say(f"evaluation GIF not written: {exc}")
