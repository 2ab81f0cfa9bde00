"""Training: one PPO policy shared by all drones (stable-baselines3), run folders, curriculum, safe loading.

See docs/training.md. Entry points: :func:`train` (``farmcover train``), :func:`load_policy` and
:class:`LearnedPolicy` (``farmcover evaluate --policy``).
"""

from __future__ import annotations

from farmcover.train.load import LearnedPolicy, load_policy
from farmcover.train.runner import RunFolderError, TrainingInterrupted, TrainResult, train

__all__ = ["LearnedPolicy", "RunFolderError", "TrainResult", "TrainingInterrupted", "load_policy", "train"]
