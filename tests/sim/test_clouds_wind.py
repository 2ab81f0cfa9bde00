"""Ellipse shadows: the analytic mask, wind units, exact forecasts, the target shadow fraction."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from farmcover.config import scenario_from_dict
from farmcover.sim import Sim
from farmcover.sim.actions import STAY
from farmcover.sim.wind import WindClouds


def make(rows: int, cols: int, batch: int = 1, forecast: dict[str, Any] | None = None, **clouds: Any) -> Sim:
    """A wind field; the forecast is the model's (the true wind) unless ``forecast`` says otherwise."""
    sc = scenario_from_dict(
        {
            "field": {"grid": {"rows": rows, "cols": cols}},
            "cell": {"size_m": 10},
            "fleet": {"count": 1, "start": [[0, 0]], "speed_mps": 10},
            "clouds": {"model": "wind", **clouds},
            "forecast": forecast if forecast is not None else {"mode": "model"},
            "episode": {"max_steps": 10_000},
        }
    )
    return Sim(sc, batch_size=batch)


def brute_force_mask(sim: Sim, clouds: list[tuple[float, float, float, float, float]]) -> np.ndarray:
    """Cells whose centre (in metres) lies inside any ellipse (x, y, a, b, heading° clockwise from north)."""
    rows, cols = np.indices(sim.free.shape)
    x, y = sim.grid.cell_to_xy(rows, cols)
    mask = np.zeros(sim.free.shape, dtype=bool)
    for cx, cy, a, b, h in clouds:
        ux, uy = math.sin(math.radians(h)), math.cos(math.radians(h))  # major axis, east/north
        along = (x - cx) * ux + (y - cy) * uy
        across = -(x - cx) * uy + (y - cy) * ux
        q = (along / a) ** 2 + (across / b) ** 2
        assert np.abs(q - 1).min() > 1e-6  # no centre on an outline: the comparison is not knife-edge
        mask |= q <= 1
    return mask


def test_shadow_is_the_analytic_ellipse_on_a_tiny_grid() -> None:
    sim = make(7, 9, shadow_fraction=0.0)
    sim.reset(seeds=[0])
    assert not sim.shadow.any()  # shadow_fraction 0: no cloud
    wind = sim.clouds
    assert isinstance(wind, WindClouds)
    clouds = [(41.0, -33.0, 26.0, 12.0, 30.0), (80.0, -61.0, 9.0, 7.0, 100.0)]
    wind.set_clouds(0, *zip(*clouds, strict=True))
    expected = brute_force_mask(sim, clouds)
    assert expected.sum() > 10
    assert (sim.shadow[0] == expected).all()
    got = wind.clouds_m(0)
    assert got["x_m"].tolist() == pytest.approx([41.0, 80.0])
    assert got["heading_deg"].tolist() == pytest.approx([30.0, 100.0])


def test_wind_direction_and_speed_in_cells_per_step() -> None:
    sim = make(5, 5, wind_speed_mps=5, wind_from_deg=270)  # westerly: clouds drift east
    vx, vy = sim.clouds.velocity  # type: ignore[attr-defined]
    assert vx == pytest.approx(0.5) and vy == pytest.approx(0.0, abs=1e-12)
    sim = make(5, 5, wind_speed_mps=8, wind_from_deg=0)  # northerly: clouds drift south (rows grow)
    vx, vy = sim.clouds.velocity  # type: ignore[attr-defined]
    assert vx == pytest.approx(0.0, abs=1e-12) and vy == pytest.approx(0.8)
    # a cloud set by hand moves by exactly that much per step
    sim.reset(seeds=[0])
    wind = sim.clouds
    assert isinstance(wind, WindClouds)
    wind.set_clouds(0, [25.0], [-25.0], [12.0], [8.0], [0.0])
    for _ in range(3):
        sim.step(np.array([[STAY]]))
    assert wind.clouds_m(0)["y_m"][0] == pytest.approx(-25.0 - 3 * 8.0)


def test_radius_range_is_scaled_down_to_a_small_field() -> None:
    sim = make(32, 20, radius_m=(300, 1500))  # 320 m field: half is 160 m
    assert sim.clouds.radius_scale == pytest.approx(160 / 1500)  # type: ignore[attr-defined]
    assert make(400, 400, radius_m=(300, 1500)).clouds.radius_scale == 1.0  # type: ignore[attr-defined]


@pytest.mark.parametrize("wind_from_deg", [250.0, 135.0])
def test_forecast_is_exact_for_wind(wind_from_deg: float) -> None:
    horizon = 24
    sim = make(
        14, 17, batch=6, wind_speed_mps=7, wind_from_deg=wind_from_deg, shadow_fraction=0.35,
        radius_m=(15, 45), forecast_horizon=horizon,
    )  # fmt: skip
    sim.reset(seeds=list(range(6)))
    for _ in range(5):
        sim.step(np.full((6, 1), STAY))
    fc = sim.shadow_forecast(horizon)
    ta = sim.time_available(horizon)
    # time_available is the first shadowed step of the forecast (0 now, horizon if none)
    stacked = np.concatenate([sim.shadow[:, None].astype(np.float32), fc[:, : horizon - 1]], axis=1)
    first = np.where(stacked.any(axis=1), stacked.argmax(axis=1), horizon)
    assert (ta == first).all()
    assert 0 < (ta == horizon).mean() < 1 and (ta == 0).any() and ((ta > 0) & (ta < horizon)).any()
    for s in range(horizon):
        sim.step(np.full((6, 1), STAY))
        assert (sim.shadow == fc[:, s].astype(bool)).all(), f"step {s + 1}"
    assert len({fc[:, s].tobytes() for s in range(horizon)}) == horizon


def test_stochastic_without_drift_forecasts_exactly_and_with_drift_wanders() -> None:
    common = {"wind_speed_mps": 6, "shadow_fraction": 0.3, "radius_m": (15, 40), "forecast_horizon": 10}
    sim = make(12, 12, batch=3, **{**common, "model": "stochastic", "drift_mps": 0.0})
    sim.reset(seeds=[1, 2, 3])
    fc = sim.shadow_forecast(10)
    for s in range(10):
        sim.step(np.full((3, 1), STAY))
        assert (sim.shadow == fc[:, s].astype(bool)).all()
    sim = make(12, 12, batch=3, **{**common, "model": "stochastic", "drift_mps": 3.0})
    sim.reset(seeds=[1, 2, 3])
    wind = sim.clouds
    assert isinstance(wind, WindClouds) and not wind.exact
    before = wind.clouds_m(0)
    sim.step(np.full((3, 1), STAY))
    after = wind.clouds_m(0)
    n = min(len(before["x_m"]), len(after["x_m"]))
    dx = after["x_m"][:n] - before["x_m"][:n]
    assert np.abs(dx - 6 * 1.0).max() > 0.1  # not exactly the wind's 6 m per 1 s step


@pytest.mark.parametrize("model", ["wind", "stochastic"])
def test_shadow_fraction_is_the_target_on_average(model: str) -> None:
    sim = make(30, 30, batch=32, model=model, wind_speed_mps=10, shadow_fraction=0.25, radius_m=(20, 60))
    sim.reset(seeds=list(range(32)))
    fractions = []
    for _ in range(100):
        sim.step(np.full((32, 1), STAY))
        fractions.append(sim.shadow[:, sim.free].mean())
    assert np.mean(fractions) == pytest.approx(0.25, abs=0.04)


def test_time_available_kept_up_to_date_equals_solving_afresh() -> None:
    kw = {"wind_speed_mps": 9, "wind_from_deg": 200.0, "shadow_fraction": 0.4, "radius_m": (12, 40)}
    sim = make(16, 16, batch=4, forecast_horizon=12, **kw)
    sim.reset(seeds=[0, 1, 2, 3])
    wind = sim.clouds
    assert isinstance(wind, WindClouds)
    rng = np.random.default_rng(0)
    for step in range(80):
        kept = sim.time_available(9)  # called every step: brought forward incrementally
        wind._ta_cache.clear()
        fresh = sim.time_available(9)
        assert (kept == fresh).all(), f"step {step}"
        fc = sim.shadow_forecast(8)
        stacked = np.concatenate([sim.shadow[:, None], fc.astype(bool)], axis=1)
        assert (fresh == np.where(stacked.any(axis=1), stacked.argmax(axis=1), 9)).all()
        sim.step(rng.integers(0, 5, size=(4, 1)))
        if step % 25 == 24:
            sim.reset(env_ids=[step % 4])


def test_time_available_near_the_drones_equals_the_whole_map() -> None:
    # a noisy forecast solves the map afresh each step; with `near` only the cells a window reads
    kw = {"wind_speed_mps": 8, "wind_from_deg": 300.0, "shadow_fraction": 0.45, "radius_m": (15, 60)}
    sim = make(19, 23, batch=3, forecast={"mode": "noisy"}, **kw)
    sim.reset(seeds=[7, 8, 9])
    rng = np.random.default_rng(3)
    near_out = np.empty((3, 19, 23), np.int32)
    for step in range(60):
        whole = sim.time_available(10)
        near = sim.time_available(10, out=near_out, near=2)
        mask = np.zeros((3, 19, 23), bool)
        for b in range(3):
            r, c = sim.pos[b, 0]
            mask[b, max(0, r - 2) : r + 3, max(0, c - 2) : c + 3] = True
        assert (near[mask] == whole[mask]).all(), f"step {step}"
        assert (near[~mask] == 10).all()
        sim.step(rng.integers(0, 5, size=(3, 1)))
    assert (whole < 10).any()  # shadows came within the horizon: the comparison saw real values


def test_stochastic_forecast_is_calibrated_against_monte_carlo() -> None:
    # 400 copies of the same clouds (same seed), each then given its own drift noise
    n, steps = 400, 10
    sim = make(
        20, 20, batch=n, model="stochastic", wind_speed_mps=6, shadow_fraction=0.35, radius_m=(20, 60),
        drift_mps=3.0, drift_tau_s=20.0,
    )  # fmt: skip
    sim.reset(seeds=[7] * n)
    for b in range(n):
        sim.rng.buf[b] = np.random.default_rng(1000 + b).random(sim.rng.block)
        sim.rng.pos[b] = 0
    fc = sim.shadow_forecast(steps)[0]
    assert ((fc > 0.05) & (fc < 0.95)).sum() > 50  # a real probability, not a 0/1 mask
    seen = np.zeros((steps, 20, 20))
    for s in range(steps):
        sim.step(np.full((n, 1), STAY))
        seen[s] = sim.shadow.mean(axis=0)
    err = np.abs(seen - fc)
    assert err.mean() < 0.025 and err.max() < 0.3  # Monte Carlo noise alone is ~0.02 per cell
    assert abs((seen - fc).mean()) < 0.01  # no bias: the blurred shadow keeps the ellipses' area
    # the 0/1 shadow at the expected centres does far worse ten steps ahead
    assert err[-1].mean() < 0.5 * np.abs(seen[-1] - (fc[-1] > 0.5)).mean()


def test_stochastic_time_available_is_the_expected_first_shadow() -> None:
    sim = make(12, 12, batch=2, model="stochastic", wind_speed_mps=6, shadow_fraction=0.4, radius_m=(15, 40))
    sim.reset(seeds=[3, 4])
    ta = sim.time_available(6)
    p = np.concatenate([sim.shadow[:, None].astype(np.float64), sim.shadow_forecast(5)], axis=1)
    expected = np.floor(np.cumprod(1.0 - p, axis=1).sum(axis=1) + 1e-9).clip(max=6)
    assert (ta == expected).all()
    assert (ta[sim.shadow] == 0).all() and ta.max() == 6


def test_wind_speed_range_draws_one_speed_per_episode_and_forecasts_stay_exact() -> None:
    sim = make(
        12, 12, batch=8, wind_speed_range_mps=(5, 20), wind_from_deg=90, shadow_fraction=0.35,
        radius_m=(15, 40), forecast_horizon=12,
    )  # fmt: skip
    sim.reset(seeds=list(range(8)))
    wind = sim.clouds
    assert isinstance(wind, WindClouds)
    speeds = wind.vel[:, 2].copy()
    assert ((speeds >= 0.5) & (speeds <= 2.0)).all() and len(set(speeds.tolist())) == 8  # cells/step
    assert np.allclose(wind.vel[:, 0], -speeds) and np.allclose(wind.vel[:, 1], 0.0)  # easterly: moving west
    fc = sim.shadow_forecast(12)
    ta = sim.time_available(12)
    stacked = np.concatenate([sim.shadow[:, None], fc[:, :11].astype(bool)], axis=1)
    assert (ta == np.where(stacked.any(axis=1), stacked.argmax(axis=1), 12)).all()
    for s in range(12):
        sim.step(np.full((8, 1), STAY))
        assert (sim.shadow == fc[:, s].astype(bool)).all()
        ta_now = sim.time_available(12)
        wind._ta_cache.clear()
        assert (ta_now == sim.time_available(12)).all()
    sim.reset(env_ids=[0])  # a new episode, a new speed from the same stream
    assert wind.vel[0, 2] != speeds[0]
    assert "wind_speed_range_mps [9.0, 5.0] must be [min, max]" in _error(wind_speed_range_mps=(9, 5))


def _error(**clouds: Any) -> str:
    from farmcover.errors import ScenarioError

    try:
        make(4, 4, **clouds)
    except ScenarioError as exc:
        return str(exc)
    return ""


def test_noisy_forecast_moves_todays_clouds_with_an_erring_wind_and_leaves_the_episode_alone() -> None:
    common = {"wind_speed_mps": 7, "shadow_fraction": 0.35, "radius_m": (15, 45), "forecast_horizon": 16}
    model = make(14, 17, batch=4, **common)
    noisy = make(14, 17, batch=4, forecast={"mode": "noisy"}, **common)
    assert noisy.forecast.mode == "noisy" and noisy.forecast.binary and not noisy.forecast.exact
    exact0 = make(14, 17, batch=4, forecast={"mode": "noisy", "wind_dir_error_deg": 0, "wind_speed_error": 0},
                  **common)  # fmt: skip
    for sim in (model, noisy, exact0):
        sim.reset(seeds=[0, 1, 2, 3])
        for _ in range(3):
            sim.step(np.full((4, 1), STAY))
    assert (model.shadow == noisy.shadow).all()  # the forecast's errors draw from a stream of their own
    assert (exact0.shadow_forecast(16) == model.shadow_forecast(16)).all()
    assert (exact0.time_available(16) == model.time_available(16)).all()
    fc = noisy.shadow_forecast(16)
    assert not (fc == model.shadow_forecast(16)).all()
    # per episode: a rotation and a speed factor drawn from the seed, different across episodes
    err = noisy.forecast.dir_err_rad.copy()
    assert len(set(err.round(9).tolist())) == 4 and (np.abs(err) < np.radians(90)).all()
    again = make(14, 17, batch=4, forecast={"mode": "noisy"}, **common)
    again.reset(seeds=[0, 1, 2, 3])
    assert (again.forecast.dir_err_rad == err).all()
    # the noisy forecast of a step is today's clouds moved on by the erring wind
    v = noisy.forecast.forecast_wind()
    assert v is not None
    vel = noisy.clouds.vel  # type: ignore[attr-defined]
    ratio = np.hypot(v[:, 0], v[:, 1]) / np.hypot(vel[:, 0], vel[:, 1])
    np.testing.assert_allclose(ratio, noisy.forecast.speed_factor)


def test_spawn_points_under_a_forecast_wind_match_the_numpy_expression_bit_for_bit() -> None:
    from farmcover.sim.wind_kernels import shifted_spawns

    rng = np.random.default_rng(0)
    for B, C in [(1, 8), (7, 33)]:
        x0, y0 = rng.normal(size=(B, C)) * 300, rng.normal(size=(B, C)) * 300
        age = rng.integers(0, 500, (B, C)).astype(np.float64)
        vel, fvel = rng.normal(size=(B, 3)), rng.normal(size=(B, 3))
        ox, oy = np.empty_like(x0), np.empty_like(y0)
        shifted_spawns(x0, y0, age, vel, fvel, ox, oy)
        assert np.array_equal(ox, x0 + age * (vel[:, 0:1] - fvel[:, 0:1]))
        assert np.array_equal(oy, y0 + age * (vel[:, 1:2] - fvel[:, 1:2]))
