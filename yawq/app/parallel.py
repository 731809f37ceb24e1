"""Many logs at once: in order, in local processes (``--jobs``) or on a Dask cluster
(``--scheduler``), the logs grouped into tasks (:func:`task_chunks`). A
:class:`Runner` is the one place that checks ``--jobs`` and tunes the process's
memory allocators; the workers ignore SIGINT (the main process stops them) and
remove their temporary files on SIGTERM.
"""

from __future__ import annotations

import contextlib
import functools
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from types import FrameType
from typing import Any

from ..errors import Interrupted, UsageError, note_signal
from ..outputs.atomic import remove_own_temporaries
from .inputs import output_stems
from .run import LogReport, process
from .settings import Prepared


@dataclass(frozen=True)
class Runner:
    """How a command runs its logs: ``jobs`` local processes, or a Dask cluster at
    ``scheduler``. Making one checks ``--jobs`` and tunes this process's memory
    allocators (once per process: :func:`tune_allocators`)."""

    jobs: int = 1
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.jobs < 1:
            raise UsageError("--jobs must be at least 1")
        tune_allocators()

    def reports(
        self, paths: list[str], prep: Prepared, progress: LogProgress | None = None
    ) -> Iterator[LogReport]:
        """:func:`run_many` of ``paths`` with this runner's processes or cluster."""
        return run_many(paths, prep, self.jobs, self.scheduler, progress)


def prefer_jemalloc() -> None:
    """Use Arrow's jemalloc memory pool where the pyarrow build has one.

    Decoding Parquet with it is about twice as fast as with the default
    mimalloc pool on Linux (10 M rows × 9 columns: ~0.8 s against ~1.8 s,
    measured with benchmarks/bench.py's data). The CLI calls this once per
    process (through :class:`Runner`); the library leaves the process-wide pool alone. An explicit
    ``ARROW_DEFAULT_MEMORY_POOL`` in the environment wins.
    """
    if os.environ.get("ARROW_DEFAULT_MEMORY_POOL"):
        return
    import pyarrow as pa

    # not built in (e.g. Windows wheels): keep the default
    with contextlib.suppress(NotImplementedError, pa.ArrowException):
        pa.set_memory_pool(pa.jemalloc_memory_pool())


#: glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def keep_freed_memory() -> bool:
    """Let glibc's malloc reuse freed large blocks instead of returning them to
    the system; True if it took the setting.

    numpy allocates each array of a long log (80 MB at 10 M samples) with
    malloc, and glibc serves blocks above 32 MB with a fresh ``mmap`` and
    unmaps them on free, so every temporary costs its page faults again: on
    this project's 2-core test machine faulting in fresh pages made about
    half of the analysis time at 10 M rows (benchmarks/stages.py). With both
    thresholds at 1-2 GiB the blocks stay in the heap and are reused; the peak
    resident memory is the same high-water mark. Linux with glibc only; an
    explicit ``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_`` or
    ``GLIBC_TUNABLES`` in the environment wins.
    """
    if not sys.platform.startswith("linux") or any(
        k in os.environ
        for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES")
    ):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(
            libc.mallopt(_M_MMAP_THRESHOLD, 1 << 30) and libc.mallopt(_M_TRIM_THRESHOLD, 1 << 31)
        )
    except (OSError, AttributeError):  # not glibc (musl has no libc.so.6 / mallopt)
        return False


_tuned = False


def tune_allocators() -> None:
    """Once per ``yawq`` process (and per worker; later calls do nothing):
    :func:`prefer_jemalloc` and :func:`keep_freed_memory`. The library leaves both alone."""
    global _tuned
    if _tuned:
        return
    _tuned = True
    prefer_jemalloc()
    keep_freed_memory()


#: ``progress(worker, path, stage)`` in the main process: ``worker`` (0 in process, else
#: the worker's process id) started ``stage`` of the log at ``path``; (worker, None,
#: None): that worker finished its log
LogProgress = Callable[[int, str | None, str | None], None]

#: a worker sends a stage to the main process at most this often [s] (a stage that
#: comes sooner after the last one sent is not sent: small logs report little)
SEND_INTERVAL_S = 0.2


def run_many(
    paths: list[str],
    prep: Prepared,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: LogProgress | None = None,
) -> Iterator[LogReport]:
    """Reports for ``paths`` in input order; ``jobs > 1`` uses that many local
    processes, ``scheduler`` a Dask distributed cluster (its address).

    Each log is analysed independently and deterministically, so results do
    not depend on ``jobs`` or the cluster. One bad log does not stop the others.
    ``progress`` hears the stage of each log (:data:`LogProgress`; worker processes
    send theirs through a queue, throttled; not from a Dask cluster).
    """
    stems = output_stems(paths)
    work = [(p, prep, stems[p]) for p in paths]
    if scheduler is not None:
        yield from _run_dask(work, scheduler)
        return
    if jobs <= 1 or len(paths) <= 1:
        for path, p, stem in work:
            say = None if progress is None else functools.partial(progress, 0, path)
            rep = process(path, p, stem, None, say)
            if progress is not None:
                progress(0, None, None)  # idle before the caller prints the report
            yield rep
        return
    queue: Any = None
    listener = None
    if progress is not None:
        queue = multiprocessing.get_context().Queue()
        listener = threading.Thread(target=_listen, args=(queue, progress), daemon=True)
        listener.start()
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init, initargs=(queue,))
    try:
        for reports in pool.map(_worker_chunk, task_chunks(work, jobs)):
            yield from reports
    except BaseException:  # a signal (or the caller stopped): stop the workers now
        stop_workers(pool)
        raise
    finally:
        if listener is not None:
            queue.put(None)
            listener.join(1.0)
    pool.shutdown()


def _listen(queue: Any, progress: LogProgress) -> None:
    """The main process's end of the workers' stage queue (until a None)."""
    while True:
        try:
            msg = queue.get()
        except (OSError, EOFError, ValueError):  # the queue broke with a stopped worker
            return
        if msg is None:
            return
        progress(*msg)


#: per-task overhead against load balance: a task takes consecutive logs up to this
#: many, and up to CHUNK_BYTES of input, and there are at least CHUNKS_PER_WORKER
#: tasks per worker; a log larger than CHUNK_BYTES (or a folder) is a task alone
CHUNK_LOGS = 16
CHUNK_BYTES = 4 << 20
CHUNKS_PER_WORKER = 4

Work = tuple[str, Prepared, str]


def task_chunks(work: list[Work], workers: int) -> list[list[Work]]:
    """``work`` cut into tasks of consecutive logs, in order: one process or Dask task
    per small log costs more than analysing it (a 2,000-row log takes ~15 ms; a task
    crossing processes ~1 ms locally, ~3 ms on Dask), so small logs go in groups."""
    most = max(1, min(CHUNK_LOGS, len(work) // max(1, CHUNKS_PER_WORKER * workers)))
    chunks: list[list[Work]] = []
    size = 0
    for item in work:
        try:
            n = os.stat(item[0]).st_size if os.path.isfile(item[0]) else CHUNK_BYTES + 1
        except OSError:
            n = 0  # reported when it is read
        if not chunks or len(chunks[-1]) >= most or size + n > CHUNK_BYTES:
            chunks.append([])
            size = 0
        chunks[-1].append(item)
        size += n
    return chunks


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and terminate the workers (SIGTERM: each removes
    its temporary files and exits), then reap them."""
    # ``_processes``: no public way to reach the workers before Python 3.14
    live = [p for p in (getattr(pool, "_processes", None) or {}).values() if p.is_alive()]
    pool.shutdown(wait=False, cancel_futures=True)
    for p in live:
        p.terminate()
    for p in live:
        p.join(10)
        if p.is_alive():
            p.kill()
            p.join(5)


_IN_TASK = False
#: a worker's queue of stages to the main process (None: nobody listens)
_STAGES: Any = None


def _worker_init(stages: Any = None) -> None:
    """A worker process: the main process alone handles SIGINT (it stops the
    workers); SIGTERM ends the current log with its temporary files removed;
    ``stages``: the queue its stages go to."""
    global _STAGES
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_signal)
    tune_allocators()  # spawned workers do not inherit the settings
    _STAGES = stages


class _Sender:
    """A worker's progress callback for one log: each stage put on the queue unless
    one was sent less than :data:`SEND_INTERVAL_S` ago (in this worker); :meth:`idle`
    tells the main process the log is done, if it heard of it."""

    last = -math.inf  # when this worker last sent

    def __init__(self, queue: Any, path: str) -> None:
        self.queue, self.path, self.sent = queue, path, False

    def __call__(self, stage: str) -> None:
        now = time.monotonic()
        if now - _Sender.last >= SEND_INTERVAL_S:
            _Sender.last = now
            self.sent = True
            self.queue.put((os.getpid(), self.path, stage))

    def idle(self) -> None:
        if self.sent:
            self.queue.put((os.getpid(), None, None))


def _worker_signal(signum: int, frame: FrameType | None) -> None:
    if _IN_TASK:
        raise note_signal(signum)  # unwinds through the writers' clean-up
    os._exit(128 + signum)  # idle: nothing to clean


def _worker_chunk(items: list[Work]) -> list[LogReport]:
    return [_worker_task(item) for item in items]


def _process_chunk(items: list[Work]) -> list[LogReport]:
    return [process(*item) for item in items]


def _worker_task(args: tuple[str, Prepared, str]) -> LogReport:
    global _IN_TASK
    _IN_TASK = True
    path, prep, stem = args
    sender = None if _STAGES is None else _Sender(_STAGES, path)
    try:
        return process(path, prep, stem, None, sender)
    except Interrupted as exc:
        remove_own_temporaries()
        os._exit(exc.exit_code)
    finally:
        _IN_TASK = False
        if sender is not None:
            sender.idle()


def _run_dask(work: list[tuple[str, Prepared, str]], scheduler: str) -> Iterator[LogReport]:
    """Per-log work on a Dask distributed cluster; results come back in input order.

    Workers need yawq installed and must see the logs and the output folder
    under the same paths (a shared file system).
    """
    try:
        import distributed
    except ImportError:
        raise UsageError("--scheduler needs Dask: pip install 'yawq[dask]'") from None
    connect: Any = distributed.Client  # untyped
    try:
        client = connect(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
    with client:
        threads = sum(client.nthreads().values()) or 1
        futures = client.map(_process_chunk, task_chunks(work, threads), pure=False)
        for fut in futures:
            yield from fut.result()
