"""``yawq analyse``: everything it does before printing (:func:`analyse_logs`)."""

from __future__ import annotations

import functools
from collections.abc import Iterator

from ..errors import UsageError
from ..outputs.atomic import check_output_file
from .inputs import Warn, expand_inputs, read_stdin
from .parallel import LogProgress, Runner
from .run import LogReport, process
from .settings import RunConfig, prepare


def analyse_logs(
    config: RunConfig,
    logs: list[str],
    runner: Runner,
    junit: str | None = None,
    warn: Warn | None = None,
    progress: LogProgress | None = None,
) -> tuple[int, Iterator[LogReport]]:
    """Validate the options and files (fail fast, also for the JUnit target), expand
    the inputs, and return how many logs there are and their reports, in input order
    (``runner``: the processes or cluster that analyse them; the work is done as the
    reports are taken; ``progress`` hears each log's stages)."""
    prep = prepare(config)
    paths = expand_inputs(logs, warn, prep.channel_map)
    if junit:
        check_output_file(junit, paths)  # before any log is analysed
    if "-" not in paths:
        return len(paths), runner.reports(paths, prep, progress)
    if len(paths) > 1:
        raise UsageError("- (stdin) cannot be combined with other logs")
    if config.fmt not in ("csv", "parquet"):
        raise UsageError("reading a log from stdin (-) needs --format csv or parquet")
    data = read_stdin(config.fmt)
    say = None if progress is None else functools.partial(progress, 0, "stdin")
    rep = process("-", prep, "stdin", data, say)
    if progress is not None:
        progress(0, None, None)
    return 1, iter([rep])
