"""Checkpoints in a run folder: ``checkpoints/model_<steps>.zip``, written atomically, the last K kept.

A checkpoint is a stable-baselines3 zip (policy weights, optimizer state, the ``data`` JSON). Writing goes to
a temporary file in the same folder, which is flushed, fsync'ed and renamed over the final name, so a run
killed at any moment (even with ``kill -9``) leaves either the old set of checkpoints or the new one, never a
torn file.

Resuming never unpickles: the model is rebuilt from the run's scenario and the checkpoint's tensors are loaded
with :meth:`~stable_baselines3.PPO.set_parameters` (``torch.load(weights_only=True)``); the step count comes
from the file name.
"""

from __future__ import annotations

import contextlib
import copy
import re
from pathlib import Path

from stable_baselines3 import PPO

from farmcover.atomic import atomic_open

_NAME = re.compile(r"^model_(\d+)\.zip$")


def checkpoint_path(folder: Path, steps: int) -> Path:
    """``folder/model_<steps>.zip``."""
    return folder / f"model_{int(steps)}.zip"


def list_checkpoints(folder: Path) -> list[tuple[int, Path]]:
    """``(steps, path)`` of every checkpoint in ``folder``, oldest first."""
    if not folder.is_dir():
        return []
    found = []
    for p in folder.iterdir():
        m = _NAME.match(p.name)
        if m and p.is_file():
            found.append((int(m.group(1)), p))
    return sorted(found)


def save_model_atomic(model: PPO, path: Path) -> Path:
    """Save ``model`` to ``path`` through a temporary file and :func:`os.replace`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as fh:
        model.save(fh)  # type: ignore[arg-type]  # a binary file object, as SB3 accepts
    return path


def save_checkpoint(model: PPO, folder: Path, steps: int, keep: int) -> Path:
    """Write ``model_<steps>.zip`` atomically and delete all but the newest ``keep`` checkpoints."""
    path = save_model_atomic(model, checkpoint_path(folder, steps))
    for _, old in list_checkpoints(folder)[:-keep]:
        with contextlib.suppress(OSError):
            old.unlink()
    return path


def load_newest(model: PPO, folder: Path) -> tuple[int, Path] | None:
    """Load the newest checkpoint of ``folder`` that loads into ``model`` (weights + optimizer state).

    Checkpoints that fail to load (truncated, foreign, tampered) are skipped. Returns ``(steps, path)`` or
    None when no checkpoint loads; ``model.num_timesteps`` is set to the checkpoint's step count.
    """
    initial = copy.deepcopy(model.get_parameters())  # state dicts share storage with the live tensors
    for steps, path in reversed(list_checkpoints(folder)):
        try:
            model.set_parameters(str(path), exact_match=True, device="cpu")
        except Exception:  # a damaged file: any of zipfile/torch/KeyError/RuntimeError; try the next one
            continue
        model.num_timesteps = steps
        return steps, path
    model.set_parameters(initial, exact_match=True, device="cpu")  # type: ignore[arg-type]  # undo a partly loaded file
    return None
