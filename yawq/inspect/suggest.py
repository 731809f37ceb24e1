"""What a log's fields and columns probably are: channels from message types, field
paths and the names real loggers use (:mod:`yawq.naming`), units from name suffixes
and from value ranges (a yaw rate beyond 3 is deg/s), and the ranking of the
candidates when several fields are proposed for one channel."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..channels import REGISTRY as CHANNELS
from ..io.raw import LogInventory, TopicInfo
from ..naming import channel_of, unit_of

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

#: value ranges that give a unit away (99.9th percentile of |x|, in the unit yawq assumes):
#: dimension → (above this, the unit it likely is, why)
RANGE_UNITS: dict[str, tuple[float, str, str]] = {
    "rate": (3.0, "deg/s", "a yaw rate beyond 3 rad/s (170°/s) is deg/s"),
    "angle": (1.0, "deg", "a road-wheel angle beyond 1 rad is degrees (or a steering-wheel angle)"),
    "angacc": (15.0, "deg/s^2", "a yaw acceleration beyond 15 rad/s² is deg/s²"),
    "speed": (90.0, "km/h", "a speed beyond 90 m/s is km/h"),
}  # fmt: skip
STEERING_WHEEL_RAD_LIMIT = 12.0  # a steering-wheel angle beyond 12 "rad" is degrees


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
    if channel == "beta":  # an angle, but no road wheel's
        why = "a side-slip angle beyond 1 rad is degrees"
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
