"""Helpers shared by the message-log readers (MCAP, ROS 1 / ROS 2 bags).

The readers decode messages with different libraries, each with its own object
shape: ``mcap_ros2`` dynamic classes and ``genpy`` classes (``__slots__``),
rosbags dataclasses, protobuf messages, and plain dicts/lists for JSON. This
module hides those differences:

* :func:`parse_path` / :func:`get_path` walk a dotted field path such as
  ``twist.linear.x`` or ``data.0`` through any of them;
* :func:`numeric_fields` lists the numeric leaf fields of a message, for
  ``yawq inspect`` and for error messages;
* :func:`stamp_getter` finds the header stamp of a message: ``header.stamp``
  (``sec``/``nanosec`` in ROS 2, ``secs``/``nsecs`` in genpy ROS 1 objects,
  ``sec``/``nanosec`` in rosbags ROS 1 objects), a top-level ``stamp`` (e.g.
  ``autoware_auto_vehicle_msgs/msg/SteeringReport``) or a protobuf
  ``timestamp`` (``seconds``/``nanos``);
* :class:`SeriesCollector` gathers the samples of one :class:`FieldRequest`
  and applies the clock rules (``header`` falls back to ``log`` for messages
  without a header stamp, or whose stamps are all zero).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from yawq.errors import InputError, UsageError
from yawq.io.raw import CLOCKS, FieldRequest, LogChannel, RawSeries

#: Arrays longer than this are not listed element by element by numeric_fields.
MAX_LISTED_ARRAY = 64

_NS = 1_000_000_000
_MISSING = object()
_STAMP_PAIRS = (("sec", "nanosec"), ("secs", "nsecs"), ("sec", "nsec"), ("seconds", "nanos"))
_STAMP_PATHS: tuple[tuple[str, ...], ...] = (("header", "stamp"), ("stamp",), ("timestamp",))


class FieldMissingError(LookupError):
    """A dotted path does not resolve in a message (internal to yawq.io)."""


def normalize_msgtype(name: str) -> str:
    """Return ``pkg/msg/Type`` for ``pkg/Type`` (ROS 1), ``pkg.msg.Type`` (protobuf) etc."""
    if "/" not in name and re.fullmatch(r"[A-Za-z0-9_]+\.msg\.[A-Za-z0-9_]+", name):
        return name.replace(".", "/")
    parts = name.split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    return name


def selects(req: FieldRequest, channel_id: int, msgtype: str) -> bool:
    """True when a channel/connection matches the request's ``type`` / ``channel_id`` keys."""
    if req.channel_id is not None and channel_id != req.channel_id:
        return False
    return not req.msgtype or normalize_msgtype(msgtype) == normalize_msgtype(req.msgtype)


def pick_channels(
    topic: str, reqs: Sequence[FieldRequest], channels: Sequence[LogChannel], path: str | Path
) -> list[int]:
    """The id of the one channel (connection) of ``topic`` that ``reqs`` read.

    Raises:
        InputError: the map entries of the topic pick differently, nothing matches
            their ``type``/``channel_id``, or several channels match (their messages
            would be merged silently).
    """
    keys = {(r.msgtype, r.channel_id) for r in reqs}
    if len(keys) > 1:
        raise InputError(
            f"the map entries for topic {topic} pick different channels (type / channel_id); "
            "give them all the same",
            path,
        )
    chosen = [c for c in channels if selects(reqs[0], c.id, c.msgtype)]
    listing = "; ".join(
        f"id {c.id}: {c.msgtype or '(no type)'}, {c.encoding or '?'}, "
        f"{'?' if c.count is None else c.count} messages"
        for c in sorted(channels, key=lambda c: c.id)
    )
    msgtype, cid = next(iter(keys))
    picked = " and ".join(
        x for x in (f"type {msgtype}" if msgtype else "", "" if cid is None else f"id {cid}") if x
    )
    if not chosen:
        raise InputError(
            f"topic {topic} has no channel with {picked}; its channels: {listing}", path
        )
    if len(chosen) > 1:
        what = f"{len(chosen)} channels with {picked}" if picked else f"{len(chosen)} channels"
        raise InputError(
            f"topic {topic} has {what} ({listing}); they would be merged: pick one in the map "
            'with type = "pkg/msg/Type" or channel_id = N',
            path,
        )
    return [chosen[0].id]


def ros1_msgtype(name: str) -> str:
    """Return the ROS 1 spelling ``pkg/Type`` of ``pkg/msg/Type``."""
    parts = normalize_msgtype(name).split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    return name


def parse_path(field: str) -> tuple[str | int, ...]:
    """Split a dotted path into attribute names and integer indices."""
    if not field or any(not part for part in field.split(".")):
        raise FieldMissingError(field)
    return tuple(int(p) if p.isdigit() else p for p in field.split("."))


def _is_proto(obj: object) -> bool:
    return hasattr(obj, "DESCRIPTOR") and hasattr(obj, "ListFields")


def _child(obj: Any, key: str | int) -> Any:
    """One step of a path; returns _MISSING when it does not resolve."""
    if isinstance(key, int):
        if isinstance(obj, (str, bytes, dict)) or not hasattr(obj, "__getitem__"):
            if isinstance(obj, bytes) and 0 <= key < len(obj):
                return obj[key]
            if isinstance(obj, dict):
                return obj.get(str(key), _MISSING)
            return _MISSING
        try:
            return obj[key] if 0 <= key < len(obj) else _MISSING
        except (TypeError, IndexError, KeyError):
            return _MISSING
    if isinstance(obj, dict):
        return obj.get(key, _MISSING)
    if key.startswith("_"):
        return _MISSING
    if _is_proto(obj):
        if key not in obj.DESCRIPTOR.fields_by_name:
            return _MISSING
        return getattr(obj, key)
    if isinstance(obj, (int, float, str, bytes, np.ndarray, list, tuple)):
        return _MISSING
    return getattr(obj, key, _MISSING)


def get_path(msg: Any, path: Sequence[str | int]) -> Any:
    """Follow ``path`` (from :func:`parse_path`) through ``msg``.

    Raises:
        FieldMissingError: a step does not resolve.
    """
    obj = msg
    for key in path:
        obj = _child(obj, key)
        if obj is _MISSING:
            raise FieldMissingError(".".join(str(p) for p in path))
    return obj


def is_number(value: object) -> bool:
    """True for ints, floats, bools and numpy scalars of those kinds."""
    return isinstance(value, (int, float, np.integer, np.floating, np.bool_))


def _children(obj: Any) -> list[tuple[str, Any]] | None:
    """Named fields of a structured message object, or None for anything else."""
    if isinstance(obj, dict):
        return [(str(k), v) for k, v in obj.items()]
    if _is_proto(obj):
        return [(f.name, getattr(obj, f.name)) for f in obj.DESCRIPTOR.fields]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return [
            (f.name, getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if not f.name.startswith("_") and not _is_constant(f)
        ]
    slots: list[str] = []
    for cls in type(obj).__mro__:
        names = cls.__dict__.get("__slots__", ())
        slots.extend([names] if isinstance(names, str) else names)
    slots = [s for s in dict.fromkeys(slots) if not s.startswith("_")]
    if slots:
        return [(s, getattr(obj, s, None)) for s in slots]
    return None


def _is_constant(f: dataclasses.Field[Any]) -> bool:
    """True for a message constant (``uint8 ARROW=0``): rosbags declares it
    ``ClassVar[...]`` in a string annotation, which dataclasses lists as a field."""
    typ = f.type if isinstance(f.type, str) else getattr(f.type, "__origin__", f.type)
    if isinstance(typ, str):
        return typ.replace("typing.", "").startswith("ClassVar")
    return typ is ClassVar


def _is_sequence(obj: object) -> bool:
    if isinstance(obj, (str, bytes, bytearray, dict)):
        return isinstance(obj, (bytes, bytearray))
    if isinstance(obj, (list, tuple, np.ndarray)):
        return True
    # protobuf repeated containers
    return hasattr(obj, "__len__") and hasattr(obj, "__getitem__") and not _children(obj)


def numeric_fields(msg: Any, prefix: str = "") -> list[str]:
    """Dotted paths of all numeric leaves of ``msg``, in declaration order.

    Array elements are listed by index (``orientation_covariance.0`` ...);
    arrays longer than :data:`MAX_LISTED_ARRAY` are left out.
    """
    out: list[str] = []
    _collect(msg, prefix, out, 0)
    return out


def _collect(obj: Any, prefix: str, out: list[str], depth: int) -> None:
    if depth > 32:
        return
    if is_number(obj):
        if prefix:
            out.append(prefix)
        return
    kids = _children(obj)
    if kids is not None:
        for name, value in kids:
            _collect(value, f"{prefix}.{name}" if prefix else name, out, depth + 1)
        return
    if _is_sequence(obj):
        try:
            n = len(obj)
        except TypeError:
            return
        if n > MAX_LISTED_ARRAY:
            return
        for i in range(n):
            _collect(obj[i], f"{prefix}.{i}" if prefix else str(i), out, depth + 1)


def _time_ns(obj: Any) -> Callable[[Any], int] | None:
    """A function reading ns from a Time-like object shaped like ``obj``, or None."""
    for sec_name, nsec_name in _STAMP_PAIRS:
        sec = _child(obj, sec_name)
        nsec = _child(obj, nsec_name)
        if sec is not _MISSING and nsec is not _MISSING and is_number(sec) and is_number(nsec):

            def read(t: Any, s: str = sec_name, n: str = nsec_name) -> int:
                sec_v = _child(t, s)
                nsec_v = _child(t, n)
                if sec_v is _MISSING or nsec_v is _MISSING:
                    raise FieldMissingError(s)
                return int(sec_v) * _NS + int(nsec_v)

            return read
    return None


def stamp_getter(msg: Any) -> tuple[Callable[[Any], int], str] | None:
    """Find the header stamp of a message shaped like ``msg``.

    Returns ``(getter, path)`` where ``getter(message)`` gives the stamp in
    integer ns and ``path`` names it (``header.stamp``, ``stamp`` or
    ``timestamp``); None when the message has no stamp.
    """
    for path in _STAMP_PATHS:
        try:
            obj = get_path(msg, path)
        except FieldMissingError:
            continue
        found = _time_ns(obj)
        if found is not None:
            read: Callable[[Any], int] = found

            def getter(m: Any, p: tuple[str, ...] = path, r: Callable[[Any], int] = read) -> int:
                return r(get_path(m, p))

            return getter, ".".join(path)
    return None


def describe_fields(msg: Any, limit: int = 40) -> str:
    """The numeric fields of ``msg`` as one short comma-separated line."""
    names = numeric_fields(msg)
    if not names:
        return "(none)"
    if len(names) > limit:
        return ", ".join(names[:limit]) + f", ... ({len(names)} in all)"
    return ", ".join(names)


def check_clock(request: FieldRequest, path: str | Path) -> None:
    """Reject a clock name that is not one of :data:`yawq.io.raw.CLOCKS`."""
    if request.clock not in CLOCKS:
        raise UsageError(
            f"unknown clock {request.clock!r} for {request.topic} {request.field}; "
            f"expected one of {', '.join(CLOCKS)}",
            path,
        )


class SeriesCollector:
    """Collects the samples of one :class:`FieldRequest` from decoded messages.

    Call :meth:`add` once per message of the topic (in file order) and
    :meth:`result` at the end. The first message decides whether the field
    exists and is numeric, and where the header stamp lives.
    """

    def __init__(
        self,
        request: FieldRequest,
        path: str | Path,
        msgtype: str,
        *,
        has_publish: bool,
    ) -> None:
        check_clock(request, path)
        if request.clock == "publish" and not has_publish:
            raise InputError(
                f"{request.topic}: ROS bags record no publish time; use clock 'header' or 'log'",
                path,
            )
        self.request = request
        self.path = str(path)
        self.msgtype = msgtype
        self._parts: tuple[str | int, ...] | None = None
        self._stamp: Callable[[Any], int] | None = None
        self._values: list[float] = []
        self._header: list[int] = []
        self._log: list[int] = []
        self._publish: list[int] = []
        self._started = False

    def _field_error(self, msg: Any, why: str) -> InputError:
        kind = f" ({self.msgtype})" if self.msgtype else ""
        return InputError(
            f"topic {self.request.topic}{kind} {why}; numeric fields: {describe_fields(msg)}",
            self.path,
        )

    def _start(self, msg: Any) -> None:
        self._started = True
        field = self.request.field
        try:
            self._parts = parse_path(field)
            value = get_path(msg, self._parts)
        except FieldMissingError:
            raise self._field_error(msg, f"has no field {field!r}") from None
        if not is_number(value):
            raise self._field_error(msg, f"field {field!r} is not numeric ({type(value).__name__})")
        if self.request.clock == "header":
            found = stamp_getter(msg)
            self._stamp = None if found is None else found[0]

    def add(self, msg: Any, log_ns: int, publish_ns: int | None = None) -> None:
        """Record one message (``publish_ns`` only for logs that have it)."""
        if not self._started:
            self._start(msg)
        assert self._parts is not None
        n = len(self._values)
        try:
            value = get_path(msg, self._parts)
        except FieldMissingError:
            raise InputError(
                f"topic {self.request.topic}: message {n} has no field {self.request.field!r}",
                self.path,
            ) from None
        if not is_number(value):
            raise InputError(
                f"topic {self.request.topic}: message {n} field {self.request.field!r} "
                "is not numeric",
                self.path,
            )
        self._values.append(float(value))
        self._log.append(int(log_ns))
        if self.request.clock == "publish":
            self._publish.append(int(log_ns if publish_ns is None else publish_ns))
        elif self._stamp is not None:
            try:
                self._header.append(self._stamp(msg))
            except (FieldMissingError, TypeError, ValueError):
                raise InputError(
                    f"topic {self.request.topic}: message {n} has no header stamp", self.path
                ) from None

    @property
    def count(self) -> int:
        """Number of samples collected so far."""
        return len(self._values)

    def result(self, warnings: list[str] | None = None) -> RawSeries:
        """The collected samples; ``warnings`` receives clock fall-back notes."""
        return make_series(
            self.request,
            np.array(self._values, dtype=np.float64),
            np.array(self._log, dtype=np.int64),
            np.array(self._publish, dtype=np.int64) if self.request.clock == "publish" else None,
            None if self._stamp is None else np.array(self._header, dtype=np.int64),
            warnings,
        )


def make_series(
    request: FieldRequest,
    values: np.ndarray,
    log_ns: np.ndarray,
    publish_ns: np.ndarray | None,
    header_ns: np.ndarray | None,
    warnings: list[str] | None = None,
) -> RawSeries:
    """A :class:`RawSeries` from decoded columns, applying the clock rules.

    ``header_ns`` is None for messages without a header stamp; ``header``
    then falls back to ``log``, as it does when every stamp is zero (with a
    note in ``warnings``). ``publish_ns`` is needed only for the publish clock.
    """
    clock = request.clock
    if clock == "publish":
        assert publish_ns is not None
        return RawSeries(request, publish_ns, values, clock)
    if clock == "log" or header_ns is None:
        return RawSeries(request, log_ns, values, "log")
    if header_ns.size and not header_ns.any():
        if warnings is not None:
            warnings.append(f"{request.topic}: every header stamp is zero; using log time instead")
        return RawSeries(request, log_ns, values, "log")
    return RawSeries(request, header_ns, values, "header")


# ------------------------------------------------------- non-standard types

#: ``.msg`` definitions of vehicle message types that rosbags' typestores lack.
#: The writer registers them; the bag reader falls back on them for bags that
#: carry no definitions of their own.
ACKERMANN_DRIVE_MSG = """\
float32 steering_angle
float32 steering_angle_velocity
float32 speed
float32 acceleration
float32 jerk
"""
ACKERMANN_DRIVE_STAMPED_MSG = """\
std_msgs/Header header
AckermannDrive drive
"""
STEERING_REPORT_MSG = """\
builtin_interfaces/Time stamp
float32 steering_tire_angle
"""
VELOCITY_REPORT_MSG = """\
std_msgs/Header header
float32 longitudinal_velocity
float32 lateral_velocity
float32 heading_rate
"""

EXTRA_DEFINITIONS: dict[str, str] = {
    "ackermann_msgs/msg/AckermannDrive": ACKERMANN_DRIVE_MSG,
    "ackermann_msgs/msg/AckermannDriveStamped": ACKERMANN_DRIVE_STAMPED_MSG,
    "autoware_auto_vehicle_msgs/msg/SteeringReport": STEERING_REPORT_MSG,
    "autoware_auto_vehicle_msgs/msg/VelocityReport": VELOCITY_REPORT_MSG,
    "autoware_vehicle_msgs/msg/SteeringReport": STEERING_REPORT_MSG,
    "autoware_vehicle_msgs/msg/VelocityReport": VELOCITY_REPORT_MSG,
}


def make_typestore(ros_version: int, extra: dict[str, str] | None = None) -> Any:
    """A rosbags typestore (ROS 2 Humble or ROS 1 Noetic) with the extra types registered.

    ``extra`` maps ``pkg/msg/Type`` to ``.msg`` text and is added to
    :data:`EXTRA_DEFINITIONS`.
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in {**EXTRA_DEFINITIONS, **(extra or {})}.items():
        types.update(get_types_from_msg(text, normalize_msgtype(name)))
    store.register({k: v for k, v in types.items() if k not in store.fielddefs})
    return store


def emit_warnings(found: list[str], warnings: list[str] | None) -> None:
    """Hand reader notes to the caller's list, or to :func:`warnings.warn` without one."""
    if warnings is not None:
        warnings.extend(found)
    else:
        import warnings as _warnings

        for text in found:
            _warnings.warn(text, stacklevel=3)
