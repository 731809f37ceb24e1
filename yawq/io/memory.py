"""Running out of memory while a log is read: an error of its own, never damage.

Readers take whatever a library raises on a damaged file for damage: they report
it, read what came before it, or try another path. A :class:`MemoryError` (also
pyarrow's ``ArrowMemoryError``) is no such thing: every broad ``except`` in
:mod:`yawq.io` lets it through (``except MemoryError: raise`` first), and
:func:`out_of_memory` around a reader's entry point makes it an
:class:`OutOfMemoryError` input error naming the file (exit 2). Nothing is analysed:
a log read half-way for want of memory would give a verdict on half the drive.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError

#: the problem, as the one error line says it
OUT_OF_MEMORY = (
    "out of memory while reading it; nothing was analysed (free memory, or raise the "
    "memory limit, e.g. ulimit -v)"
)


class OutOfMemoryError(InputError):
    """A log could not be read for want of memory (not a damaged log)."""


@contextmanager
def out_of_memory(path: str | Path) -> Iterator[None]:
    """A :class:`MemoryError` inside is raised as :class:`OutOfMemoryError` naming ``path``."""
    try:
        yield
    except MemoryError:
        raise OutOfMemoryError(OUT_OF_MEMORY, path) from None
