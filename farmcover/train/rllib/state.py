"""Checkpoints and the policy export of ``farmcover train --backend rllib``.

A checkpoint at ``s`` agent-steps is two files in the run's ``checkpoints/``, each written atomically:

- ``model_<s>.zip``: the module's weights in farmcover's policy format (a stable-baselines3 zip built by
  :func:`farmcover.train.model.build_ppo`), so every checkpoint loads with ``farmcover evaluate --policy``;
- ``rllib_<s>.pt``: the learner's state for ``--resume`` (module weights and Adam's moments, as tensors),
  saved with ``torch.save`` and read back with ``torch.load(weights_only=True)``: nothing is unpickled.

RLlib's own checkpoints (``Algorithm.save_to_path``) are pickles of the algorithm and its config and are not
written: a run folder must be safe to hand to someone else.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch

from farmcover.atomic import atomic_open
from farmcover.train.checkpoints import list_checkpoints

__all__ = [
    "learner_payload",
    "list_learner_states",
    "load_learner_state",
    "load_module_weights",
    "mirror_weights",
    "module_weights",
    "prune",
    "save_learner_state",
]

_NAME = re.compile(r"^rllib_(\d+)\.pt$")
#: the learner state's parts a checkpoint keeps (RLlib's metrics logger is left out)
_KEPT = ("rl_module", "optimizer")


def _to_torch(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value))
    if isinstance(value, np.generic):  # a numpy scalar pickles as an object; its Python value does not
        return value.item()
    if isinstance(value, dict):
        return {k: _to_torch(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_to_torch(v) for v in value)
    return value


def _to_numpy(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        return value.numpy()
    if isinstance(value, dict):
        return {k: _to_numpy(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_to_numpy(v) for v in value)
    return value


def learner_payload(learner_group_state: dict[str, Any]) -> dict[str, Any]:
    """The parts of ``LearnerGroup.get_state()`` a checkpoint keeps, as tensors."""
    learner = learner_group_state["learner"]
    return {"learner": {k: _to_torch(learner[k]) for k in _KEPT if k in learner}}


def module_weights(learner_group_state: dict[str, Any], policy_id: str) -> dict[str, Any]:
    """The shared module's ``state_dict`` (arrays) out of ``LearnerGroup.get_state()``."""
    return dict(learner_group_state["learner"]["rl_module"][policy_id])


def save_learner_state(payload: dict[str, Any], folder: Path, steps: int) -> Path:
    """Write ``folder/rllib_<steps>.pt`` atomically."""
    path = folder / f"rllib_{int(steps)}.pt"
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as fh:
        torch.save(payload, fh)
    return path


def list_learner_states(folder: Path) -> list[tuple[int, Path]]:
    """``(steps, path)`` of every ``rllib_<steps>.pt`` in ``folder``, oldest first."""
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := _NAME.match(p.name)) and p.is_file()]
    return sorted(found)


def load_learner_state(path: Path) -> dict[str, Any]:
    """The learner state of ``path`` (arrays, as ``LearnerGroup.set_state`` takes them); weights only."""
    state: dict[str, Any] = _to_numpy(torch.load(path, map_location="cpu", weights_only=True))
    return state


def prune(folder: Path, keep: int) -> None:
    """Keep the newest ``keep`` checkpoints (both files of each) in ``folder``."""
    for _, old in list_learner_states(folder)[:-keep]:
        with contextlib.suppress(OSError):
            old.unlink()
    for _, old in list_checkpoints(folder)[:-keep]:
        with contextlib.suppress(OSError):
            old.unlink()


def load_module_weights(mirror: Any, weights: dict[str, Any]) -> Any:
    """Copy the module's ``weights`` (its ``policy.*`` arrays) into the SB3 model ``mirror``; the mirror.

    Saved with :func:`farmcover.train.checkpoints.save_model_atomic`, the mirror is the policy in
    farmcover's format."""
    state = {k.removeprefix("policy."): torch.as_tensor(np.asarray(v)) for k, v in weights.items()}
    mirror.policy.load_state_dict(state, strict=True)
    return mirror


def mirror_weights(mirror: Any) -> dict[str, Any]:
    """The SB3 model's tensors as the module's ``policy.*`` arrays (the other way round)."""
    return {f"policy.{k}": v.detach().numpy().copy() for k, v in mirror.policy.state_dict().items()}
