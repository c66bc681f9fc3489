"""Exceptions with messages meant for users (the CLI prints them without a traceback)."""

from __future__ import annotations


class FibredynError(Exception):
    """Base class of fibredyn's user-facing errors."""


class ConfigError(FibredynError, ValueError):
    """Invalid input: the message names the field, the value and what is allowed."""


class InstabilityError(FibredynError, RuntimeError):
    """The explicit run went unstable. ``diagnosis`` holds step, time, element or
    node and the quantity that grew; ``result`` (if set) the history up to then."""

    def __init__(self, message: str, diagnosis: dict | None = None) -> None:
        super().__init__(message)
        self.diagnosis = diagnosis or {}
        self.result: object = None
