"""The logs a command line names: paths, globs and folders expanded
(:func:`expand_inputs`), standard input (:func:`read_stdin`), and a distinct
output name per log (:func:`output_stems`).
"""

from __future__ import annotations

import glob
import os
import re
import stat
import sys
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from ..errors import InputError, YawqError, display_path
from ..io.mapping import ChannelMap, parse_channel_map
from ..io.memory import out_of_memory
from ..io.readers import claimed_folder, folder_suffixes, is_table_run
from ..io.tabular import TEXT_PREFIX, refuse_binary
from ..outputs.files import output_stem
from .settings import sidecar

#: yawq's own outputs, skipped in a folder (the logs' endings: io.readers.folder_suffixes)
OUTPUT_ENDINGS = (".yawq.parquet", ".yawq.mcap", ".summary.json", ".summary.md")

Warn = Callable[[str], None]


def _is_regular(path: str | Path) -> bool:
    """A regular file (after symlinks): not a FIFO, socket or device, whose read may
    block forever or never end."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return True  # a dangling link or a race: reading it reports the problem


def _skip(path: str, warn: Warn | None) -> None:
    if warn is not None:
        warn(f"{display_path(path)}: not a regular file, skipped")


def _table_run(p: Path, cmap: ChannelMap | None) -> bool:
    """A folder holding files that the map (else its sidecar's map) names: one run of tables."""
    if cmap is None:
        try:
            side = sidecar(str(p))
            if side is None or not side.channels:
                return False
            cmap = parse_channel_map(side.channels, side.align, side.path)
        except YawqError:
            return False  # reported when the folder's logs are read
    return is_table_run(p, cmap)


def _folder_logs(
    folder: Path, warn: Warn | None = None, cmap: ChannelMap | None = None
) -> list[str]:
    found: list[str] = []
    suffixes = folder_suffixes()
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        if here != folder and (claimed_folder(here) is not None or _table_run(here, cmap)):
            found.append(str(here))
            dirs[:] = []
            continue
        dirs.sort()
        for name in sorted(files):
            if name.endswith(OUTPUT_ENDINGS) or name.startswith("."):
                continue
            if name.lower().endswith(suffixes):  # (a folder a format claims is one log)
                if _is_regular(here / name):
                    found.append(str(here / name))
                else:
                    _skip(str(here / name), warn)
    return sorted(found)


def expand_inputs(
    args: list[str], warn: Warn | None = None, cmap: ChannelMap | None = None
) -> list[str]:
    """Paths, globs and folders → the logs to analyse, in order, without repeats.

    A folder that is a ROS 2 bag is one log; any other folder contributes
    every log file below it (yawq's own outputs skipped); so is a folder holding
    files that the map ``cmap`` (else the folder's sidecar map) names by ``file``
    (a run of several tables). A glob that
    matches nothing, or a missing path, is kept so that it is reported.
    A FIFO, socket or device found in a folder or by a glob is skipped, and
    ``warn`` is told (``<path>: not a regular file, skipped``); one named
    directly is kept, and reading it is an error (:func:`check_readable`).
    """
    out: list[str] = []
    for arg in args:
        p = Path(arg)
        if (
            arg == "-"
            or p.is_file()
            or (p.is_dir() and (claimed_folder(p) is not None or _table_run(p, cmap)))
        ):
            out.append(arg)
        elif p.is_dir():
            logs = _folder_logs(p, warn, cmap)
            out.extend(logs if logs else [arg])  # an empty folder is reported as such
        elif glob.has_magic(arg):
            matches = sorted(glob.glob(arg, recursive=True))
            kept = [m for m in matches if os.path.isdir(m) or _is_regular(m)]
            for m in matches:
                if m not in kept:
                    _skip(m, warn)
            out.extend(kept if kept else [arg])
        else:
            out.append(arg)
    return list(dict.fromkeys(out))  # in order, without repeats


def check_readable(path: str) -> None:
    """A log named on the command line that is a FIFO, socket or device is an
    error (it could block forever); ``-`` reads standard input."""
    if path != "-" and os.path.exists(path) and not os.path.isdir(path) and not _is_regular(path):
        raise InputError("not a regular file (a FIFO, socket or device); use - for a pipe", path)


def read_stdin(fmt: str | None = None) -> bytes:
    """All of standard input, for ``-``; closed standard input is an input error. For
    ``fmt`` csv, binary data is refused from the first bytes (those buffered), before
    the rest is read; running out of memory is an error of its own."""
    stream = sys.stdin
    if stream is None:
        raise InputError("standard input is closed", "-")
    try:
        buffer = getattr(stream, "buffer", None)
        peek = getattr(buffer, "peek", None)
        if fmt == "csv" and peek is not None:
            refuse_binary(peek(TEXT_PREFIX)[:TEXT_PREFIX], "-")
        with out_of_memory("-"):
            data = buffer.read() if buffer is not None else stream.read().encode()
    except (OSError, ValueError) as exc:  # ValueError: a closed file object
        why = getattr(exc, "strerror", None) or "closed"
        raise InputError(f"cannot read standard input ({why})", "-") from None
    return data  # empty: the reader says "file is empty", as for a file


def output_stems(paths: list[str]) -> dict[str, str]:
    """A distinct, deterministic output stem per log (names compared ignoring case).

    * ``run.csv`` → ``run`` when no other log of the call has the stem ``run``;
    * logs sharing a stem get their path relative to the deepest folder holding
      all of them, ``/`` → ``__``, suffix dropped (``a/run.csv`` → ``a__run``), or
      kept where that is still shared (``run.csv``, ``run.parquet`` →
      ``run.csv``, ``run.parquet``);
    * a name so made that is already taken (a log really named ``a__run.csv``)
      gets ``~2``, ``~3``, ... in input order.
    """
    plain = {p: output_stem(p) for p in paths}
    count = Counter(s.casefold() for s in plain.values())
    stems = {p: s for p, s in plain.items() if count[s.casefold()] == 1}
    taken = {s.casefold() for s in stems.values()}
    groups: dict[str, list[str]] = {}
    for p, s in plain.items():
        if count[s.casefold()] > 1:
            groups.setdefault(s.casefold(), []).append(p)
    derived: dict[str, str] = {}
    for group in groups.values():
        derived.update(_relative_names(group))
    for p in paths:
        if p not in derived:
            continue
        name, n = derived[p], 1
        while (name if n == 1 else f"{name}~{n}").casefold() in taken:
            n += 1
        stems[p] = name if n == 1 else f"{name}~{n}"
        taken.add(stems[p].casefold())
    return stems


def _relative_names(group: list[str]) -> dict[str, str]:
    real = {p: os.path.abspath(p.rstrip("/\\") or p) for p in group}
    try:
        base = os.path.commonpath([os.path.dirname(r) for r in real.values()])
        rel = {p: os.path.relpath(r, base) for p, r in real.items()}
    except ValueError:  # Windows: different drives
        rel = {p: r.replace(":", "") for p, r in real.items()}
    flat = {p: re.sub(r"[\\/]+", "__", r.replace(os.sep, "/")) for p, r in rel.items()}
    names = {p: output_stem(f) for p, f in flat.items()}
    count = Counter(n.casefold() for n in names.values())
    return {p: (flat[p] if count[n.casefold()] > 1 else n) for p, n in names.items()}
