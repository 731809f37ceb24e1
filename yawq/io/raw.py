"""What message-log readers (MCAP, ROS 1 / ROS 2 bags) hand to the mapping stage.

A message log holds topics, each a stream of messages with its own clock and
rate. Readers do no physics and no unit conversion: they return, for each
requested ``(topic, field, clock)``, the raw numbers as a :class:`RawSeries`
with integer-nanosecond time stamps. ``yawq.io.mapping`` then applies units,
scales and signs, and ``yawq.signals`` aligns the series on one time base.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The clocks a message can be stamped with. ``header`` is the ROS
#: ``header.stamp`` inside the message (falls back to ``log`` for messages
#: without a header), ``log`` the MCAP log time / bag record time, ``publish``
#: the MCAP publish time.
CLOCKS = ("header", "log", "publish")


@dataclass(frozen=True)
class FieldRequest:
    """One numeric field wanted from one topic.

    ``field`` is a dotted path into the decoded message, e.g.
    ``twist.linear.x``; array elements are addressed by index, e.g.
    ``wheel_speeds.2`` or ``data.0``.
    """

    topic: str
    field: str
    clock: str = "header"
    #: which of several log channels (MCAP) / connections (ROS 1) on ``topic`` to read:
    #: by message type and/or id; empty/None: the topic must have exactly one
    msgtype: str = ""
    channel_id: int | None = None


@dataclass
class RawSeries:
    """The samples of one requested field, in file order (not yet sorted)."""

    request: FieldRequest
    t_ns: np.ndarray  # int64 nanoseconds on the requested clock
    values: np.ndarray  # float64
    clock_used: str = "header"  # the clock actually used (header may fall back to log)


@dataclass(frozen=True)
class LogChannel:
    """One channel (MCAP) or connection (bags) of a topic, as an error message lists it."""

    id: int
    msgtype: str
    encoding: str
    count: int | None  # messages, when the log says


#: the topics of yawq's own outputs (the annotated MCAP) begin so
YAWQ_TOPIC_PREFIX = "/yawq/"


@dataclass
class TopicInfo:
    """One topic of a message log, as ``yawq inspect`` shows it."""

    topic: str
    msgtype: str  # e.g. geometry_msgs/msg/TwistStamped
    encoding: str  # ros2msg | ros1msg | json | protobuf | cdr ...
    count: int
    start_ns: int | None  # log time of first / last message
    end_ns: int | None
    #: numeric leaf fields found in the first message, dotted paths
    numeric_fields: list[str] = field(default_factory=list)

    @property
    def yawq_output(self) -> bool:
        """A topic yawq itself wrote (``/yawq/verdict``, ``/yawq/summary`` of an
        annotated MCAP): listed, but no input channel is suggested from it."""
        return self.topic.startswith(YAWQ_TOPIC_PREFIX)


@dataclass
class LogInventory:
    """Everything ``yawq inspect`` reports about a message log."""

    path: str
    format: str  # mcap | ros1bag | ros2bag
    topics: list[TopicInfo]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)  # MCAP metadata records
    warnings: list[str] = field(default_factory=list)
