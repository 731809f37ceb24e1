"""The ``yawq`` program's entry point (console script and ``python -m yawq``).

Signal handlers go in first, before the heavy imports (numpy, pyarrow, typer
take about half a second): SIGINT and SIGTERM raise
:class:`~yawq.errors.Interrupted` wherever the program is, so temporary
outputs are removed on the way out (``except BaseException`` in the writers),
worker processes are stopped, and the program exits 130 (SIGINT) or 143
(SIGTERM) with one line ``yawq: interrupted``: no traceback, never click's
"Aborted!" with exit 1, and never a signal swallowed by a library.

When the reader of standard output goes away (``yawq analyse logs/ --json |
head -1``) the program stops quietly with exit code 141 (128 + SIGPIPE, what a
shell shows for ``yes | head -1``), its temporary outputs removed and workers
stopped like after a signal; a standard output that cannot be written (``>
/dev/full``) is the one-line error ``cannot write standard output: ...``, exit 2
(:mod:`yawq.cli`), also when it is found only by the last flush before exit.

This module imports only the standard library and :mod:`yawq.errors`.
"""

from __future__ import annotations

import os
import signal
import sys
from types import FrameType

from .errors import Interrupted, note_signal, raise_if_interrupted

SIGNALS = tuple(s for s in (signal.SIGINT, getattr(signal, "SIGTERM", None)) if s is not None)


def _raise(signum: int, frame: FrameType | None) -> None:
    raise note_signal(signum)


def _exit_now(signum: int, frame: FrameType | None) -> None:
    """After the work (interpreter shutdown): nothing to clean, no traceback."""
    _say_interrupted()
    os._exit(128 + signum)


def _say_interrupted() -> None:
    try:
        sys.stderr.write("yawq: interrupted\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass


#: the exit code when the reader of standard output has gone: 128 + SIGPIPE
EXIT_BROKEN_PIPE = 141


def discard_stream(stream: object) -> None:
    """Point ``stream``'s file descriptor at the null device, so that what is still
    buffered for it, and the flush at interpreter exit, cannot fail again (no
    "Exception ignored" lines). Nothing for a stream without one (a test's capture)."""
    try:
        fd = stream.fileno()  # type: ignore[attr-defined]
    except (AttributeError, OSError, ValueError):
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, fd)
    finally:
        os.close(null)


def _flushed(code: int | str | None) -> int | str | None:
    """Flush standard output while a failure can still be reported: the exit code,
    or 141 (reader gone) / 2 (cannot write) if the last flush fails."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        discard_stream(sys.stdout)
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        discard_stream(sys.stdout)
        try:
            sys.stderr.write(f"yawq: error: cannot write standard output: {exc.strerror}\n")
            sys.stderr.flush()
        except (OSError, ValueError):
            pass
        return 2
    except (AttributeError, ValueError):  # no standard output, or closed
        pass
    return code


def install_handlers() -> None:
    """SIGINT and SIGTERM raise :class:`Interrupted` (an ignored SIGINT, as for a
    background job, stays ignored)."""
    for sig in SIGNALS:
        if sig == signal.SIGINT and signal.getsignal(sig) is signal.SIG_IGN:
            continue
        signal.signal(sig, _raise)


def _ignore_signals() -> None:
    """While cleaning up after the first signal, further ones wait (clean-up is short)."""
    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


def clean_up() -> None:
    """Stop worker processes and remove this process's temporary outputs."""
    if "multiprocessing" in sys.modules:
        import multiprocessing

        children = multiprocessing.active_children()
        for child in children:
            child.terminate()  # a worker's own handler removes its temporary files
        for child in children:
            child.join(10)
            if child.is_alive():
                child.kill()
                child.join(5)
    writers = sys.modules.get("yawq.outputs.atomic")
    if writers is not None:
        writers.remove_own_temporaries()


#: the BLAS thread count the command sets (unless the environment already does)
BLAS_THREADS = {"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def single_threaded_blas() -> None:
    """One BLAS thread, before numpy is imported (it reads the variables then).

    The only large matrix products are the low-pass's blocks (``yawq.filters``):
    on 2 cores, OpenBLAS's own threads made them 2-3 times slower and their time
    vary tenfold while anything else ran, and ``--jobs N`` workers each start
    their own. A value already in the environment stands; the variables are
    inherited by the workers."""
    if "numpy" not in sys.modules:
        for name, value in BLAS_THREADS.items():
            os.environ.setdefault(name, value)


def debug_first(args: list[str]) -> list[str]:
    """``--debug`` anywhere before ``--``: it is the command line's own option (before the
    subcommand), and after it click would refuse it."""
    end = args.index("--") if "--" in args else len(args)
    if "--debug" not in args[:end]:
        return args
    rest = [a for i, a in enumerate(args) if not (a == "--debug" and i < end)]
    return ["--debug", *rest]


def entry(argv: list[str] | None = None) -> None:
    """Run the ``yawq`` command line; exit codes 0, 1, 2, and 130 / 143 on a signal."""
    install_handlers()
    single_threaded_blas()
    code: int | str | None = 0
    try:
        try:
            from .cli import app

            try:
                app(args=debug_first(sys.argv[1:] if argv is None else argv), prog_name="yawq")
            finally:
                raise_if_interrupted()  # a signal whose exception some library swallowed
        except KeyboardInterrupt:  # raised by something else than our handler
            raise Interrupted(signal.SIGINT) from None
    except Interrupted as exc:
        _ignore_signals()
        clean_up()
        _say_interrupted()
        code = exc.exit_code
    except BrokenPipeError:  # the reader of standard output has gone, outside yawq.cli
        clean_up()
        discard_stream(sys.stdout)
        discard_stream(sys.stderr)
        code = EXIT_BROKEN_PIPE
    except SystemExit as exc:
        code = exc.code
        for sig in SIGNALS:
            if signal.getsignal(sig) is _raise:
                signal.signal(sig, _exit_now)
    sys.exit(_flushed(code))
