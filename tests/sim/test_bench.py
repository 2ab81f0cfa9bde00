"""The core's throughput benchmark runs and reports what it measured."""

from __future__ import annotations

from farmcover.sim.bench import bench_core, reference_scenarios


def test_bench_core_reports_agent_steps_per_second() -> None:
    cases = reference_scenarios()
    assert set(cases) == {"study_6x6_k2_grid", "field_32x32_k4_wind", "field_32x32_k4_stochastic"}
    r = bench_core(cases["study_6x6_k2_grid"], batch=8, steps=150, repeats=2, warmup=1)
    assert r["batch"] == 8 and r["drones"] == 2 and r["grid"] == [6, 6] and r["clouds"] == "grid"
    assert len(r["runs"]) == 2 and r["agent_steps_per_s"] > 0
    assert r["env_steps_per_s"] == r["agent_steps_per_s"] / 2
    assert r["episodes"] >= 8  # max_steps is 68 here: every env finishes at least twice, resets included
