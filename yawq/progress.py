"""Stage reports of one log's run: the reader, the pipeline and the writers call
``progress(stage)`` as each stage starts (:data:`STAGES`), so that a caller can show
where a long run is. Plain callbacks: nothing here draws, imports a terminal library
or crosses processes (``yawq analyse`` does that, :mod:`yawq.status_line` and
:mod:`yawq.app.parallel`)."""

from __future__ import annotations

from collections.abc import Callable

#: ``progress(stage)``: called as a stage starts
Progress = Callable[[str], None]

#: the stages of one log, in order ("writing" is followed by the file's name)
STAGES = (
    "reading", "conditioning", "measures", "segments", "events", "summary", "figure", "writing"
)  # fmt: skip


def quiet(stage: str) -> None:
    """The progress callback that reports nowhere."""
