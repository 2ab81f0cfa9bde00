"""Load trained policies safely, and run them through the planners' policy protocol.

A stable-baselines3 zip holds the network tensors (``policy.pth``, ``policy.optimizer.pth``, read by
``torch.load(weights_only=True)``) and a ``data`` member whose values may be pickles that ``PPO.load`` would
execute. farmcover therefore never calls ``PPO.load`` on a file unless asked to (``trust_model=True``, the
CLI's ``--trust-model``): it builds the PPO model from the scenario (spaces, network, PPO settings) and
copies the tensors in with SB3's ``load_from_zip_file(load_data=False)`` (the loader behind
:meth:`~stable_baselines3.PPO.set_parameters`), which does not read ``data`` at all. A zip whose
``data`` carries a pickle payload loads as if ``data`` were absent; one whose tensors carry a pickle is
refused.
"""

from __future__ import annotations

import warnings
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.vec_env import DummyVecEnv

from farmcover.config import Scenario
from farmcover.errors import ModelLoadError
from farmcover.sim.actions import N_ACTIONS
from farmcover.train.model import build_ppo

if TYPE_CHECKING:
    from farmcover.sim.core import Sim

#: Largest uncompressed size of a policy zip read, in bytes (zip-bomb guard).
MAX_MODEL_BYTES = 512 * 1024 * 1024


class _SpacesOnly(gym.Env):
    """An environment that only carries spaces, so a PPO model can be built without a simulator."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        return self.observation_space.sample(), {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        return self.observation_space.sample(), 0.0, True, False, {}


def observation_space(scenario: Scenario) -> gym.Space:
    """The one-drone observation space of ``scenario`` (built from a one-env simulator)."""
    from farmcover.env.observations import ObservationBuilder
    from farmcover.sim import Sim

    sim = Sim(scenario, batch_size=1)
    return ObservationBuilder(scenario, sim).space


def spaces_env(scenario: Scenario, obs_space: gym.Space | None = None) -> DummyVecEnv:
    """A one-slot VecEnv with the scenario's spaces and no simulator behind it."""
    space = obs_space if obs_space is not None else observation_space(scenario)
    act: gym.spaces.Discrete = gym.spaces.Discrete(N_ACTIONS)
    return DummyVecEnv([lambda: _SpacesOnly(space, act)])


def _check_zip(path: Path) -> None:
    if not path.is_file():
        raise ModelLoadError(f"{path}: policy file not found")
    if not zipfile.is_zipfile(path):
        raise ModelLoadError(f"{path}: not a stable-baselines3 model zip")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise ModelLoadError(f"{path}: unreadable zip ({exc})") from None
    names = {i.filename for i in infos}
    if "policy.pth" not in names:
        raise ModelLoadError(f"{path}: no policy.pth member; not a stable-baselines3 PPO zip")
    total = sum(i.file_size for i in infos)
    if total > MAX_MODEL_BYTES:
        raise ModelLoadError(
            f"{path}: unpacks to {total:,} bytes, more than the {MAX_MODEL_BYTES:,}-byte limit "
            "(raise farmcover.train.load.MAX_MODEL_BYTES if this is intended)"
        )


def load_policy(
    scenario: Scenario,
    path: str | Path,
    *,
    trust_model: bool = False,
    obs_space: gym.Space | None = None,
) -> PPO:
    """The PPO model stored at ``path``, for ``scenario``.

    Args:
        scenario: the scenario the policy is used on; it fixes the spaces, the network and the PPO settings.
        path: a model zip written by ``farmcover train`` (or SB3's ``model.save``).
        trust_model: use ``PPO.load`` (unpickles the zip's ``data``: only for files you made yourself).
        obs_space: the observation space, when the caller already has it (skips building a simulator).

    Raises:
        ModelLoadError: the file is missing, not a model zip, too large, carries pickled tensors, or was
        trained
            for other observations or another network.
    """
    p = Path(path)
    _check_zip(p)
    space = obs_space if obs_space is not None else observation_space(scenario)
    if trust_model:
        try:
            model = PPO.load(str(p), device="cpu")
        except Exception as exc:
            raise ModelLoadError(f"{p}: cannot load model ({type(exc).__name__}: {exc})") from None
        if model.observation_space.shape != space.shape:
            raise ModelLoadError(
                f"{p}: trained on observations of shape {model.observation_space.shape}, the scenario "
                f"gives {space.shape}"
            )
        return model
    with warnings.catch_warnings():
        # the one-slot env makes SB3 warn that batch_size does not divide the rollout (no matter here)
        warnings.simplefilter("ignore", UserWarning)
        model = build_ppo(scenario, spaces_env(scenario, space), seed=0)
    try:
        # the same route as PPO.set_parameters (load_data=False: ``data`` is never read; tensors through
        # torch.load(weights_only=True)), but strict on the policy alone so a zip without optimizer state
        # loads
        _, params, _ = load_from_zip_file(str(p), device="cpu", load_data=False)
        if "policy" not in params:
            raise KeyError("no policy tensors")
    except Exception as exc:
        raise ModelLoadError(f"{p}: refused ({type(exc).__name__}: {_first_line(exc)})") from None
    mismatch = _state_mismatch(model.policy.state_dict(), params["policy"])  # type: ignore[arg-type]
    if mismatch:
        raise ModelLoadError(
            f"{p}: does not fit this scenario's network: {mismatch}{_trained_for(p, scenario)}"
        )
    try:
        model.policy.load_state_dict(params["policy"], strict=True)  # type: ignore[arg-type]
    except Exception as exc:
        raise ModelLoadError(f"{p}: refused ({type(exc).__name__}: {_first_line(exc)})") from None
    return model


def _state_mismatch(expected: dict[str, Any], found: dict[str, Any]) -> str:
    """The first layers whose tensors differ in name or shape, as text ('' when they all match).

    The first linear layer's input width is the observation size, so its mismatch says the model was
    trained on other observations; later layers say the network (``training.net_arch``) differs.
    """
    parts: list[str] = []
    for key, tensor in expected.items():
        if key not in found:
            parts.append(f"layer {key} is missing from the file")
        elif tuple(found[key].shape) != tuple(tensor.shape):
            parts.append(
                f"layer {key} has shape {tuple(found[key].shape)} in the file, the scenario needs "
                f"{tuple(tensor.shape)}"
            )
    extra = [k for k in found if k not in expected]
    if extra:
        parts.append(f"the file has layer(s) the scenario's network lacks ({', '.join(extra[:3])})")
    if not parts:
        return ""
    more = f" (and {len(parts) - 3} more)" if len(parts) > 3 else ""
    return "; ".join(parts[:3]) + more


def _trained_for(path: Path, scenario: Scenario) -> str:
    """'; trained for <scenario> (digest …)' from the run.json or MODEL_CARD.md beside the model, if any."""
    import json
    import re

    for folder in (path.parent, path.parent.parent):
        run_json = folder / "run.json"
        card = folder / "MODEL_CARD.md"
        try:
            if run_json.is_file() and run_json.stat().st_size < 1_000_000:
                info = json.loads(run_json.read_text(encoding="utf-8"))
                name, digest = info.get("scenario"), str(info.get("scenario_digest") or "")
            elif card.is_file() and card.stat().st_size < 1_000_000:
                text = card.read_text(encoding="utf-8")
                m_name = re.search(r"^\| scenario \| `([^`]+)` \|", text, re.M)
                m_digest = re.search(r"^\| scenario digest \(SHA-256\) \| `([0-9a-f]+)` \|", text, re.M)
                name = m_name.group(1) if m_name else None
                digest = m_digest.group(1) if m_digest else ""
            else:
                continue
        except (OSError, ValueError):
            continue
        if name is None and not digest:
            continue
        here = scenario.digest()
        same = " (this scenario's digest too)" if digest == here else f", this scenario's is {here[:12]}"
        return f"; it was trained for {name or 'an unnamed scenario'} (digest {digest[:12]}{same})"
    return "; no run.json or MODEL_CARD.md beside it says which scenario it was trained for"


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:300] if text else ""


class LearnedPolicy:
    """A trained PPO policy behind the planners' protocol (``reset(sim, env_ids)``, ``act(sim)``).

    It reads observations only (built by the environment's :class:`ObservationBuilder`), never the simulator's
    privileged state, and acts for all ``B × k`` drones in one forward pass.
    """

    def __init__(
        self, scenario: Scenario, model: PPO, *, deterministic: bool = True, name: str = "ppo"
    ) -> None:
        self.scenario = scenario
        self.model = model
        self.deterministic = deterministic
        self.name = name
        self._builder: Any = None
        self._sim: Sim | None = None

    @classmethod
    def from_file(
        cls, scenario: Scenario, path: str | Path, *, trust_model: bool = False, deterministic: bool = True
    ) -> LearnedPolicy:
        """Load ``path`` weights-only (or fully with ``trust_model``) for ``scenario``."""
        model = load_policy(scenario, path, trust_model=trust_model)
        return cls(scenario, model, deterministic=deterministic, name=f"ppo:{Path(path).stem}")

    def reset(self, sim: Sim, env_ids: np.ndarray | None = None) -> None:
        from farmcover.env.observations import ObservationBuilder

        if self._builder is None or self._sim is not sim:
            self._builder = ObservationBuilder(self.scenario, sim)
            self._sim = sim
        reset = getattr(self._builder, "reset", None)
        if callable(reset):
            reset(sim, env_ids)

    def act(self, sim: Sim) -> np.ndarray:
        if self._builder is None or self._sim is not sim:
            self.reset(sim)
        obs = np.asarray(self._builder.build(sim))
        b, k = obs.shape[:2]
        flat = obs.reshape(b * k, *obs.shape[2:])
        actions, _ = self.model.predict(flat, deterministic=self.deterministic)
        return np.asarray(actions, dtype=np.int64).reshape(b, k)
