"""Small inline scenarios for the environment tests."""

from __future__ import annotations

from typing import Any

from farmcover.config import Scenario, scenario_from_dict

CLOUD_MODELS = ("none", "static", "wind", "stochastic", "grid")
PRESETS = ("study", "study_memory", "study_guided", "egocentric")


def scenario(
    rows: int = 6,
    cols: int = 7,
    k: int = 2,
    clouds: str = "grid",
    preset: str = "egocentric",
    max_steps: int | None = 40,
    blocked: list[list[int]] | None = None,
    observation: dict[str, Any] | None = None,
    **sections: Any,
) -> Scenario:
    """An inline-grid scenario; ``observation`` keys and whole ``sections`` override the defaults."""
    obs = {"preset": preset, "window": 5, "overview": 5} | (observation or {})
    data: dict[str, Any] = {
        "field": {"grid": {"rows": rows, "cols": cols, "blocked": blocked or []}},
        "cell": {"size_m": 10},
        "fleet": {"count": k},
        "clouds": {"model": clouds, "cells": [[1, 1]], "count": 2, "shadow_fraction": 0.2},
        "observation": obs,
        "episode": {"max_steps": max_steps},
    }
    data.update(sections)
    return scenario_from_dict(data)
