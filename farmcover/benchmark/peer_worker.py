"""The peer side of ``farmcover benchmark env --peers``: times one peer environment, round by round.

Run by :mod:`farmcover.benchmark.peers` with the python of ``.venv-peers`` (``make peers``), as a script
file: it imports the standard library, numpy and the peer's own package, nothing of farmcover.

``python peer_worker.py PEER STEPS NUM_ENVS SEED`` builds the peer, plays one untimed warm-up round and
prints one JSON line, ``{"ready": true, "label": ..., "agents": ..., "num_envs": ..., "versions": ...}``
(or ``{"missing": package, "error": message}`` when the peer's package is not installed). Then each line
``round`` on stdin plays ``STEPS`` steps of uniform random actions (drawn before the clock starts;
finished episodes are reset inside the clock) and answers ``{"seconds": s, "agent_steps": n,
"episodes": e}``; ``quit`` or the end of stdin ends it. Whatever the peer prints itself goes to stderr.

Peers (the configuration each is timed in):

* ``dsse``: ``DSSE.DroneSwarmSearch(grid_size=40, drone_amount=4)`` (PettingZoo ``ParallelEnv``; the
  package's defaults otherwise: one person, ``timestep_limit=100``, 9 discrete actions);
* ``vmas``: ``vmas.make_env("simple_spread", num_envs=NUM_ENVS, device="cpu", continuous_actions=False,
  max_steps=100, n_agents=4)``, one torch thread; every env ends at step 100 and is reset together;
* ``mpe2``: ``mpe2.simple_spread_v4.parallel_env(N=4, max_cycles=25, continuous_actions=False)`` (the
  package's defaults but ``N``).

Memory mode (case 7 of ``farmcover benchmark env --peers``): ``python peer_worker.py memory vmas N_ENVS
STEPS`` prints one JSON line with the resident set after a two-env warm-up and the peak after building
``N_ENVS`` envs and stepping them (:func:`memory_main`).

Training mode (``farmcover benchmark train --peers``): ``python peer_worker.py train dsse SETTINGS``, with
``SETTINGS`` a JSON object ``{"timesteps", "n_envs", "ppo", "net_arch", "activation", "seed", "out"}``
(``"check": true`` only reports whether the packages are there), trains stable-baselines3's PPO once on
``DroneSwarmSearch(grid_size=40, drone_amount=4)`` through SuperSuit (``pettingzoo_env_to_vec_env_v1`` +
``concat_vec_envs_v1(n_envs, num_cpus=0, base_class="stable_baselines3")``, one process, one torch
thread, ``VecMonitor`` as farmcover's), saves the model to ``out`` and prints one JSON line
``{"trained": true, "timesteps", "import_s", "build_s", "learn_s", "save_s", ...}`` (or ``{"missing":
package}``). DSSE's observation is a ``Tuple(MultiDiscrete([40, 40]), Box(40×40))``, which neither SB3 nor
SuperSuit's ``flatten_v0`` takes: a small PettingZoo wrapper flattens it as ``gymnasium.spaces.flatten``
does (the position one-hot, then the probability matrix: 1,680 float32 values; :class:`TupleFlattener`,
without gymnasium's per-call dispatch), so the policy is SB3's ``MlpPolicy`` with the scenario's
``net_arch`` and activation.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import os
import sys
import time
from typing import IO, Any

import numpy as np

#: distributions whose versions go into the report
VERSIONS = ("DSSE", "vmas", "mpe2", "stable_baselines3", "SuperSuit", "pettingzoo", "gymnasium", "numpy",
            "torch")  # fmt: skip
#: random actions drawn before the clock, reused in turn (so drawing them is not what is measured)
POOL = 4096


class ParallelPeer:
    """A PettingZoo ``ParallelEnv`` peer: ``self.env`` stepped one env at a time with action dicts."""

    label = ""
    env: Any

    def _draw_actions(self, steps: int, seed: int) -> None:
        self.agents = list(self.env.possible_agents)
        self.steps, self.num_envs = steps, 1
        n = int(self.env.action_space(self.agents[0]).n)
        rows = np.random.default_rng(seed).integers(0, n, (min(steps, POOL), len(self.agents)))
        self.actions = [dict(zip(self.agents, row.tolist(), strict=True)) for row in rows]

    def play(self) -> tuple[float, int]:
        env, actions, episodes = self.env, self.actions, 0
        t0 = time.perf_counter()
        for i in range(self.steps):
            env.step(actions[i % len(actions)])
            if not env.agents:
                env.reset()
                episodes += 1
        return time.perf_counter() - t0, episodes


class DroneSwarmSearchPeer(ParallelPeer):
    """DSSE's ``DroneSwarmSearch``: the package's defaults but a 40×40 grid and 4 drones."""

    label = "DSSE DroneSwarmSearch 40×40, 4 drones"

    def __init__(self, steps: int, num_envs: int, seed: int) -> None:
        from DSSE import DroneSwarmSearch

        self.env = DroneSwarmSearch(grid_size=40, drone_amount=4)
        self.env.reset(seed=seed)
        self._draw_actions(steps, seed)


class MpeSpreadPeer(ParallelPeer):
    """MPE2's ``simple_spread_v4`` (4 agents, discrete actions)."""

    label = "MPE2 simple_spread_v4, 4 agents"

    def __init__(self, steps: int, num_envs: int, seed: int) -> None:
        from mpe2 import simple_spread_v4

        self.env = simple_spread_v4.parallel_env(N=4, max_cycles=25, continuous_actions=False)
        self.env.reset(seed=seed)
        self._draw_actions(steps, seed)


class VmasSpreadPeer:
    """VMAS ``simple_spread`` batched on the CPU, discrete actions, one torch thread."""

    label = "VMAS simple_spread, 4 agents"

    def __init__(self, steps: int, num_envs: int, seed: int) -> None:
        import torch
        import vmas

        torch.set_num_threads(1)
        self.torch = torch
        self.env = vmas.make_env(
            "simple_spread", num_envs=num_envs, device="cpu", continuous_actions=False, max_steps=100,
            seed=seed, n_agents=4,
        )  # fmt: skip
        self.agents = [a.name for a in self.env.agents]
        self.steps, self.num_envs = steps, num_envs
        n = int(self.env.action_space[0].n)
        gen = torch.Generator().manual_seed(seed)
        pool = torch.randint(0, n, (min(steps, 64), len(self.agents), num_envs), generator=gen)
        self.actions = [list(step.unbind(0)) for step in pool]
        self.env.reset()

    def play(self) -> tuple[float, int]:
        env, actions, episodes = self.env, self.actions, 0
        t0 = time.perf_counter()
        for i in range(self.steps):
            _, _, dones, _ = env.step(actions[i % len(actions)])
            if dones.any():
                if dones.all():
                    env.reset()
                else:
                    for e in self.torch.nonzero(dones).flatten().tolist():
                        env.reset_at(e)
                episodes += int(dones.sum())
        return time.perf_counter() - t0, episodes


PEERS: dict[str, tuple[str, type]] = {
    "dsse": ("DSSE", DroneSwarmSearchPeer),
    "mpe2": ("mpe2", MpeSpreadPeer),
    "vmas": ("vmas", VmasSpreadPeer),
}


def _versions() -> dict[str, str]:
    found = {}
    for dist in VERSIONS:
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            found[dist] = importlib.metadata.version(dist)
    return found


def _protocol_stream() -> IO[str]:
    """A private copy of stdout for the protocol; fd 1 then points at stderr, so the peers' own prints
    (DSSE prints its pre-render time) cannot break a reply."""
    proto = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    sys.stdout.flush()
    os.dup2(2, 1)
    return proto


def serve(name: str, steps: int, num_envs: int, seed: int, proto: IO[str]) -> int:
    """Build peer ``name``, warm it up, then answer ``round`` lines on stdin (see the module docstring)."""

    def say(obj: dict[str, Any]) -> None:
        proto.write(json.dumps(obj) + "\n")
        proto.flush()

    package, cls = PEERS[name]
    try:
        peer = cls(steps, num_envs, seed)
    except ModuleNotFoundError as exc:
        say({"missing": package, "error": str(exc)})
        return 3
    peer.play()  # the warm-up round (first-call costs, caches), not reported
    agents = len(peer.agents)
    say({"ready": True, "label": peer.label, "agents": agents, "num_envs": peer.num_envs,
         "steps": steps, "versions": _versions()})  # fmt: skip
    for line in sys.stdin:
        command = line.strip()
        if command == "quit":
            break
        if command != "round":
            say({"error": f"unknown command {command!r}"})
            return 2
        seconds, episodes = peer.play()
        say({"seconds": seconds, "agent_steps": steps * peer.num_envs * agents, "episodes": episodes})
    return 0


# ----------------------------------------------------------------------------------------- training mode

#: packages the training mode needs (the distribution names of ``make peers``)
TRAIN_PACKAGES = {"DSSE": "DSSE", "stable_baselines3": "stable_baselines3", "supersuit": "SuperSuit"}
TRAIN_LABEL = "SB3 PPO on DSSE DroneSwarmSearch 40×40, 4 drones, via SuperSuit"


class TupleFlattener:
    """``gymnasium.spaces.flatten`` of one ``Tuple`` of ``MultiDiscrete`` and ``Box`` spaces, as float32.

    The same values in the same order (each ``MultiDiscrete`` as the one-hot of every entry, each ``Box``
    raveled) without gymnasium's per-call dispatch, so the peer's time is DSSE's and SB3's, not the
    adapter's. Takes the space's parts as ``("onehot", nvec, start)`` or ``("box", size)`` tuples (numpy
    only, no gymnasium import).
    """

    def __init__(self, parts: list[tuple]) -> None:
        self.plan: list[tuple[str, int, Any]] = []
        offset = 0
        for part in parts:
            if part[0] == "onehot":
                nvec, start = np.asarray(part[1]).ravel(), np.asarray(part[2]).ravel()
                firsts = offset + np.concatenate([[0], np.cumsum(nvec)[:-1]]) - start
                self.plan.append(("onehot", offset, firsts))
                offset += int(nvec.sum())
            else:
                self.plan.append(("box", offset, int(part[1])))
                offset += int(part[1])
        self.size = offset

    def __call__(self, obs: Any) -> np.ndarray:
        out = np.zeros(self.size, dtype=np.float32)
        for (kind, offset, extra), value in zip(self.plan, obs, strict=True):
            if kind == "onehot":
                out[extra + np.asarray(value).ravel()] = 1.0
            else:
                out[offset : offset + extra] = np.ravel(value)
        return out


def _flattener(space: Any) -> Any:
    """A :class:`TupleFlattener` for ``space`` when it fits one, else ``gymnasium.spaces.flatten``."""
    import gymnasium
    from gymnasium.spaces import Box, MultiDiscrete, Tuple

    if isinstance(space, Tuple) and all(isinstance(s, Box | MultiDiscrete) for s in space.spaces):
        parts = [
            ("onehot", s.nvec, s.start)
            if isinstance(s, MultiDiscrete)
            else ("box", int(np.prod(s.shape or ())))
            for s in space.spaces
        ]
        return TupleFlattener(parts)
    return lambda obs: np.asarray(gymnasium.spaces.flatten(space, obs), dtype=np.float32)


def _flat_observations(env: Any) -> Any:
    """``env`` (a PettingZoo ``ParallelEnv``) with every observation flattened into one float32 ``Box``."""
    import gymnasium
    from pettingzoo.utils import BaseParallelWrapper

    class FlatObservations(BaseParallelWrapper):
        def __init__(self, env: Any) -> None:
            super().__init__(env)
            nested = {a: env.observation_space(a) for a in env.possible_agents}
            self._flatteners = {a: _flattener(sp) for a, sp in nested.items()}
            flat: dict[str, Any] = {a: gymnasium.spaces.flatten_space(sp) for a, sp in nested.items()}
            f32 = np.float32
            self._flat = {
                a: gymnasium.spaces.Box(sp.low.astype(f32), sp.high.astype(f32), dtype=f32)
                for a, sp in flat.items()
            }

        def observation_space(self, agent: str) -> Any:
            return self._flat[agent]

        def _flatten(self, obs: dict[str, Any]) -> dict[str, np.ndarray]:
            return {a: self._flatteners[a](o) for a, o in obs.items()}

        def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
            obs, infos = self.env.reset(seed=seed, options=options)
            return self._flatten(obs), infos

        def step(self, actions: dict) -> tuple[dict, dict, dict, dict, dict]:
            obs, rewards, terms, truncs, infos = self.env.step(actions)
            return self._flatten(obs), rewards, terms, truncs, infos

    return FlatObservations(env)


def train_dsse(settings: dict[str, Any], t_start: float) -> dict[str, Any]:
    """Train SB3 PPO on DSSE through SuperSuit once (see the module docstring); the timings of each part."""
    import torch

    torch.set_num_threads(1)
    import supersuit as ss
    from DSSE import DroneSwarmSearch
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecMonitor

    t_imported = time.perf_counter()
    seed, n_envs = int(settings["seed"]), int(settings["n_envs"])
    par = _flat_observations(DroneSwarmSearch(grid_size=40, drone_amount=4))
    concat = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(par), n_envs, num_cpus=0, base_class="stable_baselines3"
    )
    # PPO(seed=...) calls env.seed(), which SuperSuit's ConcatVecEnv lacks: seed the libraries and the envs
    set_random_seed(seed)
    concat.venv.reset(seed=seed)
    activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[settings["activation"]]
    arch = list(settings["net_arch"])
    model = PPO(
        "MlpPolicy", VecMonitor(concat), device="cpu", seed=None, verbose=0,
        policy_kwargs={"net_arch": {"pi": arch, "vf": arch}, "activation_fn": activation}, **settings["ppo"],
    )  # fmt: skip
    model.action_space.seed(seed)
    t_built = time.perf_counter()
    model.learn(int(settings["timesteps"]), progress_bar=False)
    t_learned = time.perf_counter()
    model.save(settings["out"])
    t_saved = time.perf_counter()
    return {
        "trained": True, "label": TRAIN_LABEL, "agents": len(par.possible_agents), "num_envs": n_envs,
        "slots": int(concat.num_envs), "obs_size": int(np.prod(concat.observation_space.shape)),
        "timesteps": int(model.num_timesteps), "import_s": t_imported - t_start,
        "build_s": t_built - t_imported, "learn_s": t_learned - t_built, "save_s": t_saved - t_learned,
        "versions": _versions(),
    }  # fmt: skip


def train_main(argv: list[str], proto: IO[str]) -> int:
    """``train dsse SETTINGS``: one training run (or only the package check), one JSON line on ``proto``."""
    import importlib.util

    t_start = time.perf_counter()
    if len(argv) != 2 or argv[0] != "dsse":
        print("usage: peer_worker.py train dsse SETTINGS_JSON", file=sys.stderr)
        return 2
    settings = json.loads(argv[1])
    for module, dist in TRAIN_PACKAGES.items():
        if importlib.util.find_spec(module) is None:
            proto.write(json.dumps({"missing": dist, "error": f"No module named {module!r}"}) + "\n")
            return 3
    if settings.get("check"):
        proto.write(json.dumps({"ready": True, "label": TRAIN_LABEL, "versions": _versions()}) + "\n")
        return 0
    proto.write(json.dumps(train_dsse(settings, t_start)) + "\n")
    return 0


def _rss_now() -> int:
    statm = "/proc/self/statm"
    if os.path.isfile(statm):
        with open(statm) as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    return _rss_peak()


def _rss_peak() -> int:
    # VmHWM, not ru_maxrss, which Linux keeps across execve (see farmcover.benchmark.memory.rss_peak)
    import resource

    if os.path.isfile("/proc/self/status"):
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) if sys.platform == "darwin" else int(peak) * 1024


def memory_main(argv: list[str], proto: IO[str]) -> int:
    """``memory vmas N_ENVS STEPS``: case 7 (:mod:`farmcover.benchmark.memory`), VMAS's side, one JSON line.

    A two-env warm-up first, then the resident set as the baseline, then ``N_ENVS`` envs stepped ``STEPS``
    times with random actions, then the peak resident set.
    """
    import gc

    if len(argv) != 3 or argv[0] != "vmas":
        print("usage: peer_worker.py memory vmas N_ENVS STEPS", file=sys.stderr)
        return 2
    n_envs, steps = int(argv[1]), int(argv[2])
    try:
        warm = VmasSpreadPeer(3, 2, 1)
    except ImportError as exc:
        proto.write(json.dumps({"missing": "vmas", "error": str(exc)}) + "\n")
        return 3
    warm.play()
    del warm
    gc.collect()
    baseline = _rss_now()
    peer = VmasSpreadPeer(steps, n_envs, 0)
    peer.play()
    peak = _rss_peak()
    proto.write(json.dumps({
        "side": "vmas", "label": VmasSpreadPeer.label, "n_envs": n_envs, "baseline_bytes": baseline,
        "peak_bytes": peak, "env_bytes": peak - baseline, "versions": _versions(),
    }) + "\n")  # fmt: skip
    return 0


def main(argv: list[str]) -> int:
    if argv and argv[0] == "memory":
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        return memory_main(argv[1:], _protocol_stream())
    if argv and argv[0] == "train":
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        return train_main(argv[1:], _protocol_stream())
    if len(argv) != 4 or argv[0] not in PEERS:
        print(f"usage: peer_worker.py {{{','.join(PEERS)}}} STEPS NUM_ENVS SEED", file=sys.stderr)
        return 2
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    return serve(argv[0], int(argv[1]), int(argv[2]), int(argv[3]), _protocol_stream())


if __name__ == "__main__":
    # run as a script, the folder of this file heads sys.path: drop it so that none of the benchmark
    # modules beside it (env.py, graphs.py, ...) can shadow a module of the peers' packages
    if sys.path and os.path.abspath(sys.path[0]) == os.path.dirname(os.path.abspath(__file__)):
        sys.path.pop(0)
    sys.exit(main(sys.argv[1:]))
