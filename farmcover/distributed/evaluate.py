"""Evaluation and benchmark episodes spread over Ray tasks, with the numbers of the local run.

A rollout plays its episodes in waves of ``B`` environments side by side (:func:`farmcover.evaluate.rollout`:
``B = min(batch, episodes)``; 32 for ``farmcover evaluate``, 256 for a benchmark row). Here the seed range
is cut into chunks of whole waves and every chunk is one Ray task that builds its own ``Sim`` with the same
``B``: the task's waves are the local run's waves, episode ``e`` still reset with seed ``seed + e``. The
driver puts the per-episode metrics back in seed order and summarises them once, so every number of the
JSON is the local run's (``wall_s_per_episode`` and ``wall_s`` are timings: they differ run to run
anyway; a row's ``wall_s`` on Ray is its chunks' rollout seconds summed).

What travels to a task (put in Ray's object store once per row): the validated scenario (every override
applied), its field grid (built on the driver, so workers need no field file) and the policy: a planner's
name, or the bytes of the policy zip, which the worker loads weights-only exactly as the CLI does (with
``--trust-model`` only if the driver was given it). No model object is pickled across. Workers need
farmcover installed, the same version as the driver (docs/distributed.md).

Benchmarks (``benchmark study`` and ``fields``) play their rows one after another and some rows are copies
of others; :func:`run_rows_on_ray` runs the benchmark twice: a first pass with a player that only submits
each row's chunks and returns an empty row, then the real pass, which takes each row's metrics as its chunks
come back. All rows' chunks are in flight together, so a cluster is kept busy across rows.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from farmcover.distributed.cluster import ClusterError, connect

if TYPE_CHECKING:
    from farmcover.config import Scenario
    from farmcover.evaluate.metrics import EpisodeMetrics
    from farmcover.field.grid import FieldGrid

EVALUATE_BATCH = 32
"""Wave size of ``farmcover evaluate`` (the default ``batch`` of :func:`farmcover.evaluate.rollout`)."""

ADDRESS_HELP = (
    "With --ray: 'auto' (RAY_ADDRESS, or the cluster 'ray start' runs on this machine) or HOST:PORT of a "
    "head node's GCS; default: a local Ray instance on 127.0.0.1."
)
TASKS_HELP = "With --ray: at most this many tasks per rollout (default: one per wave of episodes)."


@dataclass(frozen=True)
class PolicySpec:
    """What a task needs to make the policy itself: a planner's name, or a policy file's bytes.

    Attributes:
        planner: a planner name (``farmcover evaluate --planner``), or None for a trained policy.
        policy_zip: the policy zip's bytes (data, not a pickled model: the worker loads them weights-only).
        policy_name: the zip's file name (a temp file of that name is loaded, so messages name it).
        trust_model: load with ``PPO.load`` (``--trust-model``) instead of weights-only.
        deterministic: the policy's deterministic actions (``evaluation.deterministic``).
    """

    planner: str | None = None
    policy_zip: bytes | None = None
    policy_name: str = "model.zip"
    trust_model: bool = False
    deterministic: bool = True

    @classmethod
    def of_planner(cls, name: str) -> PolicySpec:
        return cls(planner=name)

    @classmethod
    def of_file(
        cls, path: str | Path, *, trust_model: bool = False, deterministic: bool = True
    ) -> PolicySpec:
        """The policy at ``path`` (read here; :class:`ModelLoadError` when it cannot be read)."""
        from farmcover.errors import ModelLoadError

        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise ModelLoadError(f"{p}: policy file not readable ({exc.strerror or exc})") from None
        return cls(policy_zip=data, policy_name=p.name, trust_model=trust_model, deterministic=deterministic)

    def build(self, scenario: Scenario, grid: FieldGrid) -> Any:
        """The policy object, made in the worker (planners fresh; loaded models cached per process)."""
        if self.planner is not None:
            from farmcover.planners import get_planner

            return get_planner(self.planner)
        from farmcover.train.load import LearnedPolicy

        model = _loaded_model(self, scenario, grid)
        return LearnedPolicy(
            scenario, model, deterministic=self.deterministic, name=f"ppo:{Path(self.policy_name).stem}"
        )


#: models loaded in this worker process: (zip digest, scenario digest, trust) -> PPO (a few at most)
_MODELS: dict[tuple[str, str, bool], Any] = {}
_MODELS_KEPT = 4


def _loaded_model(spec: PolicySpec, scenario: Scenario, grid: FieldGrid) -> Any:
    from farmcover.env.observations import ObservationBuilder
    from farmcover.sim import Sim
    from farmcover.train.load import load_policy

    assert spec.policy_zip is not None
    key = (hashlib.sha256(spec.policy_zip).hexdigest(), scenario.digest(), spec.trust_model)
    if key not in _MODELS:
        # the observation space from the grid that came along (the field file may not exist here)
        space = ObservationBuilder(scenario, Sim(scenario, batch_size=1, grid=grid)).space
        with tempfile.TemporaryDirectory(prefix="farmcover-policy-") as tmp:
            path = Path(tmp) / Path(spec.policy_name).name
            path.write_bytes(spec.policy_zip)
            model = load_policy(scenario, path, trust_model=spec.trust_model, obs_space=space)
        if len(_MODELS) >= _MODELS_KEPT:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = model
    return _MODELS[key]


@dataclass(frozen=True)
class RolloutJob:
    """One rollout as its tasks see it: the scenario, its grid, the policy and the wave size."""

    scenario: Scenario
    grid: FieldGrid
    policy: PolicySpec
    wave: int


def play_chunk(job: RolloutJob, first_seed: int, episodes: int) -> tuple[list[EpisodeMetrics], float]:
    """The body of a Ray task: ``episodes`` episodes from seed ``first_seed`` in waves of ``job.wave``.

    Returns the per-episode metrics in seed order and the rollout's seconds.
    """
    from farmcover.evaluate import rollout
    from farmcover.sim import Sim

    policy = job.policy.build(job.scenario, job.grid)
    sim = Sim(job.scenario, batch_size=job.wave, grid=job.grid)
    t0 = time.perf_counter()
    metrics = rollout(job.scenario, policy, episodes, seed=first_seed, sim=sim)
    return metrics, time.perf_counter() - t0


def plan_chunks(episodes: int, seed: int, wave: int, tasks: int | None = None) -> list[tuple[int, int]]:
    """``(first seed, episodes)`` of each chunk: whole waves of ``wave`` episodes, as even as possible.

    Every chunk starts at ``seed + j · wave`` for some ``j``, so its waves are those of one local rollout;
    ``tasks`` caps the chunks (None: one chunk per wave).

    >>> plan_chunks(200, 0, 32)[-2:]
    [(160, 32), (192, 8)]
    >>> plan_chunks(200, 5, 32, tasks=3)
    [(5, 96), (101, 64), (165, 40)]
    """
    if episodes < 1:
        return []
    if wave < 1:
        raise ValueError(f"wave must be at least 1 (got {wave})")
    waves = math.ceil(episodes / wave)
    n = waves if tasks is None else max(1, min(int(tasks), waves))
    out: list[tuple[int, int]] = []
    start = 0
    for i in range(n):
        stop = start + waves // n + (1 if i < waves % n else 0)
        first, last = start * wave, min(episodes, stop * wave)
        out.append((seed + first, last - first))
        start = stop
    return out


@dataclass
class _Pending:
    """The chunks of one submitted rollout, in seed order."""

    refs: list[Any]
    episodes: int


@dataclass
class EpisodePool:
    """Submits rollouts as Ray tasks and collects them, advancing a progress phase as chunks finish.

    Args:
        ray: the ``ray`` module (connected).
        tasks: at most this many chunks per rollout (None: one per wave).
        on_chunk: called with the episodes of every chunk that finishes, in the order they finish.
    """

    ray: Any
    tasks: int | None = None
    on_chunk: Callable[[int], None] = field(default=lambda _n: None)
    _remote: Any = None
    _sizes: dict[Any, int] = field(default_factory=dict)
    _done: dict[Any, tuple[list[Any], float]] = field(default_factory=dict)
    submitted_chunks: int = 0

    def submit(
        self,
        scenario: Scenario,
        policy: PolicySpec,
        episodes: int,
        seed: int,
        *,
        batch: int,
        grid: Any = None,
    ) -> _Pending:
        """Start ``episodes`` episodes from ``seed`` in waves of ``min(batch, episodes)``; returns at once."""
        from farmcover.field import build_grid

        wave = max(1, min(int(batch), int(episodes)))
        job = RolloutJob(scenario, grid if grid is not None else build_grid(scenario), policy, wave)
        if self._remote is None:
            self._remote = self.ray.remote(num_cpus=1)(play_chunk)
        job_ref = self.ray.put(job)
        refs = []
        for first, n in plan_chunks(episodes, seed, wave, self.tasks):
            ref = self._remote.remote(job_ref, first, n)
            self._sizes[ref] = n
            refs.append(ref)
        self.submitted_chunks += len(refs)
        return _Pending(refs, episodes)

    def collect(self, pending: _Pending) -> tuple[list[EpisodeMetrics], float]:
        """The rollout's metrics in seed order and its chunks' seconds summed (waits for its chunks)."""
        while any(ref not in self._done for ref in pending.refs):
            ready, _ = self.ray.wait(list(self._sizes), num_returns=1)
            for ref in ready:
                self._done[ref] = self._get(ref)
                self.on_chunk(self._sizes.pop(ref))
        metrics: list[EpisodeMetrics] = []
        seconds = 0.0
        for ref in pending.refs:
            part, s = self._done.pop(ref)
            metrics += part
            seconds += s
        return metrics, seconds

    def _get(self, ref: Any) -> tuple[list[Any], float]:
        from farmcover.errors import FarmcoverError

        ray = self.ray
        try:
            result: tuple[list[Any], float] = ray.get(ref)
        except ray.exceptions.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            if isinstance(cause, FarmcoverError):
                raise cause from None  # a user mistake found in the task: its own one-line message
            if _no_farmcover(exc):
                raise ClusterError(_NOT_INSTALLED) from None
            raise
        except ray.exceptions.RayError as exc:
            if _no_farmcover(exc):
                raise ClusterError(_NOT_INSTALLED) from None
            text = str(exc).strip().splitlines()
            raise ClusterError(f"a Ray task failed: {text[0] if text else type(exc).__name__}") from None
        return result


_NOT_INSTALLED = (
    "a Ray worker cannot import farmcover: install farmcover (the driver's version, with the farmcover[ray] "
    "extra) on every node of the cluster (docs/distributed.md)"
)


def _no_farmcover(exc: BaseException) -> bool:
    return "No module named 'farmcover" in str(exc)


def rollout_on_ray(
    scenario: Scenario,
    policy: PolicySpec,
    episodes: int,
    seed: int,
    *,
    address: str | None = None,
    tasks: int | None = None,
    batch: int = EVALUATE_BATCH,
    grid: FieldGrid | None = None,
    progress: bool = True,
) -> list[EpisodeMetrics]:
    """:func:`farmcover.evaluate.rollout` of ``episodes`` episodes from ``seed`` on Ray tasks.

    Args:
        scenario: the validated scenario (overrides applied).
        policy: what each task makes its policy from.
        episodes: number of episodes; episode ``e`` is reset with seed ``seed + e``.
        seed: seed of the first episode.
        address: None (a local instance), ``"auto"`` or ``HOST:PORT`` (:func:`connect`).
        tasks: at most this many tasks (None: one per wave).
        batch: the local rollout's wave size (its ``batch``); the same waves give the same episodes.
        grid: the field grid (built from the scenario when omitted).
        progress: show the episodes done as chunks finish (a bar on a terminal, else periodic lines).

    Returns:
        One :class:`EpisodeMetrics` per episode, in seed order: those of the local rollout.
    """
    from farmcover.train.progress import Progress

    _check_tasks(tasks)
    with connect(address) as cluster, Progress(enabled=progress) as shown:
        import ray

        with shown.phase(_phase_name(cluster.num_cpus), episodes, "episodes") as phase:
            pool = EpisodePool(ray, tasks, on_chunk=phase.update)
            metrics, _ = pool.collect(pool.submit(scenario, policy, episodes, seed, batch=batch, grid=grid))
    return metrics


RowPlayer = Callable[..., dict[str, Any]]
"""What a benchmark plays a row with: :func:`farmcover.benchmark.study.evaluate_method`'s signature."""


def run_rows_on_ray(
    run: Callable[[RowPlayer, Callable[[str], None]], dict[str, Any]],
    *,
    address: str | None = None,
    tasks: int | None = None,
    say: Callable[[str], None] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """A benchmark's result with every row's episodes played on Ray tasks (see the module docstring).

    Args:
        run: ``run(play, say)`` runs the benchmark, playing each row with ``play`` (the signature of
            :func:`~farmcover.benchmark.study.evaluate_method`) and reporting each finished row to ``say``;
            it is called twice and must ask for the same rows in the same order both times.
        address: None (a local instance), ``"auto"`` or ``HOST:PORT`` (:func:`connect`).
        tasks: at most this many tasks per row (None: one per wave).
        say: where the rows' lines and the progress lines go (stderr when None).
        progress: show the episodes done as chunks finish.

    Returns:
        ``run``'s result, with ``meta["ray"]``: the cluster's CPUs and the tasks played.
    """
    from farmcover.benchmark.study import ROW_BATCH, summary_row
    from farmcover.evaluate import summarize
    from farmcover.train.progress import Progress

    _check_tasks(tasks)
    with connect(address) as cluster:
        import ray

        pool = EpisodePool(ray, tasks)
        rows: list[tuple[tuple[str, ...], _Pending]] = []

        def submit(
            sc: Scenario, method: str, episodes: int, seed: int, policy_path: Any = None, **kw: Any
        ) -> dict[str, Any]:
            spec = PolicySpec.of_planner(method) if policy_path is None else PolicySpec.of_file(policy_path)
            pending = pool.submit(
                sc, spec, episodes, seed, batch=kw.get("batch", ROW_BATCH), grid=kw.get("grid")
            )
            rows.append((_row_key(sc, method, episodes, seed, policy_path), pending))
            return summary_row(summarize([]), 0.0)

        run(submit, lambda _line: None)
        total = sum(p.episodes for _, p in rows)
        order: Iterator[tuple[tuple[str, ...], _Pending]] = iter(rows)
        with Progress(enabled=progress, write=say) as shown:

            def play(
                sc: Scenario, method: str, episodes: int, seed: int, policy_path: Any = None, **_kw: Any
            ) -> dict[str, Any]:
                key, pending = next(order, ((), _Pending([], 0)))
                if key != _row_key(sc, method, episodes, seed, policy_path):
                    raise RuntimeError(f"the benchmark asked for other rows the second time ({key})")
                metrics, seconds = pool.collect(pending)
                return summary_row(summarize(metrics), seconds)

            with shown.phase(_phase_name(cluster.num_cpus), total, "episodes") as phase:
                pool.on_chunk = phase.update
                result = run(play, shown.say)
    result.setdefault("meta", {})["ray"] = {"cpus": cluster.num_cpus, "tasks": pool.submitted_chunks}
    return result


def _row_key(sc: Scenario, method: str, episodes: int, seed: int, policy_path: Any) -> tuple[str, ...]:
    return (sc.digest(), method, str(episodes), str(seed), str(policy_path))


def _phase_name(cpus: int) -> str:
    return f"episodes on Ray ({cpus} CPUs)"


def _check_tasks(tasks: int | None) -> None:
    if tasks is not None and tasks < 1:
        raise ClusterError(f"--ray-tasks must be at least 1 (got {tasks})")


def check_ray_options(use_ray: bool, address: str | None, tasks: int | None) -> None:
    """Refuse ``--address`` / ``--ray-tasks`` without ``--ray`` (they would be ignored silently)."""
    if use_ray:
        _check_tasks(tasks)
        return
    for name, value in (("--address", address), ("--ray-tasks", tasks)):
        if value is not None:
            raise ClusterError(f"{name} is read with --ray only")
