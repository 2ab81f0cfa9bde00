"""farmcover: plan and learn multi-drone coverage of farm fields under drifting cloud shadows."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
