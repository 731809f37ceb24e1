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


def nearest(name: str, known: list[str] | tuple[str, ...]) -> str | None:
    """The known name closest to a misspelt ``name`` (None if nothing is close)."""
    import difflib

    found = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return found[0] if found else None


def check_keys(
    table: dict[str, object],
    known: list[str] | tuple[str, ...] | set[str],
    what: str,
    source: str | Path,
) -> None:
    """Raise an :class:`InputError` for the first key of ``table`` not in ``known``,
    naming it, the nearest valid key and all of them (``what`` says where, e.g.
    ``"section"`` or ``"key in [criteria]"``)."""
    names = sorted(known)
    for key in table:
        if key not in known:
            near = nearest(key, names)
            hint = f"did you mean '{near}'? " if near else ""
            raise InputError(f"unknown {what} '{key}' ({hint}known: {', '.join(names)})", source)
