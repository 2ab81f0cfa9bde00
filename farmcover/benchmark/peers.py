"""``farmcover benchmark env --peers``: farmcover beside DSSE, VMAS and MPE2, timed in interleaved rounds.

Every contender plays the same number of rounds (5 by default) after an untimed warm-up; in each round
every contender plays once, farmcover's and the peers' turns alternating (the order is reversed every
other round, so a drift of the machine's load falls on both sides alike). Actions are uniform random,
drawn before the clock starts; finished episodes are reset inside the clock. A rate is a median over the
rounds with its min–max range; a ratio is taken round by round (farmcover's turn over the peer's turn
of the same round), then its median and range.

Cases:

1. ``farmcover_v0.parallel_env`` on ``scenarios/bench/egocentric_32x32_wind.yaml`` (32×32, 4 drones,
   wind shadows, ``egocentric``) against DSSE's ``DroneSwarmSearch`` (40×40, 4 drones): agent-steps/s,
   goal ≥ 2×;
2. ``farmcover_v0.parallel_env`` on the study's 6×6 preset (``scenarios/bench/study_6x6_grid.yaml``):
   no peer, the rate alone;
3. :class:`~farmcover.env.vector.FarmcoverVecEnv` (the batched core plus ``egocentric`` observations)
   at B = 1024 on the 32×32 scenario against VMAS ``simple_spread`` (4 agents, CPU, one torch thread,
   ``num_envs`` = 1024): goal ≥ 1.5×;
4. the batched core alone (:class:`~farmcover.sim.core.Sim`) at B = 64, 256, 1024, 4096, the same
   number of steps at every B (so every batch plays the same part of its episodes, resets included): the
   cost exponent ``p`` of ``time per step ∝ B^p`` (least squares on log–log) over the whole range and
   from 256 up; goal ≤ 1.05 (no worse than linear in B);
5. the roofline: one ``np.copyto`` of as many bytes as the VecEnv's observation array at B = 1024, per
   step; the VecEnv's fraction of it is ``copy time / VecEnv step time``, goal ≥ 40 %;
6. MPE2 ``simple_spread_v4`` (4 agents) as a further PettingZoo reference for case 1 (no goal).

The peers run in their own venv (``make peers`` builds ``.venv-peers`` from ``constraints-peers.txt``),
each in a child process of :mod:`farmcover.benchmark.peer_worker` that builds its env once and answers
one timed round per request. Where that venv or a peer package is missing, the peer's rows are skipped
with one line naming ``make peers``.
"""

from __future__ import annotations

import json
import os
import platform
import select
import statistics
import subprocess
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any, Protocol

import numpy as np

from farmcover.atomic import write_text_atomic
from farmcover.benchmark.env import (
    BENCH_DIR,
    CopyRounds,
    CoreRounds,
    PettingZooRounds,
    Round,
    VecEnvRounds,
)
from farmcover.errors import FarmcoverError

ROOT = Path(__file__).resolve().parents[2]
#: the peers' python that ``make peers`` creates
DEFAULT_PEERS_PYTHON = ROOT / ".venv-peers" / "bin" / "python"
WORKER = Path(__file__).with_name("peer_worker.py")
CORE_BATCHES = (64, 256, 1024, 4096)
#: the exponent's second fit starts here (the small batches carry a fixed per-step cost)
EXPONENT_FROM = 256
#: farmcover / peer agent-steps/s (cases 1 and 3), core exponent at most, roofline fraction at least
GOALS = {"pettingzoo_vs_dsse": 2.0, "vecenv_vs_vmas": 1.5, "core_exponent": 1.05, "roofline": 0.40}
#: a worker that answers nothing for this long is given up
PEER_TIMEOUT_S = 600.0


class Player(Protocol):
    def play(self) -> Round: ...


# ----------------------------------------------------------------------------------------- arithmetic


@dataclass(frozen=True)
class Spread:
    """A median with its min–max range."""

    median: float
    low: float
    high: float


def spread(values: Iterable[float]) -> Spread:
    """Median, minimum and maximum of ``values`` (at least one).

    >>> spread([3.0, 1.0, 2.0, 10.0])
    Spread(median=2.5, low=1.0, high=10.0)
    """
    vals = [float(v) for v in values]
    if not vals:
        raise ValueError("spread() of no values")
    return Spread(statistics.median(vals), min(vals), max(vals))


def round_ratios(ours: Sequence[float], theirs: Sequence[float]) -> list[float]:
    """Ratios of two contenders' rates, round by round (the rounds were played side by side).

    >>> round_ratios([4.0, 6.0], [2.0, 2.0])
    [2.0, 3.0]
    """
    if len(ours) != len(theirs):
        raise ValueError(f"round_ratios: {len(ours)} rounds against {len(theirs)}")
    return [a / b for a, b in zip(ours, theirs, strict=True)]


def cost_exponent(batches: Sequence[int], seconds_per_step: Sequence[float]) -> float:
    """The slope ``p`` of the least-squares line through ``(log B, log t)``: ``t ∝ B^p``.

    1 is linear in the batch (a constant cost per environment), below 1 a fixed per-step cost is being
    spread, above 1 a cost per environment that grows with the batch (caches, memory bandwidth).

    >>> round(cost_exponent([1, 2, 4], [3.0, 6.0, 12.0]), 6)
    1.0
    """
    if len(batches) != len(seconds_per_step) or len(batches) < 2:
        raise ValueError("cost_exponent needs at least two (batch, time) pairs")
    x = np.log(np.asarray(batches, dtype=float))
    y = np.log(np.asarray(seconds_per_step, dtype=float))
    return float(np.polyfit(x, y, 1)[0])


# ----------------------------------------------------------------------------------------- peers


class PeerUnavailable(FarmcoverError):
    """A peer cannot be timed; the message is one line (the report's skip line, or the CLI's error)."""


def skip_line(reason: str) -> str:
    """The line printed in place of a peer's rows."""
    return f"peers skipped: {reason}; run `make peers` to install DSSE, VMAS and MPE2 into .venv-peers"


class PeerProcess:
    """One peer in a child process of the peers' python (:mod:`farmcover.benchmark.peer_worker`).

    Raises:
        PeerUnavailable: the python is missing, the peer's package is not installed, or the worker
            failed before it was ready (the last line of its stderr is in the message).
    """

    def __init__(self, python: Path, peer: str, steps: int, num_envs: int = 1, seed: int = 0) -> None:
        self.peer = peer
        if not Path(python).is_file():
            raise PeerUnavailable(skip_line(f"{python} not found"))
        # the worker's stderr (the peers' own prints and warnings) for the message if it fails; the file
        # lives as long as the worker and is closed in close()
        self._stderr: IO[str] = tempfile.TemporaryFile("w+", encoding="utf-8")  # noqa: SIM115
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
        cmd = [str(python), str(WORKER), peer, str(int(steps)), str(int(num_envs)), str(int(seed))]
        try:
            self.proc = subprocess.Popen(
                cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr, text=True,
                env=env, cwd=tempfile.gettempdir(),
            )  # fmt: skip
        except OSError as exc:
            self._stderr.close()
            raise PeerUnavailable(skip_line(f"{python} does not run ({exc.strerror or exc})")) from None
        hello = self._read()
        if "missing" in hello:
            self.close()
            raise PeerUnavailable(skip_line(f"{hello['missing']} is not installed in {python}"))
        if not hello.get("ready"):
            self.close()
            raise PeerUnavailable(skip_line(f"{peer}: {hello.get('error', 'no answer')}"))
        self.label: str = hello["label"]
        self.versions: dict[str, str] = hello.get("versions", {})
        self.agents, self.num_envs = int(hello["agents"]), int(hello["num_envs"])

    def _read(self) -> dict[str, Any]:
        out = self.proc.stdout
        assert out is not None
        ready, _, _ = select.select([out], [], [], PEER_TIMEOUT_S)
        line = out.readline() if ready else ""
        if not line:
            return {"error": f"the worker ended without an answer ({self._stderr_tail()})"}
        try:
            return dict(json.loads(line))
        except ValueError:
            return {"error": f"the worker answered {line.strip()[:120]!r}"}

    def _stderr_tail(self) -> str:
        self._stderr.seek(0)
        lines = [ln.strip() for ln in self._stderr.read().splitlines() if ln.strip()]
        code = self.proc.poll()
        return (lines[-1][:200] if lines else "nothing on stderr") + (f", exit {code}" if code else "")

    def play(self) -> Round:
        assert self.proc.stdin is not None
        self.proc.stdin.write("round\n")
        self.proc.stdin.flush()
        got = self._read()
        if "seconds" not in got:
            raise PeerUnavailable(f"peer {self.peer} failed mid-run: {got.get('error')}")
        steps = int(got["agent_steps"]) // (self.agents * self.num_envs)
        return Round(float(got["seconds"]), int(got["agent_steps"]), int(got["episodes"]), steps)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                assert self.proc.stdin is not None
                self.proc.stdin.write("quit\n")
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._stderr.close()


# ----------------------------------------------------------------------------------------- contenders


@dataclass
class Contender:
    """One thing timed round by round, and its rounds."""

    key: str
    label: str
    player: Player
    n_envs: int
    agents: int
    rounds: list[Round] = field(default_factory=list)

    def rates(self) -> list[float]:
        return [r.agent_steps / r.seconds for r in self.rounds]

    def ms_per_step(self) -> list[float]:
        return [1e3 * r.seconds / r.steps for r in self.rounds]


def _steps(base: int, scale: float, least: int) -> int:
    return max(least, int(base * scale))


def farmcover_contenders(
    scale: float, n_envs: int, batches: Sequence[int], bench_dir: Path | None = None
) -> list[Contender]:
    """farmcover's side: cases 1–5 (the PettingZoo envs, the VecEnv, the copy, the core per batch)."""
    from farmcover.config import load_scenario
    from farmcover.env.vector import FarmcoverVecEnv
    from farmcover.field import build_grid

    folder = bench_dir or BENCH_DIR
    ego = load_scenario(folder / "egocentric_32x32_wind.yaml")
    study = load_scenario(folder / "study_6x6_grid.yaml")
    pz_ego = PettingZooRounds(ego, _steps(3000, scale, 20))
    pz_views = PettingZooRounds(ego, _steps(3000, scale, 20), copy=False, infos=False)
    pz_study = PettingZooRounds(study, _steps(3000, scale, 20))
    vec = VecEnvRounds(FarmcoverVecEnv(ego, n_envs, seed=0, grid=build_grid(ego)), _steps(20, scale, 2))
    copy = CopyRounds(vec.obs, _steps(50, scale, 2))
    k, ks = vec.venv.k, len(pz_study.agents)
    out = [
        Contender("pettingzoo_egocentric", "farmcover_v0 32×32, 4 drones, wind, egocentric", pz_ego, 1, k),
        Contender("pettingzoo_views", "the same, copy=False, infos=False", pz_views, 1, k),
        Contender("pettingzoo_study", "farmcover_v0 study 6×6, 2 drones, grid obstacles", pz_study, 1, ks),
        Contender("vecenv_egocentric", f"FarmcoverVecEnv B = {n_envs}, 32×32, egocentric", vec, n_envs, k),
        Contender("copy_roofline", f"np.copyto of {copy.nbytes / 1e6:.1f} MB", copy, n_envs, k),
    ]
    core_steps = _steps(200, scale, 2)  # the same at every B: each plays the same part of its episodes
    for b in batches:
        core = CoreRounds(ego, b, core_steps)
        out.append(Contender(f"core_{b}", f"Sim B = {b}, 32×32, 4 drones, wind", core, b, k))
    return out


#: peer (a name of peer_worker.PEERS) → (steps per round at scale 1, batched: steps ``n_envs`` envs)
PEER_CASES = {"dsse": (3000, False), "vmas": (100, True), "mpe2": (1000, False)}


def peer_contenders(python: Path, scale: float, n_envs: int) -> tuple[list[Contender], list[str], dict]:
    """The peers that start (DSSE, VMAS, MPE2), the skip lines of those that do not, their versions."""
    found: list[Contender] = []
    skipped: list[str] = []
    versions: dict[str, str] = {}
    if not Path(python).is_file():
        return found, [skip_line(f"{python} not found")], versions
    for peer, (base, batched) in PEER_CASES.items():
        envs = n_envs if batched else 1
        try:
            proc = PeerProcess(python, peer, _steps(base, scale, 20 if not batched else 2), envs)
        except PeerUnavailable as exc:
            skipped.append(str(exc))
            continue
        versions.update(proc.versions)
        label = f"{proc.label}, B = {envs}, CPU, 1 torch thread" if batched else proc.label
        found.append(Contender(peer, label, proc, proc.num_envs, proc.agents))
    return found, skipped, versions


#: the playing order of a round: each farmcover turn next to the peer it is compared with
ORDER = ("pettingzoo_egocentric", "dsse", "pettingzoo_views", "vecenv_egocentric", "copy_roofline", "vmas",
         "pettingzoo_study", "mpe2")  # fmt: skip


def interleave(ours: list[Contender], theirs: list[Contender]) -> list[Contender]:
    """farmcover's and the peers' contenders in :data:`ORDER`, the core's batches after them."""
    rank = {key: i for i, key in enumerate(ORDER)}
    return sorted(ours + theirs, key=lambda c: rank.get(c.key, len(ORDER)))


def play_rounds(order: list[Contender], rounds: int, progress: Callable[[str], None] | None) -> None:
    """Warm every contender up once (untimed), then play ``rounds`` rounds, reversing every other one."""
    for c in order:
        if not isinstance(c.player, PeerProcess):  # the workers warmed up before they answered ready
            c.player.play()
    for r in range(rounds):
        if progress:
            progress(f"benchmark env --peers: round {r + 1}/{rounds}")
        for c in order if r % 2 == 0 else order[::-1]:
            c.rounds.append(c.player.play())


# ----------------------------------------------------------------------------------------- report


def machine() -> dict[str, Any]:
    """The machine the numbers belong to."""
    model = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            model = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "")
    except OSError:
        pass
    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": model or platform.processor(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def _contender_json(c: Contender) -> dict[str, Any]:
    return {
        "label": c.label,
        "n_envs": c.n_envs,
        "agents": c.agents,
        "steps_per_round": c.rounds[0].steps if c.rounds else None,
        "agent_steps_per_s": asdict(spread(c.rates())) if c.rounds and c.rounds[0].agent_steps else None,
        "ms_per_step": asdict(spread(c.ms_per_step())),
        "episodes_per_round": statistics.median(r.episodes for r in c.rounds),
        "rounds": [asdict(r) for r in c.rounds],
    }


def _comparison(
    case: int | str, ours: Contender, theirs: Contender | None, goal: float | None
) -> dict[str, Any]:
    ratio = spread(round_ratios(ours.rates(), theirs.rates())) if theirs else None
    return {
        "case": case,
        "farmcover": ours.key,
        "peer": theirs.key if theirs else None,
        "ratio": asdict(ratio) if ratio else None,
        "goal": goal,
        "meets_goal": None if ratio is None or goal is None else ratio.median >= goal,
    }


def _core_json(cores: list[Contender], rounds: int) -> dict[str, Any]:
    batches = [c.n_envs for c in cores]
    if len(batches) < 2:
        return {"batches": batches}
    medians = [spread(c.ms_per_step()).median for c in cores]
    upper = [i for i, b in enumerate(batches) if b >= EXPONENT_FROM]

    def fit(idx: list[int], per_round: bool) -> Any:
        if len(idx) < 2:
            return None
        if not per_round:
            return cost_exponent([batches[i] for i in idx], [medians[i] for i in idx])
        each = [cost_exponent([batches[i] for i in idx], [cores[i].ms_per_step()[r] for i in idx])
                for r in range(rounds)]  # fmt: skip
        return asdict(spread(each))

    whole, above = fit(list(range(len(batches))), False), fit(upper, False)
    return {
        "batches": batches,
        "ms_per_step": [asdict(spread(c.ms_per_step())) for c in cores],
        "exponent": whole,
        "exponent_rounds": fit(list(range(len(batches))), True),
        "exponent_from": EXPONENT_FROM,
        "exponent_above": above,
        "exponent_above_rounds": fit(upper, True),
        "goal": GOALS["core_exponent"],
        "meets_goal": max(e for e in (whole, above) if e is not None) <= GOALS["core_exponent"],
    }


def build_report(
    contenders: list[Contender], skipped: list[str], versions: dict[str, str], rounds: int, scale: float
) -> dict[str, Any]:
    """The JSON report of a run (``--out``); :func:`report_markdown` prints it."""
    by = {c.key: c for c in contenders}
    cores = [c for c in contenders if c.key.startswith("core_")]
    vec, copy = by["vecenv_egocentric"], by["copy_roofline"]
    fraction = [a / b for a, b in zip(copy.ms_per_step(), vec.ms_per_step(), strict=True)]
    comparisons = [
        _comparison(1, by["pettingzoo_egocentric"], by.get("dsse"), GOALS["pettingzoo_vs_dsse"]),
        _comparison("1b", by["pettingzoo_views"], by.get("dsse"), GOALS["pettingzoo_vs_dsse"]),
        _comparison(2, by["pettingzoo_study"], None, None),
        _comparison(3, vec, by.get("vmas"), GOALS["vecenv_vs_vmas"]),
    ]
    if "mpe2" in by:
        comparisons.append(_comparison(6, by["pettingzoo_egocentric"], by["mpe2"], None))
    return {
        "benchmark": "env --peers",
        "rounds": rounds,
        "scale": scale,
        "machine": machine(),
        "peer_versions": versions,
        "skipped": skipped,
        "contenders": {c.key: _contender_json(c) for c in contenders},
        "comparisons": comparisons,
        "core": _core_json(cores, rounds),
        "roofline": {
            "bytes": copy.player.nbytes if isinstance(copy.player, CopyRounds) else None,
            "copy_ms_per_step": asdict(spread(copy.ms_per_step())),
            "vecenv_ms_per_step": asdict(spread(vec.ms_per_step())),
            "fraction": asdict(spread(fraction)),
            "goal": GOALS["roofline"],
            "meets_goal": spread(fraction).median >= GOALS["roofline"],
        },
    }


def run_peers_benchmark(
    rounds: int = 5,
    *,
    scale: float = 1.0,
    peers_python: Path | None = None,
    n_envs: int = 1024,
    core_batches: Sequence[int] = CORE_BATCHES,
    progress: Callable[[str], None] | None = None,
    bench_dir: Path | None = None,
    memory_envs: int = 4096,
) -> dict[str, Any]:
    """Build every contender, play the interleaved rounds and return the report (module docstring).

    ``memory_envs`` > 0 also measures case 7, the peak memory of ``memory_envs`` envs on 64×64 cells
    beside VMAS's (:mod:`farmcover.benchmark.memory`), after the rounds, each side in a fresh process.
    """
    if rounds < 1:
        raise ValueError(f"rounds must be at least 1 (got {rounds})")
    load_before = list(os.getloadavg())
    ours = farmcover_contenders(scale, n_envs, core_batches, bench_dir)
    theirs, skipped, versions = peer_contenders(peers_python or DEFAULT_PEERS_PYTHON, scale, n_envs)
    try:
        play_rounds(interleave(ours, theirs), rounds, progress)
    finally:
        for c in theirs:
            if isinstance(c.player, PeerProcess):
                c.player.close()
    report = build_report(ours + theirs, skipped, versions, rounds, scale)
    if memory_envs > 0:
        from farmcover.benchmark.memory import memory_case

        if progress:
            progress(f"benchmark env --peers: memory, B = {memory_envs}")
        report["memory"] = memory_case(memory_envs, peers_python=peers_python or DEFAULT_PEERS_PYTHON)
    report["load_average_before"] = load_before
    report["load_average_after"] = list(os.getloadavg())
    return report


def write_report(report: dict[str, Any], path: str | Path) -> Path:
    """Write ``report`` as JSON to ``path``, atomically (a temporary file, then a rename)."""
    write_text_atomic(path, json.dumps(report, indent=2) + "\n")
    return Path(path)


def _fmt(s: dict[str, float] | None, unit: str = "", digits: int = 0) -> str:
    if s is None:
        return "—"
    if unit == "×":
        return f"{s['median']:.2f}× ({s['low']:.2f}–{s['high']:.2f})"
    if unit == "%":
        return f"{100 * s['median']:.1f} % ({100 * s['low']:.1f}–{100 * s['high']:.1f})"
    return f"{s['median']:,.{digits}f} ({s['low']:,.{digits}f}–{s['high']:,.{digits}f}){unit}"


def _goal(goal: float | None, met: bool | None, text: str) -> str:
    return (
        "—" if goal is None else f"{text} {'✓' if met else '✗'}" if met is not None else f"{text} (no peer)"
    )


def _rates_table(report: dict[str, Any]) -> list[str]:
    cs = report["contenders"]
    lines = [
        "| case | farmcover | agent-steps/s | peer | agent-steps/s | ratio | goal |",
        "|---|---|---:|---|---:|---:|---|",
    ]
    for cmp in report["comparisons"]:
        ours, peer = cs[cmp["farmcover"]], cs.get(cmp["peer"] or "")
        goal = _goal(
            cmp["goal"], cmp["meets_goal"] if peer else None, f"≥ {cmp['goal']:g}×" if cmp["goal"] else ""
        )
        lines.append(
            f"| {cmp['case']} | {ours['label']} | {_fmt(ours['agent_steps_per_s'])} "
            f"| {peer['label'] if peer else '—'} | {_fmt(peer['agent_steps_per_s']) if peer else '—'} "
            f"| {_fmt(cmp['ratio'], '×')} | {goal} |"
        )
    return lines


def _core_lines(report: dict[str, Any]) -> list[str]:
    core, cs = report["core"], report["contenders"]
    if "ms_per_step" not in core:
        return []
    lines = ["| case 4: B (core alone) | ms per step | agent-steps/s |", "|---:|---:|---:|"]
    for b, ms in zip(core["batches"], core["ms_per_step"], strict=True):
        lines.append(f"| {b} | {_fmt(ms, digits=3)} | {_fmt(cs[f'core_{b}']['agent_steps_per_s'])} |")
    above = core["exponent_above"]

    def p(value: float, rounds: dict[str, float]) -> str:
        return f"{value:.3f} (rounds {rounds['low']:.3f}–{rounds['high']:.3f})"

    lines.append("")
    lines.append(
        f"cost exponent (time per step ∝ B^p, least squares on log–log): p = "
        f"{p(core['exponent'], core['exponent_rounds'])} over B = {core['batches'][0]}–{core['batches'][-1]}"
        + (f", {p(above, core['exponent_above_rounds'])} from B = {core['exponent_from']} up"
           if above is not None else "")
        + f"; goal ≤ {core['goal']} {'✓' if core['meets_goal'] else '✗'}"
    )  # fmt: skip
    return lines


def report_markdown(report: dict[str, Any]) -> str:
    """The report as printed by ``farmcover benchmark env --peers`` (Markdown, as in docs/results.md)."""
    m, roof = report["machine"], report["roofline"]
    load = "{:.2f} {:.2f} {:.2f}".format
    lines = [
        f"{report['rounds']} interleaved rounds after a warm-up; medians (min–max over the rounds); "
        f"ratios taken round by round. Scale {report['scale']:g}.",
        f"machine: {m['cpu_count']} CPUs ({m['cpu_model']}), {m['platform']}, Python {m['python']}, "
        f"numpy {m['numpy']}; peers: "
        + (", ".join(f"{k} {v}" for k, v in report["peer_versions"].items()) or "none"),
        f"load average (1, 5, 15 min) before: {load(*report['load_average_before'])}, "
        f"after: {load(*report['load_average_after'])}",
        "",
        *_rates_table(report),
        "",
        *_core_lines(report),
        "",
        f"case 5, roofline: np.copyto of {roof['bytes'] / 1e6:.1f} MB (the VecEnv's observation array) "
        f"{_fmt(roof['copy_ms_per_step'], ' ms', 2)} per step; a VecEnv step "
        f"{_fmt(roof['vecenv_ms_per_step'], ' ms', 2)}; the VecEnv's fraction {_fmt(roof['fraction'], '%')}; "
        f"goal ≥ {100 * roof['goal']:.0f} % {'✓' if roof['meets_goal'] else '✗'}",
    ]
    if "memory" in report:
        from farmcover.benchmark.memory import memory_lines

        lines += ["", *memory_lines(report["memory"])]
    lines += report["skipped"]
    return "\n".join(lines)
