"""``farmcover benchmark env``: agent-steps per second of the environment facades.

Cases (scenarios in ``scenarios/bench/``), each timed ``repeats`` times after a warm-up, reported as the
median; actions are uniform random (drawn before the clock starts), finished episodes are reset inside the
timed loop:

* ``pettingzoo``: ``farmcover_v0.parallel_env`` (1 env, 32×32, 4 drones, wind, ``egocentric``);
* ``batched_study``: :class:`farmcover.env.vector.FarmcoverVecEnv` — the batched core plus observations,
  infos and auto-reset — at B = 1024 (6×6, 2 drones, grid obstacles, ``study``);
* ``batched_egocentric``: the same at B = 1024 on the 32×32 wind scenario with ``egocentric``.

Each case is paired with a reference measured in the same run: :class:`ToyDictEnv`, a plain dict-API env
of the same grid size, fleet and observation shape written the obvious way (a Python loop over agents,
one numpy crop per observation), stepped one env at a time. Its rate is what a straightforward
implementation achieves on this machine, so the ratio is comparable across machines.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from farmcover.sim.actions import DELTAS

BENCH_DIR = Path(__file__).resolve().parents[2] / "scenarios" / "bench"

#: agent-steps/s the cases should reach on 2 CPU cores
TARGETS = {"pettingzoo": 50_000, "batched_study": 2_000_000, "batched_egocentric": 300_000}


@dataclass
class CaseResult:
    """One benchmark case: its median rate, the repeats, and the toy reference."""

    case: str
    scenario: str
    n_envs: int
    drones: int
    obs_shape: list[int]
    agent_steps: int
    agent_steps_per_s: float
    repeats_per_s: list[float]
    target: int
    meets_target: bool
    toy_agent_steps_per_s: float
    speedup_vs_toy: float


class ToyDictEnv:
    """A plain dict-API multi-agent grid env (the reference of the benchmark).

    Agents move on an ``H``×``W`` grid, cover the cells they enter (+1), and observe a crop of the
    coverage map of ``obs_size`` values around them; the episode ends after ``max_steps``.
    """

    def __init__(self, rows: int, cols: int, k: int, obs_shape: tuple[int, ...], max_steps: int) -> None:
        self.H, self.W, self.k = rows, cols, k
        self.obs_shape = obs_shape
        self.obs_size = int(np.prod(obs_shape))
        self.max_steps = max_steps
        self.agents = [f"drone_{i}" for i in range(k)]
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int | None = None) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.covered = np.zeros((self.H, self.W), dtype=np.float32)
        self.pos = [
            (int(self.rng.integers(0, self.H)), int(self.rng.integers(0, self.W))) for _ in range(self.k)
        ]
        self.t = 0
        return {a: self._obs(i) for i, a in enumerate(self.agents)}, {a: {} for a in self.agents}

    def _obs(self, i: int) -> np.ndarray:
        r, c = self.pos[i]
        flat = self.covered[max(0, r - 5) : r + 6, max(0, c - 5) : c + 6].ravel()
        out = np.zeros(self.obs_size, dtype=np.float32)
        out[: min(flat.size, self.obs_size)] = flat[: self.obs_size]
        return out.reshape(self.obs_shape)

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        obs: dict[str, np.ndarray] = {}
        rew: dict[str, float] = {}
        term: dict[str, bool] = {}
        trunc: dict[str, bool] = {}
        info: dict[str, dict] = {}
        self.t += 1
        done = self.t >= self.max_steps
        for i, a in enumerate(self.agents):
            dr, dc = DELTAS[actions[a]]
            r, c = self.pos[i][0] + int(dr), self.pos[i][1] + int(dc)
            if 0 <= r < self.H and 0 <= c < self.W:
                self.pos[i] = (r, c)
            new = self.covered[self.pos[i]] == 0.0
            self.covered[self.pos[i]] = 1.0
            obs[a] = self._obs(i)
            rew[a] = 1.0 if new else 0.0
            term[a] = False
            trunc[a] = done
            info[a] = {}
        return obs, rew, term, trunc, info


# ----------------------------------------------------------------------------------------- timers


@dataclass
class Round:
    """One timed round of a contender: wall seconds, agent-steps played and episodes reset in the clock."""

    seconds: float
    agent_steps: int
    episodes: int
    steps: int


class PettingZooRounds:
    """``farmcover_v0.parallel_env`` stepped with uniform random action dicts (drawn before the clock);
    a finished episode is reset inside the clock, without a seed (the stream continues). ``env_kwargs``
    go to ``parallel_env`` (e.g. ``copy=False, infos=False``)."""

    def __init__(self, scenario: Any, steps: int, seed: int = 0, **env_kwargs: Any) -> None:
        from farmcover import farmcover_v0

        self.env = farmcover_v0.parallel_env(scenario, **env_kwargs)
        self.agents = list(self.env.possible_agents)
        self.steps = int(steps)
        rows = np.random.default_rng(seed).integers(0, 5, (self.steps, len(self.agents)))
        self.actions = [dict(zip(self.agents, row.tolist(), strict=True)) for row in rows]
        self.obs_shape = tuple(self.env.observation_space(self.agents[0]).shape or ())
        self.env.reset(seed=seed)

    def play(self) -> Round:
        env, episodes = self.env, 0
        t0 = time.perf_counter()
        for a in self.actions:
            env.step(a)
            if not env.agents:
                env.reset()
                episodes += 1
        dt = time.perf_counter() - t0
        return Round(dt, self.steps * len(self.agents), episodes, self.steps)


class VecEnvRounds:
    """A :class:`~farmcover.env.vector.FarmcoverVecEnv` stepped with random actions (its auto-reset is
    inside the clock); the venv is seeded and reset once, rounds continue its episodes."""

    def __init__(self, venv: Any, steps: int, seed: int = 0) -> None:
        self.venv = venv
        self.steps = int(steps)
        self.actions = np.random.default_rng(seed).integers(0, 5, (self.steps, venv.num_envs))
        venv.seed(seed)
        self.obs = venv.reset()

    def play(self) -> Round:
        venv, episodes = self.venv, 0
        t0 = time.perf_counter()
        for a in self.actions:
            venv.step_async(a)
            _, _, dones, _ = venv.step_wait()
            episodes += int(dones.sum())
        dt = time.perf_counter() - t0
        return Round(dt, self.steps * venv.num_envs, episodes // venv.k, self.steps)


class CoreRounds:
    """The batched core alone (:class:`~farmcover.sim.core.Sim`, no observations): the loop of
    :func:`farmcover.sim.bench.bench_core`, round by round."""

    def __init__(self, scenario: Any, batch: int, steps: int, seed: int = 0) -> None:
        from farmcover.sim.core import Sim

        self.sim = Sim(scenario, batch_size=batch)
        self.steps = int(steps)
        rng = np.random.default_rng(seed)
        self.pool = rng.integers(0, 5, size=(min(self.steps, 64), batch, self.sim.k), dtype=np.int64)
        self.sim.reset(seeds=[seed + b for b in range(batch)])

    def play(self) -> Round:
        sim, pool, episodes = self.sim, self.pool, 0
        t0 = time.perf_counter()
        for i in range(self.steps):
            sim.step(pool[i % len(pool)])
            done = np.flatnonzero(sim.done)
            if done.size:
                episodes += done.size
                sim.reset(env_ids=done)
        dt = time.perf_counter() - t0
        return Round(dt, self.steps * sim.B * sim.k, episodes, self.steps)


class CopyRounds:
    """The roofline: one ``np.copyto`` per step of an array shaped like an observation array (both
    arrays allocated and touched before the clock)."""

    def __init__(self, like: np.ndarray, steps: int) -> None:
        self.src = np.ones_like(like)
        self.dst = np.zeros_like(like)
        self.steps = int(steps)
        self.nbytes = int(self.src.nbytes)

    def play(self) -> Round:
        src, dst = self.src, self.dst
        t0 = time.perf_counter()
        for _ in range(self.steps):
            np.copyto(dst, src)
        return Round(time.perf_counter() - t0, 0, 0, self.steps)


def _time_pettingzoo(scenario: Any, steps: int, seed: int) -> float:
    return PettingZooRounds(scenario, steps, seed).play().seconds


def _time_toy(rows: int, cols: int, k: int, obs_shape: tuple[int, ...], steps: int, seed: int) -> float:
    env = ToyDictEnv(rows, cols, k, obs_shape, max_steps=4 * rows * cols // k)
    acts = np.random.default_rng(seed).integers(0, 5, (steps, k))
    dicts = [dict(zip(env.agents, row.tolist(), strict=True)) for row in acts]
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in dicts:
        _, _, _, trunc, _ = env.step(a)
        if trunc[env.agents[0]]:
            env.reset()
    return time.perf_counter() - t0


def _time_vec(venv: Any, steps: int, seed: int) -> float:
    return VecEnvRounds(venv, steps, seed).play().seconds


# ----------------------------------------------------------------------------------------- run


def run_env_benchmark(
    repeats: int = 3, *, scale: float = 1.0, progress: bool = True, bench_dir: Path | None = None
) -> list[CaseResult]:
    """Time the three cases (see the module docstring); ``scale`` multiplies the step counts."""
    from farmcover.config import load_scenario
    from farmcover.env.vector import FarmcoverVecEnv

    folder = bench_dir or BENCH_DIR
    ego = load_scenario(folder / "egocentric_32x32_wind.yaml")
    study = load_scenario(folder / "study_6x6_grid.yaml")
    pz_steps = max(50, int(3000 * scale))
    vec_steps = {"batched_study": max(5, int(300 * scale)), "batched_egocentric": max(3, int(40 * scale))}
    n_envs = 1024

    plan: list[tuple[str, Any]] = [("pettingzoo", ego), ("batched_study", study), ("batched_egocentric", ego)]
    total = len(plan) * (repeats + 1) * 2
    results: list[CaseResult] = []
    with _progress(progress, total) as tick:
        for case, sc in plan:
            from farmcover.field import build_grid

            grid = build_grid(sc)
            k = sc.fleet.count
            if case == "pettingzoo":
                from farmcover import farmcover_v0

                shape = farmcover_v0.parallel_env(sc).observation_space("drone_0").shape
                steps, envs = pz_steps, 1
                timed: Callable[[int], float] = partial(_time_pettingzoo, sc, steps)

            else:
                venv = FarmcoverVecEnv(sc, n_envs, seed=0, grid=grid)
                shape = tuple(venv.observation_space.shape or ())
                steps, envs = vec_steps[case], n_envs
                timed = partial(_time_vec, venv, steps)

            agent_steps = steps * envs * k
            toy_steps = max(50, pz_steps)
            rates, toy_rates = [], []
            for rep in range(repeats + 1):  # the first round warms up (numba, caches) and is dropped
                dt = timed(rep)
                tick()
                toy_dt = _time_toy(grid.shape[0], grid.shape[1], k, tuple(shape), toy_steps, rep)
                tick()
                if rep:
                    rates.append(agent_steps / dt)
                    toy_rates.append(toy_steps * k / toy_dt)
            med, toy_med = statistics.median(rates), statistics.median(toy_rates)
            results.append(
                CaseResult(
                    case=case,
                    scenario=f"scenarios/bench/{Path(str(sc.source)).name}",
                    n_envs=envs,
                    drones=k,
                    obs_shape=[int(x) for x in shape],
                    agent_steps=agent_steps,
                    agent_steps_per_s=med,
                    repeats_per_s=rates,
                    target=TARGETS[case],
                    meets_target=med >= TARGETS[case],
                    toy_agent_steps_per_s=toy_med,
                    speedup_vs_toy=med / toy_med,
                )
            )
    return results


class _progress:
    """A rich progress bar on stderr (a no-op when off)."""

    def __init__(self, on: bool, total: int) -> None:
        self.on, self.total = on, total

    def __enter__(self) -> Any:
        if not self.on:
            return lambda: None
        from rich.console import Console
        from rich.progress import Progress

        self._p = Progress(console=Console(stderr=True), transient=True)
        self._p.__enter__()
        task = self._p.add_task("benchmark env", total=self.total)
        return lambda: self._p.advance(task)

    def __exit__(self, *exc: Any) -> None:
        if self.on:
            self._p.__exit__(*exc)


def results_table(results: list[CaseResult]) -> str:
    """The results as a Markdown table (as in docs/environment.md)."""
    lines = [
        "| case | scenario | envs × drones | obs shape | agent-steps/s (median) | target "
        "| toy dict env | ratio |",
        "|---|---|---|---|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {r.case} | `{r.scenario}` | {r.n_envs} × {r.drones} | {tuple(r.obs_shape)} "
            f"| {r.agent_steps_per_s:,.0f} | {r.target:,} {'✓' if r.meets_target else '✗'} "
            f"| {r.toy_agent_steps_per_s:,.0f} | {r.speedup_vs_toy:.1f}× |"
        )
    return "\n".join(lines)


def results_json(results: list[CaseResult], repeats: int) -> dict[str, Any]:
    import os
    import platform

    return {
        "benchmark": "env",
        "repeats": repeats,
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "cases": [asdict(r) for r in results],
    }


def profile_cases(scale: float = 1.0, n_envs: int = 1024, top: int = 12) -> str:
    """``farmcover benchmark env --profile``: where a step's time goes, by function (cProfile).

    Two cases of ``scenarios/bench/egocentric_32x32_wind.yaml``: ``farmcover_v0`` with its defaults for
    3000 steps, and the VecEnv at ``n_envs`` envs for 20 steps (both times ``scale``), each after one
    untimed round. Lists the ``top`` functions by their own time, in µs per step. cProfile adds about a
    microsecond to every Python call it sees, so Python's share reads larger than it is; numba kernels
    show as single calls whose time includes the handling of their arguments.
    """
    import cProfile
    import pstats

    from farmcover.config import load_scenario
    from farmcover.env.vector import FarmcoverVecEnv
    from farmcover.field import build_grid

    sc = load_scenario(BENCH_DIR / "egocentric_32x32_wind.yaml")
    cases: list[tuple[str, PettingZooRounds | VecEnvRounds]] = [
        ("farmcover_v0, 32×32, 4 drones, wind, egocentric", PettingZooRounds(sc, max(20, int(3000 * scale)))),
        (
            f"FarmcoverVecEnv B = {n_envs}, the same scenario",
            VecEnvRounds(FarmcoverVecEnv(sc, n_envs, seed=0, grid=build_grid(sc)), max(2, int(20 * scale))),
        ),
    ]
    lines: list[str] = []
    for label, player in cases:
        player.play()  # warm-up: kernels loaded, buffers touched
        prof = cProfile.Profile()
        prof.enable()
        played = player.play()
        prof.disable()
        stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
        rows = sorted(stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
        total = sum(v[2] for v in stats.values())
        per_step = 1e6 * total / played.steps
        lines += [f"{label}: {played.steps} steps, {per_step:,.1f} µs a step under cProfile",
                  "| function | calls a step | own µs a step | share |", "|---|---:|---:|---:|"]  # fmt: skip
        for (path, line, name), (_cc, nc, tt, _ct, _callers) in rows:
            where = f"{Path(path).name}:{line}({name})" if line else name
            lines.append(
                f"| `{where}` | {nc / played.steps:.2f} | {1e6 * tt / played.steps:,.2f} | {tt / total:.0%} |"
            )
        lines.append("")
    return "\n".join(lines).rstrip()
