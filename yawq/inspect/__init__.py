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

The parts: :mod:`.suggest` (what a name, field or value range is),
:mod:`.report` (the report of a message log or table as read), :mod:`.check`
(:func:`inspect_log`: the report, with the suggested map read and checked on the
data) and :mod:`.render` (the text form).
"""

from __future__ import annotations

from .check import inspect_log
from .render import render_text
from .report import inspect_messages, inspect_table
from .suggest import range_unit, suggest_name, suggest_topic_field

__all__ = [
    "inspect_log",
    "inspect_messages",
    "inspect_table",
    "range_unit",
    "render_text",
    "suggest_name",
    "suggest_topic_field",
]
