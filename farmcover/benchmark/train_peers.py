"""``farmcover benchmark train --peers``: ``farmcover train`` beside SB3 PPO on DSSE via SuperSuit.

Each contender is one command, started afresh in every round and timed from its start to its exit:

* ``farmcover``: ``farmcover train SCENARIO --out TMP --timesteps N --no-progress --json`` (by default
  ``scenarios/bench/two_drones_noguide.yaml`` and 16,384 agent-steps), in a temporary run folder;
* ``baseline`` (``--baseline-tree DIR``): the same command with ``PYTHONPATH=DIR``, e.g. a ``git worktree``
  of an older commit, for a before/after comparison in the same rounds;
* ``dsse`` (``--peers``): stable-baselines3's PPO on DSSE's ``DroneSwarmSearch(grid_size=40,
  drone_amount=4)`` through SuperSuit (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``) in the
  python of ``.venv-peers`` (:func:`farmcover.benchmark.peer_worker.train_dsse`), with the scenario's PPO
  settings: ``training.ppo`` (``n_steps``, ``batch_size``, ``n_epochs``, learning rate, discount, ...),
  ``training.net_arch`` and ``training.activation`` for the policy and value layers, ``training.n_envs``
  environments, ``training.seed``, the same agent-steps. farmcover's policy reads its images through
  :class:`~farmcover.train.model.SmallCnn`; DSSE's flattened 1,680 values go straight to the layers.

Both sides train on the CPU with one torch thread (``OMP_NUM_THREADS=1`` too). Every contender plays one
untimed warm-up (file caches, compiled kernels), then ``rounds`` rounds (3 by default), the order reversed
every other round so a drift of the machine's load falls on both sides alike. Two rates per run, both in
agent-steps (PPO's timesteps: one step of ``n_envs`` environments with ``k`` drones counts ``n_envs · k``)
per second:

* *command*: over the command's whole wall time (interpreter start, imports, environments, model,
  training, evaluations, files written, exit);
* *learn*: over PPO's ``learn()`` alone, evaluations inside it excluded (``agent_steps_per_s`` of
  ``farmcover train --json``; the peer times its ``learn()`` call).

A third row, ``network`` (on by default), is the policy network's own arithmetic for the same run
(:mod:`farmcover.benchmark.train_floor`: the forwards and minibatch updates of PPO, no environment, no
trainer), in a fresh process of the same rounds, warmed up once: the learn() rate no trainer of that
network can pass.

A rate is a median over the rounds with its min–max; a ratio is taken round by round, then its median.
The goal, farmcover ≥ 3 × the DSSE peer, is judged on each rate (and, for ``network``, on learn()).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

from farmcover.benchmark.child import last_json, run, thread_env
from farmcover.benchmark.peers import DEFAULT_PEERS_PYTHON, ROOT, WORKER, machine, round_ratios, spread
from farmcover.errors import FarmcoverError

DEFAULT_SCENARIO = ROOT / "scenarios" / "bench" / "two_drones_noguide.yaml"
DEFAULT_TIMESTEPS = 16384
#: farmcover / DSSE peer, on each rate
GOAL = 3.0
#: a training command that runs longer than this is given up
TRAIN_TIMEOUT_S = 1800.0
#: the contenders' keys in playing order (a round's order is reversed every other round)
ORDER = ("farmcover", "dsse", "baseline", "network")


class TrainPeerUnavailable(FarmcoverError):
    """The DSSE peer cannot train; the message is the report's skip line."""


def skip_line(reason: str) -> str:
    """The line printed in place of the peer's rows."""
    return (
        f"DSSE training peer skipped: {reason}; run `make peers` to install DSSE, stable-baselines3 and "
        "SuperSuit into .venv-peers"
    )


@dataclass(frozen=True)
class TrainRound:
    """One timed run of a contender."""

    command_s: float
    learn_s: float
    timesteps: int
    #: the 1-minute load average when the run ended
    load_1min: float
    #: further timings the command reported (seconds by part)
    parts_s: dict[str, float] = field(default_factory=dict)


class Runner(Protocol):
    def play(self) -> TrainRound: ...


class FarmcoverTrainRun:
    """``farmcover train SCENARIO --timesteps N --no-progress --json`` in a fresh temporary run folder.

    ``source_tree`` puts that folder first on ``PYTHONPATH`` (another checkout's farmcover, same venv).
    """

    def __init__(self, scenario: Path, timesteps: int, source_tree: Path | None = None) -> None:
        self.scenario, self.timesteps = Path(scenario).resolve(), int(timesteps)
        self.source_tree = Path(source_tree).resolve() if source_tree is not None else None
        if self.source_tree is not None and not (self.source_tree / "farmcover").is_dir():
            raise FarmcoverError(f"--baseline-tree {self.source_tree}: no farmcover package in it")

    def shell_line(self) -> str:
        """The command as a user types it (the scenario relative to the repository when inside it)."""
        scenario = self.scenario.relative_to(ROOT) if self.scenario.is_relative_to(ROOT) else self.scenario
        return f"farmcover train {scenario} --out TMP --timesteps {self.timesteps} --no-progress --json"

    def command(self, out: str) -> list[str]:
        launch = "import sys; from farmcover.cli.app import main; sys.argv[0] = 'farmcover'; sys.exit(main())"
        return [sys.executable, "-c", launch, "train", str(self.scenario), "--out", out,
                "--timesteps", str(self.timesteps), "--no-progress", "--json"]  # fmt: skip

    def play(self) -> TrainRound:
        extra = {"PYTHONPATH": str(self.source_tree)} if self.source_tree is not None else None
        with tempfile.TemporaryDirectory(prefix="farmcover-train-bench-") as tmp:
            seconds, stdout = run(
                self.command(str(Path(tmp) / "run")),
                thread_env(extra),
                tmp,
                "farmcover train",
                TRAIN_TIMEOUT_S,
            )
        summary = last_json(stdout, "farmcover train")
        steps = int(summary["timesteps"])
        parts = {k: float(v) for k, v in dict(summary.get("phases_s", {})).items()}
        parts["training_wall_s"] = float(summary["wall_s"])
        learn_s = steps / float(summary["agent_steps_per_s"])
        return TrainRound(seconds, learn_s, steps, os.getloadavg()[0], parts)


def peer_settings(scenario: Any, timesteps: int) -> dict[str, Any]:
    """The DSSE peer's training settings: the scenario's PPO arguments, layers, environments and seed."""
    from farmcover.train.model import ppo_kwargs

    tr = scenario.training
    return {
        "timesteps": int(timesteps),
        "n_envs": int(tr.n_envs),
        "ppo": ppo_kwargs(scenario),
        "net_arch": list(tr.net_arch),
        "activation": str(tr.activation),
        "seed": int(tr.seed),
    }


class PeerTrainRun:
    """SB3 PPO on DSSE via SuperSuit, one fresh process of :mod:`~farmcover.benchmark.peer_worker` a run.

    Raises:
        TrainPeerUnavailable: the peers' python is missing or lacks DSSE, stable-baselines3 or SuperSuit.
    """

    def __init__(self, python: Path, settings: dict[str, Any]) -> None:
        self.python, self.settings = Path(python), dict(settings)
        if not self.python.is_file():
            raise TrainPeerUnavailable(skip_line(f"{self.python} not found"))
        try:
            # exit 3 with {"missing": ...}: a package is not installed
            check = self._command({"check": True})
            _, stdout = run(check, thread_env(), tempfile.gettempdir(), "peer", TRAIN_TIMEOUT_S, codes=(0, 3))
            hello = last_json(stdout, "peer")
        except FarmcoverError as exc:
            raise TrainPeerUnavailable(skip_line(str(exc))) from None
        if "missing" in hello:
            raise TrainPeerUnavailable(skip_line(f"{hello['missing']} is not installed in {self.python}"))
        self.label: str = hello["label"]
        self.versions: dict[str, str] = dict(hello.get("versions", {}))

    def _command(self, settings: dict[str, Any]) -> list[str]:
        return [str(self.python), str(WORKER), "train", "dsse", json.dumps(settings)]

    def play(self) -> TrainRound:
        with tempfile.TemporaryDirectory(prefix="farmcover-train-bench-") as tmp:
            cmd = self._command({**self.settings, "out": str(Path(tmp) / "model.zip")})
            seconds, stdout = run(cmd, thread_env(), tmp, "SB3 PPO on DSSE", TRAIN_TIMEOUT_S)
        got = last_json(stdout, "SB3 PPO on DSSE")
        parts = {k: float(got[k]) for k in ("import_s", "build_s", "learn_s", "save_s")}
        return TrainRound(seconds, float(got["learn_s"]), int(got["timesteps"]), os.getloadavg()[0], parts)


class FloorRun:
    """The network's arithmetic of the same run (:class:`~farmcover.benchmark.train_floor.NetworkFloor`),
    each round in a fresh process as the commands; its seconds stand for both the command and learn()."""

    def __init__(self, scenario: Path, timesteps: int) -> None:
        self.scenario, self.timesteps = Path(scenario).resolve(), int(timesteps)

    def play(self) -> TrainRound:
        cmd = [
            sys.executable,
            "-m",
            "farmcover.benchmark.train_floor",
            str(self.scenario),
            str(self.timesteps),
        ]
        _, stdout = run(cmd, thread_env(), tempfile.gettempdir(), "the network floor", TRAIN_TIMEOUT_S)
        got = last_json(stdout, "the network floor")
        seconds = float(got["seconds"])
        return TrainRound(seconds, seconds, self.timesteps, os.getloadavg()[0], dict(got["work"]))


# ----------------------------------------------------------------------------------------- rounds


@dataclass
class TrainContender:
    """One command timed round by round, and its rounds."""

    key: str
    label: str
    runner: Runner
    rounds: list[TrainRound] = field(default_factory=list)

    def command_rates(self) -> list[float]:
        return [r.timesteps / r.command_s for r in self.rounds]

    def learn_rates(self) -> list[float]:
        return [r.timesteps / r.learn_s for r in self.rounds]


def play_train_rounds(
    order: Sequence[TrainContender], rounds: int, warmup: bool, progress: Callable[[str], None] | None
) -> None:
    """One untimed warm-up each (with ``warmup``), then ``rounds`` rounds, reversed every other one."""
    say = progress or (lambda _: None)
    if warmup:
        for c in order:
            say(f"benchmark train: warm-up of {c.key}")
            c.runner.play()
    for r in range(rounds):
        for c in order if r % 2 == 0 else order[::-1]:
            say(f"benchmark train: round {r + 1}/{rounds}, {c.key}")
            c.rounds.append(c.runner.play())


def _contender_json(c: TrainContender) -> dict[str, Any]:
    parts = sorted({k for r in c.rounds for k in r.parts_s})
    return {
        "label": c.label,
        "timesteps": c.rounds[0].timesteps,
        "command_s": asdict(spread(r.command_s for r in c.rounds)),
        "learn_s": asdict(spread(r.learn_s for r in c.rounds)),
        "command_agent_steps_per_s": asdict(spread(c.command_rates())),
        "learn_agent_steps_per_s": asdict(spread(c.learn_rates())),
        "parts_s": {k: asdict(spread(r.parts_s[k] for r in c.rounds if k in r.parts_s)) for k in parts},
        "rounds": [asdict(r) for r in c.rounds],
    }


def comparison(ours: TrainContender, theirs: TrainContender, goal: float | None) -> dict[str, Any]:
    """Round-by-round ratios of ``ours`` over ``theirs`` on both rates, and whether each meets ``goal``."""
    command = spread(round_ratios(ours.command_rates(), theirs.command_rates()))
    learn = spread(round_ratios(ours.learn_rates(), theirs.learn_rates()))
    return {
        "ours": ours.key,
        "theirs": theirs.key,
        "command_ratio": asdict(command),
        "learn_ratio": asdict(learn),
        "goal": goal,
        "command_meets_goal": None if goal is None else command.median >= goal,
        "learn_meets_goal": None if goal is None else learn.median >= goal,
    }


def build_train_report(
    contenders: Sequence[TrainContender], skipped: list[str], settings: dict[str, Any], rounds: int
) -> dict[str, Any]:
    """The JSON report of a run (``--out``); :func:`train_report_markdown` prints it."""
    by = {c.key: c for c in contenders}
    comparisons = []
    if "farmcover" in by and "dsse" in by:
        comparisons.append(comparison(by["farmcover"], by["dsse"], GOAL))
    if "farmcover" in by and "baseline" in by:
        comparisons.append(comparison(by["farmcover"], by["baseline"], None))
    if "baseline" in by and "dsse" in by:
        comparisons.append(comparison(by["baseline"], by["dsse"], GOAL))
    if "network" in by and "dsse" in by:
        comparisons.append(comparison(by["network"], by["dsse"], GOAL))
    if "network" in by and "farmcover" in by:
        comparisons.append(comparison(by["farmcover"], by["network"], None))
    return {
        "benchmark": "train --peers",
        "rounds": rounds,
        "settings": settings,
        "machine": machine(),
        "skipped": skipped,
        "contenders": {c.key: _contender_json(c) for c in contenders},
        "comparisons": comparisons,
    }


def run_train_benchmark(
    rounds: int = 3,
    *,
    scenario: Path = DEFAULT_SCENARIO,
    timesteps: int = DEFAULT_TIMESTEPS,
    peers: bool = True,
    peers_python: Path | None = None,
    baseline_tree: Path | None = None,
    floor: bool = True,
    warmup: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Build the contenders, play the interleaved rounds, return the report (module docstring)."""
    from farmcover.config import load_scenario

    if rounds < 1:
        raise ValueError(f"rounds must be at least 1 (got {rounds})")
    settings = peer_settings(load_scenario(scenario), timesteps)
    ours = FarmcoverTrainRun(scenario, timesteps)
    found = [TrainContender("farmcover", "farmcover train (this tree)", ours)]
    if baseline_tree is not None:
        run = FarmcoverTrainRun(scenario, timesteps, baseline_tree)
        found.append(TrainContender("baseline", f"farmcover train ({run.source_tree})", run))
    if floor:
        label = "the policy network's arithmetic alone (no env, no trainer)"
        found.append(TrainContender("network", label, FloorRun(scenario, timesteps)))
    skipped: list[str] = []
    versions: dict[str, str] = {}
    if peers:
        try:
            peer = PeerTrainRun(peers_python or DEFAULT_PEERS_PYTHON, settings)
            found.append(TrainContender("dsse", peer.label, peer))
            versions = peer.versions
        except TrainPeerUnavailable as exc:
            skipped.append(str(exc))
    rank = {key: i for i, key in enumerate(ORDER)}
    order = sorted(found, key=lambda c: rank[c.key])
    load_before = list(os.getloadavg())
    play_train_rounds(order, rounds, warmup, progress)
    report = build_train_report(order, skipped, settings, rounds)
    report.update(
        scenario=str(Path(scenario)),
        command=ours.shell_line(),
        warmup=warmup,
        peer_versions=versions,
        load_average_before=load_before,
        load_average_after=list(os.getloadavg()),
    )
    return report


# ----------------------------------------------------------------------------------------- report


def _fmt(s: dict[str, float], digits: int = 0, unit: str = "") -> str:
    if unit == "×":
        return f"{s['median']:.2f}× ({s['low']:.2f}–{s['high']:.2f})"
    return f"{s['median']:,.{digits}f} ({s['low']:,.{digits}f}–{s['high']:,.{digits}f})"


def _verdict(goal: float | None, met: bool | None) -> str:
    return "—" if goal is None else f"≥ {goal:g}× {'✓' if met else '✗'}"


def train_report_markdown(report: dict[str, Any]) -> str:
    """The report as printed by ``farmcover benchmark train`` (Markdown, as in docs/results.md)."""
    m, cs, st = report["machine"], report["contenders"], report["settings"]
    load = "{:.2f} {:.2f} {:.2f}".format
    ppo = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in st["ppo"].items())
    lines = [
        f"`{report['command']}`; {report['rounds']} interleaved round{'s' if report['rounds'] > 1 else ''}"
        + (" after a warm-up" if report["warmup"] else "")
        + "; medians (min–max over the rounds); ratios taken round by round.",
        f"PPO: {ppo}; net_arch {st['net_arch']} {st['activation']}; n_envs {st['n_envs']}; "
        f"seed {st['seed']}; {st['timesteps']:,} agent-steps; CPU, one torch thread.",
        f"machine: {m['cpu_count']} CPUs ({m['cpu_model']}), {m['platform']}, Python {m['python']}; peer: "
        + (", ".join(f"{k} {v}" for k, v in report["peer_versions"].items()) or "none"),
        f"load average (1, 5, 15 min) before: {load(*report['load_average_before'])}, "
        f"after: {load(*report['load_average_after'])}",
        "",
        "| contender | command s | agent-steps/s (command) | learn() s | agent-steps/s (learn) |",
        "|---|---:|---:|---:|---:|",
    ]
    for key, c in cs.items():
        command = "| — | — " if key == "network" else (
            f"| {_fmt(c['command_s'], 2)} | {_fmt(c['command_agent_steps_per_s'])} "
        )  # fmt: skip
        lines.append(
            f"| {c['label']} {command}| {_fmt(c['learn_s'], 2)} | {_fmt(c['learn_agent_steps_per_s'])} |"
        )
    if report["comparisons"]:
        lines += ["", "| ratio | command | goal | learn() | goal |", "|---|---:|---|---:|---|"]
    for cmp in report["comparisons"]:
        command = "| — | — " if "network" in (cmp["ours"], cmp["theirs"]) else (
            f"| {_fmt(cmp['command_ratio'], unit='×')} | {_verdict(cmp['goal'], cmp['command_meets_goal'])} "
        )  # fmt: skip
        lines.append(
            f"| {cmp['ours']} / {cmp['theirs']} {command}| {_fmt(cmp['learn_ratio'], unit='×')} "
            f"| {_verdict(cmp['goal'], cmp['learn_meets_goal'])} |"
        )
    return "\n".join(lines + report["skipped"])
