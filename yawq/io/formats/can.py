"""Raw CAN logs (Vector BLF and ASC, candump ``.log``) decoded with a CAN database.

The frames are read by python-can (``can.LogReader``: the format from the suffix;
an MDF4 bus-logging file's CAN_DataFrame arrays by :mod:`yawq.io.formats.mdf_bus`)
and the database (DBC, KCD, ARXML, SYM) by cantools; yawq decodes the signals
itself, vectorised per message: the frames of one ID become a matrix of payload
bits, and each signal is a weighted sum over its bit positions (Intel or
Motorola order, signed, IEEE float), then scale and offset — cantools' own
per-frame decode is the cost a long log cannot afford.

The channel map names a message and a signal per channel (``topic`` and
``field`` also work)::

    dbc = "car.dbc"              # beside the map; else <log>.dbc or the one .dbc beside the log
    [channels]
    steer = { message = "CHASSIS", signal = "SteerAngle" }

Each message is a topic with its own stamps, aligned like message-log topics.
Units and scaling come from the database; a map's unit overrides the database's
with a note. Multiplexed signals take the frames whose multiplexer selects them.
Frames of IDs the database does not know are counted (one warning), not errors;
a mapped signal that never appears is an error naming it.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import logging
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from yawq.errors import InputError, short
from yawq.io.file_units import unit_in_force
from yawq.io.formats.message_log import MessageLogReader, MetadataReader, RawReader
from yawq.io.mapping import ChannelMap
from yawq.io.protocol import LoadedLog
from yawq.io.raw import FieldRequest, LogInventory, RawSeries, TopicInfo

INSTALL = "pip install 'yawq[can]'"
#: the suffixes python-can reads that yawq takes as CAN logs (``.log``: candump -L)
CAN_SUFFIXES = (".blf", ".asc", ".log")
#: the suffixes a folder scan takes as CAN logs: a folder's ``.log`` files are more often
#: a program's text logs than candump's
CAN_FOLDER_SUFFIXES = (".blf", ".asc")
#: BLF files start with this
BLF_MAGIC = b"LOGG"
#: a candump -L line: ``(1609459200.000000) can0 123#DEADBEEF`` (``##`` for CAN FD,
#: ``#R`` for a remote frame)
CANDUMP_LINE = re.compile(rb"^\(\d+(\.\d+)?\) \S+ [0-9A-Fa-f]{1,8}#")


def _libs() -> tuple[Any, Any]:
    try:
        import can
        import cantools
    except ImportError:
        raise InputError(f"reading raw CAN needs python-can and cantools: {INSTALL}") from None
    return can, cantools


def find_database(path: str, cmap: ChannelMap | None, what: str = "a raw CAN log") -> Path:
    """The CAN database: the map's ``dbc`` (or ``--dbc``), else ``<log>.dbc``, else the
    only ``.dbc`` beside the log."""
    if cmap is not None and cmap.dbc:
        return Path(cmap.dbc)
    p = Path(path)
    own = p.with_suffix(".dbc")
    if own.is_file():
        return own
    found = sorted(p.parent.glob("*.dbc"))
    if len(found) == 1:
        return found[0]
    raise InputError(
        f'{what} needs its CAN database: pass --dbc car.dbc, set dbc = "car.dbc" in the '
        f"channel map, or put {own.name} beside the log"
        + (f" (found several: {', '.join(f.name for f in found)})" if found else ""),
        path,
    )


def load_database(db_path: Path) -> Any:
    _, cantools = _libs()
    try:
        return cantools.database.load_file(str(db_path), strict=False)
    except FileNotFoundError:
        raise InputError("CAN database not found", db_path) from None
    except Exception as exc:  # cantools' parse errors of every kind
        raise InputError(f"not a readable CAN database ({short(exc)})", db_path) from None


@dataclasses.dataclass
class Frames:
    """The frames of the wanted IDs: per ID, stamps [ns] and payloads (rows, padded)."""

    t_ns: dict[int, np.ndarray]
    data: dict[int, np.ndarray]  # uint8 (frames, bytes)
    unknown: int  # frames whose ID the database does not know
    unknown_ids: int
    total: int


class _Said(logging.Handler):
    """What python-can logs while reading (it logs what it skips, e.g. BLF objects of an
    unknown header version): collected for one warning instead of stray stderr lines."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.said: collections.Counter[str] = collections.Counter()

    def emit(self, record: logging.LogRecord) -> None:
        self.said[record.getMessage()] += 1


@contextlib.contextmanager
def _collected(notes: list[str]) -> Iterator[None]:
    logger = logging.getLogger("can")
    handler, propagate = _Said(), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate
        if handler.said:
            (text, n), *_ = handler.said.most_common(1)
            total = sum(handler.said.values())
            notes.append(
                f"python-can skipped what it could not read ({total} time(s); e.g. {text!r}"
                f"{f', {n} times' if n > 1 else ''})"
            )


def _check_candump(path: str) -> None:
    """A ``.log`` file is candump's -L format (python-can reads it as such): its first
    line must look so, else the error says what the file is not."""
    try:
        with Path(path).open("rb") as fh:
            first = fh.readline(256).strip()
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", path) from None
    if not CANDUMP_LINE.match(first):
        shown = first[:40].decode("utf-8", "replace")
        raise InputError(
            "not a candump log (-L format, lines like '(1609459200.000000) can0 123#DEADBEEF'); "
            f"its first line is {shown!r}",
            path,
        )


def _iter_frames(path: str, notes: list[str]) -> Iterator[Any]:
    can, _ = _libs()
    if Path(path).suffix.lower() == ".log":
        _check_candump(path)
    with _collected(notes):
        try:
            reader = can.LogReader(path)
        except Exception as exc:
            raise InputError(f"cannot open CAN log ({short(exc)})", path) from None
        try:
            yield from reader
        except Exception as exc:  # python-can's parse errors of every kind
            raise InputError(f"damaged or truncated CAN log ({short(exc)})", path) from None
        finally:
            stop = getattr(reader, "stop", None)
            if stop is not None:
                stop()
    expected = getattr(reader, "file_size", None)  # a BLF header says how long the file is
    present = Path(path).stat().st_size
    if isinstance(expected, int) and expected > present:
        notes.append(
            f"truncated: {present} of the {expected} bytes its header gives; the frames "
            "after the cut are lost"
        )


def read_frames(
    path: str, wanted: set[int], known: set[int], notes: list[str] | None = None
) -> Frames:
    """One pass over the log (python-can's iteration); per frame only the ID test and an
    append: the decoding is done per ID on arrays afterwards."""
    stamps: dict[int, list[float]] = {i: [] for i in wanted}
    payloads: dict[int, list[bytes]] = {i: [] for i in wanted}
    unknown_ids: set[int] = set()
    unknown = total = 0
    for msg in _iter_frames(path, notes if notes is not None else []):
        total += 1
        if msg.is_error_frame or msg.is_remote_frame:
            continue
        fid = msg.arbitration_id
        if fid in stamps:
            stamps[fid].append(msg.timestamp)
            payloads[fid].append(bytes(msg.data))
        elif fid not in known:
            unknown += 1
            unknown_ids.add(fid)
    t_ns: dict[int, np.ndarray] = {}
    data: dict[int, np.ndarray] = {}
    for fid in wanted:
        rows = payloads[fid]
        width = max((len(r) for r in rows), default=0)
        buf = b"".join(r.ljust(width, b"\0") for r in rows)
        data[fid] = np.frombuffer(buf, np.uint8).reshape(len(rows), width) if width else (
            np.zeros((len(rows), 0), np.uint8)
        )  # fmt: skip
        t_ns[fid] = np.round(np.asarray(stamps[fid], np.float64) * 1e9).astype(np.int64)
    return Frames(t_ns, data, unknown, len(unknown_ids), total)


#: reads the frames of a log: (path, wanted IDs, known IDs, notes) → :class:`Frames`
FrameReader = Callable[[str, set[int], set[int], list[str] | None], Frames]


def bit_positions(start: int, length: int, big_endian: bool) -> np.ndarray:
    """The payload bit indices (byte·8 + bit, bit 0 the byte's LSB) of a signal, MSB
    first. Intel: start is the LSB; Motorola (DBC): start is the MSB, the next bit is
    the one below it, wrapping to bit 7 of the following byte."""
    if not big_endian:
        return np.arange(start + length - 1, start - 1, -1)
    out = [start]
    for _ in range(length - 1):
        p = out[-1]
        out.append(p - 1 if p % 8 else p + 15)
    return np.asarray(out)


def decode_signal(data: np.ndarray, signal: Any) -> np.ndarray:
    """The physical values of ``signal`` (a cantools Signal) in every payload row."""
    n = data.shape[0]
    pos = bit_positions(signal.start, signal.length, signal.byte_order == "big_endian")
    if n == 0:
        return np.zeros(0)
    if pos.max(initial=0) >= data.shape[1] * 8 or pos.min(initial=0) < 0:
        raise ValueError(f"signal {signal.name} lies beyond the frames' {data.shape[1]} bytes")
    bits = np.unpackbits(data, axis=1, bitorder="little")[:, pos].astype(np.uint64)
    weights = np.left_shift(np.uint64(1), np.arange(signal.length - 1, -1, -1, dtype=np.uint64))
    raw = (bits * weights).sum(axis=1, dtype=np.uint64)
    if signal.is_float:
        values = raw.astype(np.uint32).view(np.float32).astype(np.float64) if (
            signal.length == 32
        ) else raw.view(np.float64)  # fmt: skip
    elif signal.is_signed:
        values = raw.astype(np.int64)
        if signal.length < 64:
            neg = values >= (1 << (signal.length - 1))
            values = np.where(neg, values - (1 << signal.length), values)
        values = values.astype(np.float64)
    else:
        values = raw.astype(np.float64)
    scale = float(getattr(signal, "scale", 1.0) or 1.0)
    offset = float(getattr(signal, "offset", 0.0) or 0.0)
    out: np.ndarray = values * scale + offset
    return out


def _message(db: Any, name: str, source: str) -> Any:
    try:
        return db.get_message_by_name(name)
    except KeyError:
        names = sorted(m.name for m in db.messages)
        raise InputError(
            f"message '{name}' is not in the CAN database (messages: {', '.join(names[:40])})",
            source,
        ) from None


def _signal(msg: Any, name: str, source: str) -> Any:
    for s in msg.signals:
        if s.name == name:
            return s
    names = ", ".join(s.name for s in msg.signals)
    raise InputError(f"signal '{name}' is not in message '{msg.name}' (signals: {names})", source)


def read_can(
    path: str,
    requests: list[FieldRequest],
    warnings: list[str] | None = None,
    *,
    db: Any,
    frames_of: FrameReader = read_frames,
) -> dict[FieldRequest, RawSeries]:
    """The requested signals (``topic`` = message, ``field`` = signal) of a CAN log whose
    frames ``frames_of`` reads (python-can's, or an MDF file's bus logging)."""
    notes = warnings if warnings is not None else []
    plan = {}
    for req in requests:
        msg = _message(db, req.topic, path)
        plan[req] = (msg, _signal(msg, req.field, path))
    known = {m.frame_id for m in db.messages}
    frames = frames_of(path, {m.frame_id for m, _ in plan.values()}, known, notes)
    if frames.unknown:
        notes.append(
            f"{frames.unknown} of {frames.total} frame(s), {frames.unknown_ids} ID(s), are not "
            "in the CAN database and were skipped"
        )
    out: dict[FieldRequest, RawSeries] = {}
    for req, (msg, sig) in plan.items():
        fid = msg.frame_id
        data, t_ns = frames.data[fid], frames.t_ns[fid]
        if data.shape[0] == 0:
            raise InputError(
                f"message '{msg.name}' (ID 0x{fid:X}) of signal '{sig.name}' never appears in "
                "the log",
                path,
            )
        try:
            values = decode_signal(data, sig)
            keep = np.ones(values.size, bool)
            if sig.multiplexer_ids:
                mux = decode_signal(data, _signal(msg, sig.multiplexer_signal, path))
                keep = np.isin(mux, sig.multiplexer_ids)
        except ValueError as exc:
            raise InputError(f"message '{msg.name}': {exc}", path) from None
        if not keep.any():
            raise InputError(
                f"signal '{sig.name}' of message '{msg.name}' never appears in the log "
                f"(its multiplexer {sig.multiplexer_signal} never selects it)",
                path,
            )
        out[req] = RawSeries(req, t_ns[keep], values[keep], "log")
    return out


class _WithDatabase(MessageLogReader):
    """The message-log reading of one CAN log, with its database bound."""

    name = "can"

    def __init__(self, db: Any, frames_of: FrameReader) -> None:
        self.db = db
        self.frames_of = frames_of

    def backend(self) -> tuple[RawReader, MetadataReader]:
        def read(
            path: str, requests: list[FieldRequest], **kw: Any
        ) -> dict[FieldRequest, RawSeries]:
            return read_can(path, requests, kw.get("warnings"), db=self.db,
                            frames_of=self.frames_of)  # fmt: skip

        return read, lambda _path: {}


class CanLogReader(MessageLogReader):
    """Vector BLF / ASC and candump logs of raw CAN frames, with a CAN database;
    ``frames_of`` reads the frames (python-can's iteration; for an MDF4 bus-logging
    file its CAN_DataFrame arrays), ``what`` names such a log in messages."""

    name = "can"
    suffixes = CAN_SUFFIXES
    magic = (BLF_MAGIC,)
    #: ``--dbc`` is for this format
    takes_database = True

    def __init__(self, frames_of: FrameReader = read_frames, what: str = "a raw CAN log") -> None:
        self.frames_of = frames_of
        self.what = what

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        return CAN_FOLDER_SUFFIXES

    def read(
        self,
        path: str,
        channel_map: ChannelMap | None,
        *,
        fallback_map: ChannelMap | None = None,
        sort_time: bool = False,
        data: bytes | None = None,
        salvage: bool = False,
    ) -> LoadedLog:
        # the channels from the first map that names some; the database from the first
        # that names one (--dbc comes as a map with only that), else beside the log
        maps = [m for m in (channel_map, fallback_map) if m is not None]
        cmap = next((m for m in maps if m.channels), None)
        named = next((m for m in maps if m.dbc), None)
        db_path = find_database(path, named, self.what)
        db = load_database(db_path)
        if cmap is None:
            raise InputError(
                "a CAN log needs a channel map naming message and signal per channel "
                "(`yawq inspect` lists them)",
                path,
            )
        notes: list[str] = []
        cmap = _with_database_units(cmap, db, path, notes)
        loaded = _WithDatabase(db, self.frames_of).read(
            path, cmap, sort_time=sort_time, salvage=salvage
        )
        loaded.signals.warnings[:0] = notes
        loaded.signals.provenance["can_database"] = str(db_path)
        return loaded

    def inventory(self, path: str, dbc: str | None = None) -> LogInventory:
        db = load_database(find_database(path, ChannelMap(dbc=dbc), self.what))
        known = {m.frame_id: m for m in db.messages}
        frames = self.frames_of(path, set(known), set(known), None)
        topics = []
        for fid, msg in sorted(known.items(), key=lambda kv: kv[1].name):
            t = frames.t_ns[fid]
            topics.append(TopicInfo(
                msg.name, f"CAN 0x{fid:X}", "can", int(t.size),
                int(t[0]) if t.size else None, int(t[-1]) if t.size else None,
                [s.name for s in msg.signals],
            ))  # fmt: skip
        return LogInventory(path, "can", topics)


def _with_database_units(cmap: ChannelMap, db: Any, path: str, notes: list[str]) -> ChannelMap:
    """The map with each channel's unit from the database where the map gives none (an
    unknown one is an error naming it); a map's unit that differs wins, with a note."""
    specs = dict(cmap.channels)
    for name, spec in cmap.channels.items():
        if name == "time" or not spec.topic:
            continue
        sig = _signal(_message(db, spec.topic, path), spec.field, path)
        unit = unit_in_force(
            name, spec.unit, sig.unit or "", path, notes,
            what=f"signal '{sig.name}'", where="the CAN database", whose="database",
        )  # fmt: skip
        specs[name] = dataclasses.replace(spec, unit=unit)
    return dataclasses.replace(cmap, channels=specs)


CAN = CanLogReader()
