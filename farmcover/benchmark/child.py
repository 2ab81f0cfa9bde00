"""Child processes of the benchmarks: one command run to its end, and the JSON line it printed last.

``benchmark train --peers`` times its contenders this way, and ``benchmark env --peers`` measures each
side of its memory case in a fresh process (:mod:`farmcover.benchmark.memory`).
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from typing import Any

from farmcover.errors import FarmcoverError


def thread_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """This process's environment with one OpenMP / MKL thread and unbuffered Python, plus ``extra``."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    return {**env, **(extra or {})}


def run(
    cmd: list[str], env: dict[str, str], cwd: str, what: str, timeout: float, codes: tuple[int, ...] = (0,)
) -> tuple[float, str]:
    """Run ``cmd``; its wall time and stdout. Raises FarmcoverError naming ``what`` with the end of stderr
    when it cannot start, runs past ``timeout`` seconds, or exits with a status not in ``codes``."""
    t0 = time.perf_counter()
    try:
        done = subprocess.run(
            cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise FarmcoverError(f"{what}: {exc}") from None
    seconds = time.perf_counter() - t0
    if done.returncode not in codes:
        tail = [ln for ln in done.stderr.splitlines() if ln.strip()][-1:] or ["nothing on stderr"]
        raise FarmcoverError(f"{what} failed (exit {done.returncode}): {tail[0][:300]}")
    return seconds, done.stdout


def last_json(stdout: str, what: str) -> dict[str, Any]:
    """The last line of ``stdout`` that starts with ``{``, parsed; FarmcoverError naming ``what`` if none."""
    lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
    if not lines:
        raise FarmcoverError(f"{what}: no JSON line on stdout ({stdout.strip()[-200:]!r})")
    return dict(json.loads(lines[-1]))
