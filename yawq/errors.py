"""Error classes: every failure a user can act on is a :class:`YawqError`.

The CLI turns a ``YawqError`` into one line on stderr,
``yawq: error: <file>: <problem>``, and exit code 2. Anything else is a bug.
"""

from __future__ import annotations

from pathlib import Path


class YawqError(Exception):
    """A problem with the user's input or options (exit code 2)."""

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        self.problem = message
        text = message if self.path is None else f"{self.path}: {message}"
        super().__init__(text)


class InputError(YawqError):
    """A log, vehicle, map or criteria file that cannot be used."""


class UsageError(YawqError):
    """Options that contradict each other or the input."""
