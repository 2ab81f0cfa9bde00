"""``farmcover benchmark env --peers``: its arithmetic, the skip line without the peers' venv, and a tiny
real run of farmcover's side. No test needs ``.venv-peers``."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from farmcover.benchmark.env import Round
from farmcover.benchmark.peers import (
    Contender,
    CopyRounds,
    PeerProcess,
    PeerUnavailable,
    Spread,
    build_report,
    cost_exponent,
    peer_contenders,
    report_markdown,
    round_ratios,
    run_peers_benchmark,
    skip_line,
    spread,
    write_report,
)
from farmcover.cli.app import main


class Replay:
    """A player that hands back fixed rounds, one per call."""

    def __init__(self, rounds: list[Round]) -> None:
        self.rounds = list(rounds)

    def play(self) -> Round:
        return self.rounds.pop(0)


# ----------------------------------------------------------------------------------------- arithmetic


def test_cost_exponent_of_a_power_law_is_its_power() -> None:
    batches = [64, 256, 1024, 4096]
    assert cost_exponent(batches, [3e-6 * b**0.9 for b in batches]) == pytest.approx(0.9, abs=1e-12)
    assert cost_exponent(batches, [5e-7 * b for b in batches]) == pytest.approx(1.0, abs=1e-12)
    # one doubling of time per doubling of B, then a flat step: slope of the fit through (0,0),(1,1),(2,1)
    # in log2 units is 0.5 by hand (x̄ = 1, ȳ = 2/3, Σ(x-x̄)(y-ȳ) = 1, Σ(x-x̄)² = 2)
    assert cost_exponent([1, 2, 4], [1.0, 2.0, 2.0]) == pytest.approx(0.5, abs=1e-12)


def test_cost_exponent_sees_a_fixed_cost_spread_over_the_batch() -> None:
    # 1 ms per step whatever B, plus 1 µs per environment: sublinear over the whole range, nearer 1 above 256
    batches = [64, 256, 1024, 4096]
    t = [1e-3 + 1e-6 * b for b in batches]
    whole, above = cost_exponent(batches, t), cost_exponent(batches[1:], t[1:])
    assert 0.3 < whole < above < 1.0
    with pytest.raises(ValueError, match="at least two"):
        cost_exponent([64], [1e-3])


def test_spread_is_median_and_range() -> None:
    assert spread([5.0, 1.0, 3.0]) == Spread(3.0, 1.0, 5.0)
    assert spread([4.0, 1.0, 2.0, 10.0]) == Spread(3.0, 1.0, 10.0)
    with pytest.raises(ValueError):
        spread([])


def test_ratios_are_taken_round_by_round() -> None:
    assert round_ratios([10.0, 30.0, 8.0], [5.0, 10.0, 8.0]) == [2.0, 3.0, 1.0]
    with pytest.raises(ValueError, match="2 rounds against 1"):
        round_ratios([1.0, 2.0], [1.0])


def _fake_contenders() -> list[Contender]:
    """Two rounds each, with rates and step times chosen to be checked by hand."""

    def c(key: str, rounds: list[Round], n_envs: int = 1, agents: int = 4) -> Contender:
        return Contender(key, key.replace("_", " "), Replay(rounds), n_envs, agents, rounds)

    copy = c("copy_roofline", [Round(0.05, 0, 0, 10), Round(0.05, 0, 0, 10)])
    copy.player = CopyRounds(np.zeros(500_000, dtype=np.float32), 10)  # 2 MB
    return [
        c("pettingzoo_egocentric", [Round(1.0, 100, 0, 25), Round(2.0, 100, 0, 25)]),  # 100, 50 /s
        c("dsse", [Round(1.0, 40, 1, 10), Round(1.0, 50, 1, 10)]),  # 40, 50 /s
        c("pettingzoo_views", [Round(1.0, 200, 0, 50), Round(1.0, 100, 0, 25)]),  # 200, 100 /s
        c("pettingzoo_study", [Round(1.0, 60, 0, 30), Round(1.0, 80, 0, 40)]),
        c("vecenv_egocentric", [Round(0.1, 400, 0, 10), Round(0.2, 400, 0, 10)], 10),  # 10, 20 ms/step
        copy,  # 5 ms per step
        c("vmas", [Round(0.1, 100, 0, 10), Round(0.1, 100, 0, 10)], 10),  # 1000 /s
        *(c(f"core_{b}", [Round(b * 1e-4, b * 40, 0, 10)] * 2, b) for b in (64, 256, 1024)),  # t ∝ B
    ]


def test_report_arithmetic_by_hand() -> None:
    report = build_report(_fake_contenders(), [], {}, rounds=2, scale=1.0)
    case1, case1b, case2, case3 = report["comparisons"]
    assert case1["ratio"] == {"median": 1.75, "low": 1.0, "high": 2.5}  # 100/40, 50/50
    assert case1["goal"] == 2.0 and case1["meets_goal"] is False
    assert case1b["case"] == "1b" and case1b["ratio"] == {"median": 3.5, "low": 2.0, "high": 5.0}
    assert case1b["meets_goal"] is True  # 200/40, 100/50
    assert case2["peer"] is None and case2["ratio"] is None and case2["meets_goal"] is None
    assert case3["ratio"] == {"median": 3.0, "low": 2.0, "high": 4.0}  # 4000/1000, 2000/1000
    assert case3["meets_goal"] is True
    roof = report["roofline"]
    assert roof["fraction"] == {"median": 0.375, "low": 0.25, "high": 0.5}  # 5/10, 5/20
    assert roof["meets_goal"] is False and roof["bytes"] == 2_000_000
    core = report["core"]
    assert core["exponent"] == pytest.approx(1.0) and core["exponent_above"] == pytest.approx(1.0)
    assert core["meets_goal"] is True
    assert report["contenders"]["vecenv_egocentric"]["ms_per_step"]["median"] == pytest.approx(15.0)
    text = report_markdown({**report, "load_average_before": [1, 2, 3], "load_average_after": [4, 5, 6]})
    assert "| 1.75× (1.00–2.50) | ≥ 2× ✗ |" in text and "| 3.00× (2.00–4.00) | ≥ 1.5× ✓ |" in text
    assert "fraction 37.5 % (25.0–50.0); goal ≥ 40 % ✗" in text
    assert "before: 1.00 2.00 3.00, after: 4.00 5.00 6.00" in text


def test_core_exponent_goal_fails_above_linear() -> None:
    contenders = _fake_contenders()
    for c in contenders:
        if c.key.startswith("core_"):  # t ∝ B^1.2
            t = 1e-6 * c.n_envs**1.2
            c.rounds = [Round(t * 10, c.n_envs * 40, 0, 10)] * 2
    core = build_report(contenders, [], {}, rounds=2, scale=1.0)["core"]
    assert core["exponent"] == pytest.approx(1.2) and core["meets_goal"] is False


# ----------------------------------------------------------------------------------------- no peers


def test_missing_peers_python_gives_one_skip_line(tmp_path: Path) -> None:
    python = tmp_path / "no-venv" / "bin" / "python"
    found, skipped, versions = peer_contenders(python, 1.0, 16)
    assert found == [] and versions == {}
    assert skipped == [skip_line(f"{python} not found")]
    assert "make peers" in skipped[0] and "\n" not in skipped[0]
    with pytest.raises(PeerUnavailable, match="make peers"):
        PeerProcess(python, "dsse", 10)


@pytest.mark.skipif(importlib.util.find_spec("DSSE") is not None, reason="DSSE is installed here")
def test_a_python_without_the_peer_package_gives_one_skip_line() -> None:
    with pytest.raises(PeerUnavailable) as err:
        PeerProcess(Path(sys.executable), "dsse", 10)
    assert str(err.value) == skip_line(f"DSSE is not installed in {sys.executable}")


def test_cli_refuses_a_folder_as_out_before_timing(capsys, tmp_path: Path) -> None:
    assert main(["benchmark", "env", "--peers", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path}: the --out file is a folder; give a file name\n"


# ----------------------------------------------------------------------------------------- real run


def test_tiny_real_run_of_farmcover_side(tmp_path: Path) -> None:
    report = run_peers_benchmark(
        2, scale=0.01, peers_python=tmp_path / "python", n_envs=16, core_batches=(16, 64, 256), memory_envs=0
    )
    assert "memory" not in report
    assert report["skipped"] == [skip_line(f"{tmp_path / 'python'} not found")]
    assert set(report["contenders"]) == {
        "pettingzoo_egocentric", "pettingzoo_views", "pettingzoo_study", "vecenv_egocentric",
        "copy_roofline", "core_16", "core_64", "core_256",
    }  # fmt: skip
    for key, c in report["contenders"].items():
        assert len(c["rounds"]) == 2 and all(r["seconds"] > 0 for r in c["rounds"])
        if key != "copy_roofline":
            assert c["agent_steps_per_s"]["low"] > 0
    assert report["contenders"]["vecenv_egocentric"]["n_envs"] == 16
    assert report["roofline"]["bytes"] == 16 * 4 * 10 * 11 * 11 * 4  # the VecEnv's float32 observations
    # the fraction is the copy's time over the VecEnv's, round by round (at B = 16 either may be faster)
    cs = report["contenders"]
    ratios = sorted(
        r_copy["seconds"] / r_copy["steps"] / (r_vec["seconds"] / r_vec["steps"])
        for r_copy, r_vec in zip(
            cs["copy_roofline"]["rounds"], cs["vecenv_egocentric"]["rounds"], strict=True
        )
    )
    fraction = report["roofline"]["fraction"]
    assert fraction["low"] == pytest.approx(ratios[0]) and fraction["high"] == pytest.approx(ratios[-1])
    assert math.isfinite(report["core"]["exponent"]) and report["core"]["exponent_from"] == 256
    assert report["core"]["exponent_above"] is None  # one batch from 256 up: no fit
    assert len(report["load_average_before"]) == 3 and report["machine"]["cpu_count"] >= 1
    path = write_report(report, tmp_path / "env_peers.json")
    assert json.loads(path.read_text(encoding="utf-8"))["contenders"].keys() == report["contenders"].keys()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["env_peers.json"]
    assert "peers skipped:" in report_markdown(report).splitlines()[-1]


def test_memory_case_counts_the_env_above_its_baseline(tmp_path: Path) -> None:
    import numpy as np

    from farmcover.benchmark.memory import GOAL, memory_case, memory_lines, rss_now

    big = np.ones(400 * 2**20, np.uint8)  # this process grows: a child must not count it (ru_maxrss would)
    case = memory_case(64, size=16, steps=3, peers_python=tmp_path / "python")
    assert case["farmcover"]["peak_bytes"] < rss_now()
    del big
    ours = case["farmcover"]
    assert "error" not in ours, ours
    assert ours["n_envs"] == 64 and ours["label"].startswith("FarmcoverVecEnv B = 64, 16×16")
    assert ours["obs_bytes"] == 64 * 4 * 10 * 11 * 11 * 4  # one float32 observation array
    # the Sim's cells alone: covered and shadow (bool) and visits (int32) of every env
    assert ours["state_bytes"] > 64 * 16 * 16 * (1 + 1 + 4)
    assert ours["peak_bytes"] >= ours["baseline_bytes"] > 0
    assert ours["env_bytes"] == ours["peak_bytes"] - ours["baseline_bytes"]
    assert case["ratio"] == pytest.approx(ours["env_bytes"] / (ours["state_bytes"] + ours["obs_bytes"]))
    assert case["meets_goal"] == (case["ratio"] <= GOAL) and case["vmas"] is None
    lines = memory_lines(case)
    assert "FarmcoverVecEnv B = 64" in lines[0] and lines[1].endswith("(no peers python)")
