"""Fixtures of the field-import tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., tuple[int, str, str]]:
    """Run ``farmcover`` in-process; returns ``(exit code, stdout, stderr)``."""
    from farmcover.cli.app import main

    def run(*args: str) -> tuple[int, str, str]:
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err

    return run
