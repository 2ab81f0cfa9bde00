"""Atomic file writes: a temporary file in the target's folder, then :func:`os.replace`.

A crash or an exception mid-write leaves the target as it was (absent or the previous version) and no
temporary file behind. The new file gets ordinary permissions (``0o666`` less the umask), not the ``0o600``
that :func:`tempfile.mkstemp` creates.

A process killed outright (``kill -9``, power loss) cannot remove its temporary file. Temporary files are
named ``.farmcover-<pid>-<random>.<target name>.partial<suffix>``, and every write first removes those of
dead processes from its folder (see :func:`remove_stale_partials`).
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from farmcover.errors import FarmcoverError

#: temporary files written by this module: ``.farmcover-<pid>-<8 random characters>.…``
_OWN_PARTIAL = re.compile(r"^\.farmcover-(\d+)-[a-z0-9_]{8}\..*\.partial")
#: ``.farmcover-<8 random characters>.partial``: the mission writer's staged files, which carry no pid
_PIDLESS_PARTIAL = re.compile(r"^\.farmcover-[a-z0-9_]{8}\.partial$")
#: a pid-less partial older than this is left from a killed run (a mission export stages in seconds)
PIDLESS_STALE_S = 3600.0
#: longest part of the target's name kept in the temporary name (file systems cap names at 255 bytes)
_NAME_KEPT = 100


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_stale_partials(folder: str | Path, *, now: float | None = None) -> list[Path]:
    """Remove temporary files that killed farmcover processes left in ``folder``; returns those removed.

    A file of this module's naming is stale when the process named in it no longer runs; a pid-less
    ``.farmcover-XXXXXXXX.partial`` when it is older than :data:`PIDLESS_STALE_S`. Nothing else is touched.
    """
    removed: list[Path] = []
    now = time.time() if now is None else now
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(".farmcover-"):
            continue
        own = _OWN_PARTIAL.match(entry.name)
        try:
            if own is not None:
                stale = not _alive(int(own.group(1)))
            elif _PIDLESS_PARTIAL.match(entry.name):
                stale = now - entry.stat(follow_symlinks=False).st_mtime > PIDLESS_STALE_S
            else:
                continue
            if stale and entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            continue  # removed meanwhile by another run, or not ours to remove
    return removed


def check_writable(path: str | Path, what: str = "output file") -> Path:
    """Refuse an output path that cannot take a file, before any work is done for it.

    Raises:
        FarmcoverError: the path is a folder, its folder does not exist, or the folder is not writable.
    """
    target = Path(path)
    fd, probe = _mkstemp(target, ".probe.partial", what)  # a real probe: os.access() trusts root too much
    os.close(fd)
    os.unlink(probe)
    return target


def _mkstemp(target: Path, suffix: str, what: str = "output file") -> tuple[int, str]:
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise FarmcoverError(f"{target}: the {what} is a folder; give a file name")
    if not folder.is_dir():
        raise FarmcoverError(f"{target}: folder {folder} does not exist")
    try:
        return tempfile.mkstemp(prefix=f".farmcover-{os.getpid()}-", suffix=suffix, dir=folder)
    except OSError as exc:
        raise FarmcoverError(f"{target}: cannot write in folder {folder} ({exc.strerror or exc})") from None


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on failure it is removed.

    For writers that want a file name (``fig.savefig(tmp)``, ``imageio.imwrite(tmp, ...)``): the
    temporary name ends with ``suffix``.

    Raises:
        FarmcoverError: ``path`` is a folder, or its folder is missing or not writable.
    """
    target = Path(path)
    fd, tmp = _mkstemp(target, f".{target.name[:_NAME_KEPT]}.partial{suffix}")
    os.close(fd)
    remove_stale_partials(target.parent if str(target.parent) else Path("."))
    try:
        yield Path(tmp)
        os.chmod(tmp, _file_mode())
        try:
            os.replace(tmp, target)
        except IsADirectoryError:
            raise FarmcoverError(f"{target}: the output file is a folder; give a file name") from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success it is flushed, fsynced and renamed onto ``path``."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes only ('w' or 'wb'), got {mode!r}")
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
