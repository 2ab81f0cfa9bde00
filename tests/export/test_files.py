"""All-or-nothing writes, safe names, output-folder checks."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from farmcover.errors import ExportError
from farmcover.export import MissionSet, build_missions, export_missions, parse_formats
from farmcover.export import files as files_mod
from farmcover.export import writer as writer_mod
from farmcover.export.files import safe_stem, target, write_all
from farmcover.field import FieldGrid


def _listing(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_files_are_named_per_drone(tmp_path: Path, holed_plan: MissionSet) -> None:
    written = export_missions(holed_plan, tmp_path / "out", "plan,wpl,geojson")
    names = sorted(p.name for p in written)
    assert names == sorted(
        [f"holed_drone{i}.{ext}" for i in (0, 1) for ext in ("plan", "waypoints", "geojson")]
        + ["holed.geojson"]
    )
    assert sorted(os.listdir(tmp_path / "out")) == names  # no temporary file left


def test_failure_while_writing_leaves_folder_unchanged(
    tmp_path: Path, holed_plan: MissionSet, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "holed_drone0.plan").write_bytes(b"previous export")
    before = _listing(out)
    real_fsync = os.fsync
    calls = {"n": 0}

    def dying_fsync(fd: int) -> None:
        calls["n"] += 1
        if calls["n"] == 4:  # the disk fills up while the 4th file is being written
            os.ftruncate(fd, 10)
            raise OSError(28, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(files_mod.os, "fsync", dying_fsync)
    with pytest.raises(ExportError, match=r"cannot write the mission files.*No space left"):
        export_missions(holed_plan, out)
    assert calls["n"] == 4
    assert _listing(out) == before  # the old file intact, nothing new, no temporary file


def test_crash_during_rendering_writes_nothing(
    tmp_path: Path, holed_plan: MissionSet, monkeypatch: pytest.MonkeyPatch
) -> None:
    def crash(*args: object, **kwargs: object) -> bytes:
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(writer_mod, "render_kml", crash)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="renderer crashed"):
        export_missions(holed_plan, out)
    assert not out.exists()  # rendering happens before the folder is created


def test_failed_rename_leaves_no_partial_file(
    tmp_path: Path, holed_plan: MissionSet, monkeypatch: pytest.MonkeyPatch
) -> None:
    real_replace = os.replace
    calls = {"n": 0}

    def flaky_replace(src: str, dst: str) -> None:
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(5, "Input/output error")
        real_replace(src, dst)

    monkeypatch.setattr(files_mod.os, "replace", flaky_replace)
    out = tmp_path / "out"
    with pytest.raises(ExportError, match="Input/output error"):
        export_missions(holed_plan, out, "plan,wpl")
    left = sorted(os.listdir(out))
    # the two files renamed before the failure are complete; no staged temporary file survives
    assert left == ["holed_drone0.plan", "holed_drone1.plan"]
    for name in left:
        assert (out / name).read_bytes().rstrip().endswith(b"}")


def test_interrupt_cleans_up_staged_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real_replace = os.replace

    def interrupted(src: str, dst: str) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(files_mod.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_all(tmp_path, {"a.txt": b"1", "b.txt": b"2"})
    monkeypatch.setattr(files_mod.os, "replace", real_replace)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("name", "stem"),
    [
        ("../../etc/passwd", "etc_passwd"),
        ("/abs/path", "abs_path"),
        ("a\\b", "a_b"),
        ("..", "mission"),
        ("", "mission"),
        (".hidden", "hidden"),
        ("--help", "help"),
        ("Weide Süd (2024)", "Weide_Sud_2024"),
        ("NUL", "NUL_"),
        ("x" * 500, "x" * 120),
    ],
)
def test_safe_stem(name: str, stem: str) -> None:
    assert safe_stem(name) == stem


@pytest.mark.parametrize("name", ["../x.plan", "a/b.plan", "..", ".", "", "x y.plan", "/etc/passwd"])
def test_unsafe_file_names_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(ExportError, match="not a safe file name"):
        target(tmp_path, name)


def test_traversal_in_scenario_name_stays_inside_out(
    tmp_path: Path, holed_grid: FieldGrid, holed_paths
) -> None:
    plan = build_missions(holed_grid, holed_paths, altitude_m=60, speed_mps=8, name="../../escape/me")
    out = tmp_path / "a" / "b" / "out"
    written = export_missions(plan, out, "csv,geojson")
    assert all(p.parent == out for p in written)
    assert sorted(p.name for p in written)[0] == "escape_me.csv"
    assert sorted(os.listdir(tmp_path / "a" / "b")) == ["out"]
    assert not (tmp_path / "escape").exists()


def test_out_is_a_file(tmp_path: Path, holed_plan: MissionSet) -> None:
    f = tmp_path / "taken"
    f.write_text("x")
    with pytest.raises(ExportError, match="taken: --out must be a folder, but it is a file"):
        export_missions(holed_plan, f)


def test_symlinked_name_is_replaced_not_followed(tmp_path: Path, holed_plan: MissionSet) -> None:
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / "holed.csv").symlink_to(outside)
    export_missions(holed_plan, out, "csv")
    assert outside.read_text() == "keep me"
    assert not (out / "holed.csv").is_symlink()


def test_parse_formats() -> None:
    assert parse_formats(None) == ("plan", "wpl", "kml", "geojson", "csv", "png", "wpml")
    assert parse_formats("all") == parse_formats(None)
    assert parse_formats("geojson, PLAN") == ("plan", "geojson")  # canonical order, case-insensitive
    with pytest.raises(ExportError, match="--format: unknown format 'shp' \\(choose from plan,wpl"):
        parse_formats("plan,shp")
    with pytest.raises(ExportError, match="no format given"):
        parse_formats(" , ")
