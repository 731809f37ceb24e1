"""Channel maps: which column or topic field holds each canonical channel, in
which unit and sign convention, and how multi-rate signals are aligned.

A map is TOML, given as ``--map FILE`` or as the ``[channels]`` / ``[align]``
sections of the vehicle file::

    [channels.u]
    topic = "/vehicle/twist"   # message logs only
    field = "twist.linear.x"   # dotted message path, or a CSV / Parquet column
    unit = "m/s"
    scale = 1.0                # after the unit, e.g. 1 / steering ratio
    sign = 1                   # -1 flips this channel's convention
    time = "header"            # header | log | publish (message logs)
    type = "geometry_msgs/msg/TwistStamped"  # pick one of several channels on the topic
    channel_id = 3             # ... or by MCAP channel / ROS 1 connection id
    file = "imu.csv"           # a run of several tables (a folder): this channel's file
    group = 1                  # MDF: the channel group of a name found in several
    offset = 0.0               # SI, added after unit, scale and sign (a sensor's zero)
    time_offset = 0.0          # s, added to this channel's stamps (runs, message logs, MDF)

    [align]
    rate_hz = 100              # or base = "u"
    max_gap_s = 0.05
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..arrays import F64
from ..channels import REGISTRY, UNITS
from ..errors import InputError, check_keys
from ..vehicle import read_toml
from .raw import CLOCKS

if TYPE_CHECKING:
    from ..signals import Provenance

#: canonical channel → its registry row (:mod:`yawq.channels`); ``time`` is special
CHANNELS = REGISTRY


#: the keys of one ``[channels.<name>]`` entry
SPEC_KEYS = (
    "field", "topic", "unit", "scale", "sign", "time", "type", "channel_id", "file", "group",
    "offset", "time_offset", "sec", "nanosec", "message", "signal",
)  # fmt: skip


@dataclass(frozen=True)
class ChannelSpec:
    """Where one canonical channel comes from and how to convert it to SI."""

    name: str
    field: str
    topic: str | None = None
    unit: str | None = None  # None: already SI
    scale: float = 1.0
    sign: float = 1.0
    time: str = "header"
    type: str | None = None  # message logs: pick the topic's channel of this message type
    channel_id: int | None = None  # ... or with this id
    file: str | None = None  # a run of several tables: the file (name or glob) holding it
    group: int | None = None  # MDF: the channel group (index) of a name found in several
    offset: float = 0.0  # SI, added after unit, scale and sign (a sensor's zero)
    time_offset: float = 0.0  # s, added to the channel's own stamps (a late clock: < 0)
    #: time only: the column of nanoseconds beside ``field``'s whole seconds
    nanosec: str | None = None

    @property
    def factor(self) -> float:
        """Multiplier from the logged number to the canonical SI value."""
        dim = CHANNELS[self.name].dimension
        unit = 1.0 if self.unit is None else UNITS[dim][self.unit]
        return unit * self.scale * self.sign

    @property
    def logged_unit(self) -> str:
        """The unit of the logged numbers: the map's (or the file's, once read), else the
        channel's SI unit (a map without a unit says the log is in SI)."""
        return self.unit or next(iter(UNITS[CHANNELS[self.name].dimension]))

    def convert(self, values: F64) -> F64:
        """The logged numbers ``values`` as canonical SI values (factor, then offset)."""
        out: F64 = values if self.factor == 1.0 else values * self.factor
        return out + self.offset if self.offset else out

    def shift_ns(self, t_ns: NDArray[np.int64]) -> NDArray[np.int64]:
        """The channel's stamps [ns] moved by ``time_offset``."""
        if not self.time_offset:
            return t_ns
        shifted: NDArray[np.int64] = t_ns + np.int64(round(self.time_offset * 1e9))
        return shifted


@dataclass(frozen=True)
class AlignSpec:
    """The common time base of multi-rate signals."""

    rate_hz: float | None = None
    base: str | None = None
    max_gap_s: float | None = None  # None: 3 median sample periods of each channel

    @property
    def given(self) -> bool:
        """True when the map sets any of the keys (a table is then aligned too)."""
        return self.rate_hz is not None or self.base is not None or self.max_gap_s is not None


@dataclass
class ChannelMap:
    """A parsed channel map; empty means canonical column names."""

    channels: dict[str, ChannelSpec] = field(default_factory=dict)
    align: AlignSpec = field(default_factory=AlignSpec)
    source: str = ""
    dbc: str | None = None  # raw CAN logs: the CAN database (path)

    def spec(self, name: str) -> ChannelSpec:
        """The spec for ``name``, defaulting to a column of the same name in SI."""
        return self.channels.get(name, ChannelSpec(name=name, field=name))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form for metadata."""
        out: dict[str, Any] = {
            "channels": {k: _spec_dict(v) for k, v in self.channels.items()},
            "align": {k: v for k, v in asdict(self.align).items() if v is not None},
        }
        if self.dbc is not None:
            out["dbc"] = self.dbc
        return out

    @property
    def is_message_map(self) -> bool:
        """True when channels name topics (MCAP / bags)."""
        return any(s.topic for s in self.channels.values())

    @property
    def files(self) -> list[str]:
        """The files named by ``file`` entries (a run of several tables), in map order."""
        return list(dict.fromkeys(s.file for s in self.channels.values() if s.file))


def _spec_dict(spec: ChannelSpec) -> dict[str, Any]:
    d = asdict(spec)
    d.pop("name")
    for k in ("offset", "time_offset"):  # recorded only when set
        if not d[k]:
            d.pop(k)
    return {k: v for k, v in d.items() if v is not None}


def _num(value: Any, what: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{what} must be a finite number, got {value!r}", source)
    return float(value)


def parse_channel_map(
    channels: dict[str, Any],
    align: dict[str, Any] | None,
    source: str | Path,
    dbc: str | None = None,
) -> ChannelMap:
    """Validate the ``[channels]`` and ``[align]`` tables of a map (``[channels]`` may
    name a raw CAN log's database: ``dbc = "car.dbc"``, relative to the map's folder)."""
    src = str(source)
    specs: dict[str, ChannelSpec] = {}
    dbc = _database(channels.get("dbc", dbc), src)
    for name, body in channels.items():
        if name == "dbc":
            continue
        check_keys({name: body}, set(CHANNELS), "channel", src)
        if isinstance(body, str):  # shorthand: u = "Speed"
            body = {"field": body}
        if not isinstance(body, dict):
            raise InputError(f"[channels.{name}] must be a table or a column name", src)
        check_keys(body, SPEC_KEYS, f"key in [channels.{name}]", src)
        body = _can_names(name, body, src)
        nanosec = _split_clock(name, body, src)
        fld = body.get("sec", body.get("field", name))
        if not isinstance(fld, str) or not fld:
            raise InputError(f"channels.{name}.field must be text", src)
        topic = body.get("topic")
        if topic is not None and (not isinstance(topic, str) or not topic):
            raise InputError(f"channels.{name}.topic must be text", src)
        dim = CHANNELS[name].dimension
        unit = body.get("unit")
        if unit is not None and unit not in UNITS[dim]:
            raise InputError(
                f"channels.{name}.unit '{unit}' is not a unit of {dim} "
                f"(use {' | '.join(UNITS[dim])})",
                src,
            )
        sign = _num(body.get("sign", 1), f"channels.{name}.sign", src)
        if sign not in (1.0, -1.0):
            raise InputError(f"channels.{name}.sign must be 1 or -1, got {sign:g}", src)
        scale = _num(body.get("scale", 1.0), f"channels.{name}.scale", src)
        if scale == 0:
            raise InputError(f"channels.{name}.scale must not be 0", src)
        if abs(scale) < sys.float_info.min:  # denormal: values would collapse or lose digits
            raise InputError(
                f"channels.{name}.scale {scale:.3g} is too small "
                f"(below {sys.float_info.min:.3g}, the smallest normal float64)",
                src,
            )
        clock = body.get("time", "header")
        if clock not in CLOCKS:
            raise InputError(
                f"channels.{name}.time must be one of {' | '.join(CLOCKS)}, got {clock!r}", src
            )
        msgtype = body.get("type")
        if msgtype is not None and (not isinstance(msgtype, str) or not msgtype):
            raise InputError(f"channels.{name}.type must be text (a message type)", src)
        cid = body.get("channel_id")
        if cid is not None and (isinstance(cid, bool) or not isinstance(cid, int) or cid < 0):
            raise InputError(f"channels.{name}.channel_id must be a whole number ≥ 0", src)
        fname = body.get("file")
        if fname is not None and (not isinstance(fname, str) or not fname.strip()):
            raise InputError(f"channels.{name}.file must be text (a file name in the run)", src)
        group = body.get("group")
        if group is not None and (
            isinstance(group, bool) or not isinstance(group, int) or group < 0
        ):
            raise InputError(f"channels.{name}.group must be a whole number ≥ 0", src)
        offset = _num(body.get("offset", 0.0), f"channels.{name}.offset", src)
        shift = _num(body.get("time_offset", 0.0), f"channels.{name}.time_offset", src)
        if name == "time" and (offset or shift):
            raise InputError("channels.time takes no offset or time_offset", src)
        specs[name] = ChannelSpec(
            name, fld, topic, unit, scale, sign, clock, msgtype, cid, fname, group, offset, shift,
            nanosec,
        )  # fmt: skip
    return ChannelMap(specs, _parse_align(align or {}, specs, src), src, dbc)


def _database(value: Any, src: str) -> str | None:
    """``dbc``: a path, relative to the folder of the map file that names it."""
    if value is None:
        return None
    if not isinstance(value, str) or not value.strip():
        raise InputError("dbc must be text (the CAN database's path)", src)
    p = Path(value)
    base = Path(src).parent if src and Path(src).suffix.lower() == ".toml" else None
    return str(base / p if base is not None and not p.is_absolute() else p)


def _can_names(name: str, body: dict[str, Any], src: str) -> dict[str, Any]:
    """``message`` / ``signal`` (raw CAN) are ``topic`` / ``field``."""
    out = dict(body)
    for alias, key in (("message", "topic"), ("signal", "field")):
        if alias in out:
            if key in out:
                raise InputError(f"channels.{name} takes {alias} or {key}, not both", src)
            out[key] = out.pop(alias)
    return out


def _split_clock(name: str, body: dict[str, Any], src: str) -> str | None:
    """``time = { sec = "s", nanosec = "ns" }``: the nanoseconds column (None without)."""
    if "sec" not in body and "nanosec" not in body:
        return None
    if name != "time":
        raise InputError(f"channels.{name} takes no sec/nanosec: only channels.time does", src)
    if "field" in body:
        raise InputError("channels.time takes field, or sec and nanosec, not both", src)
    for key in ("sec", "nanosec"):
        if not isinstance(body.get(key), str) or not body[key]:
            raise InputError(
                f"channels.time.{key} must be text (a column name): give sec and nanosec", src
            )
    if "unit" in body or "scale" in body:
        raise InputError("channels.time with sec and nanosec takes no unit or scale", src)
    nanosec: str = body["nanosec"]
    return nanosec


def _parse_align(align: dict[str, Any], specs: dict[str, ChannelSpec], src: str) -> AlignSpec:
    check_keys(align, ("rate_hz", "base", "max_gap_s"), "key in [align]", src)
    rate = align.get("rate_hz")
    base = align.get("base")
    if rate is not None and base is not None:
        raise InputError("[align] takes rate_hz or base, not both", src)
    if rate is not None:
        rate = _num(rate, "align.rate_hz", src)
        if rate <= 0:
            raise InputError("align.rate_hz must be positive", src)
    if base is not None and (not isinstance(base, str) or base not in CHANNELS):
        raise InputError(f"align.base must name a channel, got {base!r}", src)
    gap = align.get("max_gap_s")
    if gap is not None:
        gap = _num(gap, "align.max_gap_s", src)
        if gap <= 0:
            raise InputError("align.max_gap_s must be positive", src)
    return AlignSpec(rate, base, gap)


def load_channel_map(path: str | Path) -> ChannelMap:
    """Read a map file (``[channels]`` and optional ``[align]``)."""
    data = read_toml(path, "channel map")
    check_keys(data, ("channels", "align", "dbc"), "section", path)
    if not isinstance(data.get("channels", {}), dict) or not isinstance(
        data.get("align", {}), dict
    ):
        raise InputError("[channels] and [align] must be tables", path)
    return parse_channel_map(data.get("channels", {}), data.get("align"), path, data.get("dbc"))


def embedded_channel_map(d: dict[str, Any] | None, source: str) -> ChannelMap | None:
    """The channel map a log carries (``{"channels": ..., "align": ...}``), or None."""
    if not d:
        return None
    return parse_channel_map(d.get("channels", {}), d.get("align"), f"{source} (embedded map)")


def spec_in_force(provenance: Provenance, name: str) -> ChannelSpec | None:
    """The map entry a log was read with for channel ``name`` (from the ``map`` its
    reader recorded in the provenance), or None when the log records none for it (a
    canonical column read as SI, or a map that does not parse)."""
    doc = provenance.get("map")
    chans = doc.get("channels") if isinstance(doc, dict) else None
    body = chans.get(name) if isinstance(chans, dict) else None
    if not isinstance(body, dict):
        return None
    try:
        return parse_channel_map({name: body}, None, "the map in force").channels[name]
    except InputError:
        return None
