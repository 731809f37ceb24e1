"""What the annotated MCAP's messages hold: the topic and schema names, the
``/yawq/verdict`` fields (:data:`VERDICT_FIELDS`, one per annotated-table column;
their CDR layout and message definition are :mod:`~yawq.outputs.mcap_out.cdr`'s),
and the summary JSON in the form Foxglove's JSON-schema parser can type
(:func:`foxglove_form`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import pyarrow as pa

from ..annotated import yawq_columns

VERDICT_TOPIC = "/yawq/verdict"
SUMMARY_TOPIC = "/yawq/summary"
#: the verdict's message definition (ros2msg, ROS 2's package/msg/Type form)
VERDICT_SCHEMA_NAME = "yawq/msg/Verdict"
SUMMARY_SCHEMA_NAME = "yawq.Summary"


@dataclass(frozen=True)
class VerdictField:
    """One field of a ``/yawq/verdict`` message, from one annotated-table column."""

    column: str  # in the annotated table
    key: str  # in the message
    description: str


#: the candidate fields; a message carries those whose column the annotated table has
#: (so a column added to the table, e.g. ``event``, is picked up here by adding it to
#: this list; its CDR type follows the column's Arrow type: float32 for floats, the
#: same width for integers). The sample's time is no field: it is the message's
#: log_time (:data:`TIME_NOTE`)
VERDICT_FIELDS = (
    VerdictField("state", "state", "under | neutral | over | undefined"),
    VerdictField("state", "state_code", "-1 under, 0 neutral, 1 over, 2 undefined (the constants above)"),
    VerdictField("q_s", "q_s", "Q_s: -1 under, 0 neutral, +1 over; NaN where the sample is undefined"),
    VerdictField("q", "q", "Q = eps_d / eps_n; NaN where undefined"),
    VerdictField("eps_d", "eps_d", "dynamic normalised yaw impulse eps_d (eq. 1); NaN where undefined"),
    VerdictField("eps_n", "eps_n", "neutral kinematic yaw impulse eps_n (eq. 15); NaN where undefined"),
    VerdictField("q_reliable", "q_reliable", "false where |eps_n| is small or eps_d, eps_n differ in sign"),
    VerdictField("confidence", "confidence", "chance the noise did not flip the call (0.5-1); NaN where undefined"),
    VerdictField("bridged", "bridged", "true where the state comes from the minimum-segment rule: the sample itself was undefined (within the noise, or at a zero crossing of the yaw moment or slip sum) and takes the state around it"),
    VerdictField("segment", "segment", "index of the run of equal state the sample belongs to"),
    VerdictField("event", "event", "the event (manoeuvre: corner, reversal or step) the sample belongs to; -1 outside events"),
)  # fmt: skip


def verdict_fields(table: pa.Table) -> list[VerdictField]:
    """The :data:`VERDICT_FIELDS` whose column ``table`` has, each with the name of that
    column (``yawq_q_s``: :func:`~yawq.outputs.annotated.yawq_columns`)."""
    names = yawq_columns(table)
    return [replace(f, column=names[f.column]) for f in VERDICT_FIELDS if f.column in names]


#: where a verdict message's time is (it has no time field)
TIME_NOTE = (
    "The sample's instant is the message's log_time (= publish_time), in ns on the log's "
    "own clock; its time in s since the log's first sample is (log_time - time_origin_ns) "
    "/ 1e9, time_origin_ns being in the file's yawq.output metadata record"
)

#: what a message holds for a null of these integer fields (the annotated table's null
#: convention; the messages keep theirs: -1 outside the events)
_NULL_AS = {"event": -1}


def foxglove_form(value: Any) -> tuple[Any, dict[str, Any]]:
    """``value`` (the summary JSON) as Foxglove's JSON-schema parser can type it, and
    its schema: objects keep the members that can be typed (a null member is left
    out, as the verdict's undefined fields are), arrays their typed items (the union
    of all elements; integers among numbers are numbers). An array holding a null, an
    array or values of different types is left out: Foxglove types a field with one
    type, never ``null`` or a type list, and no arrays of arrays. The value returned
    validates against the schema returned."""
    form = _form(value)
    if form is None or form[1].get("type") != "object":
        return {}, {"type": "object", "properties": {}}
    return form


def _form(value: Any) -> tuple[Any, dict[str, Any]] | None:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return None
    if isinstance(value, bool):
        return value, {"type": "boolean"}
    if isinstance(value, int):
        return value, {"type": "integer"}
    if isinstance(value, float):
        return value, {"type": "number"}
    if isinstance(value, str):
        return value, {"type": "string"}
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        props: dict[str, Any] = {}
        for k, v in value.items():
            got = _form(v)
            if got is not None:
                out[str(k)], props[str(k)] = got
        return out, {"type": "object", "properties": props}
    if isinstance(value, list | tuple):
        flat = _flat_records(value)
        if flat is not None:
            return flat
        forms = [_form(v) for v in value]
        items = [f for f in forms if f is not None]
        if len(items) < len(forms):
            return None
        item: dict[str, Any] | None = items[0][1] if items else _NO_ITEMS
        for _, s in items[1:]:
            item = None if item is None else _union(item, s)
        if item is None or item["type"] == "array":
            return None
        return [v for v, _ in items], {"type": "array", "items": item}
    return None


#: the items of an empty array (some type is needed; it unites with any other)
_NO_ITEMS: dict[str, Any] = {"type": "string"}

_SCALAR_TYPES = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _flat_records(value: list[Any] | tuple[Any, ...]) -> tuple[Any, dict[str, Any]] | None:
    """:func:`_form` of a list of objects whose members are all scalars (the segments,
    the events' flat parts), in one pass over the members; None for any other list
    (or one holding a non-finite float), which :func:`_form` walks element by element."""
    if not value or not all(type(v) is dict for v in value):
        return None
    seen: dict[str, set[str]] = {}
    dropped = False
    for d in value:
        for k, v in d.items():
            t = _SCALAR_TYPES.get(type(v))
            if t is None:
                if v is not None:
                    return None  # a nested value: element by element
                dropped = True
                continue
            if t == "number" and not math.isfinite(v):
                return None
            seen.setdefault(k, set()).add(t)
    props: dict[str, Any] = {}
    for k, types in seen.items():
        if len(types) == 1:
            props[str(k)] = {"type": next(iter(types))}
        elif types == {"integer", "number"}:
            props[str(k)] = {"type": "number"}
        else:
            return None
    rows = [{k: v for k, v in d.items() if v is not None} for d in value] if dropped else value
    return list(rows), {"type": "array", "items": {"type": "object", "properties": props}}


def _union(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any] | None:
    """One schema for elements of schemas ``a`` and ``b`` (None: none)."""
    ta, tb = a["type"], b["type"]
    if ta == tb == "object":
        props = dict(a["properties"])
        for k, v in b["properties"].items():
            if k in props:
                u = _union(props[k], v)
                if u is None:
                    return None
                props[k] = u
            else:
                props[k] = v
        return {"type": "object", "properties": props}
    if ta == tb == "array":
        if a["items"] is _NO_ITEMS or b["items"] is _NO_ITEMS:  # an empty array: any items
            return b if a["items"] is _NO_ITEMS else a
        u = _union(a["items"], b["items"])
        return None if u is None else {"type": "array", "items": u}
    if ta == tb:
        return a
    if {ta, tb} == {"integer", "number"}:
        return {"type": "number"}
    return None


def schema_of(value: Any) -> dict[str, Any]:
    """The schema of :func:`foxglove_form` of ``value``."""
    return foxglove_form(value)[1]
