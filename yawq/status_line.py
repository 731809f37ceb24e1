"""One line on a terminal saying what ``yawq analyse`` is doing: the stage of each log
in work (``reading``, ``measures``, ``writing run.yawq.mcap``, ... from
:mod:`yawq.progress`) and, with many logs, how many are done.

The line is redrawn in place (carriage return, erase to the end of the line) at most
:data:`RATE` times a second, by the caller's thread when a stage starts and by a
ticker thread in between (the seconds go on while a stage runs); :meth:`StatusLine.paused`
erases it while the caller prints, :meth:`StatusLine.close` for good. Only for a
terminal: :func:`status_line` gives None for anything else (a pipe, a file, CI logs).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import threading
import time
from collections.abc import Iterator
from typing import TextIO

#: redraws per second at most
RATE = 4.0
ERASE = "\r\x1b[K"

#: held while the line is written: a fork (a ``--jobs`` worker starting) waits for the
#: write to end, so no child starts with the stream's buffer locked mid-write
_WRITING = threading.Lock()
if hasattr(os, "register_at_fork"):  # POSIX (Windows does not fork)
    os.register_at_fork(
        before=_WRITING.acquire, after_in_parent=_WRITING.release, after_in_child=_WRITING.release
    )


class StatusLine:
    """The status line of a run of ``total`` logs on ``stream`` (a terminal)."""

    def __init__(self, stream: TextIO, total: int = 1) -> None:
        self.stream = stream
        self.total = total
        self.done = 0
        #: worker → (log name, stage, when the log started)
        self.work: dict[int, tuple[str, str, float]] = {}
        self._lock = threading.RLock()
        self._shown = ""  # the text on screen ("": nothing)
        self._drawn_at = -1.0
        self._held = False
        self._closed = False
        self._tick = threading.Event()
        self._ticker = threading.Thread(target=self._run, name="yawq-status", daemon=True)
        self._ticker.start()

    def stage(self, worker: int, path: str | None, stage: str | None) -> None:
        """``worker`` started ``stage`` of the log at ``path`` (None, None: it is idle)."""
        with self._lock:
            if path is None or stage is None:
                self.work.pop(worker, None)
            else:
                name = os.path.basename(path.rstrip("/")) or path
                old = self.work.get(worker)
                started = old[2] if old is not None and old[0] == name else time.monotonic()
                self.work[worker] = (name, stage, started)
            self._draw()

    def finished(self) -> None:
        """One more log is done (its report came)."""
        with self._lock:
            self.done += 1
            self._draw()

    def text(self) -> str:
        """What the line says now."""
        now = time.monotonic()
        parts = [f"{name}: {stage} ({now - t0:.0f} s)" for name, stage, t0 in self.work.values()]
        if self.total > 1:
            parts.insert(0, f"{self.done}/{self.total} logs")
        return "yawq: " + "; ".join(parts) if parts else ""

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """The line erased, and not drawn, while the caller prints."""
        with self._lock:
            self._erase()
            self._held = True
        try:
            yield
        finally:
            with self._lock:
                self._held = False

    def close(self) -> None:
        """Erase the line and stop drawing it."""
        with self._lock:
            self._erase()
            self._closed = True
        self._tick.set()
        self._ticker.join(1.0)

    def _draw(self) -> None:
        if self._held or self._closed:
            return
        now = time.monotonic()
        if now - self._drawn_at < 1.0 / RATE:
            return  # the ticker draws it
        text = self.text()
        width = self._width()
        if len(text) >= width:  # a wrapped line would not be erased by \r
            text = text[: max(0, width - 2)] + "…"
        if text == self._shown:
            return
        self._drawn_at = now
        self._write((ERASE + text) if text else ERASE)
        self._shown = text

    def _width(self) -> int:
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (OSError, ValueError, AttributeError):
            columns = 0
        return columns or shutil.get_terminal_size((80, 24)).columns  # 0: not known

    def _erase(self) -> None:
        if self._shown:
            self._write(ERASE)
            self._shown = ""

    def _write(self, text: str) -> None:
        try:
            with _WRITING:
                self.stream.write(text)
                self.stream.flush()
        except (OSError, ValueError):  # the terminal has gone: stop drawing
            self._closed = True

    def _run(self) -> None:
        while not self._tick.wait(1.0 / RATE):
            with self._lock:
                self._draw()


def status_line(stream: TextIO, quiet: bool = False) -> StatusLine | None:
    """A status line on ``stream`` when it is a terminal that can erase a line (not
    ``TERM=dumb``) and the run is not ``quiet``; else None: nothing is drawn."""
    if quiet or os.environ.get("TERM") == "dumb":
        return None
    try:
        if not stream.isatty():
            return None
    except (AttributeError, ValueError):
        return None
    return StatusLine(stream)
