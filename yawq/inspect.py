"""``yawq inspect``: what a log holds, and a channel map for the fields that
look like yawq channels.

For message logs: topics, message types, counts, rates and time spans, and
the numeric fields of custom message types; for tables: columns, types,
rows, rate and span (from the time column, or the one column that increases
strictly when none is named like a time). Suggestions come from the message
type and field path (``geometry_msgs/msg/TwistStamped`` → ``twist.linear.x``
is ``u``) or from the names real loggers use (``vx``, ``speedo``, ``yawRate``,
``gyro_z``, ``LatAcc``, ``SW_pos``, ``VehSpd_kph``, ``yaw_rate[deg/s]``, ...:
:mod:`yawq.naming`), with units from name suffixes and value ranges (a yaw
rate beyond 3 is deg/s). The log is then read with the suggested map and
checked (:mod:`yawq.plausibility`): its warnings, and advice such as
``--exact-kinematics`` when the steer is large at low speed, end the report.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .channels import REGISTRY as CHANNELS
from .channels import UNITS
from .errors import InputError, UsageError, YawqError, display_path, display_text
from .filters import smooth
from .io.logger_csv import column_unit, logger_metadata
from .io.mapping import ChannelSpec, parse_channel_map
from .io.memory import OutOfMemoryError, out_of_memory
from .io.raw import LogInventory, TopicInfo
from .io.readers import REGISTRY, TableInventory, detect_format, get_reader, read_log
from .io.tabular import column_f64
from .io.timebase import table_time
from .naming import PREFER_FILTERED, channel_of, split_name, unit_of
from .plausibility import review
from .signals import Provenance, Signals

#: (message-type pattern, field path) → channel
TYPE_FIELDS: list[tuple[str, str, str]] = [
    (r"TwistStamped$", "twist.linear.x", "u"),
    (r"TwistStamped$", "twist.linear.y", "v"),
    (r"TwistStamped$", "twist.angular.z", "yaw_rate"),
    (r"/Twist$", "linear.x", "u"),
    (r"/Twist$", "linear.y", "v"),
    (r"/Twist$", "angular.z", "yaw_rate"),
    (r"Odometry$", "twist.twist.linear.x", "u"),
    (r"Odometry$", "twist.twist.linear.y", "v"),
    (r"Odometry$", "twist.twist.angular.z", "yaw_rate"),
    (r"Imu$", "angular_velocity.z", "yaw_rate"),
    (r"Imu$", "linear_acceleration.y", "ay"),
    (r"AckermannDriveStamped$", "drive.steering_angle", "steer"),
    (r"SteeringReport$", "steering_tire_angle", "steer"),
    (r"VelocityReport$", "longitudinal_velocity", "u"),
    (r"VelocityReport$", "lateral_velocity", "v"),
    (r"VelocityReport$", "heading_rate", "yaw_rate"),
]
#: message types whose fields are known: only the suggested ones are listed
STANDARD_TYPES = re.compile(
    r"^(geometry_msgs|sensor_msgs|nav_msgs|std_msgs|ackermann_msgs|autoware_\w+|builtin_interfaces"
    r"|visualization_msgs|diagnostic_msgs|rosgraph_msgs|rcl_interfaces|tf2_msgs)/"
)
#: a colour's components (std_msgs/ColorRGBA inside a custom type): ``color.r`` is no yaw rate
_COLOUR = re.compile(r"^(colou?rs?|rgba?)$", re.IGNORECASE)
_FORCE_FIELDS = ("wrench.force.y", "force.y", "data")
MAX_FIELDS_LISTED = 40  # numeric fields of a custom type shown per topic

#: value ranges that give a unit away (99.9th percentile of |x|, in the unit yawq assumes):
#: dimension → (above this, the unit it likely is, why)
RANGE_UNITS: dict[str, tuple[float, str, str]] = {
    "rate": (3.0, "deg/s", "a yaw rate beyond 3 rad/s (170°/s) is deg/s"),
    "angle": (1.0, "deg", "a road-wheel angle beyond 1 rad is degrees (or a steering-wheel angle)"),
    "angacc": (15.0, "deg/s^2", "a yaw acceleration beyond 15 rad/s² is deg/s²"),
    "speed": (90.0, "km/h", "a speed beyond 90 m/s is km/h"),
}  # fmt: skip
NO_SPEED_KMH = 500.0  # a "speed" beyond this is neither m/s nor km/h (a motor's rpm, ERPM)
STEERING_WHEEL_DEG = 45.0  # |steer| beyond this many "degrees" is a steering-wheel angle
STEERING_WHEEL_RAD_LIMIT = 12.0  # a steering-wheel angle beyond 12 "rad" is degrees
TYPICAL_STEERING_RATIO = 15.0  # for the checks of a steering-wheel angle without a vehicle file
EXACT_STEER = 0.15  # rad: small-angle slip angles err by > 0.7 % beyond this
EXACT_SPEED = 5.0  # m/s: "low speed" for the exact-kinematics advice
EXACT_MIN_S = 0.5  # s of such samples before the advice is given


def suggest_name(name: str) -> str | None:
    """The canonical channel a column (or topic) name probably is, or None."""
    hit = channel_of(name)
    return None if hit is None else hit[1]


def suggest_topic_field(topic: str, msgtype: str, field: str) -> tuple[int, str] | None:
    """(rank, channel) of what a message field probably is, or None; lower rank wins."""
    for rank, (type_pat, path, channel) in enumerate(TYPE_FIELDS):
        if re.search(type_pat, msgtype) and field == path:
            return rank, channel
    rank = len(TYPE_FIELDS)
    name = topic.lower()
    if field in _FORCE_FIELDS and ("force" in name or "wrench" in name or "fy" in name):
        if "front" in name:
            return rank, "fy_front"
        if "rear" in name:
            return rank, "fy_rear"
    last = topic.rstrip("/").rsplit("/", 1)[-1]
    if field == "data":  # std_msgs scalars: go by the topic name
        hit = channel_of(last)
        return None if hit is None else (rank + 1 + hit[0], hit[1])
    if STANDARD_TYPES.match(msgtype):
        return None  # a standard type's other fields are what their names say
    parts = field.split(".")  # a custom type: the field's own name, then with its parent
    named = [q for q in parts if not q.isdigit()]  # colors.0.r: the parent is colors
    if len(named) > 1 and named[-1] in ("r", "g", "b", "a") and _COLOUR.match(named[-2]):
        return None
    names = [parts[-1], "_".join(parts[-2:]), f"{last}_{parts[-1]}"]
    hits = [h for h in (channel_of(n) for n in names) if h is not None and h[1] != "time"]
    if not hits:
        return None
    best = min(hits)
    return rank + 1 + best[0], best[1]


@dataclass(frozen=True)
class _Pick:
    rank: int
    channel: str
    spec: dict[str, Any]


def _best(pairs: list[_Pick]) -> dict[str, dict[str, Any]]:
    """For each channel the suggestion of lowest rank (the first on ties)."""
    out: dict[str, _Pick] = {}
    for p in pairs:
        if p.channel not in out or p.rank < out[p.channel].rank:
            out[p.channel] = p
    return {ch: p.spec for ch, p in out.items()}


def _with_name_unit(channel: str, name: str, spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` with the unit a suffix of ``name`` gives (``steer_deg``), if any."""
    if channel == "time":
        return spec
    unit = unit_of(name, CHANNELS[channel].dimension)
    if unit is None or unit == CHANNELS[channel].unit:
        return spec
    return {**spec, "unit": unit}


def _p999(x: np.ndarray) -> float | None:
    """99.9th percentile of |x| over the finite values (a sample of a long series)."""
    x = x[:: max(1, x.size // 1_000_000)]
    x = np.abs(x[np.isfinite(x)])
    return float(np.percentile(x, 99.9)) if x.size else None


def range_unit(channel: str, values: np.ndarray) -> tuple[str, str] | None:
    """(unit, why) that the values of a channel read in SI suggest instead, or None."""
    dim = CHANNELS[channel].dimension if channel in CHANNELS else ""
    p = _p999(values)
    if p is None:
        return None
    if channel == "steering_wheel":
        if p > STEERING_WHEEL_RAD_LIMIT:
            return "deg", f"|values| up to {p:.3g}: a steering-wheel angle beyond 12 rad is degrees"
        return None
    if dim not in RANGE_UNITS or p <= RANGE_UNITS[dim][0]:
        return None
    _, unit, why = RANGE_UNITS[dim]
    return unit, f"|values| up to {p:.3g} (99.9th percentile): {why}"


def _topic_picks(t: TopicInfo) -> list[_Pick]:
    """What the fields of one topic are proposed as (none for yawq's own output topics)."""
    picks = []
    for f in [] if t.yawq_output else t.numeric_fields:
        hit = suggest_topic_field(t.topic, t.msgtype, f)
        if hit:
            spec = _with_name_unit(hit[1], f, {"topic": t.topic, "field": f})
            picks.append(_Pick(hit[0], hit[1], spec))
    return picks


def _ranked(inv: LogInventory) -> dict[str, list[dict[str, Any]]]:
    """Per channel every field proposed for it, best first (ties in log order)."""
    picks = sorted((p for t in inv.topics for p in _topic_picks(t)), key=lambda p: p.rank)
    out: dict[str, list[dict[str, Any]]] = {}
    for p in picks:
        out.setdefault(p.channel, []).append(p.spec)
    return out


def inspect_messages(inv: LogInventory) -> dict[str, Any]:
    """The inspect report of a message log."""
    topics = []
    pairs: list[_Pick] = []
    for t in inv.topics:
        span = None if t.start_ns is None or t.end_ns is None else (t.end_ns - t.start_ns) * 1e-9
        rate = (t.count - 1) / span if span and t.count > 1 else None
        picks = _topic_picks(t)
        pairs += picks
        found = {p.spec["field"]: p.channel for p in picks}
        custom = not STANDARD_TYPES.match(t.msgtype)
        topics.append({
            "topic": t.topic, "type": t.msgtype, "encoding": t.encoding, "count": t.count,
            "rate_hz": rate, "start_s": None if t.start_ns is None else t.start_ns * 1e-9,
            "span_s": span, "numeric_fields": t.numeric_fields, "suggested": found,
            "custom_type": custom, "yawq_output": t.yawq_output,
        })  # fmt: skip
    return {
        "file": inv.path,
        "format": inv.format,
        "topics": topics,
        "suggested_map": {"channels": _best(pairs)},
        "metadata": sorted(inv.metadata),
        "warnings": list(inv.warnings),
    }


def _increasing(table: Any, name: str, path: str) -> bool:
    try:
        x = column_f64(table, name, path, name)
    except YawqError:
        return False
    return bool(x.size > 1 and np.isfinite(x).all() and np.all(np.diff(x) > 0))


def _lag_s(table: Any, path: str, raw: str, filtered: str, tcol: str | None) -> float | None:
    """The delay [s] of a filtered column against its raw sibling (cross-correlation over
    ±0.5 s of a block of up to 20 000 samples, both low-passed at 2 Hz); None if they are
    not alike (r < 0.9)."""
    try:
        x, y = (column_f64(table, c, path, c) for c in (raw, filtered))
        t = column_f64(table, tcol, path, tcol) if tcol else None
    except YawqError:
        return None
    n = x.size
    start = max(0, n // 2 - 10_000)
    x, y = x[start : start + 20_000], y[start : start + 20_000]
    dt = float(np.median(np.diff(t[start : start + 20_000]))) if t is not None and n > 2 else 0.0
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 50 or not dt > 0:
        return None
    xs, ys = smooth(x, dt, min(2.0, 0.2 / dt)), smooth(y, dt, min(2.0, 0.2 / dt))
    if xs is None or ys is None:  # compare what lies below 2 Hz: a raw ṙ is noise above
        return None
    x, y = xs[ok] - xs[ok].mean(), ys[ok] - ys[ok].mean()
    sx, sy = float(np.std(x)), float(np.std(y))
    if not (sx > 0 and sy > 0):
        return None
    k = min(int(0.5 / dt), x.size // 4)
    lags = np.arange(-k, k + 1)
    corr = np.array([np.mean(x[max(0, -j) : x.size - max(0, j)] * y[max(0, j) : y.size - max(0, -j)])
                     for j in lags]) / (sx * sy)  # fmt: skip
    best = int(np.argmax(corr))
    if corr[best] < 0.9:
        return None
    return float(lags[best]) * dt


def inspect_table(inv: TableInventory) -> dict[str, Any]:
    """The inspect report of a tabular log (CSV, Parquet)."""
    path, fmt, table = inv.path, inv.format, inv.table
    cols = []
    pairs: list[_Pick] = []
    for name in table.column_names:
        hit = channel_of(name)
        ch = None if hit is None else hit[1]
        col: dict[str, Any] = {
            "column": name,
            "type": str(table.column(name).type),
            "suggested": ch,
        }
        cols.append(col)
        if hit is not None:
            pairs.append(_Pick(hit[0], hit[1], _with_name_unit(hit[1], name, {"field": name})))
    info: dict[str, Any] = {"file": path, "format": fmt, "rows": table.num_rows, "columns": cols}
    info["warnings"], info["notes"] = [], []
    logger = logger_metadata(table)  # a data logger's export: its metadata block and units
    if logger is not None:
        info["logger"] = logger
    for c in cols:
        unit = column_unit(table, c["column"])
        if unit is not None:
            c["unit"] = unit
    flat = _constant_columns(table, path, cols)
    for c in cols:  # a constant column is no channel: noted, and not proposed for one
        what = flat.get(c["column"])
        if what is None:
            continue
        ch = c["suggested"]
        dead = what in _DEAD
        c["note"] = f"{what}: not proposed" if dead and ch not in (None, "time") else what
        if dead and ch not in (None, "time"):
            info["notes"].append(
                f"{ch}: '{c['column']}' is {what} throughout: not proposed (map a column "
                "that varies)"
            )
    empty = {k for k, what in flat.items() if what in _DEAD}
    pairs = [p for p in pairs if p.spec["field"] not in empty or p.channel == "time"]
    suggested = _best(pairs)
    for ch in PREFER_FILTERED:  # a filtered copy only if it does not lag its raw sibling
        chosen = suggested.get(ch, {}).get("field")
        raw = [p for p in pairs if p.channel == ch and not split_name(p.spec["field"]).filtered]
        if chosen is None or not split_name(chosen).filtered or not raw:
            continue
        lag = _lag_s(
            table, path, raw[0].spec["field"], chosen, suggested.get("time", {}).get("field")
        )
        if lag is None or lag != 0.0:
            suggested[ch] = raw[0].spec
            why = "it is not a copy" if lag is None else f"it lags by {lag:.3g} s"
            info["warnings"].append(
                f"{ch}: '{chosen}' looks like a filtered '{raw[0].spec['field']}' but {why}: "
                f"the raw column is suggested"
            )
    if "time" not in suggested and table.num_rows > 1:  # the one column that increases
        rising = [c["column"] for c in cols if _increasing(table, c["column"], path)]
        if rising:
            suggested = {"time": {"field": rising[0]}, **suggested}
            info["time_guessed"] = rising[0]
            info["warnings"].append(
                f"time: no column is named like a time stamp; '{rising[0]}' increases "
                "strictly and is taken as the time (check it, and its unit)"
            )
        else:
            info["warnings"].append(
                "time: no column is named like a time stamp and none increases strictly: "
                "name the time column in [channels.time]"
            )
    tcol = suggested.get("time", {}).get("field")
    if tcol and table.num_rows > 1:
        try:  # the same time base as the analysis: units from the type, name or steps
            tb = table_time(table, ChannelSpec("time", tcol), path, column_f64)
            dt = np.diff(tb.t)
            info["span_s"] = float(tb.t[-1] - tb.t[0])
            info["rate_hz"] = float(1.0 / np.median(dt)) if np.median(dt) > 0 else None
            info["time_not_increasing"] = int(np.count_nonzero(dt <= 0))
            info["time_unit"] = tb.unit
            info["warnings"] += tb.warnings
        except InputError as exc:
            info["span_s"] = None
            info["warnings"].append(exc.problem)
    for c in cols:  # units the values give away, also for the columns the map does not use
        ch = c["suggested"]
        if ch in (None, "time") or (ch in suggested and suggested[ch].get("field") == c["column"]):
            continue
        if c["column"] in flat:
            continue
        try:
            hint = range_unit(ch, column_f64(table, c["column"], path, c["column"]))
        except YawqError:
            hint = None
        used = suggested.get(ch, {}).get("field")
        c["note"] = f"not used: the map takes '{used}'" + (f"; in {hint[0]}?" if hint else "")
    info["suggested_map"] = {"channels": suggested}
    return info


def _constant_columns(table: Any, path: str, cols: list[dict[str, Any]]) -> dict[str, str]:
    """The numeric columns whose finite values are all one (column → what it looks like:
    ``all zero``, ``constant 5``, ``no finite value``)."""
    out: dict[str, str] = {}
    if table.num_rows < 2:
        return out
    for c in cols:
        if c["suggested"] == "time":
            continue
        try:
            x = column_f64(table, c["column"], path, c["column"])
        except (YawqError, ValueError):  # not numbers (pyarrow: integers beyond 2**53)
            continue
        x = x[np.isfinite(x)]
        if x.size == 0:
            out[c["column"]] = "no finite value"
        elif float(np.ptp(x)) == 0.0:
            out[c["column"]] = "all zero" if x[0] == 0 else f"constant {x[0]:.6g}"
    return out


#: what a constant column looks like when it holds nothing (not proposed for a channel);
#: another constant (a step steer, a constant-speed test) is proposed with a note
_DEAD = ("all zero", "no finite value")


def _drop_constant(sig: Signals, info: dict[str, Any]) -> tuple[Signals, list[str]]:
    """``sig`` without the channels of the suggested map that are all zero (read as the
    map reads them: message fields, MDF channels), taken out of the map with a note, and
    those channels; a channel of another constant value is kept, with a note."""
    chans = info["suggested_map"]["channels"]
    flat = []
    for ch, x in sig.channels.items():
        x = x[np.isfinite(x)]
        if ch not in chans or x.size < 2 or float(np.ptp(x)) != 0.0:
            continue
        field = chans[ch].get("field", ch)
        if x[0] != 0:
            info["notes"].append(
                f"{ch}: '{field}' is constant {x[0]:.6g} throughout (proposed: check that it "
                "is the measured channel)"
            )
            continue
        flat.append(ch)
        info["notes"].append(
            f"{ch}: '{field}' is all zero throughout: not proposed (map a channel that varies)"
        )
        del chans[ch]
    if not flat:
        return sig, flat
    return replace(sig, channels={k: x for k, x in sig.channels.items() if k not in flat}), flat


def _read_varying(
    path: str,
    fmt: str,
    info: dict[str, Any],
    ranked: dict[str, list[dict[str, Any]]],
    dbc: str | None,
) -> Signals | None:
    """The log read with the suggested map; a message field found all zero is replaced
    by the next field proposed for its channel (an odometry's unused ``twist.angular.z``
    by the IMU's yaw rate) and the log read again, until none is left to try."""
    chans = info["suggested_map"]["channels"]
    used = dict.fromkeys(ranked, 1)  # candidates of each channel tried so far
    last: Signals | None = None
    swapped: list[str] = []
    while True:
        sig = _read_suggested(path, fmt, info["suggested_map"], True, dbc)
        if sig is None:  # the next candidates cannot be read: the last reading stands
            for ch in swapped:
                del chans[ch]
            return last
        info["notes"] += [
            f"{ch}: proposed '{chans[ch]['field']}' of {chans[ch]['topic']} instead"
            for ch in swapped
        ]
        last, flat = _drop_constant(sig, info)
        swapped = [ch for ch in flat if used.get(ch, 1) < len(ranked.get(ch, []))]
        if not swapped:
            return last
        for ch in swapped:
            chans[ch] = ranked[ch][used[ch]]
            used[ch] += 1


def inspect_log(path: str, dbc: str | None = None) -> dict[str, Any]:
    """Inspect any supported log: the report, with the suggested map checked on the data
    (``dbc``: a raw CAN log's database, when it is not beside the log)."""
    fmt = detect_format(path)
    reader = get_reader(fmt)
    takes_database = getattr(reader, "takes_database", False)
    if dbc is not None and not takes_database:
        raise UsageError(f"--dbc is for raw CAN logs (and MF4 bus logging); this is a {fmt} log")
    with out_of_memory(path):
        inv = reader.inventory(path, dbc) if takes_database else reader.inventory(path)  # type: ignore[call-arg]
    messages = isinstance(inv, LogInventory)
    info = own = reader.report(inv, suggest_name)  # a format's own (MDF: channel groups)
    if info is None:
        info = inspect_messages(inv) if isinstance(inv, LogInventory) else inspect_table(inv)
    info["unit_notes"] = {}
    info["suggestions"] = []
    info.setdefault("notes", [])
    if own is None and isinstance(inv, LogInventory):
        sig = _read_varying(path, fmt, info, _ranked(inv), dbc)
    else:
        sig = _read_suggested(path, fmt, info["suggested_map"], messages, dbc)
        sig = None if sig is None else _drop_constant(sig, info)[0]
    if sig is not None:
        sig = _range_units(sig, info)
        found = review(_derived(sig))
        info["warnings"] += found.warnings
        info["notes"] += found.notes
        info["suggestions"] += _advice(sig)
    return info


def _read_suggested(
    path: str, fmt: str, suggested: dict[str, Any], messages: bool, dbc: str | None = None
) -> Signals | None:
    """The log read with the suggested map (None if it cannot be)."""
    try:
        cmap = parse_channel_map(suggested["channels"], None, "suggested map", dbc)
        if messages and not cmap.channels:
            return None
        return read_log(path, fmt, cmap).signals
    except OutOfMemoryError:  # not a log the map does not fit: the report would be partial
        raise
    except YawqError:
        return None


def _range_units(sig: Signals, info: dict[str, Any]) -> Signals:
    """Units the values give away, put into the suggested map (and applied to ``sig``)."""
    chans = info["suggested_map"]["channels"]
    out = dict(sig.channels)
    if "groups" in info:  # MDF: the file's units are applied by the reader
        return sig
    for ch, spec in list(chans.items()):
        if ch == "time" or "unit" in spec or ch not in out:
            continue
        top = _p999(out[ch]) or 0.0
        if CHANNELS[ch].dimension == "speed" and top > NO_SPEED_KMH:
            info["notes"].append(
                f"{ch}: '{spec.get('field', ch)}' reaches {top:.3g} (99.9th percentile): no "
                "speed in m/s or km/h (a motor speed in rpm or ERPM?): not proposed (map the "
                "vehicle's speed)"
            )
            del chans[ch], out[ch]
            continue
        hint = range_unit(ch, out[ch])
        if hint is None:
            continue
        unit, why = hint
        if ch == "steer" and (_p999(out[ch]) or 0.0) > STEERING_WHEEL_DEG:
            why += "; beyond 45 it is a steering-wheel angle in degrees: map it as steering_wheel"
            why += " and give steering_ratio in [vehicle]"
        chans[ch] = {**spec, "unit": unit}
        info["unit_notes"][ch] = why
        out[ch] = out[ch] * UNITS[CHANNELS[ch].dimension][unit]
    return replace(sig, channels=out)


def _derived(sig: Signals) -> Signals:
    """The road-wheel steer and V the analysis would derive, without a vehicle file (a
    steering-wheel angle through a typical ratio: the checks tolerate 6-40)."""
    ch = dict(sig.channels)
    notes: dict[str, str] = {}
    if "steer" not in ch and "steer_fl" in ch and "steer_fr" in ch:
        ch["steer"] = 0.5 * (ch["steer_fl"] + ch["steer_fr"])
        notes["steer"] = "mean of steer_fl and steer_fr"
    elif "steer" not in ch and "steering_wheel" in ch:
        ch["steer"] = ch["steering_wheel"] / TYPICAL_STEERING_RATIO
        notes["steer"] = f"steering-wheel angle / a typical ratio {TYPICAL_STEERING_RATIO:g}"
    if "v" not in ch and "beta" in ch and "u" in ch:
        ch["v"] = ch["u"] * np.tan(ch["beta"])
        notes["v"] = "u * tan(beta)"
    prov: Provenance = {**sig.provenance, "derive": {**sig.provenance.get("derive", {}), **notes}}
    return replace(sig, channels=ch, provenance=prov)


def _advice(sig: Signals) -> list[str]:
    """Options the data call for: ``--exact-kinematics`` when δ is large at low speed."""
    d = _derived(sig)
    if not (d.has("steer") and d.has("u")) or len(d) < 2:
        return []
    steer, u = np.abs(d.get("steer")), d.get("u")
    with np.errstate(invalid="ignore"):
        slow = (u > 1.0) & (u < EXACT_SPEED) & (steer > EXACT_STEER)
    span = float(d.time[-1] - d.time[0])
    seconds = span * float(slow.mean())
    if seconds < EXACT_MIN_S:
        return []
    top = float(np.percentile(steer[slow], 99))
    err = 100.0 * (1.0 - math.atan(top) / top)
    return [
        f"the steer reaches {top:.2f} rad below {EXACT_SPEED:g} m/s ({seconds:.1f} s of the "
        f"log): the small-angle slip angles err by up to {err:.1f} % there; consider "
        "--exact-kinematics"
    ]


def render_text(info: dict[str, Any]) -> str:
    """The human form of an inspect report, ending with a TOML map suggestion."""
    lines = [f"{display_path(info['file'])}: {info['format']}"]
    reader = REGISTRY.get(info["format"])
    own = None if reader is None else reader.render(info)
    if own is not None:
        lines = own
    elif "topics" in info:
        lines.append(f"{'topic':32} {'type':44} {'count':>7} {'rate Hz':>8} {'span s':>8}")
        for t in info["topics"]:
            rate = "" if t["rate_hz"] is None else f"{t['rate_hz']:.1f}"
            span = "" if t["span_s"] is None else f"{t['span_s']:.3f}"
            lines.append(f"{t['topic']:32} {t['type']:44} {t['count']:>7} {rate:>8} {span:>8}")
            listed = list(t["suggested"])
            if t.get("custom_type") and not t.get("yawq_output"):  # its fields but the header's
                listed = [f for f in t["numeric_fields"] if not f.startswith("header.")]
            for f in listed[:MAX_FIELDS_LISTED]:
                ch = t["suggested"].get(f)
                lines.append(f"    {f}  → {ch}" if ch else f"    {f}")
            if len(listed) > MAX_FIELDS_LISTED:
                lines.append(f"    ... {len(listed) - MAX_FIELDS_LISTED} more numeric fields")
    else:
        hz = info.get("rate_hz")
        lines.append(
            f"{info['rows']} rows"
            + (f", {info['span_s']:.3f} s" if info.get("span_s") is not None else "")
            + (f", {hz:.1f} Hz" if hz else "")
        )
        for key, value in (info.get("logger") or {}).items():
            shown = ", ".join(map(str, value)) if isinstance(value, list) else value
            lines.append(f"  {key}: {shown}")
        for c in info["columns"]:
            sug = f"  → {c['suggested']}" if c["suggested"] else ""
            note = f" ({c['note']})" if c.get("note") else ""
            unit = f" [{c['unit']}]" if c.get("unit") else ""
            lines.append(f"  {c['column']:28} {c['type']:12}{unit}{sug}{note}")
    for w in info.get("warnings", []):
        lines.append(f"warning: {display_text(w)}")
    for n in info.get("notes", []):
        lines.append(f"note: {display_text(n)}")
    for s in info.get("suggestions", []):
        lines.append(f"suggestion: {s}")
    chans = info["suggested_map"]["channels"]
    if chans:
        lines += ["", "# suggested channel map (check units and signs):", "[channels]"]
        notes = info.get("unit_notes", {})
        for ch, spec in chans.items():
            body = ", ".join(f"{k} = {json.dumps(v)}" for k, v in spec.items())
            why = f"  # {notes[ch]}" if ch in notes else ""
            lines.append(f"{ch} = {{ {body} }}{why}")
    return "\n".join(lines) + "\n"
