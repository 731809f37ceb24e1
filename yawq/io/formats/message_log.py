"""What the message-log formats share: the channel map names topics and fields, the
format's backend reads them as :class:`~yawq.io.raw.RawSeries`, and the series are
aligned on one time base.

A backend is two functions: ``read(path, requests, warnings=..., **options)``
returning ``{FieldRequest: RawSeries}`` and ``metadata(path)`` returning
``{name: {key: value}}`` (the vehicle and map are under ``yawq``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from yawq.errors import InputError, UsageError, display_path
from yawq.io.mapping import ChannelMap, ChannelSpec, embedded_channel_map
from yawq.io.protocol import Inventory, LoadedLog, Suggest
from yawq.io.raw import FieldRequest, LogInventory, RawSeries
from yawq.io.tabular import embedded_json
from yawq.signals import Series, align, logged_on_grid


def logged_name(spec: ChannelSpec) -> str:
    """The name of a topic field's column in the annotated output: ``topic.field``
    (``/vehicle/twist.twist.linear.x``; a CAN message and signal: ``ABS.WheelSpeed``)."""
    return f"{spec.topic}.{spec.field}"


RawReader = Callable[..., dict[FieldRequest, RawSeries]]
MetadataReader = Callable[[str], dict[str, Any]]


class MessageLogReader:
    """A message-log format; subclasses provide :meth:`backend` and :meth:`inventory`."""

    name = ""
    suffixes: tuple[str, ...] = ()
    magic: tuple[bytes, ...] = ()
    reads_bytes = False

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        return self.suffixes

    def claims_folder(self, path: Path) -> bool:
        return False

    def report(self, inv: Inventory, suggest: Suggest) -> dict[str, Any] | None:
        return None

    def render(self, info: dict[str, Any]) -> list[str] | None:
        return None

    def backend(self) -> tuple[RawReader, MetadataReader]:
        """The functions reading the requested fields and the log's metadata."""
        raise NotImplementedError

    def read_options(self, salvage: bool) -> dict[str, Any]:
        """Extra keyword arguments of the backend's read function."""
        return {}

    def inventory(self, path: str) -> LogInventory:
        raise NotImplementedError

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
        reader, meta_reader = self.backend()
        metadata: dict[str, Any] = meta_reader(path)
        emb = metadata.get("yawq", {})
        vehicle = embedded_json(emb, "vehicle", path)
        emb_map = embedded_json(emb, "channels", path)
        cmap = channel_map or embedded_channel_map(emb_map, path) or fallback_map
        if cmap is None or not cmap.is_message_map:
            given = ""
            if cmap is not None:  # a table's map (a vehicle file given for other logs too)
                fields = ", ".join(sorted({s.field for s in cmap.channels.values()})[:6])
                given = f"the channel map of {display_path(str(cmap.source))} names columns ({fields}), not topics; "
            raise InputError(
                f"{given}a message log needs a channel map naming topics and fields "
                "(--map FILE, [channels] in the vehicle file or in a <log>.toml beside the log; "
                "`yawq inspect` suggests one)",
                path,
            )
        specs = {name: s for name, s in cmap.channels.items() if name != "time"}
        no_topic = [n for n, s in specs.items() if not s.topic]
        if no_topic:
            raise InputError(
                f"channel map entries without a topic: {', '.join(no_topic)}", cmap.source
            )
        requests = {
            name: FieldRequest(s.topic or "", s.field, s.time, s.type or "", s.channel_id)
            for name, s in specs.items()
        }
        warnings: list[str] = []
        raw = _read_raw(reader, path, list(requests.values()), warnings, self.read_options(salvage))
        series = {}
        clocks = {}
        for name, req in requests.items():
            rs = raw[req]
            series[name] = Series(specs[name].shift_ns(rs.t_ns), specs[name].convert(rs.values))
            clocks[name] = rs.clock_used
        a = cmap.align
        signals = align(series, path, a.rate_hz, a.base, a.max_gap_s)
        signals.logged = logged_on_grid(signals.channels, {
            n: (logged_name(s), s.logged_unit, s.factor, s.offset) for n, s in specs.items()
        })  # fmt: skip
        signals.warnings[:0] = warnings
        signals.provenance["reader"] = self.name
        signals.provenance["map"] = cmap.to_dict()
        signals.provenance["clocks"] = clocks
        return LoadedLog(signals, self.name, vehicle, emb_map, metadata)


def _read_raw(
    reader: RawReader,
    path: str,
    requests: list[FieldRequest],
    warnings: list[str],
    options: dict[str, Any],
) -> dict[FieldRequest, RawSeries]:
    """``reader``'s series, with what the ``YAWQ_DECODER`` choice cannot do as one-line
    errors: an unknown value, and a log that ``bulk`` (never fall back to the library
    decoders; for tests and benchmarks) cannot decode, e.g. a truncated MCAP."""
    from yawq.io.bulk.core import BulkUnavailableError, resolve_decoder

    try:
        resolve_decoder(None)
    except ValueError as exc:
        raise UsageError(f"YAWQ_DECODER: {exc}") from None
    try:
        return reader(path, requests, warnings=warnings, **options)
    except BulkUnavailableError as exc:
        why = str(exc).removeprefix(f"{Path(path)}: ")
        raise InputError(
            f"YAWQ_DECODER=bulk cannot read it ({why}); unset YAWQ_DECODER to use the "
            "default decoder",
            path,
        ) from None
