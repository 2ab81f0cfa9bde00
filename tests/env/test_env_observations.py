"""Observation presets: hand-computed values, shapes, ranges, and observations always inside their space."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import scenario

from farmcover.env.batch import EnvCore
from farmcover.env.guidance import ZeroGuidance
from farmcover.env.observations import ObservationBuilder
from farmcover.sim import Sim


def test_study_vector_by_hand() -> None:
    # 5×5 field, one drone on (0, 1), one static shadow cell on (1, 1), one no-fly cell on (2, 2)
    sc = scenario(rows=5, cols=5, k=1, clouds="static", preset="study", fleet={"count": 1, "start": [[0, 1]]})
    sc.field.grid.blocked.append((2, 2))  # type: ignore[union-attr]
    sim = Sim(sc)
    sim.reset(seeds=[0])
    ob = ObservationBuilder(sc, sim, guidance=ZeroGuidance())
    o = ob.build(sim)[0, 0]
    assert o.shape == ob.space.shape == (2 + 81 + 1,)  # a static shadow is no obstacle: no slots
    np.testing.assert_allclose(o[:2], [0.0, 0.25])  # own position (row/4, col/4)
    m = o[2:83].reshape(9, 9)  # drone-centred map: centre (4, 4) is the drone's cell
    assert m[4, 4] == 0.0  # covered start cell
    assert m[5, 4] == 0.0  # the static shadow on (1, 1): flown over, nothing to image (as covered)
    assert m[6, 5] == -1.0  # the no-fly cell (2, 2)
    assert m[4, 3] == 1.0 and m[4, 7] == 1.0  # free, not covered: (0, 0) and (0, 4)
    assert m[3, 4] == -1.0 and m[4, 8] == -1.0  # north of the field, east of the field
    assert (m == -1.0).sum() == 81 - 24
    assert o[-1] == pytest.approx(1 / 23)


def test_study_memory_and_guided_layout() -> None:
    sc = scenario(rows=4, cols=3, k=2, clouds="grid", preset="study_memory")
    sim = Sim(sc)
    sim.reset(seeds=[0])
    ob = ObservationBuilder(sc, sim, guidance=ZeroGuidance())
    n_map = 7 * 5
    assert ob.space.shape == (2 + 3 * 2 + 2 * 1 + 2 * n_map + 1,)
    o = ob.build(sim)[0, 0]
    nxt = sim.shadow_forecast(1)[0, 0]
    mem = o[-1 - n_map : -1].reshape(7, 5)
    r, c = sim.pos[0, 0]
    np.testing.assert_allclose(mem[3 - r : 7 - r, 2 - c : 5 - c], nxt)  # grid cells inside the window


class _OnePathCell:
    """Guidance with weight 0.5 on cell (0, 2) for every drone."""

    def reset(self, sim, env_ids=None) -> None:
        return None

    def guidance_map(self, sim) -> np.ndarray:
        g = np.zeros((sim.B, sim.k, sim.H, sim.W), np.float32)
        g[:, :, 0, 2] = 0.5
        return g


def test_study_guided_adds_guidance_to_the_map() -> None:
    sc = scenario(
        rows=3, cols=3, k=1, clouds="none", preset="study_guided", fleet={"count": 1, "start": [[0, 0]]}
    )
    sim = Sim(sc)
    sim.reset(seeds=[0])
    ob = ObservationBuilder(sc, sim, guidance=_OnePathCell())
    m = ob.build(sim)[0, 0][2:-1].reshape(5, 5)
    assert m[2, 4] == pytest.approx(1.5)  # (0, 2): free 1 + guidance 0.5
    assert m[2, 3] == 1.0 and m[2, 2] == 0.0
    assert ob.space.high.max() == 2.0


def test_egocentric_channels_by_hand() -> None:
    sc = scenario(
        rows=5, cols=5, k=2, clouds="none", fleet={"count": 2, "start": [[0, 0], [1, 1]]},
        observation={"window": 3, "overview": 3, "guidance": False},
    )  # fmt: skip
    sim = Sim(sc)
    sim.reset(seeds=[0])
    ob = ObservationBuilder(sc, sim)
    o = ob.build(sim)[0, 0]
    assert o.shape == (5 + 5, 3, 3)
    inside = [[0, 0, 0], [0, 1, 1], [0, 1, 1]]
    np.testing.assert_array_equal(o[0], inside)  # in-field
    np.testing.assert_array_equal(o[1], [[0, 0, 0], [0, 1, 0], [0, 0, 1]])  # covered: both start cells
    np.testing.assert_array_equal(o[2], np.zeros((3, 3)))  # no shadow
    np.testing.assert_array_equal(o[3], inside)  # never shadowed within the horizon: 1
    np.testing.assert_array_equal(o[4], [[0, 0, 0], [0, 0, 0], [0, 0, 1]])  # drone 1 on (1, 1)
    # overview over 5×5 with 3 pixels: rows/cols blocks [0], [1, 2], [3, 4]
    np.testing.assert_array_equal(o[5], np.ones((3, 3)))  # all free
    np.testing.assert_allclose(o[6], [[1, 0, 0], [0, 0.25, 0], [0, 0, 0]])  # (0,0) and (1,1) covered
    np.testing.assert_array_equal(o[8], [[0, 0, 0], [0, 1, 0], [0, 0, 0]])  # other drone
    np.testing.assert_array_equal(o[9], [[1, 0, 0], [0, 0, 0], [0, 0, 0]])  # self
    o1 = ob.build(sim)[0, 1]  # drone 1 sees drone 0 in its window's top-left corner
    assert o1[4, 0, 0] == 1.0 and o1[4].sum() == 1.0


def test_egocentric_uint8_is_255_times_float() -> None:
    kw = {"rows": 8, "cols": 9, "k": 3, "clouds": "wind"}
    f = EnvCore(scenario(**kw), 2)
    u = EnvCore(scenario(**kw, observation={"dtype": "uint8"}), 2)
    of, ou = f.reset(seeds=[3, 4]), u.reset(seeds=[3, 4])
    assert ou.dtype == np.uint8
    np.testing.assert_array_equal(ou, np.rint(of * 255).astype(np.uint8))


def test_flat_layout_is_window_then_overview() -> None:
    img = EnvCore(scenario(k=2, clouds="grid"), 1)
    flat = EnvCore(scenario(k=2, clouds="grid", observation={"layout": "flat"}), 1)
    a, b = img.reset(seeds=[5]), flat.reset(seeds=[5])
    np.testing.assert_array_equal(b, a.reshape(1, 2, -1))
    sc = scenario(k=2, observation={"layout": "flat", "window": 7, "overview": 4})
    assert EnvCore(sc, 1).space.shape == (6 * 49 + 5 * 16,)


def test_build_subset_of_envs_matches_full_build() -> None:
    core = EnvCore(scenario(k=2, clouds="stochastic"), 4)
    core.reset(seeds=[0, 1, 2, 3])
    for _ in range(5):
        core.step(np.random.default_rng(0).integers(0, 5, (4, 2)))
    full = core.obs.build(core.sim)
    np.testing.assert_array_equal(core.obs.build(core.sim, env_ids=np.array([2, 0])), full[[2, 0]])


CASES = [
    ("study", "grid", {}),
    ("study", "static", {}),
    ("study_memory", "stochastic", {}),
    ("study_guided", "grid", {}),
    ("egocentric", "wind", {}),
    ("egocentric", "stochastic", {"dtype": "uint8"}),
    ("egocentric", "grid", {"layout": "flat", "forecast": "shadow_next"}),
    ("egocentric", "none", {"window": 9, "overview": 9}),
]


@pytest.mark.parametrize(("preset", "clouds", "obs"), CASES)
def test_observations_always_inside_their_space(preset: str, clouds: str, obs: dict) -> None:
    sc = scenario(rows=7, cols=6, k=3, clouds=clouds, preset=preset, max_steps=25, observation=obs)
    core = EnvCore(sc, 6)
    space = core.space
    o = core.reset(seeds=list(range(6)))
    rng = np.random.default_rng(0)
    for t in range(120):
        assert o.dtype == space.dtype
        assert o.shape[2:] == space.shape
        assert np.all(o >= space.low) and np.all(o <= space.high), f"step {t}"
        assert np.isfinite(o).all()
        res, o = core.step(rng.integers(0, 5, (6, 3)))
        ended = np.flatnonzero(res.terminated | res.truncated)
        if ended.size:
            o[ended] = core.reset(env_ids=ended)
    assert all(space.contains(o[b, i]) for b in range(6) for i in range(3))


def test_default_guidance_comes_from_the_guided_planner() -> None:
    from farmcover.env.guidance import PlannerGuidance
    from farmcover.planners.guided import GuidedPlanner

    sc = scenario(rows=6, cols=6, k=2, clouds="none", observation={"window": 5, "overview": 5})
    core = EnvCore(sc, 2)
    assert isinstance(core.obs.guidance, PlannerGuidance)
    assert isinstance(core.obs.guidance.planner, GuidedPlanner)
    obs = core.reset(seeds=[0, 1])
    g = obs[:, :, 5]  # own guidance channel
    assert g.max() == pytest.approx(1.0)  # the next path cell is next to the drone, inside the window
    assert ((g > 0) <= (obs[:, :, 0] > 0)).all()  # guidance only on field cells
    off = EnvCore(sc.with_updates(training=sc.training.model_copy(update={"guidance": False})), 2)
    assert off.reset(seeds=[0, 1])[:, :, 5].max() == 0.0


def _egocentric_by_definition(core: EnvCore) -> np.ndarray:
    """The egocentric image of every drone, written out cell by cell from the documented layout."""
    from farmcover.env.obs_egocentric import _block_ranges

    sim, cfg = core.sim, core.obs.cfg
    H, W, k, B = sim.H, sim.W, sim.k, sim.B
    half, o = cfg.window // 2, cfg.overview
    covered = sim.covered | sim.skip
    # the whole map, solved afresh; times 1/horizon as the kernel rounds it (uint8 rounds 212.5 either way)
    ta = np.minimum(sim.time_available(cfg.horizon) * (1.0 / cfg.horizon), 1.0)
    rlo, rhi = _block_ranges(H, o)
    clo, chi = _block_ranges(W, o)
    out = np.zeros((B, k, 10, cfg.window, cfg.window))
    for b in range(B):
        maps = [sim.free, covered[b], sim.shadow[b], ta[b]]
        for i in range(k):
            pr, pc = sim.pos[b, i]
            for y in range(cfg.window):
                for x in range(cfg.window):
                    r, c = pr - half + y, pc - half + x
                    if 0 <= r < H and 0 <= c < W:
                        for ch, m in enumerate(maps):
                            out[b, i, ch, y, x] = m[r, c]
            for d in range(k):
                r, c = sim.pos[b, d]
                y, x = r - pr + half, c - pc + half
                if d != i and 0 <= y < cfg.window and 0 <= x < cfg.window:
                    out[b, i, 4, y, x] = 1.0
                for pi in range(o):
                    for pj in range(o):
                        if rlo[pi] <= r < rhi[pi] and clo[pj] <= c < chi[pj]:
                            out[b, i, 9 if d == i else 8, pi, pj] = 1.0
            for pi in range(o):
                for pj in range(o):
                    block = (slice(rlo[pi], rhi[pi]), slice(clo[pj], chi[pj]))
                    for ch, m in enumerate(maps[:3]):
                        out[b, i, 5 + ch, pi, pj] = m[block].mean()
    return out


@pytest.mark.parametrize(
    ("rows", "cols", "dtype"), [(23, 17, "float32"), (23, 17, "uint8"), (5, 8, "float32")]
)
def test_egocentric_equals_its_definition_under_a_noisy_wind(rows: int, cols: int, dtype: str) -> None:
    # pixels that partition the grid (23×17, 7 pixels) and pixels that sample it (5×8 rows < 7 pixels);
    # the forecast channel is solved only near the drones, the definition solves the whole map
    sc = scenario(
        rows=rows, cols=cols, k=3, clouds="wind", max_steps=400,
        observation={"window": 7, "overview": 7, "guidance": False, "dtype": dtype, "horizon": 12},
    )  # fmt: skip
    core = EnvCore(sc, 3)
    assert core.sim.forecast.mode == "noisy"
    o = core.reset(seeds=[4, 5, 6])
    rng = np.random.default_rng(1)
    scale, bias = (255.0, 0.5) if dtype == "uint8" else (1.0, 0.0)
    for t in range(40):
        want = (scale * _egocentric_by_definition(core) + bias).astype(dtype)
        if dtype == "uint8":
            np.testing.assert_array_equal(o, want, err_msg=f"step {t}")
        else:
            np.testing.assert_allclose(o, want, rtol=0, atol=1e-6, err_msg=f"step {t}")
        _, o = core.step(rng.integers(0, 5, (3, 3)))
