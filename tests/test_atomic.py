from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from farmcover.atomic import (
    PIDLESS_STALE_S,
    atomic_open,
    atomic_path,
    check_writable,
    remove_stale_partials,
    write_text_atomic,
)
from farmcover.errors import FarmcoverError


def test_written_file_has_ordinary_permissions(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.txt", "hello")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").read_text() == "hello"
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644  # not mkstemp's 0o600


def test_failure_keeps_previous_version_and_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_open(target, "wb") as fh:
        fh.write(b"half a new")
        raise RuntimeError("crash mid-write")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]


def test_atomic_path_replaces_on_success(tmp_path: Path) -> None:
    target = tmp_path / "pic.png"
    with atomic_path(target, suffix=".png") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(f".farmcover-{os.getpid()}-")
        assert tmp.name.endswith(".pic.png.partial.png")
        tmp.write_bytes(b"png")
    assert target.read_bytes() == b"png"
    assert [p.name for p in tmp_path.iterdir()] == ["pic.png"]


def test_atomic_open_refuses_read_modes(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="writes only"), atomic_open(tmp_path / "x", "r"):
        pass


def _dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_partial_of_a_killed_process_is_removed_by_the_next_write(tmp_path: Path) -> None:
    # what `kill -9` during a write leaves: a temporary file of a process that no longer runs
    import signal
    import subprocess
    import sys

    script = (
        "import os, sys, time\n"
        "from farmcover.atomic import atomic_open\n"
        "with atomic_open(sys.argv[1], 'wb') as fh:\n"
        "    fh.write(b'half'); fh.flush(); print('writing', flush=True); time.sleep(60)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script, str(tmp_path / "plan.json")], stdout=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(f".farmcover-{proc.pid}-") and ".partial" in left[0]
    write_text_atomic(tmp_path / "other.txt", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.txt"]


def test_stale_partials_rules(tmp_path: Path) -> None:
    dead, me = _dead_pid(), os.getpid()
    names = {
        f".farmcover-{dead}-abcd1234.model.zip.partial.tmp": True,  # dead process: removed
        f".farmcover-{me}-abcd1234.model.zip.partial.tmp": False,  # this process is still writing it
        ".farmcover-old12345.partial": True,  # pid-less, older than PIDLESS_STALE_S
        ".farmcover-new12345.partial": False,  # pid-less and recent: maybe a live export
        ".hidden-user-file.partial": False,  # not farmcover's naming
        "notes.txt": False,
    }
    for name in names:
        (tmp_path / name).write_text("x")
    now = (tmp_path / "notes.txt").stat().st_mtime
    os.utime(tmp_path / ".farmcover-old12345.partial", (now - PIDLESS_STALE_S - 10,) * 2)
    removed = remove_stale_partials(tmp_path, now=now)
    assert sorted(p.name for p in removed) == sorted(n for n, gone in names.items() if gone)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(n for n, gone in names.items() if not gone)


def test_output_path_that_is_a_folder_is_refused(tmp_path: Path) -> None:
    (tmp_path / "out.png").mkdir()
    with pytest.raises(FarmcoverError, match=r"out.png: the output file is a folder; give a file name"):
        check_writable(tmp_path / "out.png")
    with pytest.raises(FarmcoverError, match="is a folder"), atomic_path(tmp_path / "out.png"):
        pass
    with pytest.raises(FarmcoverError, match=r"folder .*missing does not exist"):
        check_writable(tmp_path / "missing" / "x.png")


def test_unwritable_folder_is_one_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import tempfile

    def refuse(*_a: object, **_k: object) -> None:
        raise PermissionError(13, "Permission denied")

    # root writes into 0o555 folders, so the read-only folder is simulated where the file is created
    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(FarmcoverError, match=r"a.png: cannot write in folder .* \(Permission denied\)"):
        check_writable(tmp_path / "a.png")
    with pytest.raises(FarmcoverError, match="Permission denied"), atomic_path(tmp_path / "a.png"):
        pass


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(FarmcoverError, match="cannot write in folder"):
            check_writable(ro / "a.png")
    finally:
        ro.chmod(0o755)
