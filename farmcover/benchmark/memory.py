"""Case 7 of ``farmcover benchmark env --peers``: the peak memory of the VecEnv beside VMAS's.

Each side runs in a fresh child process, so neither counts the other's memory. The child imports its
packages, builds and steps a two-env copy of the case (so that the compiled kernels are loaded and
counted with the code, not with the env), reads its resident set size (the *baseline*), builds ``B`` envs,
plays ``STEPS`` steps of uniform random actions and reads its peak resident set size (``VmHWM`` on Linux,
see :func:`rss_peak`). The *env's memory* is the peak minus the baseline.

farmcover's child also adds up the bytes of the arrays the env holds: the *state arrays* (the Sim's
drones and cells, the clouds' state, the random blocks) and one *observation array* (the ``B·k``
observations a step returns). The goal is the env's memory ≤ 2 × those bytes. What is counted beyond them
is the env's working memory: the second observation buffer (steps alternate between two, see
:class:`farmcover.env.vector.FarmcoverVecEnv`), the kept time-available map of the forecast channel,
the result arrays of a step, and whatever the allocator keeps.

farmcover's case is ``scenarios/bench/egocentric_32x32_wind.yaml`` with its field widened to 64×64
cells; VMAS's is the ``simple_spread`` of case 3 (:mod:`farmcover.benchmark.peer_worker`). Run as
``python -m farmcover.benchmark.memory N_ENVS SIZE STEPS`` it measures farmcover's side and prints one
JSON line.
"""

from __future__ import annotations

import gc
import json
import os
import resource
import sys
from pathlib import Path
from typing import Any

import numpy as np

#: the goal: the env's memory at most this many times its state and observation arrays
GOAL = 2.0
ROOT = Path(__file__).resolve().parents[2]
MIB = 2**20


def rss_now() -> int:
    """The resident set size of this process now, in bytes (``/proc/self/statm``; the peak elsewhere)."""
    statm = Path("/proc/self/statm")
    if statm.is_file():
        return int(statm.read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    return rss_peak()


def rss_peak() -> int:
    """The peak resident set size of this process, in bytes.

    Linux: ``VmHWM`` of ``/proc/self/status``, the peak of this program's own memory. Not ``ru_maxrss``:
    Linux keeps that across ``execve``, so a child started by a big process reports at least the parent's
    size at the fork. Elsewhere ``ru_maxrss`` (bytes on macOS).
    """
    status = Path("/proc/self/status")
    if status.is_file():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) if sys.platform == "darwin" else int(peak) * 1024


def _nbytes(obj: Any) -> int:
    return sum(v.nbytes for v in vars(obj).values() if isinstance(v, np.ndarray))


def measure_farmcover(n_envs: int, size: int, steps: int, bench_dir: Path | None = None) -> dict[str, Any]:
    """farmcover's side, in this process (call it in a fresh one): see the module docstring."""
    from farmcover.benchmark.env import BENCH_DIR
    from farmcover.config import load_scenario
    from farmcover.env.vector import FarmcoverVecEnv

    sc = load_scenario((bench_dir or BENCH_DIR) / "egocentric_32x32_wind.yaml")
    grid = sc.field.grid
    assert grid is not None
    sc = sc.with_updates(
        field=sc.field.model_copy(update={"grid": grid.model_copy(update={"rows": size, "cols": size})})
    )
    rng = np.random.default_rng(0)

    def play(venv: FarmcoverVecEnv, n: int) -> None:
        venv.reset()
        for _ in range(n):
            venv.step_async(rng.integers(0, 5, venv.num_envs))
            venv.step_wait()

    play(FarmcoverVecEnv(sc, 2, seed=1), 3)  # loads the kernels: counted with the code
    gc.collect()
    baseline = rss_now()
    venv = FarmcoverVecEnv(sc, n_envs, seed=0)
    play(venv, steps)
    peak = rss_peak()
    sim = venv.core.sim
    state = _nbytes(sim) + _nbytes(sim.clouds) + _nbytes(sim.rng)
    obs = int(venv._bufs[0].nbytes)
    return {
        "side": "farmcover",
        "label": f"FarmcoverVecEnv B = {n_envs}, {size}×{size}, 4 drones, wind, egocentric",
        "n_envs": n_envs,
        "baseline_bytes": baseline,
        "peak_bytes": peak,
        "env_bytes": peak - baseline,
        "state_bytes": state,
        "obs_bytes": obs,
    }


def run_child(argv: list[str], python: str | Path | None = None, timeout: float = 600.0) -> dict[str, Any]:
    """Run one measuring child (one OpenMP thread) and return its JSON line, ``{"error": ...}`` when it
    fails."""
    from farmcover.benchmark.child import last_json, run, thread_env
    from farmcover.errors import FarmcoverError

    what = f"memory case ({Path(argv[0]).name})"
    try:
        _, stdout = run([str(python or sys.executable), *argv], thread_env(), str(ROOT), what, timeout)
        return last_json(stdout, what)
    except FarmcoverError as exc:
        return {"error": str(exc)}


def memory_case(
    n_envs: int, size: int = 64, steps: int = 20, peers_python: Path | None = None
) -> dict[str, Any]:
    """Case 7: farmcover's and (when its python is there) VMAS's side, each in a fresh child process."""
    ours = run_child(["-m", "farmcover.benchmark.memory", str(n_envs), str(size), str(steps)])
    theirs: dict[str, Any] | None = None
    if peers_python is not None and Path(peers_python).is_file():
        worker = Path(__file__).with_name("peer_worker.py")
        theirs = run_child([str(worker), "memory", "vmas", str(n_envs), str(steps)], python=peers_python)
    out: dict[str, Any] = {"farmcover": ours, "vmas": theirs, "goal": GOAL}
    if "error" not in ours:
        allowance = ours["state_bytes"] + ours["obs_bytes"]
        out["ratio"] = ours["env_bytes"] / allowance
        out["meets_goal"] = out["ratio"] <= GOAL
    return out


def memory_lines(case: dict[str, Any]) -> list[str]:
    """The case as printed under the table of ``benchmark env --peers``."""
    ours, theirs = case["farmcover"], case.get("vmas")
    if "error" in ours:
        return [f"case 7, memory: farmcover's side failed ({ours['error']})"]
    lines = [
        f"case 7, memory: {ours['label']}: peak resident set {ours['peak_bytes'] / MIB:,.0f} MiB, "
        f"{ours['env_bytes'] / MIB:,.0f} MiB above the process after its imports and kernels; its state "
        f"arrays {ours['state_bytes'] / MIB:,.0f} MiB and observation array {ours['obs_bytes'] / MIB:,.0f} "
        f"MiB, so {case['ratio']:.2f}× those; goal ≤ {case['goal']:g}× {'✓' if case['meets_goal'] else '✗'}"
    ]
    if theirs is None:
        lines.append("case 7, memory: VMAS not measured (no peers python)")
    elif "error" in theirs:
        lines.append(f"case 7, memory: VMAS failed ({theirs['error']})")
    else:
        lines.append(
            f"case 7, memory: {theirs['label']}, B = {theirs['n_envs']}: peak resident set "
            f"{theirs['peak_bytes'] / MIB:,.0f} MiB, {theirs['env_bytes'] / MIB:,.0f} MiB above the process "
            "after its imports and a two-env warm-up"
        )
    return lines


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print("usage: python -m farmcover.benchmark.memory N_ENVS SIZE STEPS", file=sys.stderr)
        return 2
    print(json.dumps(measure_farmcover(int(argv[0]), int(argv[1]), int(argv[2]))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
