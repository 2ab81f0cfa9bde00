from __future__ import annotations

from pathlib import Path

import pytest

from farmcover.config import Camera, load_scenario, lower_bound_steps
from farmcover.errors import LimitExceededError, ScenarioError


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_shipped_scenario_validates(scenarios_dir: Path) -> None:
    files = sorted(scenarios_dir.glob("*.yaml"))
    assert len(files) >= 6
    for f in files:
        assert load_scenario(f).field is not None


def test_unknown_key_is_named(tmp_path: Path) -> None:
    p = write(tmp_path, "field: {grid: {rows: 2, cols: 2}}\nfleet: {count: 1, sped_mps: 3}\n")
    with pytest.raises(ScenarioError, match=r"fleet\.sped_mps: unknown key"):
        load_scenario(p)


def test_bad_value_names_path_and_value(tmp_path: Path) -> None:
    p = write(tmp_path, "field: {grid: {rows: 2, cols: 2}}\nfleet: {count: 40}\n")
    with pytest.raises(ScenarioError, match=r"fleet\.count: .*16 \(got 40\)"):
        load_scenario(p)


def test_yaml_alias_bomb_is_refused(tmp_path: Path) -> None:
    lines = ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    for i in range(1, 10):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        lines.append(f"{cur}: &{cur} [{', '.join(['*' + prev] * 9)}]")
    p = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(LimitExceededError, match="alias bomb"):
        load_scenario(p)


def test_python_tags_are_not_constructed(tmp_path: Path) -> None:
    p = write(tmp_path, "field: !!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(ScenarioError, match="invalid YAML"):
        load_scenario(p)


def test_oversized_file_is_refused(tmp_path: Path) -> None:
    p = write(tmp_path, "# " + "x" * 2_000_000 + "\n")
    with pytest.raises(LimitExceededError, match="1,000,000-byte limit"):
        load_scenario(p)


def test_field_needs_exactly_one_source(tmp_path: Path) -> None:
    p = write(tmp_path, "field: {}\n")
    with pytest.raises(ScenarioError, match="exactly one of 'path'"):
        load_scenario(p)


def test_blocked_cell_outside_grid(tmp_path: Path) -> None:
    p = write(tmp_path, "field: {grid: {rows: 2, cols: 2, blocked: [[2, 0]]}}\n")
    with pytest.raises(ScenarioError, match=r"blocked cell \[2, 0\] lies outside"):
        load_scenario(p)


def test_camera_formulas_match_qgroundcontrol() -> None:
    # Hand computation: GSD = 60·13.2·100/(5472·8.8) = 1.6447 cm/px; footprint = 5472·GSD/100 = 90.0 m
    cam = Camera(
        altitude_m=60, sensor_width_mm=13.2, focal_length_mm=8.8, image_width_px=5472, side_overlap=0.75
    )
    assert cam.gsd_cm_per_px == pytest.approx(1.64474, rel=1e-4)
    assert cam.footprint_m == pytest.approx(90.0, rel=1e-6)
    assert cam.spacing_m == pytest.approx(22.5, rel=1e-6)


def test_lower_bound() -> None:
    assert lower_bound_steps(36, 1) == 35
    assert lower_bound_steps(36, 2) == 17
    assert lower_bound_steps(37, 4) == 9


def test_paths_resolve_against_scenario_folder(scenarios_dir: Path) -> None:
    sc = load_scenario(scenarios_dir / "two_drones.yaml")
    assert sc.resolve(sc.field.path or "").is_file()
    assert len(sc.digest()) == 64
