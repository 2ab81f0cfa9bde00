"""``farmcover benchmark rllib``: RLlib's sampling with 1 and 2 env runners beside the SB3 route, and what
more runners would give.

One scenario (by default ``scenarios/bench/two_drones_noguide.yaml``), its PPO settings, its train batch of
``n_steps × n_envs`` env steps. The contenders are built once and then timed in interleaved rounds (the
order reversed every other round, so a drift of the machine's load falls on all alike):

* ``sb3``: ``farmcover train``'s route, stable-baselines3's PPO on the batched ``FarmcoverVecEnv`` in this
  process: ``collect_rollouts`` (sampling: env steps and the policy's forward passes) and ``train`` (the
  update) timed apart;
* ``rllib-N`` for each ``--runners`` count N: the algorithm ``farmcover train --backend rllib
  --env-runners N --envs-per-runner n_envs/N`` builds (the same environments in all, as SB3's).
  Sampling is RLlib's ``synchronous_parallel_sample`` of one train batch over the N env runners (Ray
  actors); the update is ``algo.train()`` (sample + learner update) minus the sampling
  of the same round;
* ``rllib-pettingzoo-1`` (unless ``--no-pettingzoo-wrapper``): one runner stepping farmcover_v0 through
  RLlib's own ``ParallelPettingZooEnv`` instead of farmcover's thin ``MultiAgentEnv``.

Rates are agent-steps per second (one env step of ``k`` drones counts ``k``), medians over the rounds with
their min–max. The projection assumes synchronous PPO as RLlib runs it: an iteration samples ``T``
agent-steps over ``N`` runners at the measured single-runner rate ``r``, then updates for ``U`` seconds, so
``T / (T / (N·r) + U)`` agent-steps/s, with ``U`` the measured update time; it leaves out the network
(a batch of ``T`` observations crossing it per iteration) and weight broadcasts, which grow with ``N``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_SCENARIO", "measure", "project", "render"]

DEFAULT_SCENARIO = Path("scenarios/bench/two_drones_noguide.yaml")
#: runner counts of the projection table
PROJECTED = (1, 2, 4, 8, 16, 32, 64)


def _sb3(scenario: Any, seed: int) -> Callable[[], tuple[float, float, int]]:
    """One SB3 round: (sampling seconds, update seconds, agent-steps)."""
    from farmcover.train.model import build_ppo, training_scenario
    from farmcover.train.vec import make_vec_env

    sc = training_scenario(scenario)
    env = make_vec_env(sc, sc.training.n_envs, seed)
    model: Any = build_ppo(sc, env, seed=seed)
    _, callback = model._setup_learn(10**12, None, reset_num_timesteps=True, progress_bar=False)
    callback.on_training_start(locals(), globals())
    n = int(model.n_steps) * int(env.num_envs)

    def one() -> tuple[float, float, int]:
        t0 = time.perf_counter()
        model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=model.n_steps)
        t1 = time.perf_counter()
        model.train()
        return t1 - t0, time.perf_counter() - t1, n

    return one


#: the name RLlib's own PettingZoo wrapper is registered under for the ``rllib-pettingzoo-1`` contender
PZ_ENV_NAME = "farmcover_v0_rllib_pettingzoo_wrapper"


def _pettingzoo_wrapper(cfg: Any) -> Any:
    """farmcover_v0 through RLlib's ``ParallelPettingZooEnv`` (the alternative to farmcover's thin env)."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from farmcover.env.parallel_env import FarmcoverParallelEnv

    return ParallelPettingZooEnv(
        FarmcoverParallelEnv(cfg["scenario"], clouds=cfg.get("clouds"), grid=cfg.get("grid"))
    )


def _rllib(
    scenario: Any, seed: int, runners: int, env_name: str | None = None
) -> tuple[Callable[[], tuple[float, float, int]], Any]:
    """One RLlib round of the algorithm with ``runners`` env runners, and the algorithm (to stop it)."""
    from ray.rllib.execution.rollout_ops import synchronous_parallel_sample

    from farmcover.field import build_grid
    from farmcover.train.curriculum import stages_of
    from farmcover.train.progress import Progress
    from farmcover.train.rllib.runner import RllibLoop
    from farmcover.train.rllib.settings import rllib_settings
    from farmcover.train.run_folder import RunFolder

    settings = rllib_settings(scenario)
    stages = stages_of(scenario, build_grid(scenario))
    loop = RllibLoop(
        scenario,
        RunFolder(Path("/nonexistent-farmcover-benchmark")),  # nothing is written: no run() is called
        stages,
        {},
        settings,
        seed=seed,
        runners=(runners, max(1, int(scenario.training.n_envs) // runners)),
        prog=Progress(enabled=False),
        say=lambda _line: None,
        env_name=env_name,
    )
    algo, k, batch = loop.algo, int(scenario.fleet.count), settings.train_batch

    def one() -> tuple[float, float, int]:
        t0 = time.perf_counter()
        episodes: Any = synchronous_parallel_sample(
            worker_set=algo.env_runner_group,
            max_env_steps=batch,
            concat=True,
            sample_timeout_s=None,
            _uses_new_env_runners=True,
            _return_metrics=False,
        )
        sample = time.perf_counter() - t0
        env_steps = sum(int(e.env_steps()) for e in episodes)
        t1 = time.perf_counter()
        algo.train()
        return sample, max(0.0, time.perf_counter() - t1 - sample), env_steps * k

    return one, loop


def measure(
    scenario: Any,
    *,
    runners: tuple[int, ...] = (1, 2),
    rounds: int = 5,
    seed: int = 0,
    pettingzoo_wrapper: bool = True,
    say: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Time every contender in ``rounds`` interleaved rounds after one untimed round each.

    With ``pettingzoo_wrapper`` a contender ``rllib-pettingzoo-1`` samples with one runner through RLlib's
    ``ParallelPettingZooEnv`` instead of farmcover's env (the choice the RLlib backend made, measured).
    Ray must be connected (:func:`farmcover.distributed.cluster.connect`) with at least ``max(runners)``
    CPUs for the runners. Returns the per-contender medians and ranges, the ratio of the largest runner
    count's sampling rate over one runner's, and the projection.
    """
    import torch

    torch.set_num_threads(1)
    contenders: dict[str, Callable[[], tuple[float, float, int]]] = {"sb3": _sb3(scenario, seed)}
    loops = []
    for n in runners:
        one, loop = _rllib(scenario, seed, n)
        contenders[f"rllib-{n}"] = one
        loops.append(loop)
    if pettingzoo_wrapper:
        from ray.tune.registry import register_env

        register_env(PZ_ENV_NAME, _pettingzoo_wrapper)
        one, loop = _rllib(scenario, seed, 1, PZ_ENV_NAME)
        contenders["rllib-pettingzoo-1"] = one
        loops.append(loop)
    try:
        for name, one in contenders.items():
            say(f"warm-up: {name}")
            one()
        times: dict[str, list[tuple[float, float, int]]] = {name: [] for name in contenders}
        names = list(contenders)
        for r in range(rounds):
            order = names if r % 2 == 0 else names[::-1]
            for name in order:
                times[name].append(contenders[name]())
            say(f"round {r + 1}/{rounds}: " + ", ".join(f"{n} {_rate(times[n][-1]):,.0f}/s" for n in names))
    finally:
        for loop in loops:
            loop.stop()
    return _summarise(times, runners)


def _rate(t: tuple[float, float, int]) -> float:
    return t[2] / max(t[0], 1e-9)


def _summarise(times: dict[str, list[tuple[float, float, int]]], runners: tuple[int, ...]) -> dict[str, Any]:
    rows: dict[str, dict[str, Any]] = {}
    for name, ts in times.items():
        rates = [_rate(t) for t in ts]
        updates = [t[1] for t in ts]
        iters = [t[2] / max(t[0] + t[1], 1e-9) for t in ts]
        rows[name] = {
            "agent_steps_per_iteration": ts[0][2],
            "sampling_agent_steps_per_s": _stat(rates),
            "update_s": _stat(updates),
            "iteration_agent_steps_per_s": _stat(iters),
        }
    one, most = f"rllib-{min(runners)}", f"rllib-{max(runners)}"
    ratios = [_rate(a) / max(_rate(b), 1e-9) for a, b in zip(times[most], times[one], strict=True)]
    rllib_vs_sb3 = [_rate(a) / max(_rate(b), 1e-9) for a, b in zip(times[one], times["sb3"], strict=True)]
    base = rows[one]
    proj = project(
        base["sampling_agent_steps_per_s"]["median"],
        base["update_s"]["median"],
        base["agent_steps_per_iteration"],
    )
    return {
        "rows": rows,
        "sampling_ratio": {"of": f"{most} / {one}", **_stat(ratios)},
        "rllib_1_over_sb3_sampling": _stat(rllib_vs_sb3),
        "projection": proj,
    }


def _stat(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def project(rate_per_runner: float, update_s: float, batch: int) -> list[dict[str, float]]:
    """Synchronous PPO's agent-steps/s with N runners: ``batch / (batch / (N·rate) + update_s)``."""
    out = []
    for n in PROJECTED:
        iteration = batch / (n * rate_per_runner) + update_s
        out.append({"runners": n, "iteration_s": iteration, "agent_steps_per_s": batch / iteration})
    return out


def _range(st: dict[str, float], fmt: str) -> str:
    return f"{st['median']:{fmt}} ({st['min']:{fmt}}–{st['max']:{fmt}})"


def render(result: dict[str, Any], scenario: str, load: tuple[float, float, float], cores: int) -> str:
    """A Markdown report of :func:`measure`'s result."""
    lines = [
        f"RLlib sampling beside the SB3 route: {scenario}, {cores} cores, load average "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
        "",
        "| contender | agent-steps per iteration | sampling, agent-steps/s | update, s "
        "| whole iteration, agent-steps/s |",
        "|---|---|---|---|---|",
    ]
    for name, row in result["rows"].items():
        s, u, i = row["sampling_agent_steps_per_s"], row["update_s"], row["iteration_agent_steps_per_s"]
        lines.append(
            f"| {name} | {row['agent_steps_per_iteration']:,} | {_range(s, ',.0f')} | {_range(u, '.2f')} "
            f"| {_range(i, ',.0f')} |"
        )
    ratio, vs = result["sampling_ratio"], result["rllib_1_over_sb3_sampling"]
    lines += [
        "",
        f"Sampling {ratio['of']}: {_range(ratio, '.2f')}×, round by round; "
        f"rllib-1 / sb3: {_range(vs, '.2f')}×.",
        "",
        "Projection (synchronous PPO, the single-runner rate and the measured update; network and weight "
        "broadcasts left out):",
        "",
        "| env runners | iteration, s | agent-steps/s |",
        "|---|---|---|",
    ]
    lines += [
        f"| {p['runners']} | {p['iteration_s']:.2f} | {p['agent_steps_per_s']:,.0f} |"
        for p in result["projection"]
    ]
    return "\n".join(lines)
