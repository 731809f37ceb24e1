"""Error classes: every failure a user can act on is a :class:`YawqError`.

The CLI turns a ``YawqError`` into one line on stderr,
``yawq: error: <file>: <problem>``, and exit code 2. Anything else is a bug.

File names are the user's, and may hold a newline or a terminal escape:
:func:`display_path` (and :func:`display_text` for any text that may quote
them) is how every path is shown, so an error stays one line and a report
stays valid.
"""

from __future__ import annotations

import re
from pathlib import Path

# C0 and C1 controls, DEL, line/paragraph separators, bidirectional overrides and
# isolates, and lone surrogates (the undecodable bytes of a non-UTF-8 file name)
_UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ud800-\udfff]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(m: re.Match[str]) -> str:
    ch = m.group()
    code = ord(ch)
    if ch in _NAMED:
        return _NAMED[ch]
    if 0xDC80 <= code <= 0xDCFF:  # surrogateescape: the original byte
        return f"\\x{code - 0xDC00:02x}"
    return f"\\x{code:02x}" if code <= 0xFF else f"\\u{code:04x}"


def display_text(text: str) -> str:
    """``text`` on one line, printable: control characters written as ``\\n``,
    ``\\x1b``, ``\\u202e`` (a backslash itself is left as it is)."""
    return _UNSAFE.sub(_escape, text)


def display_path(path: str | Path) -> str:
    """A path as yawq prints it everywhere (errors, warnings, reports, JUnit)."""
    return display_text(str(path))


#: the problem reported for a MemoryError anywhere in a run (exit 2, never "damage"
#: nor an internal error: the input may be fine, the machine or its limit too small)
OUT_OF_MEMORY = "out of memory (the machine, or this process's memory limit, gave too little)"


class YawqError(Exception):
    """A problem with the user's input or options (exit code 2)."""

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        self.problem = message
        text = message if self.path is None else f"{self.path}: {message}"
        super().__init__(display_text(text))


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


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived (raised by the handlers :mod:`yawq.entry` installs).

    A ``BaseException``, so ``except Exception`` does not swallow it while clean-up
    code (``finally``, ``except BaseException``) still runs; the exit code is
    ``128 + signum`` (130, 143).
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signum)

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


_pending: list[int] = []  # signals received (set by the handlers, never cleared)


def note_signal(signum: int) -> Interrupted:
    """Record a signal and return the exception to raise for it."""
    _pending.append(signum)
    return Interrupted(signum)


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` again if a signal came and its exception was lost.

    Some library code swallows any exception raised at a bad moment (pyarrow's
    lazy pandas import does), so yawq checks at its own checkpoints: before each
    log, before renaming outputs into place, and before reporting a failure.
    """
    if _pending:
        raise Interrupted(_pending[0])


def short(exc: BaseException, limit: int = 200) -> str:
    """A library's exception as one line of at most ``limit`` characters."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."
