"""Same scenario, seed and actions give the same trajectory: across envs and across the three facades."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import scenario

from farmcover import farmcover_v0
from farmcover.env.vector import FarmcoverVecEnv, supersuit_vec_env


def _rollout_pz(env, seed: int, actions: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    obs, _ = env.reset(seed=seed)
    agents = env.possible_agents
    all_obs, all_rew = [np.stack([obs[a] for a in agents])], []
    for a_t in actions:
        obs, rew, term, trunc, _ = env.step({a: int(a_t[i]) for i, a in enumerate(agents)})
        all_rew.append(np.array([rew[a] for a in agents]))
        if term[agents[0]] or trunc[agents[0]]:
            obs, _ = env.reset()
        all_obs.append(np.stack([obs[a] for a in agents]))
    return all_obs, all_rew


@pytest.mark.parametrize("clouds", ["wind", "stochastic", "grid"])
def test_two_envs_same_seed_same_500_steps(clouds: str) -> None:
    sc = scenario(k=2, clouds=clouds, max_steps=60)
    actions = np.random.default_rng(1).integers(0, 5, (500, 2))
    o1, r1 = _rollout_pz(farmcover_v0.parallel_env(sc), 11, actions)
    o2, r2 = _rollout_pz(farmcover_v0.parallel_env(sc), 11, actions)
    np.testing.assert_array_equal(np.stack(o1), np.stack(o2))
    np.testing.assert_array_equal(np.stack(r1), np.stack(r2))
    o3, _ = _rollout_pz(farmcover_v0.parallel_env(sc), 12, actions)
    assert not np.array_equal(np.stack(o1), np.stack(o3)), "another seed should play another episode"


@pytest.mark.parametrize(
    ("clouds", "preset", "guidance", "side"),
    [
        ("grid", "egocentric", "guided", 5),
        ("wind", "study_memory", "guided", 5),
        # a planner's next step as guidance on a 3×4 field, where random walks finish at different steps:
        # the auto-reset of one env must not change the other envs' guidance
        ("wind", "egocentric", "frontier-rollout", 3),
    ],
)
def test_native_supersuit_and_pettingzoo_agree_for_500_steps(
    clouds: str, preset: str, guidance: str, side: int
) -> None:
    n, k, steps, seed = 3, 2, 500, 7
    sc = scenario(
        rows=side, cols=side + (side < 5), k=k, clouds=clouds, preset=preset, max_steps=30,
        observation={"guidance_planner": guidance},
    )  # fmt: skip
    actions = np.random.default_rng(0).integers(0, 5, (steps, n * k))
    native = FarmcoverVecEnv(sc, n, seed=seed)
    ss = supersuit_vec_env(sc, n, seed=seed)
    pzs = [farmcover_v0.parallel_env(sc) for _ in range(n)]
    o_nat, o_ss = native.reset(), ss.reset()
    o_pz = np.concatenate([np.stack(list(p.reset(seed=seed + e)[0].values())) for e, p in enumerate(pzs)])
    np.testing.assert_array_equal(o_nat, o_ss)
    np.testing.assert_array_equal(o_nat, o_pz)
    episodes = 0
    partial = 0
    for t in range(steps):
        a = actions[t]
        o_nat, r_nat, d_nat, i_nat = native.step(a)
        o_ss, r_ss, d_ss, i_ss = ss.step(a)
        obs_pz, rew_pz, done_pz = [], [], []
        for e, p in enumerate(pzs):
            ob, rw, te, tr, _ = p.step({f"drone_{i}": int(a[e * k + i]) for i in range(k)})
            done = te["drone_0"] or tr["drone_0"]
            rew_pz += [rw[f"drone_{i}"] for i in range(k)]
            done_pz += [done] * k
            if done:
                episodes += 1
                for i in range(k):
                    s = e * k + i
                    np.testing.assert_array_equal(i_nat[s]["terminal_observation"], ob[f"drone_{i}"])
                    np.testing.assert_array_equal(i_ss[s]["terminal_observation"], ob[f"drone_{i}"])
                    assert i_nat[s]["TimeLimit.truncated"] == tr["drone_0"] == i_ss[s]["TimeLimit.truncated"]
                ob, _ = p.reset()
            obs_pz += [ob[f"drone_{i}"] for i in range(k)]
        np.testing.assert_array_equal(o_nat, o_ss, err_msg=f"step {t}")
        np.testing.assert_array_equal(o_nat, np.stack(obs_pz), err_msg=f"step {t}")
        np.testing.assert_allclose(r_nat, r_ss, err_msg=f"step {t}")
        np.testing.assert_allclose(r_nat, rew_pz, err_msg=f"step {t}")
        np.testing.assert_array_equal(d_nat, d_ss)
        np.testing.assert_array_equal(d_nat, done_pz)
        ended = d_nat.reshape(n, k)[:, 0]
        partial += int(ended.any() and not ended.all())
    assert episodes >= 3 * (steps // 30) - 3, "auto-resets must have happened"
    if side < 5:
        assert partial >= 10, "some envs must have been reset while others went on"
