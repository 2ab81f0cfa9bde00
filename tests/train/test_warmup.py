"""The numba warm-up: the kernel groups of a run, counted compiles and cache loads, the make venv step."""

from __future__ import annotations

from pathlib import Path

from farmcover.train.progress import Progress
from farmcover.train.warmup import kernel_counts, main, warm_up, warm_up_tasks


def test_tasks_follow_the_scenario(make_scenario, tiny_yaml: str) -> None:
    plain = make_scenario(tiny_yaml)
    assert [name for name, _ in warm_up_tasks(plain)] == ["simulator and observations"]
    guided = make_scenario(
        tiny_yaml.replace(
            "observation: {preset: study}",
            "observation: {preset: egocentric, layout: flat, window: 5, overview: 4, guidance: true,"
            " guidance_planner: frontier}",
        ).replace("training:\n", "training:\n  imitation: {planner: stc}\n", 1),
        "guided.yaml",
    )
    assert [name for name, _ in warm_up_tasks(guided)] == [
        "simulator and observations",
        "guidance (frontier)",
        "teacher (stc)",
    ]


def test_warm_up_runs_every_group_and_counts_the_kernels(tiny) -> None:
    lines: list[str] = []
    progress = Progress(tty=False, write=lines.append)
    report = warm_up(tiny, progress)
    # compiled on a fresh cache, loaded from it afterwards (0 and 0 when an earlier test of this process
    # already had them): the process has its simulator kernels either way
    compiled, loaded = kernel_counts()
    assert compiled + loaded >= 1 and compiled >= report.compiled and loaded >= report.loaded
    assert lines[0] == "numba kernels: 1 groups to do" and lines[-1].startswith(
        "numba kernels: 1 groups done"
    )
    assert "numba kernels:" in report.describe()


def test_the_make_venv_step(tiny_path: Path, tmp_path: Path, capsys) -> None:
    assert main([str(tiny_path)]) == 0
    assert capsys.readouterr().out.startswith(f"{tiny_path}: numba kernels: ")
    assert main([str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
