"""PettingZoo conformance for k = 1, 2, 8, every observation preset and every cloud model."""

from __future__ import annotations

import contextlib
import io
import warnings
from pathlib import Path

import pytest
from env_helpers import CLOUD_MODELS, PRESETS, scenario
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test
from pettingzoo.utils import parallel_to_aec

from farmcover import farmcover_v0


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("clouds", CLOUD_MODELS)
@pytest.mark.parametrize("k", [1, 2, 8])
def test_pettingzoo_api(k: int, clouds: str, preset: str) -> None:
    sc = scenario(k=k, clouds=clouds, preset=preset, blocked=[[3, 3]])
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("error")
        parallel_api_test(farmcover_v0.parallel_env(sc), num_cycles=1000)
        api_test(parallel_to_aec(farmcover_v0.parallel_env(sc)), num_cycles=1000)
        parallel_seed_test(lambda: farmcover_v0.parallel_env(sc))


@pytest.mark.parametrize("layout_dtype", [("flat", "float32"), ("image", "uint8")])
def test_pettingzoo_api_egocentric_variants(layout_dtype: tuple[str, str]) -> None:
    layout, dtype = layout_dtype
    sc = scenario(
        k=2, clouds="wind", observation={"layout": layout, "dtype": dtype, "window": 7, "overview": 7}
    )
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("error")
        parallel_api_test(farmcover_v0.parallel_env(sc), num_cycles=1000)
        api_test(farmcover_v0.env(sc), num_cycles=1000)


def test_aec_env_has_standard_wrappers() -> None:
    from pettingzoo.utils import wrappers

    e = farmcover_v0.env(scenario(k=2))
    assert isinstance(e, wrappers.OrderEnforcingWrapper)
    assert isinstance(e.env, wrappers.AssertOutOfBoundsWrapper)


def test_farmcover_v0_reexports_the_adapter() -> None:
    """``farmcover_v0`` is a short module naming the adapter of env/ (PettingZoo's ``pursuit_v5`` layout)."""
    from farmcover.env import overrides, parallel_env

    assert farmcover_v0.raw_env is farmcover_v0.FarmcoverParallelEnv is parallel_env.FarmcoverParallelEnv
    assert farmcover_v0.parallel_env is parallel_env.parallel_env and farmcover_v0.env is parallel_env.env
    assert farmcover_v0.apply_overrides is overrides.apply_overrides
    assert type(farmcover_v0.parallel_env(scenario(k=1))) is farmcover_v0.raw_env
    assert len(Path(farmcover_v0.__file__).read_text(encoding="utf-8").splitlines()) <= 40


def test_metadata_agents_and_cached_spaces() -> None:
    e = farmcover_v0.parallel_env(scenario(k=3))
    assert e.metadata["name"] == "farmcover_v0"
    assert e.metadata["render_modes"] == ["human", "rgb_array"]
    assert e.metadata["is_parallelizable"] is True
    assert e.possible_agents == ["drone_0", "drone_1", "drone_2"]
    assert e.observation_space("drone_1") is e.observation_space("drone_1")
    assert e.action_space("drone_2") is e.action_space("drone_2")
    assert e.action_space("drone_0").n == 5
    e.reset(seed=0)
    s = e.state()
    assert s.shape == e.state_space.shape == ((3 + 3) * 6 * 7,)
    assert e.state_space.contains(s)


def test_pettingzoo_registry_makes_the_env() -> None:
    import pettingzoo

    import farmcover.env  # noqa: F401  (registers)

    if not hasattr(pettingzoo, "make"):
        pytest.skip("this PettingZoo has no registry")
    par = pettingzoo.make("parallel", "farmcover/farmcover-v0", scenario=scenario(k=2))
    assert par.possible_agents == ["drone_0", "drone_1"]


def test_step_infos_read_as_plain_dicts_and_are_built_only_when_read() -> None:
    import copy
    import json
    import pickle

    import numpy as np

    from farmcover.env.parallel_env import StepInfo
    from farmcover.sim.core import TERM_NAMES

    env = farmcover_v0.parallel_env(scenario(k=3, clouds="grid"))

    def step() -> tuple[dict, dict]:
        env.reset(seed=2)
        _, rewards, _, _, infos = env.step({"drone_0": 1, "drone_1": 0, "drone_2": 3})
        return rewards, infos

    rewards, infos = step()
    info = infos["drone_1"]
    assert isinstance(info, StepInfo) and info._res is not None  # nothing built yet
    assert list(info) == ["reward_terms", "new_cells", "collided", "TimeLimit.truncated"]
    assert info._res is None
    terms = info["reward_terms"]
    assert list(terms) == list(TERM_NAMES) and all(type(v) is float for v in terms.values())
    assert sum(terms.values()) == pytest.approx(rewards["drone_1"])
    assert type(info["new_cells"]) is int and type(info["collided"]) is bool
    assert terms["new_cell"] == info["new_cells"] * env.scenario.rewards.new_cell
    plain = {"reward_terms": terms, "new_cells": info["new_cells"], "collided": info["collided"],
             "TimeLimit.truncated": False}  # fmt: skip
    # every way of reading an unread info gives the plain dict, whichever method reads it first
    readers = [
        lambda i: dict(i),
        lambda i: {**i},
        lambda i: json.loads(json.dumps(i)),
        lambda i: pickle.loads(pickle.dumps(i)),
        lambda i: copy.deepcopy(i),
        lambda i: copy.copy(i),
        lambda i: dict(i.items()),
        lambda i: {key: i.get(key) for key in i.keys()},  # noqa: SIM118
        lambda i: i,
    ]
    for read in readers:
        fresh = step()[1]["drone_1"]
        got = read(fresh)
        assert got == plain and plain == got
        assert type(got) in (dict, StepInfo) and not (type(got) is StepInfo and read is not readers[-1])
    assert step()[1]["drone_1"] == step()[1]["drone_1"]
    assert not (step()[1]["drone_1"] != step()[1]["drone_1"])  # noqa: SIM202
    fresh = step()[1]["drone_2"]
    assert len(fresh) == 4 and "reward_terms" in fresh and repr(fresh).startswith("{'reward_terms': {")
    fresh = step()[1]["drone_0"]
    fresh["mine"] = 1  # a write first: the entries are there beside it
    assert list(fresh) == ["reward_terms", "new_cells", "collided", "TimeLimit.truncated", "mine"]
    # the info of a step keeps its values after later steps
    _, first = step()
    kept = first["drone_2"]
    for _ in range(5):
        env.step({a: int(np.random.default_rng(0).integers(0, 5)) for a in env.agents})
    assert kept == step()[1]["drone_2"]


def test_action_masks_in_infos_and_for_maskable_ppo() -> None:
    import numpy as np

    from farmcover.env.single import SingleDroneEnv
    from farmcover.env.vector import FarmcoverVecEnv

    sc = scenario(k=3, clouds="grid")
    plain = farmcover_v0.parallel_env(sc)
    _, infos = plain.reset(seed=4)
    assert all("action_mask" not in i for i in infos.values())  # off by default
    env = farmcover_v0.parallel_env(sc, action_masks=True)
    _, infos = env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(10):
        want = env.sim.action_mask()[0]
        for i, agent in enumerate(env.possible_agents):
            mask = infos[agent]["action_mask"]
            assert mask.dtype == np.int8 and mask.shape == (5,)
            np.testing.assert_array_equal(mask, want[i])
        _, _, _, _, infos = env.step({a: int(rng.integers(0, 5)) for a in env.agents})
    assert list(infos["drone_0"])[-1] == "action_mask" and "reward_terms" in infos["drone_0"]
    bare = farmcover_v0.parallel_env(sc, action_masks=True, infos=False)
    bare.reset(seed=4)
    _, _, _, _, infos = bare.step({})
    assert set(infos["drone_1"]) == {"action_mask"}
    # the VecEnv: one mask per slot (env · k + drone), also through env_method as MaskablePPO asks
    venv = FarmcoverVecEnv(sc, 2, seed=4)
    venv.reset()
    masks = venv.action_masks()
    assert masks.shape == (6, 5) and masks.dtype == bool
    np.testing.assert_array_equal(masks, venv.sim.action_mask().reshape(6, 5))
    np.testing.assert_array_equal(np.stack(venv.env_method("action_masks")), masks)
    np.testing.assert_array_equal(np.stack(venv.env_method("action_masks", indices=[4])), masks[[4]])
    single = SingleDroneEnv(scenario(k=1, clouds="grid"))
    single.reset(seed=1)
    np.testing.assert_array_equal(single.action_masks(), single.core.sim.action_mask()[0, 0])
