"""Atomic outputs: every file is staged as a hidden temporary beside its target and
renamed into place only when all of a run's outputs are complete, so a failed or
killed run leaves no partial file, and no output may replace an input.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import signal
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from ..errors import InputError, UsageError, raise_if_interrupted

Writer = Callable[[Path], object]  # its return value is ignored


_UMASK = os.umask(0)


os.umask(_UMASK)


@contextlib.contextmanager
def atomic_outputs(inputs: list[str]) -> Iterator[Callable[[Path, Writer], None]]:
    """Stage outputs as temporary files; rename them all into place on success.

    ``add(path, writer)`` calls ``writer(tmp_path)``. If anything fails, every
    temporary file is removed and no target is touched.
    """
    protected = {_real(p) for p in inputs if p != "-"}
    staged: list[tuple[Path, Path]] = []

    def add(target: Path, writer: Writer) -> None:
        if _real(str(target)) in protected:
            raise UsageError(f"refusing to overwrite the input file {target}")
        if target.is_dir():
            raise InputError("cannot write output (it is a folder, not a file)", target)
        folder = target.parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
            _sweep_stale(target)
            _OWN_FOLDERS.add(folder)  # before the file exists: a signal may come at any time
            fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(target), suffix=".tmp", dir=folder)
            staged.append((Path(tmp), target))
            os.close(fd)
            os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs are ordinary files
        except OSError as exc:
            why = "it is a file, not a folder" if folder.is_file() else exc.strerror
            raise InputError(f"cannot write output folder ({why})", folder) from None
        try:
            writer(Path(tmp))
        except OSError as exc:
            raise InputError(f"cannot write output ({exc.strerror})", target) from None

    try:
        yield add
        raise_if_interrupted()
        with _signals_held():  # all renames or, if a signal came first, none
            for tmp, target in staged:
                try:
                    os.replace(tmp, target)
                except OSError as exc:
                    raise InputError(f"cannot write output ({exc.strerror})", target) from None
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                tmp.unlink()
        raise


#: folders this process has made temporary files in (for :func:`remove_own_temporaries`)
_OWN_FOLDERS: set[Path] = set()


_HELD = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM") if hasattr(signal, n))


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Defer SIGINT and SIGTERM while a run's outputs are renamed into place, so a
    signal gives all the renames or none (blocking the signal in this thread is
    not enough: the kernel hands it to another thread, e.g. Arrow's)."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set (and only run) in the main thread
        return
    got: list[int] = []
    old = {s: signal.getsignal(s) for s in _HELD}
    held = [s for s, h in old.items() if callable(h)]
    for s in held:
        signal.signal(s, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        for s in held:
            signal.signal(s, old[s])
        if got:
            handler = old[got[0]]
            assert callable(handler)
            handler(got[0], None)  # now: raises Interrupted (or KeyboardInterrupt)


def remove_own_temporaries() -> list[Path]:
    """Remove every temporary output this process still has (after a signal).

    ``atomic_outputs`` removes its own on the way out; this also catches a file
    whose creation a signal interrupted before it was recorded."""
    removed: list[Path] = []
    pattern = re.compile(rf"\..+\.{re.escape(_HOST)}-{os.getpid()}\.[a-z0-9_]+\.tmp")
    for folder in list(_OWN_FOLDERS):
        try:
            entries = list(os.scandir(folder))
        except OSError:
            continue
        for entry in entries:
            if pattern.fullmatch(entry.name):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
    return removed


def check_output_file(path: str | Path, inputs: Sequence[str] = ()) -> None:
    """Fail fast, before any work, if ``path`` (e.g. ``--junit``) cannot be written:
    it is a folder, an input, or below a file or a folder that cannot be written."""
    target = Path(path)
    if target.is_dir():
        raise UsageError("cannot write output (it is a folder, not a file)", target)
    if _real(str(target)) in {_real(p) for p in inputs if p != "-"}:
        raise UsageError(f"refusing to overwrite the input file {target}")
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent  # it will be made; what exists must be a writable folder
    if not folder.is_dir():
        raise UsageError("cannot write output folder (it is a file, not a folder)", folder)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError("cannot write output folder (permission denied)", folder)


_HOST = re.sub(r"[^A-Za-z0-9_]", "_", socket.gethostname() or "host")[:40]


_TEMP = re.compile(r"\.(?P<host>[A-Za-z0-9_]+)-(?P<pid>\d+)\.[a-z0-9_]+\.tmp")


STALE_AFTER_S = 60.0  # never touch a temporary file younger than this


#: the longest file name (bytes) most file systems take (ext4, XFS, btrfs, APFS, NTFS)
NAME_MAX = 255
#: what mkstemp adds after the prefix: 8 random characters and the ".tmp" suffix
_RANDOM_AND_SUFFIX = 8 + len(".tmp")
#: a shortened name part keeps this many hex digits of the SHA-256 of the whole name
_HASH_DIGITS = 12
#: room kept for the process id in a temporary name (Linux's pid_max is at most 4194304)
_PID_DIGITS = 7


def _temp_head(name: str) -> str:
    """The name part of a target's temporary files, ``.<name>``: the whole name, or,
    when ``.<name>.<host>-<pid>.<random>.tmp`` would be longer than
    :data:`NAME_MAX` bytes (a 240-character log name), the name cut short and a
    hash of all of it (``.<first part>~<hash>``), so the temporary name fits while
    it still identifies the target, the host and the process (for
    :func:`_sweep_stale` and :func:`remove_own_temporaries`)."""
    tail = len(f".{_HOST}-{_PID_DIGITS * '9'}.") + _RANDOM_AND_SUFFIX
    head = f".{name}"
    if len(os.fsencode(head)) + tail <= NAME_MAX:
        return head
    digest = hashlib.sha256(os.fsencode(name)).hexdigest()[:_HASH_DIGITS]
    budget = NAME_MAX - tail - len(f"~{digest}")
    kept, size = [], 0
    for ch in head:  # whole characters (at most 255), never half a UTF-8 sequence
        size += len(os.fsencode(ch))
        if size > budget:
            break
        kept.append(ch)
    return f"{''.join(kept)}~{digest}"


def _temp_prefix(target: Path) -> str:
    return f"{_temp_head(target.name)}.{_HOST}-{os.getpid()}."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (OverflowError, OSError):
        return True  # another user's process (EPERM), or cannot tell: keep its file
    return True


def _sweep_stale(target: Path) -> None:
    """Remove temporary files of ``target`` left by dead yawq runs on this host.

    A file is removed only when its name says it was made on this host by a
    process that no longer exists and it has not been modified for
    ``STALE_AFTER_S`` seconds; anything else (other hosts on a shared folder,
    live runs, unreadable names) is left alone. Not on Windows, where probing
    a process with ``os.kill`` would terminate it.
    """
    if sys.platform == "win32":
        return
    head = _temp_head(target.name)
    try:
        entries = [e for e in os.scandir(target.parent) if e.name.startswith(head)]
    except OSError:
        return
    now = time.time()
    for entry in entries:
        m = _TEMP.fullmatch(entry.name[len(head) :])
        if m is None or m["host"] != _HOST or int(m["pid"]) == os.getpid():
            continue
        with contextlib.suppress(OSError):
            if now - entry.stat(follow_symlinks=False).st_mtime < STALE_AFTER_S:
                continue
            if not _pid_alive(int(m["pid"])):
                os.unlink(entry.path)


def _real(path: str) -> str:
    return os.path.realpath(os.path.abspath(path))


def write_any(path: Path, content: bytes | str) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, "utf-8")
