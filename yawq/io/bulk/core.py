"""What every bulk decoder shares: the decoder choice, fallbacks, the batch data model
(:class:`Rows` in, :class:`Decoded` out), unaligned byte views, and turning decoded
topics into :class:`~yawq.io.raw.RawSeries` (see :mod:`yawq.io.bulk`)."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from yawq.io.messages import SeriesCollector, make_series
from yawq.io.raw import FieldRequest, RawSeries

#: The logger of every bulk decoder (fallbacks are noted at DEBUG level).
log = logging.getLogger("yawq.io.bulk")

DECODERS = ("auto", "bulk", "library")
#: The decoder used when neither the ``decoder`` argument nor ``YAWQ_DECODER`` says.
DEFAULT_DECODER = "auto"
#: Decompressed bytes gathered before the messages are decoded (bounds memory).
BATCH_BYTES = 64 << 20

NS = 1_000_000_000

I64: TypeAlias = npt.NDArray[np.int64]
F64: TypeAlias = npt.NDArray[np.float64]
Array: TypeAlias = npt.NDArray[Any]


class BulkUnavailableError(Exception):
    """The bulk decoder cannot read this topic or file exactly like the library."""


def resolve_decoder(decoder: str | None) -> str:
    """The decoder to use: the argument, else ``$YAWQ_DECODER``, else :data:`DEFAULT_DECODER`."""
    value = decoder or os.environ.get("YAWQ_DECODER") or DEFAULT_DECODER
    if value not in DECODERS:
        raise ValueError(f"unknown decoder {value!r}; expected one of {', '.join(DECODERS)}")
    return value


def fall_back(mode: str, what: str, exc: BaseException) -> None:
    """Note that ``what`` goes to the library decoder; in ``bulk`` mode raise instead."""
    reason = str(exc) or type(exc).__name__
    if mode == "bulk":
        raise BulkUnavailableError(f"{what}: {reason}") from None
    log.debug("%s: using the library decoder (%s)", what, reason)


def batch_limit(requested: int | None) -> int:
    """Bytes to gather per batch: ``requested``, else :data:`BATCH_BYTES` (read at call time)."""
    return requested or BATCH_BYTES


class ByteViews:
    """Unaligned, overlapping views of a byte buffer: ``views.get(dt)[i]`` reads ``dt`` at byte i."""

    def __init__(self, buf: Any) -> None:
        self.buf = buf
        self.size = len(buf)
        self._cache: dict[str, Array] = {}

    def get(self, dtype: str) -> Array:
        view = self._cache.get(dtype)
        if view is None:
            dt = np.dtype(dtype)
            n = max(self.size - dt.itemsize + 1, 0)
            view = np.ndarray(shape=(n,), dtype=dt, buffer=self.buf, offset=0, strides=(1,))
            self._cache[dtype] = view
        return view


def cat(arrays: Sequence[Array]) -> Array:
    """One array of ``arrays`` (the array itself when there is one)."""
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


@dataclass
class Rows:
    """Where the messages of one topic lie in a batch buffer, with their clocks."""

    starts: I64  # offsets of the payloads
    lengths: I64  # payload sizes
    log: I64  # ns
    publish: I64 | None = None  # ns (MCAP only)
    #: tie-break keys for time ordering, least significant first (np.lexsort order)
    keys: tuple[Array, ...] = ()


@dataclass
class Decoded:
    """The decoded samples of one topic, in the library decoder's order."""

    values: dict[str, F64]
    header: I64 | None
    log: I64
    publish: I64 | None = None


#: A buffer of messages and, per topic, where its messages lie in it.
Batch: TypeAlias = tuple[Any, dict[str, Rows]]


def concat(parts: Sequence[Decoded]) -> Decoded:
    """Join the decoded samples of one topic read from several files, in order."""
    if len(parts) == 1:
        return parts[0]
    names = list(parts[0].values)
    headers = [p.header for p in parts if p.header is not None]
    publish = [p.publish for p in parts if p.publish is not None]
    return Decoded(
        {n: np.concatenate([p.values[n] for p in parts]) for n in names},
        None if parts[0].header is None else np.concatenate(headers),
        np.concatenate([p.log for p in parts]),
        None if parts[0].publish is None else np.concatenate(publish),
    )


def assemble(
    requests: Sequence[FieldRequest],
    collectors: Mapping[FieldRequest, SeriesCollector],
    done: Mapping[str, Decoded],
    found: list[str],
) -> dict[FieldRequest, RawSeries]:
    """One RawSeries per request (in request order), from collectors or bulk-decoded topics.

    ``found`` receives the clock notes in request order, as with the library
    path. Arrays shared by several requests of one bulk-decoded topic are
    copied, so that no two series share memory.
    """
    out: dict[FieldRequest, RawSeries] = {}
    given: set[int] = set()
    for req in dict.fromkeys(requests):
        d = done.get(req.topic)
        if d is None:
            out[req] = collectors[req].result(found)
            continue
        series = make_series(req, d.values[req.field], d.log, d.publish, d.header, found)
        for name in ("t_ns", "values"):
            arr = getattr(series, name)
            if id(arr) in given:
                setattr(series, name, arr.copy())
            else:
                given.add(id(arr))
        out[req] = series
    return out
