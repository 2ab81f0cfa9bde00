"""Episode ends, rewards in infos, pickling, arguments and rendering of farmcover_v0."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from env_helpers import scenario

from farmcover import farmcover_v0
from farmcover.errors import FarmcoverError
from farmcover.sim.actions import DOWN, LEFT, RIGHT, STAY, UP

LINE = {"fleet": {"count": 1, "start": [[0, 0]]}}


def test_hand_computed_rewards_and_termination() -> None:
    # a 1×3 strip, one drone on (0, 0): the study's rewards +10 new, −1 collision, −0.1·W revisit
    env = farmcover_v0.parallel_env(scenario(rows=1, cols=3, k=1, clouds="none", max_steps=50, **LINE))
    env.reset(seed=0)
    expected = [
        (LEFT, -1.0, {"collision": -1.0}),  # off the grid
        (RIGHT, 10.0, {"new_cell": 10.0}),  # (0, 1) new
        (LEFT, -0.1, {"revisit": -0.1}),  # (0, 0) entered once before (start)
        (RIGHT, -0.1, {"revisit": -0.1}),  # (0, 1) entered once before
        (UP, -1.0, {"collision": -1.0}),
        (RIGHT, 10.0, {"new_cell": 10.0}),  # (0, 2): the last cell
    ]
    for t, (a, reward, terms) in enumerate(expected):
        _, rew, term, trunc, info = env.step({"drone_0": a})
        assert rew["drone_0"] == pytest.approx(reward), t
        got = {k: v for k, v in info["drone_0"]["reward_terms"].items() if v != 0}
        assert got == pytest.approx(terms), t
        assert sum(info["drone_0"]["reward_terms"].values()) == pytest.approx(rew["drone_0"])
        assert term["drone_0"] == (t == len(expected) - 1)
        assert not trunc["drone_0"] and info["drone_0"]["TimeLimit.truncated"] is False
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"drone_0": STAY})


def test_truncation_sets_timelimit_truncated() -> None:
    env = farmcover_v0.parallel_env(scenario(rows=4, cols=4, k=2, clouds="none"), max_cycles=5)
    assert env.max_cycles == 5
    env.reset(seed=0)
    for t in range(5):
        _, _, term, trunc, info = env.step({"drone_0": STAY, "drone_1": STAY})
        last = t == 4
        for a in ("drone_0", "drone_1"):
            assert trunc[a] is last and term[a] is False
            assert info[a]["TimeLimit.truncated"] is last
    assert env.agents == []  # every agent ends at the same step


def test_agent_list_never_shrinks_mid_episode() -> None:
    env = farmcover_v0.parallel_env(scenario(k=3, clouds="grid", max_steps=30))
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(29):
        env.step({a: int(rng.integers(0, 5)) for a in env.agents})
        assert env.agents == env.possible_agents
    env.step({a: DOWN for a in env.agents})
    assert env.agents == []


def test_env_pickles_mid_episode_and_continues_identically() -> None:
    env = farmcover_v0.parallel_env(
        scenario(k=2, clouds="stochastic", max_steps=200), render_mode="rgb_array"
    )
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step({a: int(rng.integers(0, 5)) for a in env.agents})
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(30):
        acts = {a: int(rng.integers(0, 5)) for a in env.agents}
        o1, r1, *_ = env.step(acts)
        o2, r2, *_ = copy.step(acts)
        assert r1 == r2
        for a in acts:
            np.testing.assert_array_equal(o1[a], o2[a])
    np.testing.assert_array_equal(env.render(), copy.render())


def test_reset_without_seed_continues_the_stream() -> None:
    sc = scenario(k=1, clouds="grid")
    a, b = farmcover_v0.parallel_env(sc), farmcover_v0.parallel_env(sc)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    np.testing.assert_array_equal(oa["drone_0"], ob["drone_0"])
    first = a.sim.shadow.copy()
    oa2, _ = a.reset()
    ob2, _ = b.reset()
    np.testing.assert_array_equal(oa2["drone_0"], ob2["drone_0"])
    # the second episode is another one (obstacles drawn anew), not a replay of the first
    assert not np.array_equal(a.sim.shadow, first)


def test_bad_arguments_are_farmcover_errors() -> None:
    sc = scenario(k=1)
    with pytest.raises(FarmcoverError, match=r"unknown argument.*colour"):
        farmcover_v0.parallel_env(sc, colour="red")
    with pytest.raises(FarmcoverError, match="render_mode"):
        farmcover_v0.parallel_env(sc, render_mode="ascii")
    with pytest.raises(FarmcoverError, match=r"observation: .*window must be odd"):
        farmcover_v0.parallel_env(sc, window=4)
    with pytest.raises(FarmcoverError, match=r"observation.dtype"):
        farmcover_v0.parallel_env(sc, dtype="int8")
    with pytest.raises(FarmcoverError, match="max_cycles"):
        farmcover_v0.parallel_env(sc, max_cycles=0)


def test_keyword_overrides_reach_the_observations() -> None:
    sc = scenario(k=2, preset="study")
    env = farmcover_v0.parallel_env(
        sc, preset="egocentric", window=7, overview=7, guidance=False, clouds="wind"
    )
    assert env.observation_space("drone_0").shape == (10, 7, 7)
    assert env.sim.clouds_cfg.model == "wind"


def test_rgb_frames_and_human_mode_without_display(monkeypatch: pytest.MonkeyPatch) -> None:
    env = farmcover_v0.parallel_env(scenario(rows=4, cols=5, k=2), render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] * 5 == frame.shape[1] * 4  # cells are square
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    human = farmcover_v0.parallel_env(scenario(rows=4, cols=5, k=2), render_mode="human")
    human.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(3):
            human.step({"drone_0": STAY, "drone_1": STAY})
    assert sum("needs a display" in str(w.message) for w in caught) == 1


class _FixedTarget:
    """Guidance whose next cell is always (0, 2)."""

    def reset(self, sim, env_ids=None) -> None:
        return None

    def guidance_map(self, sim) -> np.ndarray:
        return np.zeros((sim.B, sim.k, sim.H, sim.W), np.float32)

    def next_cells(self, sim) -> np.ndarray:
        return np.tile(np.array([0, 2], np.int64), (sim.B, sim.k, 1))


def test_guidance_shaping_is_potential_based_by_hand() -> None:
    # Φ = −(Manhattan distance to the next guidance cell); term = c·(γ·Φ(s′) − Φ(s)), Φ(s′) = 0 at the end
    sc = scenario(
        rows=1, cols=4, k=1, clouds="none", rewards={"guidance_shaping": 2.0, "shaping_gamma": 0.5}, **LINE
    )
    env = farmcover_v0.parallel_env(sc, guidance_provider=_FixedTarget())
    env.reset(seed=0)
    _, rew, _, _, info = env.step({"drone_0": RIGHT})  # (0,0) → (0,1): Φ −2 → −1
    assert info["drone_0"]["reward_terms"]["shaping"] == pytest.approx(2.0 * (0.5 * -1 + 2))
    assert rew["drone_0"] == pytest.approx(10.0 + 3.0)
    _, _, _, _, info = env.step({"drone_0": STAY})  # Φ −1 → −1
    assert info["drone_0"]["reward_terms"]["shaping"] == pytest.approx(2.0 * (0.5 * -1 + 1))
    env.step({"drone_0": RIGHT})
    _, _, term, _, info = env.step({"drone_0": RIGHT})  # covers the last cell: Φ(s′) = 0
    assert term["drone_0"]
    assert info["drone_0"]["reward_terms"]["shaping"] == pytest.approx(2.0 * (0.0 + 0.0))


def test_default_scenario_loads() -> None:
    env = farmcover_v0.parallel_env()
    assert env.scenario.display_name == "two_drones"
    assert env.possible_agents == ["drone_0", "drone_1"]
