"""Progress of a training run, phase by phase: bars on a terminal, periodic lines without one.

A run goes through phases: the numba kernels it needs (compiled, or loaded from numba's cache), each
round of the imitation warm-start (the teacher or the policy flies, then the policy is fitted), PPO, and
the evaluations. Each phase knows its amount of work before it starts (agent-steps, batches, episodes,
kernel groups), so its progress starts at 0 and ends at its total exactly, and its rate and ETA are its
own (a bar made before the warm-start used to count the warm-start's minutes in PPO's rate).

* On a terminal (stdout and stderr both ttys) every phase is a tqdm bar on stderr; phases that run inside
  another (an evaluation during PPO) show a second bar under it that disappears when done.
* Otherwise (CI, ``make train > log``) every phase prints one line when it starts, one every
  ``interval_s`` seconds while it runs and one when it ends. The periodic lines come from a timer
  thread, so a phase whose single steps are long (a numba compile, a PPO update) is not silent either.

``Progress(enabled=False)`` prints nothing and costs nothing.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any, TextIO

#: seconds between two progress lines of a phase when there is no terminal
DEFAULT_INTERVAL_S = 15.0


def _seconds(s: float) -> str:
    """``75.4`` → ``'1:15'``; under a minute ``'42 s'``."""
    s = max(0.0, s)
    if s < 60:
        return f"{s:.0f} s"
    m, sec = divmod(round(s), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class Phase:
    """One phase of a run: ``total`` units of work, advanced with :meth:`update`, ended with :meth:`close`.

    Use it as a context manager; an exception closes it without claiming it finished.
    """

    def __init__(
        self, progress: Progress, name: str, total: int, unit: str, *, nested: bool, eta: bool = True
    ) -> None:
        self.progress = progress
        self.eta = eta
        self.name = name
        self.total = max(0, int(total))
        self.unit = unit
        self.n = 0
        self.nested = nested
        self.closed = False
        self.t0 = progress.clock()
        self._bar: Any = None
        if progress.tty:
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=name,
                unit=unit,
                unit_scale=self.total >= 10_000,  # 20.0k agent-steps, but 3/3 groups
                dynamic_ncols=True,
                file=progress.stream,
                leave=not nested,
                smoothing=0.0,  # the rate over the whole phase: PPO pauses for its updates between rollouts
                bar_format=None if eta else "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}]",
            )

    def elapsed_s(self) -> float:
        return self.progress.clock() - self.t0

    def eta_s(self) -> float | None:
        """Seconds left at the phase's average rate so far (None before the first unit is done)."""
        if self.n <= 0:
            return None
        return self.elapsed_s() / self.n * max(0, self.total - self.n)

    def update(self, n: int = 1) -> None:
        """``n`` more units done."""
        self.n += int(n)
        if self._bar is not None:
            self._bar.update(int(n))

    def set_total(self, total: int) -> None:
        """The work left changed (a curriculum stage ended early): the new total, at least what is done."""
        self.total = max(int(total), self.n)
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.refresh()

    def status(self) -> str:
        """``'PPO: 4,096/8,192 agent-steps (50 %), 40 s, ETA 40 s'``."""
        pct = 100.0 * self.n / self.total if self.total else 100.0
        eta = self.eta_s()
        eta_text = "" if not self.eta else ", ETA ?" if eta is None else f", ETA {_seconds(eta)}"
        return (
            f"{self.name}: {self.n:,}/{self.total:,} {self.unit} ({pct:.0f} %), "
            f"{_seconds(self.elapsed_s())}{eta_text}"
        )

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self._bar is not None:
            self._bar.close()
        self.progress._closed(self)

    def __enter__(self) -> Phase:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is not None:
            self.progress._abandon(self)
        self.close()


class Progress:
    """The progress display of one run (see the module docstring).

    Args:
        enabled: False prints nothing (``--no-progress``).
        tty: bars (True) or periodic lines (False); None decides from whether stdout and stderr are
            terminals.
        stream: where bars are drawn (default stderr).
        write: where lines go without a terminal (default: a line on stderr).
        interval_s: seconds between two lines of a phase without a terminal.
        clock: seconds, monotonic (tests pass a fake one).
    """

    def __init__(
        self,
        *,
        enabled: bool = True,
        tty: bool | None = None,
        stream: TextIO | None = None,
        write: Callable[[str], None] | None = None,
        interval_s: float = DEFAULT_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not interval_s > 0:
            raise ValueError(f"interval_s must be positive (got {interval_s})")
        self.enabled = bool(enabled)
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            tty = _is_tty(sys.stdout) and _is_tty(self.stream)
        self.tty = bool(tty) and self.enabled
        self._write = write if write is not None else self._print
        self.interval_s = float(interval_s)
        self.clock = clock
        self._stack: list[Phase] = []
        self._lock = threading.Lock()
        self._abandoned: set[int] = set()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None
        self._last_line = 0.0
        #: seconds each closed phase took, by name, in the order they ended (``farmcover train --json``)
        self.timings: dict[str, float] = {}

    def _print(self, msg: str) -> None:
        print(msg, file=self.stream, flush=True)

    def say(self, msg: str) -> None:
        """A status line that does not break the bars (always printed, progress enabled or not)."""
        if self.tty and self._stack:
            from tqdm.auto import tqdm

            tqdm.write(msg, file=self.stream)
        else:
            with self._lock:
                self._write(msg)

    def phase(self, name: str, total: int, unit: str = "steps", *, eta: bool = True) -> Phase:
        """Start a phase of ``total`` units (nested in the running phase, if one runs).

        ``unit`` is plural (``"agent-steps"``, ``"batches"``, ``"episodes"``); ``eta=False`` for units of
        very unequal cost (kernel groups), whose ETA would mislead.
        """
        if not self.enabled:
            return _NullPhase(self, name, total, unit)
        with self._lock:
            nested = bool(self._stack)
        p = Phase(self, name, total, unit, nested=nested, eta=eta)
        with self._lock:
            self._stack.append(p)
            if not self.tty:
                self._write(f"{name}: {p.total:,} {unit} to do")
                self._last_line = self.clock()
        if not self.tty:
            self._start_ticker()
        return p

    def _abandon(self, phase: Phase) -> None:
        self._abandoned.add(id(phase))

    def _closed(self, phase: Phase) -> None:
        self.timings[phase.name] = round(self.timings.get(phase.name, 0.0) + phase.elapsed_s(), 3)
        with self._lock:
            if phase in self._stack:
                self._stack.remove(phase)
            if not self.tty:
                if id(phase) in self._abandoned:
                    self._write(f"{phase.name}: stopped at {phase.n:,}/{phase.total:,} {phase.unit}")
                else:
                    self._write(
                        f"{phase.name}: {phase.n:,} {phase.unit} done in {_seconds(phase.elapsed_s())}"
                    )
                self._last_line = self.clock()
            self._abandoned.discard(id(phase))

    def _start_ticker(self) -> None:
        if self._ticker is not None and self._ticker.is_alive():
            return
        self._stop.clear()
        self._ticker = threading.Thread(target=self._tick, name="farmcover-progress", daemon=True)
        self._ticker.start()

    def _tick(self) -> None:
        # wake often enough to keep to the interval, print the innermost phase's status
        step = min(self.interval_s / 4, 1.0)
        while not self._stop.wait(step):
            with self._lock:
                if not self._stack:
                    continue
                if self.clock() - self._last_line >= self.interval_s:
                    self._write(self._stack[-1].status())
                    self._last_line = self.clock()

    def close(self) -> None:
        """Close any phase left open and stop the timer thread."""
        for p in reversed(list(self._stack)):
            p.close()
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(timeout=5)
            self._ticker = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is not None:
            for p in self._stack:
                self._abandon(p)
        self.close()


class _NullPhase(Phase):
    """A phase of a disabled :class:`Progress`: counts, shows nothing."""

    def __init__(self, progress: Progress, name: str, total: int, unit: str) -> None:
        self.progress = progress
        self.name = name
        self.total = max(0, int(total))
        self.unit = unit
        self.n = 0
        self.nested = False
        self.eta = True
        self.closed = False
        self.t0 = progress.clock()
        self._bar = None

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            name = self.name
            self.progress.timings[name] = round(self.progress.timings.get(name, 0.0) + self.elapsed_s(), 3)


def _is_tty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or replaced streams (pytest's capture)
        return False
