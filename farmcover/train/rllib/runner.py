"""``farmcover train SCENARIO --backend rllib``: RLlib PPO (new API stack), one module for every drone.

The run folder is the one ``farmcover train`` writes (:mod:`farmcover.train.runner`): ``scenario.yaml``,
``run.json`` (``"vec": "rllib"`` and the Ray settings), ``state.json``, ``checkpoints/``, ``tb/``,
``metrics.csv``, ``model.zip``, ``eval.json``, ``best_model.zip``, ``learning_curve.png``, ``eval.gif``.
Checkpoints hold the policy in farmcover's format and the learner state for ``--resume``
(:mod:`farmcover.train.rllib.state`).

What runs where: the driver (this process) holds RLlib's learner (``num_learners=0``: the PPO update runs
here, on one torch thread) and, with ``--env-runners 0``, samples too; each of ``--env-runners N`` is a Ray
actor (one CPU) stepping ``--envs-per-runner M`` copies of farmcover_v0. Steps are agent-steps, as in the
SB3 route: one env step of ``k`` drones counts ``k``.

Same sections as the SB3 route: ``training.ppo`` (translated, :mod:`farmcover.train.rllib.settings`),
``n_envs`` (the train batch is ``n_steps × n_envs`` env steps), the imitation warm-start (run on the same
network in the driver, then copied into the learner), the curriculum (a new algorithm per stage, the learner
state carried over), ``checkpoint_every``, ``eval_every``, ``eval_episodes``, ``keep_checkpoints``.

Fault tolerance: a failed env runner is restarted by RLlib (``restart_failed_env_runners``) and the
iteration goes on with the others; a killed driver resumes from the newest checkpoint with ``--resume``.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from farmcover.config import Scenario
from farmcover.errors import ScenarioError
from farmcover.train.callbacks import MetricsLog, evaluation_columns, keep_if_best, stage_done
from farmcover.train.curriculum import Stage, stages_of
from farmcover.train.evaluation import TRAIN_EVAL_SEED, QuickEval, quick_evaluate
from farmcover.train.progress import Progress
from farmcover.train.rllib.settings import RllibSettings, rllib_settings
from farmcover.train.run_folder import RunFolder, RunFolderError
from farmcover.train.runner import (
    TrainingInterrupted,
    TrainResult,
    _finish_artifacts,
    _install_signal_handlers,
    _restore_signal_handlers,
    check_training,
    interrupted,
    outcome_text,
    run_state,
    scaled_eval_every,
    warm_start,
)

__all__ = ["check_rllib", "train_rllib"]

#: the ``vec`` value run.json records for an RLlib run (a resume must use the same backend)
BACKEND = "rllib"


def check_rllib(scenario: Scenario, env_runners: int, envs_per_runner: int) -> RllibSettings:
    """The checks made before the run folder is touched: the SB3 ones, the translation, the runner counts."""
    check_training(scenario)
    settings = rllib_settings(scenario)
    if env_runners < 0:
        raise ScenarioError(f"--env-runners: must be 0 or more (got {env_runners})")
    if envs_per_runner < 1:
        raise ScenarioError(f"--envs-per-runner: must be at least 1 (got {envs_per_runner})")
    return settings


def _shared_policy(agent_id: Any, episode: Any = None, **kwargs: Any) -> str:
    from farmcover.train.rllib.env import POLICY_ID

    return POLICY_ID


def train_rllib(
    scenario: Scenario,
    out: str | Path,
    *,
    timesteps: int | None = None,
    quick: bool = False,
    seed: int | None = None,
    resume: bool = False,
    address: str | None = None,
    env_runners: int = 0,
    envs_per_runner: int = 1,
    progress: bool | Progress = True,
    log: Any = None,
) -> TrainResult:
    """Train (or resume) the shared policy of ``scenario`` with RLlib into the run folder ``out``.

    Args:
        scenario, out, timesteps, quick, seed, resume, progress, log: as :func:`farmcover.train.train`.
        address: None starts a local Ray instance on 127.0.0.1; ``auto`` or ``HOST:PORT`` joins a cluster.
        env_runners: Ray actors that sample (0: the driver samples).
        envs_per_runner: farmcover_v0 copies each runner steps.

    Raises:
        RunFolderError: ``out`` holds a run (without ``resume``), another scenario's run, or an SB3 run.
        TrainingInterrupted: SIGINT/SIGTERM arrived; a checkpoint was written first.
        ClusterError: Ray is missing or the address cannot be reached.
    """
    prog = progress if isinstance(progress, Progress) else Progress(enabled=bool(progress), write=log)
    with prog:
        return _train(
            scenario,
            Path(out),
            timesteps=timesteps,
            quick=quick,
            seed=seed,
            resume=resume,
            address=address,
            runners=(env_runners, envs_per_runner),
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
    address: str | None,
    runners: tuple[int, int],
    prog: Progress,
    say: Any,
) -> TrainResult:
    t_start = time.perf_counter()
    torch.set_num_threads(1)
    tr = scenario.training
    seed = tr.seed if seed is None else int(seed)
    total = int(timesteps if timesteps is not None else (tr.quick_timesteps if quick else tr.timesteps))
    settings = check_rllib(scenario, *runners)
    from farmcover.distributed.cluster import connect

    num_cpus = max(runners[0], os.cpu_count() or 1)
    # Ray first: an unreachable address or a missing Ray leaves no run folder behind
    with connect(address, num_cpus=num_cpus) as cluster:
        folder = RunFolder(run_dir)
        if resume:
            info = folder.reopen(scenario)
            if info.get("vec") != BACKEND:
                raise RunFolderError(
                    f"{run_dir}: the run there was trained with --vec {info.get('vec')} "
                    "(stable-baselines3); resume it without --backend rllib"
                )
            seed = int(info.get("seed", seed))
        else:
            info = folder.create(scenario, seed=seed, vec=BACKEND)
        from farmcover.field import build_grid
        from farmcover.train.warmup import warm_up

        stages = stages_of(scenario, build_grid(scenario))
        state = folder.read_state() if resume else {}
        say(warm_up(scenario, prog, grid=stages[0].grid).describe())
        info["rllib"] = {
            "env_runners": runners[0],
            "envs_per_runner": runners[1],
            "address": "local" if cluster.started_here else cluster.address,
            "cluster_cpus": cluster.num_cpus,
        }
        loop = RllibLoop(
            scenario, folder, stages, state, settings, seed=seed, runners=runners, prog=prog, say=say
        )
        try:
            resumed_from = loop.resume() if resume else None
            folder.record_start(info, resumed_from, total)
            loop.imitation_done = tr.imitation is None or (
                resumed_from is not None and bool(state.get("imitation_done", resumed_from > 0))
            )
            loop.run(total, t_start)
            return loop.finish(resumed_from)
        finally:
            loop.stop()


class RllibLoop:
    """One start of an RLlib run: the imitation warm-start when due, then PPO iterations stage by stage.

    Attributes ``stop_requested`` and ``signum`` are set by the SIGINT/SIGTERM handler (as on the SB3
    callback); they are read between train iterations.
    """

    def __init__(
        self,
        scenario: Scenario,
        folder: RunFolder,
        stages: list[Stage],
        state: dict[str, Any],
        settings: RllibSettings,
        *,
        seed: int,
        runners: tuple[int, int],
        prog: Progress,
        say: Any,
        env_name: str | None = None,
    ) -> None:
        from farmcover.train.load import observation_space, spaces_env
        from farmcover.train.model import build_ppo

        self.scenario, self.folder, self.stages, self.settings = scenario, folder, stages, settings
        self.seed, self.runners, self.prog, self.say = seed, runners, prog, say
        self.stage_idx = min(int(state.get("stage", 0)), len(stages) - 1)
        self.stage_start = int(state.get("stage_started_at", 0))
        self.wall_offset = float(state.get("wall_s", 0.0))
        self.imitation_done = False
        self.imitation: dict[str, Any] | None = None
        self.stop_requested = False
        self.signum: int | None = None
        self.steps = 0
        self.learn_s = 0.0
        #: an evaluation met the stage's completion threshold: the stage ends after this iteration
        self._advance = False
        self.last_eval: QuickEval | None = None
        self.last_eval_steps: int | None = None
        self.best_score = folder.best_score(self.stages[self.stage_idx].name)
        self._t0 = time.perf_counter()
        self.obs_space = observation_space(scenario)
        # farmcover's policy format: an SB3 model of the same network, the module's weights copied in
        with warnings.catch_warnings():  # SB3 checks its batch size against the one-slot spaces env
            warnings.simplefilter("ignore", UserWarning)
            self.mirror = build_ppo(scenario, spaces_env(scenario, self.obs_space), seed=seed)
        self.k = int(scenario.fleet.count)
        self.algo: Any = None
        #: the registered env the runners step (farmcover's own MultiAgentEnv unless a benchmark swaps it)
        self.env_name = env_name
        self._build(self.seed)

    @property
    def stage(self) -> Stage:
        return self.stages[self.stage_idx]

    def wall_s(self) -> float:
        return self.wall_offset + (time.perf_counter() - self._t0)

    # ------------------------------------------------------------------ the algorithm
    def _config(self, seed: int) -> Any:
        from gymnasium import spaces
        from ray.rllib.algorithms.ppo import PPOConfig
        from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
        from ray.rllib.core.rl_module.rl_module import RLModuleSpec

        from farmcover.sim.actions import N_ACTIONS
        from farmcover.train.model import policy_kwargs
        from farmcover.train.rllib.env import ENV_NAME, POLICY_ID, env_config
        from farmcover.train.rllib.module import SharedPolicyModule

        stage = self.stage
        clouds = None if stage.clouds == self.scenario.clouds else stage.clouds
        module = RLModuleSpec(
            module_class=SharedPolicyModule,
            observation_space=self.obs_space,
            action_space=spaces.Discrete(N_ACTIONS),
            model_config={"policy_kwargs": policy_kwargs(self.scenario, self.obs_space)},
        )
        n_runners, per_runner = self.runners
        return (
            PPOConfig()
            .environment(self.env_name or ENV_NAME, env_config=env_config(self.scenario, clouds, stage.grid))
            .framework("torch")
            .env_runners(
                num_env_runners=n_runners,
                num_envs_per_env_runner=per_runner,
                num_cpus_per_env_runner=1,
                rollout_fragment_length="auto",
            )
            .learners(num_learners=0)
            .multi_agent(policies={POLICY_ID}, policy_mapping_fn=_shared_policy)
            .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={POLICY_ID: module}))
            .training(**self.settings.training)
            .fault_tolerance(restart_failed_env_runners=True)
            .debugging(seed=seed, log_level="ERROR")
        )

    def _build(self, seed: int, carry: dict[str, Any] | None = None) -> None:
        from farmcover.train.rllib.env import register

        register()
        with warnings.catch_warnings():
            # RLlib registers its env wrapper with gymnasium again for every algorithm it builds
            warnings.filterwarnings("ignore", message=".*Overriding environment")
            self.algo = self._config(seed).build_algo()
        self._steps0 = self.steps  # the algorithm's step counters start at 0
        if carry is not None:
            self._set_learner_state(carry)

    def _set_learner_state(self, payload: dict[str, Any]) -> None:
        self.algo.learner_group.set_state(payload)
        self.algo.env_runner_group.sync_weights(
            from_worker_or_learner_group=self.algo.learner_group, inference_only=True
        )

    def _learner_state(self) -> dict[str, Any]:
        from farmcover.train.rllib.state import learner_payload

        return learner_payload(self.algo.learner_group.get_state())

    def _weights(self) -> dict[str, Any]:
        from farmcover.train.rllib.env import POLICY_ID
        from farmcover.train.rllib.state import module_weights

        return module_weights(self.algo.learner_group.get_state(components="learner/rl_module"), POLICY_ID)

    def _sync_mirror(self) -> Any:
        """The SB3 mirror with the learner's current weights."""
        from farmcover.train.rllib.state import load_module_weights

        return load_module_weights(self.mirror, self._weights())

    def stop(self) -> None:
        if self.algo is not None:
            self.algo.stop()
            self.algo = None

    # ------------------------------------------------------------------ checkpoints
    def resume(self) -> int | None:
        """Load the newest learner state that loads; its step count (None: none loads, start over)."""
        from farmcover.train.rllib.state import list_learner_states, load_learner_state

        for steps, path in reversed(list_learner_states(self.folder.checkpoints)):
            try:
                payload = load_learner_state(path)
            except Exception:  # a damaged or foreign file: try the next one
                continue
            self.stop()
            self.steps = steps
            try:
                self._build(self.seed + steps, carry=payload)  # fresh episodes seeded from the step count
            except Exception:  # tensors of another network
                self.stop()
                self.steps = 0
                self._build(self.seed)
                continue
            self.say(f"resuming from {path.name} at {steps} steps (stage {self.stage.name})")
            return steps
        self.say(f"{self.folder.path}: no checkpoint loads; starting from step 0")
        self.stage_idx, self.stage_start, self.wall_offset = 0, 0, 0.0
        return None

    def checkpoint(self, steps: int) -> Path:
        from farmcover.train.checkpoints import checkpoint_path
        from farmcover.train.rllib.state import prune, save_learner_state

        ckpt = self.folder.checkpoints
        save_learner_state(self._learner_state(), ckpt, steps)
        path = self._export(checkpoint_path(ckpt, steps))
        prune(ckpt, self.scenario.training.keep_checkpoints)
        self.record_state(steps)
        return path

    def _export(self, path: Path) -> Path:
        from farmcover.train.checkpoints import save_model_atomic

        return save_model_atomic(self._sync_mirror(), path)

    def record_state(self, steps: int) -> None:
        self.folder.write_state(run_state(self, steps, self.wall_s()))

    # ------------------------------------------------------------------ the run
    def run(self, total: int, t_start: float) -> None:
        tr = self.scenario.training
        self.wall_offset += time.perf_counter() - t_start  # numba kernels, Ray, the algorithm
        self._t0 = time.perf_counter()
        self.metrics = MetricsLog(self.folder.path / "metrics.csv")
        rollout = self.settings.train_batch * self.k
        self.eval_every = scaled_eval_every(tr.eval_every, total - self.steps, rollout)
        self._next_eval = (self.steps // self.eval_every + 1) * self.eval_every
        self._next_ckpt = (self.steps // tr.checkpoint_every + 1) * tr.checkpoint_every
        from torch.utils.tensorboard import SummaryWriter

        self.tb = SummaryWriter(str(self.folder.path / "tb" / "rllib"))
        old = _install_signal_handlers(lambda: self)
        try:
            if not self.imitation_done:
                self._imitate()
            self._iterations(total)
            self.checkpoint(self.steps)
        finally:
            _restore_signal_handlers(old)
            self.metrics.close()
            self.tb.close()

    def _iterations(self, total: int) -> None:
        from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS

        remaining = max(0, total - self.steps)
        phase = self.prog.phase("PPO (RLlib)", remaining, unit="agent-steps")
        tr = self.scenario.training
        while self.steps < total:
            if self.stop_requested:
                raise self._interrupted(f"at {self.steps} steps", "continue with")
            t0 = time.perf_counter()
            result = self.algo.train()
            dt = time.perf_counter() - t0
            self.learn_s += dt
            runners = result.get(ENV_RUNNER_RESULTS, {})
            lifetime = float(runners.get("num_env_steps_sampled_lifetime", 0.0))
            before = self.steps
            self.steps = self._steps0 + round(lifetime) * self.k
            phase.update(self.steps - before)
            row = self._row(runners, (self.steps - before) / max(dt, 1e-9))
            if self.steps >= self._next_eval:
                self._next_eval = (self.steps // self.eval_every + 1) * self.eval_every
                row.update(self._evaluate_row(self.steps))
            self.metrics.write(row)
            self._tensorboard(row)
            if self.steps >= self._next_ckpt:
                self._next_ckpt = (self.steps // tr.checkpoint_every + 1) * tr.checkpoint_every
                self.checkpoint(self.steps)
            stage = self.stage
            if not stage.last and (
                self._advance
                or (stage.max_timesteps is not None and self.steps >= self.stage_start + stage.max_timesteps)
            ):
                self._next_stage()
        phase.set_total(phase.n)
        phase.close()

    def _row(self, runners: dict[str, Any], rate: float) -> dict[str, Any]:
        ret = runners.get("episode_return_mean")
        length = runners.get("episode_len_mean")
        return {
            "timesteps": self.steps,
            "wall_s": round(self.wall_s(), 3),
            "stage": self.stage.name,
            "agent_steps_per_s": rate,
            # per drone, as SB3's VecMonitor counts one drone's slot
            "ep_rew_mean": None if ret is None or not np.isfinite(ret) else float(ret) / self.k,
            "ep_len_mean": None if length is None or not np.isfinite(length) else float(length),
        }

    def _tensorboard(self, row: dict[str, Any]) -> None:
        for key, value in row.items():
            if key not in ("timesteps", "stage") and isinstance(value, int | float):
                self.tb.add_scalar(f"rllib/{key}", float(value), self.steps)
        self.tb.flush()

    def _evaluate_row(self, steps: int) -> dict[str, Any]:
        ev = self.evaluate(steps)
        score = keep_if_best(
            self.folder.path, self.mirror, ev, steps, self.stage.name, self.wall_s(), self.best_score
        )
        if score is not None:
            self.best_score = score
        if stage_done(self.stage, ev, steps, self.say):
            self._advance = True
        return evaluation_columns(ev)

    def evaluate(
        self, steps: int, frames: list[np.ndarray] | None = None, episodes: int | None = None
    ) -> QuickEval:
        """Play ``training.eval_episodes`` held-out episodes of the stage with the current weights."""
        n = self.scenario.training.eval_episodes if episodes is None else episodes
        with self.prog.phase(f"evaluation at {steps:,} steps", n, "episodes") as phase:
            ev = quick_evaluate(
                self.scenario,
                self._sync_mirror(),
                n,
                TRAIN_EVAL_SEED,
                clouds=self.stage.clouds,
                grid=self.stage.grid,
                frames=frames,
                on_episodes=phase.update,
            )
        if episodes is None:
            self.last_eval, self.last_eval_steps = ev, steps
        return ev

    def _next_stage(self) -> None:
        if not self._advance:
            self.say(
                f"stage {self.stage.name}: step budget {self.stage.max_timesteps} spent at {self.steps} "
                "steps; advancing"
            )
        carry = self._learner_state()
        self.stop()
        self.stage_idx += 1
        self.stage_start = self.steps
        self._advance = False
        self.best_score = None
        self._build(self.seed + self.steps, carry=carry)
        self.say(f"stage {self.stage.name} from {self.steps} steps")

    def _imitate(self) -> None:
        """The imitation warm-start on the SB3 network of the same shape, copied into the learner."""
        from farmcover.train.imitation import ImitationInterrupted
        from farmcover.train.rllib.env import POLICY_ID
        from farmcover.train.rllib.state import mirror_weights

        try:
            report = warm_start(self, self.mirror, lambda: self.stop_requested)
        except ImitationInterrupted:
            raise self._interrupted("during the imitation warm-start", "repeat the warm-start with") from None
        weights = mirror_weights(self.mirror)
        self._set_learner_state({"learner": {"rl_module": {POLICY_ID: weights}}})
        self.imitation = report.as_dict()
        self.imitation_done = True
        self.checkpoint(self.steps)
        self.folder.write_json("imitation.json", self.imitation)
        # the imitated policy's evaluation: the learning curve's first point (as on the SB3 route)
        row = {"timesteps": self.steps, "wall_s": round(self.wall_s(), 3), "stage": self.stage.name}
        self.metrics.write({**row, **self._evaluate_row(self.steps)})

    def _interrupted(self, where: str, then: str) -> TrainingInterrupted:
        import signal

        path = self.checkpoint(self.steps)
        return interrupted(path, self.signum if self.signum is not None else signal.SIGINT, where, then)

    # ------------------------------------------------------------------ the end
    def finish(self, resumed_from: int | None) -> TrainResult:
        """Export model.zip, evaluate it, write eval.json, the learning curve and the GIF."""
        run_dir = self.folder.path
        steps = self.steps
        model_path = self._export(run_dir / "model.zip")
        frames: list[np.ndarray] = []
        if self.last_eval is not None and self.last_eval_steps == steps:
            self.evaluate(steps, frames=frames, episodes=1)
            ev = self.last_eval
        else:
            ev = self.evaluate(steps, frames=frames)
        evaluation = {**ev.as_dict(), "stage": self.stage.name, "seed": TRAIN_EVAL_SEED}
        self.folder.write_json("eval.json", evaluation)
        _finish_artifacts(run_dir, frames, self.say)
        rate = (steps - (resumed_from or 0)) / max(self.learn_s, 1e-9)
        self.say(
            f"trained {steps} steps with RLlib in {self.wall_s():.1f} s ({rate:,.0f} agent-steps/s); "
            f"{outcome_text(ev)} → {model_path}"
        )
        return TrainResult(
            run_dir,
            model_path,
            steps,
            self.wall_s(),
            rate,
            resumed_from,
            evaluation,
            self.imitation,
            dict(self.prog.timings),
        )
