"""Shared fixtures of the training tests: tiny inline scenarios that train in seconds."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from farmcover.config import Scenario, load_scenario

#: 4×4 field, one drone from the corner, no shadows, study observations: PPO learns it in ~20k steps.
TINY_YAML = """\
name: tiny
field:
  grid: {rows: 4, cols: 4}
fleet: {count: 1, start: [[0, 0]]}
clouds: {model: none}
observation: {preset: study}
episode: {max_steps: 40}
training:
  seed: 3
  n_envs: 8
  ppo: {n_steps: 64, batch_size: 256, n_epochs: 4, learning_rate: 0.003, gamma: 0.95, ent_coef: 0.01}
  checkpoint_every: 1024
  keep_checkpoints: 2
  eval_every: 4096
  eval_episodes: 16
"""


def write_scenario(folder: Path, text: str, name: str = "tiny.yaml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def tiny_yaml() -> str:
    return TINY_YAML


@pytest.fixture
def make_scenario(tmp_path: Path):
    """``make_scenario(text, name)`` writes a scenario file into tmp_path and loads it."""

    def make(text: str, name: str = "tiny.yaml") -> Scenario:
        return load_scenario(write_scenario(tmp_path, text, name))

    return make


@pytest.fixture
def tiny_path(tmp_path: Path) -> Path:
    return write_scenario(tmp_path, TINY_YAML)


@pytest.fixture
def tiny(tiny_path: Path) -> Scenario:
    return load_scenario(tiny_path)
