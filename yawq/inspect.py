"""``yawq inspect``: what a log holds, and a channel map for the fields that
look like yawq channels.

For message logs: topics, message types, counts, rates and time spans; for
tables: columns, types, rows, rate and span. Suggestions come from the
message type and field path (e.g. ``geometry_msgs/msg/TwistStamped`` →
``twist.linear.x`` is ``u``) or from column names (``vx``, ``yawRate``, ...).
"""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np

from .errors import InputError, YawqError
from .io.formats.mdf import MdfInventory, inspect_report, render_lines
from .io.mapping import ChannelSpec, parse_channel_map
from .io.raw import LogInventory
from .io.readers import TableInventory, detect_format, get_reader, read_log
from .io.tabular import column_f64
from .io.timebase import table_time
from .plausibility import check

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
#: (topic or column name pattern) → channel, tried in order, case-insensitive
NAME_PATTERNS: list[tuple[str, str]] = [
    (r"^(t|time|timestamp|time_s)$", "time"),
    (r"(steer|delta)(_?angle)?(_?rear|_?r)$", "steer_rear"),
    (r"steering_?wheel|swa|hand_?wheel", "steering_wheel"),
    (r"(delta|steer)_?fl$", "steer_fl"),
    (r"(delta|steer)_?fr$", "steer_fr"),
    (r"^(delta|steer|steer_angle|steering_angle|road_?wheel_?angle)$", "steer"),
    (r"steer|delta(?!fl|fr)", "steer"),
    (r"^(u|vx|v_x|speed|velocity_x|vel_x|forward_velocity)$", "u"),
    (r"^(v|vy|v_y|velocity_y|vel_y|lateral_velocity)$", "v"),
    (r"yaw_?rate|^r$|^wz$|heading_rate", "yaw_rate"),
    (r"yaw_?(ang)?_?acc", "yaw_acc"),
    (r"^(ay|a_y|acc_?y|ay_?cg|lat_?acc)", "ay"),
    (r"(fy|force_y).*(front|_f$|^fyf)|^fyf", "fy_front"),
    (r"(fy|force_y).*(rear|_r$|^fyr)|^fyr", "fy_rear"),
    (r"^beta|side_?slip", "beta"),
]
_FORCE_FIELDS = ("wrench.force.y", "force.y", "data")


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
    if field == "data":  # std_msgs scalars: go by the topic name
        ch = suggest_name(topic.rsplit("/", 1)[-1])
        return None if ch is None else (rank, ch)
    return None


def suggest_name(name: str) -> str | None:
    """The canonical channel a column (or topic) name probably is, or None."""
    low = name.strip().lower()
    for pat, channel in NAME_PATTERNS:
        if re.search(pat, low):
            return channel
    return None


def _best(pairs: list[tuple[int, str, dict[str, Any]]]) -> dict[str, dict[str, Any]]:
    """For each channel the suggestion of lowest rank (the first on ties)."""
    out: dict[str, tuple[int, dict[str, Any]]] = {}
    for rank, channel, spec in pairs:
        if channel not in out or rank < out[channel][0]:
            out[channel] = (rank, spec)
    return {ch: spec for ch, (_, spec) in out.items()}


def inspect_messages(inv: LogInventory) -> dict[str, Any]:
    """The inspect report of a message log."""
    topics = []
    pairs: list[tuple[int, str, dict[str, Any]]] = []
    for t in inv.topics:
        span = None if t.start_ns is None or t.end_ns is None else (t.end_ns - t.start_ns) * 1e-9
        rate = (t.count - 1) / span if span and t.count > 1 else None
        found = {}
        for f in t.numeric_fields:
            hit = suggest_topic_field(t.topic, t.msgtype, f)
            if hit:
                found[f] = hit[1]
                pairs.append((hit[0], hit[1], {"topic": t.topic, "field": f}))
        topics.append({
            "topic": t.topic, "type": t.msgtype, "encoding": t.encoding, "count": t.count,
            "rate_hz": rate, "start_s": None if t.start_ns is None else t.start_ns * 1e-9,
            "span_s": span, "numeric_fields": t.numeric_fields, "suggested": found,
        })  # fmt: skip
    return {
        "file": inv.path,
        "format": inv.format,
        "topics": topics,
        "suggested_map": {"channels": _best(pairs)},
        "metadata": sorted(inv.metadata),
        "warnings": list(inv.warnings),
    }


def inspect_table(inv: TableInventory) -> dict[str, Any]:
    """The inspect report of a tabular log (CSV, Parquet)."""
    path, fmt, table = inv.path, inv.format, inv.table
    cols = []
    pairs: list[tuple[int, str, dict[str, Any]]] = []
    for name in table.column_names:
        ch = suggest_name(name)
        cols.append({"column": name, "type": str(table.column(name).type), "suggested": ch})
        if ch:
            pairs.append((0, ch, {"field": name}))
    info: dict[str, Any] = {"file": path, "format": fmt, "rows": table.num_rows, "columns": cols}
    suggested = _best(pairs)
    tcol = suggested.get("time", {}).get("field")
    info["warnings"] = []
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
    info["suggested_map"] = {"channels": suggested}
    return info


def inspect_log(path: str) -> dict[str, Any]:
    """Inspect any supported log, with plausibility warnings under the suggested map."""
    fmt = detect_format(path)
    inv = get_reader(fmt).inventory(path)
    messages = isinstance(inv, LogInventory)
    if isinstance(inv, MdfInventory):  # channel groups, listed by the MDF reader
        info = inspect_report(inv, suggest_name)
    elif isinstance(inv, LogInventory):
        info = inspect_messages(inv)
    else:
        info = inspect_table(inv)
    info["warnings"] += _plausibility(path, fmt, info["suggested_map"], messages)
    return info


def _plausibility(path: str, fmt: str, suggested: dict[str, Any], messages: bool) -> list[str]:
    """Plausibility warnings of the log read with the suggested map (none if unreadable)."""
    try:
        cmap = parse_channel_map(suggested["channels"], None, "suggested map")
        if messages and not cmap.channels:
            return []
        return check(read_log(path, fmt, cmap).signals)
    except YawqError:
        return []


def render_text(info: dict[str, Any]) -> str:
    """The human form of an inspect report, ending with a TOML map suggestion."""
    lines = [f"{info['file']}: {info['format']}"]
    if "groups" in info:
        lines = render_lines(info)
    elif "topics" in info:
        lines.append(f"{'topic':32} {'type':44} {'count':>7} {'rate Hz':>8} {'span s':>8}")
        for t in info["topics"]:
            rate = "" if t["rate_hz"] is None else f"{t['rate_hz']:.1f}"
            span = "" if t["span_s"] is None else f"{t['span_s']:.3f}"
            lines.append(f"{t['topic']:32} {t['type']:44} {t['count']:>7} {rate:>8} {span:>8}")
            for f, ch in t["suggested"].items():
                lines.append(f"    {f}  → {ch}")
    else:
        hz = info.get("rate_hz")
        lines.append(
            f"{info['rows']} rows"
            + (f", {info['span_s']:.3f} s" if info.get("span_s") is not None else "")
            + (f", {hz:.1f} Hz" if hz else "")
        )
        for c in info["columns"]:
            sug = f"  → {c['suggested']}" if c["suggested"] else ""
            lines.append(f"  {c['column']:28} {c['type']:12}{sug}")
    for w in info.get("warnings", []):
        lines.append(f"warning: {w}")
    chans = info["suggested_map"]["channels"]
    if chans:
        lines += ["", "# suggested channel map (check units and signs):", "[channels]"]
        for ch, spec in chans.items():
            body = ", ".join(f"{k} = {json.dumps(v)}" for k, v in spec.items())
            lines.append(f"{ch} = {{ {body} }}")
    return "\n".join(lines) + "\n"
