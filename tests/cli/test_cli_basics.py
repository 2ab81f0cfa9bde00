from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from farmcover import __version__
from farmcover.cli.app import main


def test_version(capsys) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"farmcover {__version__}"


def test_validate_summary(capsys, scenarios_dir: Path) -> None:
    assert main(["validate", str(scenarios_dir / "study_6x6_moving.yaml")]) == 0
    out = capsys.readouterr().out
    assert "free_cells" in out and " 36" in out
    assert "lower_bound_steps  35" in out


def test_user_error_is_one_line_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("field: {grid: {rows: 2, cols: 2}}\nfleeet: {}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "farmcover.cli.app", "validate", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "fleeet: unknown key" in lines[0]
    assert "Traceback" not in proc.stderr


def test_missing_file_is_user_error(capsys, tmp_path: Path) -> None:
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert "scenario file not found" in capsys.readouterr().err


def test_evaluate_writes_episode_gif(tmp_path: Path, scenarios_dir: Path) -> None:
    import imageio.v3 as iio

    gif = tmp_path / "episode.gif"
    scen = str(scenarios_dir / "study_6x6_static.yaml")
    assert (
        main(["evaluate", scen, "--planner", "islands-stc", "--episodes", "1", "--json", "--gif", str(gif)])
        == 0
    )
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == 33  # the state after reset, then one frame per step of the 32-step optimum
