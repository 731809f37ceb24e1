"""MDF4 bus logging: an ``.mf4`` file of raw CAN frames (ASAM MDF bus-logging
standard), decoded with a CAN database like a BLF log.

Such a file holds one or more channel groups with the structure channel
``CAN_DataFrame`` and its members ``CAN_DataFrame.ID`` (bit 31: extended),
``.DataBytes`` (a byte array per frame), ``.DLC``, ``.DataLength`` and
``.BusChannel``. asammdf reads the members as arrays (no per-frame objects);
the frames of each wanted ID then go through yawq's own decoder in
:mod:`yawq.io.formats.can` — the same one as BLF, ASC and candump logs, so
that units, scaling and multiplexing are the database's as cantools reads it.
(asammdf's ``MDF.extract_bus_logging`` decodes with canmatrix, a second
database parser, into a new MDF object: a second decoder whose results could
differ from the BLF's for the same database.)

A file with named channels besides its frames is read by name when the map
names MDF channels; a message / signal map, or none when the file holds frames
only, reads the frames. The database is ``--dbc``, the map's ``dbc``, or the
``.dbc`` beside the file (as for BLF).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from yawq.errors import InputError
from yawq.io.formats.can import CanLogReader, Frames

if TYPE_CHECKING:
    from yawq.io.formats.mdf.file import _File

#: the structure channel of a CAN data frame and the members yawq reads
FRAME = "CAN_DataFrame"
ID = f"{FRAME}.ID"
DATA = f"{FRAME}.DataBytes"
BUS = f"{FRAME}.BusChannel"
#: how a bus-logging file is named in messages
WHAT = "a CAN bus-logging MF4 file (CAN_DataFrame frames)"
#: the ID bits (bit 31 of CAN_DataFrame.ID says the ID is extended)
ID_MASK = 0x1FFFFFFF


def member_index(f: _File, g: int, name: str) -> int | None:
    """The index of channel ``name`` in group ``g`` (None: not there)."""
    for i, c in enumerate(f.mdf.groups[g].channels):
        if c.name == name:
            return i
    return None


def bus_groups(f: _File) -> list[int]:
    """The channel groups of CAN data frames (with an ID and a DataBytes member)."""
    return [
        g
        for g in range(f.groups())
        if member_index(f, g, ID) is not None and member_index(f, g, DATA) is not None
    ]


def named_channels(f: _File) -> bool:
    """Whether the file has channels besides its CAN frames' (and their masters)."""
    bus = set(bus_groups(f))
    return any(f.names(g) for g in range(f.groups()) if g not in bus)


def _payloads(samples: np.ndarray, what: str, path: str) -> np.ndarray:
    """DataBytes as a uint8 matrix (frames, bytes): fixed-size arrays as they are,
    variable-length ones (bytes per frame) padded with zeros like a BLF's."""
    if samples.ndim == 2 and samples.dtype == np.uint8:
        return samples
    if samples.ndim == 1 and samples.dtype.kind in "OSV":
        rows = [bytes(r) for r in samples]
        width = max((len(r) for r in rows), default=0)
        if width == 0:
            return np.zeros((len(rows), 0), np.uint8)
        buf = b"".join(r.ljust(width, b"\0") for r in rows)
        return np.frombuffer(buf, np.uint8).reshape(len(rows), width)
    raise InputError(
        f"{what}: {DATA} is not a byte array per frame (dtype {samples.dtype}, shape "
        f"{samples.shape}); damaged?",
        path,
    )


def _group_frames(f: _File, g: int, start: int) -> tuple[np.ndarray, ...]:
    """(t_ns since the epoch, IDs, payloads, buses) of group ``g``'s frames."""
    from yawq.io.formats.mdf.channels import stamps_ns
    from yawq.io.formats.mdf.file import _damaged, _quiet

    idx = {k: member_index(f, g, k) for k in (ID, DATA, BUS)}
    n = f.check_records(g)
    factor = f.time_factor(g)
    f.check_layout(g, f.master(g) or 0)
    for i in idx.values():
        if i is not None:
            f.check_layout(g, i)
    wanted = [(k, g, i) for k, i in idx.items() if i is not None]
    try:
        with _quiet():
            sigs = dict(zip((k for k, _, _ in wanted), f.mdf.select(wanted), strict=True))
    except MemoryError:
        raise
    except Exception as exc:
        raise _damaged(f.path, f"channel group {f.label(g)}", exc) from None
    what = f"channel group {f.label(g)}"
    ids = np.asarray(sigs[ID].samples)
    if ids.ndim != 1 or ids.dtype.kind not in "iu":
        raise InputError(f"{what}: {ID} is not an integer per frame; damaged?", f.path)
    data = _payloads(np.asarray(sigs[DATA].samples), what, f.path)
    ts = np.asarray(sigs[ID].timestamps, dtype=np.float64)
    bus = np.asarray(sigs[BUS].samples) if BUS in sigs else np.zeros(ids.size, np.int64)
    if not (ts.size == ids.size == data.shape[0] == bus.size == n):
        raise InputError(
            f"not a readable MDF file: {what} holds {n} records but "
            f"{min(ts.size, ids.size, data.shape[0])} could be read; damaged or truncated?",
            f.path,
        )
    t_ns = start + stamps_ns(f, g, ts, factor, start)
    return t_ns, ids.astype(np.int64) & ID_MASK, data, bus.astype(np.int64)


def read_bus_frames(
    path: str, wanted: set[int], known: set[int], notes: list[str] | None = None
) -> Frames:
    """The frames of the wanted IDs from every CAN_DataFrame group, in time order; a
    wanted ID on more than one bus channel is an error (two streams would interleave)."""
    from yawq.io.formats.mdf.file import _damage_is_input_error, _File

    with _damage_is_input_error(path), _File(path) as f:
        groups = bus_groups(f)
        if not groups:
            raise InputError(f"no {FRAME} channel group: not a CAN bus-logging file", path)
        start = f.start_ns()
        parts = [_group_frames(f, g, start) for g in groups]
    width = max(p[2].shape[1] for p in parts)
    t_ns = np.concatenate([p[0] for p in parts])
    ids = np.concatenate([p[1] for p in parts])
    data = np.concatenate([np.pad(p[2], ((0, 0), (0, width - p[2].shape[1]))) for p in parts])
    bus = np.concatenate([p[3] for p in parts])
    order = np.argsort(t_ns, kind="stable")
    t_ns, ids, data, bus = t_ns[order], ids[order], data[order], bus[order]
    out_t: dict[int, np.ndarray] = {}
    out_d: dict[int, np.ndarray] = {}
    for fid in wanted:
        sel = ids == fid
        buses = np.unique(bus[sel])
        if buses.size > 1:
            raise InputError(
                f"frames of ID 0x{fid:X} are on bus channels {', '.join(map(str, buses))}: "
                "yawq reads one bus per ID (split the file per bus channel)",
                path,
            )
        out_t[fid], out_d[fid] = t_ns[sel], data[sel]
    unknown = ~np.isin(ids, np.fromiter(known, np.int64, len(known)))
    return Frames(out_t, out_d, int(unknown.sum()), int(np.unique(ids[unknown]).size), ids.size)


#: the CAN reading of bus-logging MF4 files (its inventory lists messages and signals)
MDF_CAN = CanLogReader(read_bus_frames, WHAT)
