"""``farmcover train --backend rllib``: the PPO translation, training on a local 2-CPU Ray instance, the
export to farmcover's policy format, a killed env runner, a killed driver and ``--resume``."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from farmcover.config import load_scenario
from farmcover.errors import ScenarioError
from farmcover.train.rllib.settings import rllib_settings
from tests.distributed.conftest import require_ray
from tests.train.conftest import write_scenario

ROOT = Path(__file__).resolve().parents[2]


#: 5×5 field, two drones, no shadows, study observations: an RLlib iteration takes about a second
SMALL_YAML = """\
name: rllib_small
field:
  grid: {rows: 5, cols: 5}
fleet: {count: 2, start: [[0, 0], [4, 4]]}
clouds: {model: none}
observation: {preset: study}
episode: {max_steps: 40}
training:
  seed: 5
  n_envs: 4
  ppo: {n_steps: 64, batch_size: 128, n_epochs: 2, learning_rate: 0.001}
  checkpoint_every: 512
  keep_checkpoints: 3
  eval_every: 100000
  eval_episodes: 4
"""


# ------------------------------------------------------------------ the translation (no Ray needed)


def test_sb3_names_become_rllib_names() -> None:
    sc = load_scenario(ROOT / "scenarios" / "two_drones.yaml")
    s = rllib_settings(sc)
    t = s.training
    # two_drones: n_steps 128 × n_envs 16 env steps, batch_size 1024, lr 1e-4, clip 0.1, ent 0.001
    assert s.train_batch == 128 * 16 == t["train_batch_size_per_learner"]
    assert t["minibatch_size"] == 1024
    assert t["num_epochs"] == 4
    assert t["lr"] == pytest.approx(1e-4)
    assert t["clip_param"] == pytest.approx(0.1)
    assert t["entropy_coeff"] == pytest.approx(0.001)
    # SB3's own defaults where the scenario is silent: GAE λ 0.95, value coefficient 0.5, grad norm 0.5
    assert t["lambda_"] == pytest.approx(0.95)
    assert t["vf_loss_coeff"] == pytest.approx(0.5)
    assert t["grad_clip"] == pytest.approx(0.5) and t["grad_clip_by"] == "global_norm"
    assert t["use_kl_loss"] is False and t["vf_clip_param"] > 1e9


def test_a_key_rllib_has_no_counterpart_for_is_refused(tmp_path: Path) -> None:
    text = SMALL_YAML.replace("learning_rate: 0.001}", "learning_rate: 0.001, target_kl: 0.02}")
    sc = load_scenario(write_scenario(tmp_path, text))
    with pytest.raises(ScenarioError, match=r"training\.ppo\.target_kl: not supported by --backend rllib"):
        rllib_settings(sc)


def test_a_minibatch_larger_than_the_train_batch_is_refused(tmp_path: Path) -> None:
    sc = load_scenario(write_scenario(tmp_path, SMALL_YAML.replace("batch_size: 128", "batch_size: 512")))
    with pytest.raises(ScenarioError, match=r"training\.ppo\.batch_size \(512\) is more than"):
        rllib_settings(sc)


def test_cli_refuses_rllib_options_without_the_backend(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from farmcover.cli.app import main

    path = write_scenario(tmp_path, SMALL_YAML)
    assert main(["train", str(path), "--env-runners", "2", "--out", str(tmp_path / "r")]) == 2
    assert "error: --address, --env-runners and --envs-per-runner are read with --backend rllib only" in (
        capsys.readouterr().err
    )
    assert not (tmp_path / "r").exists()


# ------------------------------------------------------------------ training on Ray


def _run(args: list[str], **kw: object) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "farmcover.cli.app", "train", *args, "--backend", "rllib", "--no-progress"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RAY_USAGE_STATS_ENABLED": "0"}
    return subprocess.Popen(  # type: ignore[call-overload, no-any-return]
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True, start_new_session=True, **kw
    )


def _wait(predicate, proc: subprocess.Popen, timeout_s: float, what: str) -> None:  # type: ignore[no-untyped-def]
    t0 = time.monotonic()
    while not predicate():
        if proc.poll() is not None:
            pytest.fail(f"training exited before {what}: {proc.stderr.read() if proc.stderr else ''}")
        if time.monotonic() - t0 > timeout_s:
            _kill_group(proc)
            pytest.fail(f"no {what} within {timeout_s} s")
        time.sleep(0.2)


def _kill_group(proc: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def _env_runner_pids(driver: int) -> list[int]:
    """Processes of RLlib env runners (Ray names them in their command line) started for ``driver``'s run."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if "MultiAgentEnvRunner" in cmdline and int(entry.name) != driver:
            pids.append(int(entry.name))
    return pids


def _rows(run: Path) -> list[dict[str, str]]:
    import csv

    path = run / "metrics.csv"
    if not path.is_file():
        return []
    with path.open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_an_env_runner_killed_mid_run_is_replaced_and_training_ends(tmp_path: Path) -> None:
    require_ray()
    from farmcover.train.load import load_policy

    path = write_scenario(tmp_path, SMALL_YAML)
    run = tmp_path / "run"
    # 2 runners × 1 env; 12 iterations of 256 env steps (512 agent-steps)
    proc = _run([str(path), "--out", str(run), "--timesteps", "6144", "--env-runners", "2"])
    try:
        _wait(lambda: len(_rows(run)) >= 2, proc, 240, "two metrics rows")
        runners = _env_runner_pids(proc.pid)
        assert len(runners) >= 2, runners
        os.kill(runners[0], signal.SIGKILL)
        _out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            _kill_group(proc)
    assert proc.returncode == 0, err[-2000:]
    rows = _rows(run)
    assert int(rows[-1]["timesteps"]) == 6144
    # a row was written after the kill: training went on
    state = json.loads((run / "state.json").read_text())
    assert state["timesteps"] == 6144
    sc = load_scenario(path)
    model = load_policy(sc, run / "checkpoints" / "model_6144.zip")
    assert model.policy is not None


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_kill_9_of_the_driver_then_resume_keeps_the_step_count(tmp_path: Path) -> None:
    require_ray()
    from farmcover.train.rllib.state import list_learner_states

    path = write_scenario(tmp_path, SMALL_YAML)
    run = tmp_path / "run"
    proc = _run([str(path), "--out", str(run), "--timesteps", "100000000"])
    try:
        _wait(lambda: len(list_learner_states(run / "checkpoints")) >= 2, proc, 240, "two checkpoints")
    finally:
        _kill_group(proc)  # the driver and the Ray instance it started, as a crash would
    last_steps = list_learner_states(run / "checkpoints")[-1][0]
    assert last_steps % 512 == 0 and last_steps >= 1024
    total = last_steps + 1024
    res = _run([str(path), "--out", str(run), "--timesteps", str(total), "--resume"])
    _out, err = res.communicate(timeout=300)
    assert res.returncode == 0, err[-2000:]
    assert f"resuming from rllib_{last_steps}.pt at {last_steps} steps" in err
    info = json.loads((run / "run.json").read_text())
    assert [s["from_timesteps"] for s in info["starts"]] == [0, last_steps]
    assert info["vec"] == "rllib"
    assert json.loads((run / "state.json").read_text())["timesteps"] == total
    assert int(_rows(run)[-1]["timesteps"]) == total


@pytest.mark.xdist_group("ray")
def test_an_unreachable_address_is_one_error_line_within_30_s(tmp_path: Path) -> None:
    require_ray()
    path = write_scenario(tmp_path, SMALL_YAML)
    t0 = time.monotonic()
    proc = _run([str(path), "--out", str(tmp_path / "run"), "--address", "127.0.0.1:1"])
    _out, err = proc.communicate(timeout=60)
    assert time.monotonic() - t0 < 30
    assert proc.returncode == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --address 127.0.0.1:1"), err
    assert not (tmp_path / "run").exists()  # nothing written before Ray was reached


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_same_seed_same_weights_when_the_driver_samples(tmp_path: Path) -> None:
    """Reproducible with ``--env-runners 0``; remote runners' samples arrive in the order they finish
    (docs/distributed.md)."""
    require_ray()
    import torch
    from stable_baselines3.common.save_util import load_from_zip_file

    from farmcover.distributed.cluster import connect
    from farmcover.train.rllib.runner import train_rllib

    sc = load_scenario(write_scenario(tmp_path, SMALL_YAML))
    weights = []
    with connect(None, num_cpus=2):
        for name, seed in (("a", None), ("b", None), ("c", 11)):
            r = train_rllib(
                sc,
                tmp_path / name,
                timesteps=1024,
                seed=seed,
                env_runners=0,
                envs_per_runner=2,
                progress=False,
            )
            weights.append(load_from_zip_file(str(r.model_path), load_data=False)[1]["policy"])
    a, b, c = weights
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_every_runner_environment_plays_its_own_seed() -> None:
    from farmcover.train.rllib.env import episode_seed

    # RLlib's seeds for 3 runners × 4 environments: training.seed + runner + environment (they repeat)
    given = [(7 + w + i, w) for w in (1, 2, 3) for i in range(4)]
    assert len({s for s, _ in given}) < len(given)
    assert len({episode_seed(s, w) for s, w in given}) == len(given)
    assert episode_seed(8, 1) == episode_seed(8, 1)


class _Uniform:
    """Uniformly random moves (seeded): the baseline a trained policy must beat."""

    name = "uniform"

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, sim, env_ids=None) -> None:  # type: ignore[no-untyped-def]
        pass

    def act(self, sim):  # type: ignore[no-untyped-def]
        from farmcover.sim.actions import N_ACTIONS

        return self.rng.integers(0, N_ACTIONS, size=(sim.B, sim.k), dtype=np.int64)


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_two_drones_on_ray_exports_a_policy_that_beats_random_moves(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """A few RLlib iterations on scenarios/two_drones.yaml (after a short imitation warm-start), the export
    evaluated by ``farmcover evaluate --policy``, against uniformly random moves on the same seeds."""
    require_ray()
    from farmcover.cli.app import main
    from farmcover.evaluate import rollout, summarize
    from farmcover.train.rllib.runner import train_rllib

    sc = load_scenario(ROOT / "scenarios" / "two_drones.yaml")
    tr = sc.training
    imitation = tr.imitation.model_copy(update={"steps_per_round": 4000, "rounds": 1, "epochs": 40})
    ppo = {**tr.ppo, "n_steps": 64, "batch_size": 256}
    small = tr.model_copy(
        update={
            "n_envs": 4,
            "ppo": ppo,
            "imitation": imitation,
            "eval_episodes": 4,
            "checkpoint_every": 10**6,
        }
    )
    result = train_rllib(
        sc.with_updates(training=small), tmp_path / "run", timesteps=1536, env_runners=1, progress=False
    )
    assert result.timesteps == 1536  # 3 iterations of 256 env steps × 2 drones
    model = tmp_path / "run" / "model.zip"
    seeds = ["--episodes", "8", "--seed", "300"]
    scenario = str(ROOT / "scenarios" / "two_drones.yaml")
    assert main(["evaluate", scenario, "--policy", str(model), *seeds, "--json"]) == 0
    learned = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    uniform = summarize(rollout(sc, _Uniform(0), episodes=8, seed=300))
    assert learned["coverage_mean"] > uniform["coverage_mean"] + 0.15, (learned, uniform)


def test_rllib_state_round_trips_through_weights_only_files(tmp_path: Path) -> None:
    import torch

    from farmcover.train.rllib.state import learner_payload, load_learner_state, save_learner_state

    state = {
        "learner": {
            "rl_module": {"shared": {"policy.w": np.arange(6, dtype=np.float32).reshape(2, 3)}},
            "optimizer": {
                "shared_default_optimizer": {"module_id": "shared", "state": {"step": np.int64(3)}}
            },
            "metrics_logger": {"stats": {"x": object()}},  # not kept: it does not load weights-only
        }
    }
    payload = learner_payload(state)
    assert set(payload["learner"]) == {"rl_module", "optimizer"}
    path = save_learner_state(payload, tmp_path, 512)
    assert path.name == "rllib_512.pt"
    back = load_learner_state(path)
    w = back["learner"]["rl_module"]["shared"]["policy.w"]
    assert isinstance(w, np.ndarray) and w.tolist() == [[0, 1, 2], [3, 4, 5]]
    # a file carrying a pickled object is refused by the weights-only reader
    evil = tmp_path / "rllib_1024.pt"
    torch.save({"learner": {"x": _Uniform(1)}}, evil)
    with pytest.raises(Exception, match="Weights only load failed"):
        load_learner_state(evil)


def test_the_model_card_names_the_trainer() -> None:
    from farmcover.train.card import _trainer_rows

    rllib = {"vec": "rllib", "rllib": {"env_runners": 2, "envs_per_runner": 8, "cluster_cpus": 16}}
    assert _trainer_rows(rllib) == [
        "| trainer | RLlib PPO (`farmcover train --backend rllib`, docs/distributed.md): "
        "2 env runner(s) × 8 env(s), 16 Ray CPUs |"
    ]
    assert _trainer_rows({"vec": "native"}) == ["| trainer | stable-baselines3 PPO, `--vec native` |"]


@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_a_curriculum_moves_to_its_next_stage_with_the_learner_carried_over(tmp_path: Path) -> None:
    require_ray()
    from farmcover.train.rllib.runner import train_rllib

    text = SMALL_YAML.replace("observation: {preset: study}", "observation: {preset: egocentric}").replace(
        "  eval_episodes: 4\n",
        "  eval_episodes: 4\n  curriculum:\n"
        "    - {name: clear, clouds: {model: none}, completion_threshold: 0.99, max_timesteps: 1024}\n"
        "    - {name: moving, clouds: {model: grid, count: 2, move_every: 2}}\n",
    )
    sc = load_scenario(write_scenario(tmp_path, text))
    seen: list[str] = []
    result = train_rllib(sc, tmp_path / "run", timesteps=2048, progress=False, log=seen.append)
    assert result.timesteps == 2048
    assert any("stage clear: step budget 1024 spent at 1024 steps" in m for m in seen)
    assert any("stage moving from 1024 steps" in m for m in seen)
    stages = [(int(r["timesteps"]), r["stage"]) for r in _rows(tmp_path / "run")]
    assert stages == [(512, "clear"), (1024, "clear"), (1536, "moving"), (2048, "moving")]
    state = json.loads((tmp_path / "run" / "state.json").read_text())
    assert (state["stage"], state["stage_name"], state["stage_started_at"]) == (1, "moving", 1024)
