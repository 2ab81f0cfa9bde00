"""Weights-only loading: a tampered model zip must not run code."""

from __future__ import annotations

import base64
import io
import json
import pickle
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from farmcover.errors import ModelLoadError
from farmcover.train.load import load_policy, spaces_env
from farmcover.train.model import build_ppo

SPACE = gym.spaces.Box(-1.0, 2.0, (52,), np.float32)


class _CreatesFile:
    """Unpickling this opens (creates) ``path``: a stand-in for arbitrary code in a pickle."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def _saved_model(tiny, path: Path):
    model = build_ppo(tiny, spaces_env(tiny, SPACE), seed=1)
    model.save(path)
    return model


def _rewrite(src: Path, dst: Path, replace: dict[str, bytes]) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, replace.get(item.filename, zin.read(item.filename)))


def test_weights_round_trip(tiny, tmp_path: Path) -> None:
    model = _saved_model(tiny, tmp_path / "m.zip")
    loaded = load_policy(tiny, tmp_path / "m.zip", obs_space=SPACE)
    for a, b in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert torch.equal(a, b)


def test_pickle_in_data_member_is_never_unpickled(tiny, tmp_path: Path) -> None:
    _saved_model(tiny, tmp_path / "m.zip")
    marker = tmp_path / "pwned"
    data = json.loads(zipfile.ZipFile(tmp_path / "m.zip").read("data"))
    payload = base64.b64encode(pickle.dumps(_CreatesFile(marker))).decode()
    data["policy_kwargs"] = {":type:": "<class 'dict'>", ":serialized:": payload}
    _rewrite(tmp_path / "m.zip", tmp_path / "bad.zip", {"data": json.dumps(data).encode()})

    model = load_policy(tiny, tmp_path / "bad.zip", obs_space=SPACE)  # weights-only: loads, ignores data
    assert not marker.exists()
    assert model.policy.action_net.out_features == 5

    # the payload is live: the trusted path (PPO.load) would have run it
    with pytest.raises(ModelLoadError):
        load_policy(tiny, tmp_path / "bad.zip", obs_space=SPACE, trust_model=True)
    assert marker.exists()


def test_pickle_in_tensor_member_is_refused(tiny, tmp_path: Path) -> None:
    _saved_model(tiny, tmp_path / "m.zip")
    marker = tmp_path / "pwned"
    buf = io.BytesIO()
    torch.save({"x": _CreatesFile(marker)}, buf)
    _rewrite(tmp_path / "m.zip", tmp_path / "bad.zip", {"policy.pth": buf.getvalue()})
    with pytest.raises(ModelLoadError, match=r"bad\.zip: refused \(UnpicklingError"):
        load_policy(tiny, tmp_path / "bad.zip", obs_space=SPACE)
    assert not marker.exists()


def test_not_a_model_and_wrong_shape_are_named(tiny, tmp_path: Path) -> None:
    (tmp_path / "x.zip").write_bytes(b"not a zip")
    with pytest.raises(ModelLoadError, match=r"x\.zip: not a stable-baselines3 model zip"):
        load_policy(tiny, tmp_path / "x.zip", obs_space=SPACE)
    with pytest.raises(ModelLoadError, match=r"nope\.zip: policy file not found"):
        load_policy(tiny, tmp_path / "nope.zip", obs_space=SPACE)
    model = build_ppo(tiny, spaces_env(tiny, gym.spaces.Box(0, 1, (7,), np.float32)), seed=0)
    model.save(tmp_path / "other.zip")
    with pytest.raises(ModelLoadError, match=r"other\.zip: does not fit this scenario's network"):
        load_policy(tiny, tmp_path / "other.zip", obs_space=SPACE)


def test_mismatch_names_the_layer_the_shapes_and_the_scenario_trained_for(tiny, tmp_path: Path) -> None:
    # used to be "RuntimeError: Error(s) in loading state_dict" and nothing else
    model = build_ppo(tiny, spaces_env(tiny, gym.spaces.Box(0, 1, (7,), np.float32)), seed=0)
    run = tmp_path / "run"
    run.mkdir()
    model.save(run / "model.zip")
    with pytest.raises(ModelLoadError) as exc:
        load_policy(tiny, run / "model.zip", obs_space=SPACE)
    msg = str(exc.value)
    assert "no run.json or MODEL_CARD.md beside it says which scenario it was trained for" in msg
    assert (
        "layer mlp_extractor.policy_net.0.weight has shape (64, 7) in the file, the scenario needs (64, 52)"
        in msg
    )
    (run / "run.json").write_text(
        json.dumps({"scenario": "scenarios/other.yaml", "scenario_digest": "ab" * 32})
    )
    with pytest.raises(ModelLoadError) as exc:
        load_policy(tiny, run / "model.zip", obs_space=SPACE)
    assert str(exc.value).endswith(
        "; it was trained for scenarios/other.yaml (digest abababababab, "
        f"this scenario's is {tiny.digest()[:12]})"
    )


def test_mismatch_of_a_shipped_policy_names_its_model_card(scenarios_dir: Path) -> None:
    from farmcover.config import load_scenario
    from farmcover.train.load import observation_space

    root = scenarios_dir.parent
    sc = load_scenario(scenarios_dir / "study_6x6_moving.yaml")
    with pytest.raises(ModelLoadError) as exc:
        load_policy(sc, root / "policies" / "two_drones" / "model.zip", obs_space=observation_space(sc))
    msg = str(exc.value)
    assert (
        "does not fit this scenario's network: layer " in msg and " in the file, the scenario needs " in msg
    )
    assert "it was trained for scenarios/two_drones.yaml (digest " in msg
