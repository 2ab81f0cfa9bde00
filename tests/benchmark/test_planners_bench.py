"""The planner benchmark runs end to end on small sizes and reports the documented keys."""

from __future__ import annotations

import json

import pytest

from farmcover.benchmark.planners import blob_field, run


def test_small_benchmark_json(capsys: pytest.CaptureFixture[str]) -> None:
    res = run(True, stc_side=64, partition_side=40, study_sizes=(4, 6), study_episodes=1)
    out = json.loads(capsys.readouterr().out)
    assert out == json.loads(json.dumps(res))
    assert out["stc"]["cells"] == 4096 and out["stc"]["repeats_cells"] == 0
    assert out["partition"]["makespan_ratio_max"] <= 1.1
    assert [(r["N"], r["method"]) for r in out["study"]] == [
        (n, m) for n in (4, 6) for m in ("stc-replan", "longest-path", "islands-stc")
    ]
    assert all(r["completion_rate"] == 1.0 for r in out["study"])


def test_blob_field_is_connected_with_the_asked_fraction() -> None:
    from farmcover.planners.gridpaths import components

    free = blob_field(50, 50, 0.1, seed=0)
    assert components(free)[1] == 1
    assert 0.8 <= free.mean() <= 0.9
