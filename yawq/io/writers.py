"""Writers: the annotated Parquet file, the summary JSON and Markdown, and
canonical logs (for simulated runs and sample logs).

Every output is written to a temporary file in the target folder and renamed
into place only when all outputs of a run are complete, so a failed or
killed run leaves no partial file, and no output may replace an input.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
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
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ..channels import REGISTRY
from ..errors import InputError, UsageError, raise_if_interrupted
from ..measures import STATES, UNDEFINED
from ..pipeline import Result
from ..report import markdown, settings, summary_json
from ..signals import Signals
from ..summary import Summary
from .tabular import META_MAP, META_RENAMED, META_VEHICLE, RESERVED_COLUMNS, free_name

Writer = Callable[[Path], object]  # its return value is ignored
_UMASK = os.umask(0)
os.umask(_UMASK)


def output_stem(source: str) -> str:
    """``run.csv`` → ``run``, ``logs/run_ros2/`` → ``run_ros2``, ``-`` → ``stdin``."""
    if source == "-":
        return "stdin"
    p = Path(source.rstrip("/\\"))
    return p.stem if p.suffix else p.name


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


# Temporary outputs are named ``.<target>.<host>-<pid>.<random>.tmp`` so that a
# later run can tell the leftovers of a killed run (SIGKILL runs no clean-up)
# from the live temporary files of a concurrent one.
_HOST = re.sub(r"[^A-Za-z0-9_]", "_", socket.gethostname() or "host")[:40]
_TEMP = re.compile(r"\.(?P<host>[A-Za-z0-9_]+)-(?P<pid>\d+)\.[a-z0-9_]+\.tmp")
STALE_AFTER_S = 60.0  # never touch a temporary file younger than this


def _temp_prefix(target: Path) -> str:
    return f".{target.name}.{_HOST}-{os.getpid()}."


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
    head = f".{target.name}"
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


def _meta(obj: dict[str, Any]) -> dict[bytes, bytes]:
    return {
        k.encode(): (v if isinstance(v, str) else json.dumps(v)).encode() for k, v in obj.items()
    }


#: Parquet metadata key linking an annotated file to the summary JSON written with it
META_SUMMARY_SHA256 = "yawq.summary_sha256"


def annotated_table(result: Result, summary_sha256: str | None = None) -> pa.Table:
    """Every input channel plus eps_d, eps_n, q, q_s, q_reliable, state, segment.

    Input columns carried through under a name yawq writes itself (a canonical
    channel or one of :data:`~yawq.io.tabular.ANNOTATION_COLUMNS`) are renamed
    ``input_<name>`` (:func:`~yawq.io.tabular.free_name`); the metadata
    ``yawq.renamed_columns`` maps each new name to the input's.

    ``summary_sha256``: the SHA-256 (hex) of the summary JSON file written
    beside it, recorded as ``yawq.summary_sha256`` so that a reader can tell
    whether the two come from the same run."""
    sig = result.signals
    cols: dict[str, Any] = {"time": sig.time}
    cols.update(sig.channels)
    if result.forces.method != "logged":
        cols["fy_front"] = result.forces.front
        cols["fy_rear"] = result.forces.rear
    renamed = dict(sig.provenance.get("renamed_columns", {}))
    taken = set(cols) | set(sig.passthrough) | RESERVED_COLUMNS
    for name, values in sig.passthrough.items():
        if name in RESERVED_COLUMNS:  # not renamed by the reader (a library caller's Signals)
            new = free_name(name, taken)
            taken.add(new)
            renamed[new] = renamed.pop(name, name)
            name = new
        cols[name] = values
    undefined = np.isnan(result.q_s)
    # dictionary indices follow STATES: 0 under, 1 neutral, 2 over, 3 undefined
    state_idx = np.where(result.state == UNDEFINED, 3, result.state + 1).astype(np.int8)
    cols["eps_d"] = result.eps_d
    cols["eps_n"] = result.eps_n
    cols["q"] = result.q
    cols["q_s"] = pa.array(result.q_s, mask=undefined, type=pa.float64())
    cols["q_reliable"] = result.q_reliable
    cols["state"] = pa.DictionaryArray.from_arrays(pa.array(state_idx), pa.array(list(STATES)))
    cols["segment"] = result.segment.astype(np.int32)
    table = pa.table(cols)
    sett = settings(result)
    meta = {
        "yawq.settings": sett,
        META_VEHICLE: result.vehicle.to_dict(),
        "yawq.version": sett["yawq_version"],
        "yawq.source": sig.source,
        "yawq.epsilon": repr(result.options.epsilon),
        "yawq.units": {
            **{c.name: c.unit for c in REGISTRY.values() if c.core},
            **dict.fromkeys(("eps_d", "eps_n", "q", "q_s"), "-"),
        },
    }
    if renamed:
        meta[META_RENAMED] = renamed
    if summary_sha256 is not None:
        meta[META_SUMMARY_SHA256] = summary_sha256
    return table.replace_schema_metadata(_meta(meta))


#: Parquet writer settings: zstd, dictionary encoding only for text (state)
#: columns: trying dictionaries on float columns costs time for nothing
def parquet_options(table: pa.Table) -> dict[str, Any]:
    """The ``pq.write_table`` keyword arguments yawq uses for ``table``."""
    text = [
        f.name for f in table.schema if pa.types.is_dictionary(f.type) or pa.types.is_string(f.type)
    ]
    return {"compression": "zstd", "use_dictionary": text}


def write_parquet(table: pa.Table, path: Path) -> None:
    """Parquet with :func:`parquet_options`."""
    pq.write_table(table, path, **parquet_options(table))


def write_json(data: bytes, path: Path) -> None:
    """The summary JSON file (``data``: :func:`summary_json_text`, UTF-8)."""
    path.write_bytes(data)


def summary_json_text(obj: dict[str, Any]) -> str:
    """Indented JSON with one segment per line: readable, and fast for logs with
    many segments (the C encoder does each line; pretty-printing all of them
    through Python's encoder costs seconds)."""
    segments = obj.get("segments")
    if not isinstance(segments, list) or not segments:
        return json.dumps(_nan_to_none(obj), indent=2, ensure_ascii=False) + "\n"
    head = json.dumps(_nan_to_none({**obj, "segments": []}), indent=2, ensure_ascii=False)
    body = ",\n".join(
        "    " + json.dumps(seg, ensure_ascii=False, allow_nan=False) for seg in segments
    )
    marker = '"segments": []'
    return head.replace(marker, '"segments": [\n' + body + "\n  ]", 1) + "\n"


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_nan_to_none(v) for v in obj]
    return obj


def json_text(obj: dict[str, Any]) -> str:
    """Compact one-line JSON of a summary (NaN as null; segments are always finite)."""
    segments = obj.get("segments")
    if isinstance(segments, list):
        text = json.dumps(_nan_to_none({**obj, "segments": None}), ensure_ascii=False)
        seg = json.dumps(segments, ensure_ascii=False, allow_nan=False)
        return text.replace('"segments": null', '"segments": ' + seg, 1)
    return json.dumps(_nan_to_none(obj), ensure_ascii=False)


def write_results(
    result: Result,
    summ: Summary | dict[str, Any],
    out_dir: Path,
    inputs: list[str],
    stem: str | None = None,
    extra: dict[str, bytes | str] | None = None,
) -> dict[str, Path]:
    """``<stem>.yawq.parquet``, ``<stem>.summary.json``, ``<stem>.summary.md`` and any
    ``extra`` outputs (suffix → content, e.g. ``{".png": b"..."}``) in ``out_dir``,
    all or none.

    The summary JSON is renamed into place last, and the annotated Parquet
    records its SHA-256 (``yawq.summary_sha256``): if a run is killed between
    the renames, the files it did replace no longer match the summary beside
    them, and :func:`summary_matches` says so.
    """
    stem = stem or output_stem(result.signals.source)
    paths = {
        "parquet": out_dir / f"{stem}.yawq.parquet",
        "json": out_dir / f"{stem}.summary.json",
        "markdown": out_dir / f"{stem}.summary.md",
    }
    obj = summary_json(summ) if isinstance(summ, Summary) else summ
    data = summary_json_text(obj).encode("utf-8")
    table = annotated_table(result, hashlib.sha256(data).hexdigest())
    text = markdown(summ)
    with atomic_outputs(inputs) as add:
        add(paths["parquet"], lambda p: write_parquet(table, p))
        add(paths["markdown"], lambda p: p.write_text(text, "utf-8"))
        for suffix, content in (extra or {}).items():
            target = out_dir / f"{stem}{suffix}"
            paths[suffix.lstrip(".")] = target
            add(target, lambda p, c=content: _write_any(p, c))
        add(paths["json"], lambda p: write_json(data, p))  # staged last: renamed last
    return paths


def summary_matches(annotated: str | Path, summary: str | Path) -> bool:
    """Whether an annotated Parquet file and a summary JSON file were written
    by the same run (the SHA-256 recorded in the one is the other's)."""
    meta = pq.read_schema(annotated).metadata or {}
    want = meta.get(META_SUMMARY_SHA256.encode())
    have = hashlib.sha256(Path(summary).read_bytes()).hexdigest()
    return want is not None and want.decode() == have


def _write_any(path: Path, content: bytes | str) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, "utf-8")


def write_csv(table: pa.Table, path: Path) -> None:
    """CSV with a plain (unquoted) header and round-trip float text."""
    with path.open("wb") as fh:
        fh.write((",".join(table.column_names) + "\n").encode())
        pacsv.write_csv(table, fh, pacsv.WriteOptions(include_header=False))


def signals_table(signals: Signals, meta: dict[str, Any]) -> pa.Table:
    """A canonical log table (time + channels) with yawq metadata."""
    cols = {"time": signals.time, **signals.channels}
    return pa.table(cols).replace_schema_metadata(_meta(meta))


def write_log(
    signals: Signals,
    path: Path,
    vehicle: dict[str, Any] | None = None,
    channel_map: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
    inputs: list[str] | None = None,
) -> None:
    """Write canonical channels as ``.parquet`` (vehicle embedded) or ``.csv``."""
    meta: dict[str, Any] = dict(extra or {})
    if vehicle is not None:
        meta[META_VEHICLE] = vehicle
    if channel_map is not None:
        meta[META_MAP] = channel_map
    table = signals_table(signals, meta)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise UsageError(f"cannot write '{suffix}' logs: use .parquet or .csv ({path})")
    with atomic_outputs(inputs or []) as add:
        if suffix == ".parquet":
            add(path, lambda p: write_parquet(table, p))
        else:
            add(path, lambda p: write_csv(table, p))
