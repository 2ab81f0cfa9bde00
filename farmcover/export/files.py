"""Safe file names and all-or-nothing writes into an output folder.

Every file is first written in full to a hidden temporary file in the output folder (same file system, so
the final rename is atomic), flushed to disk, and only then renamed onto its name with :func:`os.replace`.
:func:`write_all` stages *every* file of an export before renaming any: a failure while rendering or
writing leaves the folder exactly as it was, with no temporary file behind.
"""

from __future__ import annotations

import os
import re
import tempfile
import unicodedata
from collections.abc import Mapping
from pathlib import Path

from farmcover.errors import ExportError

#: longest file name stem written (many file systems cap names at 255 bytes)
MAX_STEM = 120
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_WINDOWS_RESERVED = {
    "con",
    "prn",
    "aux",
    "nul",
    *(f"com{i}" for i in range(1, 10)),
    *(f"lpt{i}" for i in range(1, 10)),
}
_TMP_PREFIX = ".farmcover-"
_TMP_SUFFIX = ".partial"


def safe_stem(name: str, fallback: str = "mission") -> str:
    """A file-name stem made of ``A-Z a-z 0-9 . _ -`` only, that cannot climb out of a folder.

    Path separators, ``..``, spaces and other characters become ``_``; leading dots and dashes are dropped
    (no hidden files, no names read as options); accents are dropped (``é`` -> ``e``); Windows device
    names get a ``_`` suffix.

    >>> safe_stem("../../etc/passwd")
    'etc_passwd'
    >>> safe_stem("Field 7 (north)")
    'Field_7_north'
    >>> safe_stem("..")
    'mission'
    """
    ascii_name = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode("ascii")
    stem = re.sub(r"_+", "_", _UNSAFE.sub("_", ascii_name))
    stem = stem.lstrip("._-")[:MAX_STEM].rstrip("._")
    if not stem:
        stem = fallback
    if stem.split(".")[0].lower() in _WINDOWS_RESERVED:
        stem = stem + "_"
    return stem


def prepare_out_dir(out: str | Path) -> Path:
    """The output folder, created if missing; refuses a path that is a file.

    Raises:
        ExportError: ``out`` exists and is not a folder, or cannot be created.
    """
    p = Path(out).expanduser()
    if p.exists() and not p.is_dir():
        raise ExportError(f"{p}: --out must be a folder, but it is a file")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"{p}: cannot create the output folder ({exc.strerror or exc})") from None
    return p


def target(out_dir: Path, file_name: str) -> Path:
    """``out_dir / file_name``, guaranteed to be a direct child of ``out_dir``.

    Raises:
        ExportError: the name is not a plain, safe file name.
    """
    if file_name != Path(file_name).name or file_name in {"", ".", ".."} or _UNSAFE.search(file_name):
        raise ExportError(f"{file_name!r}: not a safe file name for the output folder")
    path = out_dir / file_name
    # not path.resolve(): an existing symlink of that name is replaced by os.replace, never followed
    if (out_dir.resolve() / file_name).parent != out_dir.resolve():
        raise ExportError(f"{file_name!r}: would be written outside {out_dir}")
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _stage(out_dir: Path, data: bytes) -> Path:
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=_TMP_PREFIX, suffix=_TMP_SUFFIX)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; missions are ordinary files
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


def write_all(out_dir: Path, files: Mapping[str, bytes]) -> list[Path]:
    """Write every ``{file name: content}`` into ``out_dir``, each atomically, staging all before renaming.

    Returns:
        the written paths, in the order given.

    Raises:
        ExportError: a name is unsafe, or the disk refused a write (nothing is left half-written).
    """
    targets = [target(out_dir, name) for name in files]
    pending: list[Path] = []  # staged temporary files not yet renamed onto their target
    try:
        for data in files.values():
            pending.append(_stage(out_dir, data))
        for dst in targets:
            os.replace(pending[0], dst)
            pending.pop(0)
    except OSError as exc:
        raise ExportError(f"{out_dir}: cannot write the mission files ({exc.strerror or exc})") from None
    finally:
        for tmp in pending:
            tmp.unlink(missing_ok=True)
    return targets
