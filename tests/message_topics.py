"""Message-log test data: one topic of every supported message type with distinct
values per field and distinct header / log / publish clocks per topic, and a custom
type (``Probe``) defined only in the file."""

from __future__ import annotations

from typing import Any

import numpy as np

from yawq.samples.msgwrite import FORMATS, TopicData

N = 300
T0 = 1_700_000_000_123_456_789
DT = 10_000_000  # 100 Hz

MCAP_FORMATS = [f for f in FORMATS if f.startswith("mcap-")]
BAG_FORMATS = ["ros1bag", "ros2bag-sqlite3", "ros2bag-mcap"]

#: topic -> (msgtype, {field: is_float32}, has a stamp)
TYPES: dict[str, tuple[str, dict[str, bool], bool]] = {
    "/twist_stamped": (
        "geometry_msgs/msg/TwistStamped",
        {"twist.linear.x": False, "twist.angular.z": False},
        True,
    ),
    "/twist": ("geometry_msgs/msg/Twist", {"linear.x": False, "angular.z": False}, False),
    "/wrench": (
        "geometry_msgs/msg/WrenchStamped",
        {"wrench.force.x": False, "wrench.torque.z": False},
        True,
    ),
    "/vector": ("geometry_msgs/msg/Vector3Stamped", {"vector.y": False}, True),
    "/odom": (
        "nav_msgs/msg/Odometry",
        {"twist.twist.linear.x": False, "pose.pose.position.x": False, "pose.covariance.7": False},
        True,
    ),
    "/imu": (
        "sensor_msgs/msg/Imu",
        {
            "angular_velocity.z": False,
            "linear_acceleration.y": False,
            "orientation_covariance.4": False,
        },
        True,
    ),
    "/f64": ("std_msgs/msg/Float64", {"data": False}, False),
    "/f32": ("std_msgs/msg/Float32", {"data": True}, False),
    "/ackermann": (
        "ackermann_msgs/msg/AckermannDriveStamped",
        {"drive.speed": True, "drive.steering_angle": True},
        True,
    ),
    "/steering": (
        "autoware_auto_vehicle_msgs/msg/SteeringReport",
        {"steering_tire_angle": True},
        True,
    ),
    "/velocity": (
        "autoware_auto_vehicle_msgs/msg/VelocityReport",
        {"longitudinal_velocity": True, "heading_rate": True},
        True,
    ),
}


def t_ns(n: int = N) -> np.ndarray:
    return T0 + np.arange(n, dtype=np.int64) * DT


def make_topics(n: int = N) -> list[TopicData]:
    """Every supported type, distinct values per field, distinct clocks per topic."""
    rng = np.random.default_rng(7)
    out: list[TopicData] = []
    for k, (topic, (msgtype, fields, _stamp)) in enumerate(TYPES.items()):
        values = {f: rng.normal(0.0, 10.0, n) for f in fields}
        log_off = rng.integers(1_000, 5_000_000, n).astype(np.int64)
        pub_off = -rng.integers(1, 900_000, n).astype(np.int64)
        t = t_ns(n) + k * 1_000
        out.append(TopicData(topic, msgtype, t, values, log_off, pub_off))
    return out


def expected(td: TopicData, field: str) -> np.ndarray:
    vals = np.asarray(td.fields[field], dtype=np.float64)
    if TYPES[td.topic][1][field]:
        return vals.astype(np.float32).astype(np.float64)
    return vals


PROBE = "yawq_test_msgs/msg/Probe"
PROBE_MSG = "std_msgs/Header header\nfloat64 value\nint32 count\nfloat32[3] triple\n"


def probe_topic(n: int = 40) -> TopicData:
    return TopicData(
        "/probe",
        PROBE,
        t_ns(n),
        {
            "value": np.linspace(-2.0, 3.0, n),
            "count": np.arange(n) - 5,
            "triple.2": np.arange(n) * 0.5,
        },
    )


def copy_messages(reader: Any, writer: Any) -> dict[int, int]:
    """Every schema, channel and message of an MCAP ``reader`` (its summary's records)
    into a started ``writer``, in file order; the writer's channel id for each of the
    reader's."""
    summary = reader.get_summary()
    assert summary is not None
    sids = {
        s.id: writer.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()
    }
    cids = {
        c.id: writer.register_channel(c.topic, c.message_encoding, sids[c.schema_id])
        for c in summary.channels.values()
    }
    for _, ch, m in reader.iter_messages(log_time_order=False):
        writer.add_message(cids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
    return cids
