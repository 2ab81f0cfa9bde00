"""Errors raised for user mistakes.

Every error a user can cause is a :class:`FarmcoverError`; the CLI prints it as one line
``error: <message>`` and exits with status 2. Messages name the file, feature or key at fault.
"""

from __future__ import annotations


class FarmcoverError(Exception):
    """Base class of every error caused by user input."""


class ScenarioError(FarmcoverError):
    """A scenario file is missing, malformed or fails validation."""


class FieldImportError(FarmcoverError):
    """A field file cannot be read, repaired or projected."""


class LimitExceededError(FarmcoverError):
    """An input would exhaust memory or time; the message states the limit and how to raise it."""


class ModelLoadError(FarmcoverError):
    """A policy file cannot be loaded safely."""


class ExportError(FarmcoverError):
    """A mission cannot be exported."""


class PlanningError(FarmcoverError):
    """A coverage plan cannot be made (start outside the field, unknown planner, ...)."""
