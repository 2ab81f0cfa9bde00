"""Ray for the tests of farmcover.distributed: skipped where the farmcover[ray] extra is absent, except
where ``FARMCOVER_REQUIRE_RAY=1`` (CI) says it must be there, and then its absence fails."""

from __future__ import annotations

import os
from types import ModuleType

import pytest


def require_ray() -> ModuleType:
    """The ``ray`` module; skips the test without it, or fails it under ``FARMCOVER_REQUIRE_RAY=1``."""
    if os.environ.get("FARMCOVER_REQUIRE_RAY") == "1":
        import ray  # an ImportError here fails the test: CI installs the extra and runs these tests

        return ray
    return pytest.importorskip("ray", reason="the farmcover[ray] extra is not installed")
