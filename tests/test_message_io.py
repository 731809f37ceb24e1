"""Tests of the message-log IO layer: MCAP / ROS bag writers and readers."""

from __future__ import annotations

import shutil
import sqlite3
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from yawq.errors import InputError, UsageError
from yawq.io.formats.mcap.log import inventory_mcap, mcap_metadata, read_mcap
from yawq.io.formats.rosbag.bag import bag_metadata, inventory_bag, read_bag
from yawq.io.raw import FieldRequest, RawSeries
from yawq.samples.msgwrite import TopicData, write_message_log

from .conftest import SAMPLES, invoke, one_error_line
from .message_topics import (
    BAG_FORMATS,
    FORMATS,
    MCAP_FORMATS,
    PROBE,
    PROBE_MSG,
    TYPES,
    N,
    expected,
    make_topics,
    probe_topic,
    t_ns,
)


def _suffix(fmt: str) -> str:
    return ".mcap" if fmt.startswith("mcap") else ".bag" if fmt == "ros1bag" else ""


def _read(
    path: Path, reqs: list[FieldRequest], warns: list[str] | None = None
) -> dict[FieldRequest, RawSeries]:
    if path.suffix == ".mcap":
        return read_mcap(path, reqs, warnings=warns)
    return read_bag(path, reqs, warnings=warns)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("logs")
    topics = make_topics()
    out: dict[str, Path] = {}
    for fmt in FORMATS:
        path = base / f"run_{fmt}{_suffix(fmt)}"
        meta = None if fmt == "ros1bag" else {"vehicle": {"mass_kg": "1520", "name": "test car"}}
        write_message_log(path, fmt, topics, metadata=meta)
        out[fmt] = path
    return out


@pytest.fixture(scope="module")
def topics() -> dict[str, TopicData]:
    return {td.topic: td for td in make_topics()}


# ------------------------------------------------------------------ round trip


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("clock", ["header", "log", "publish"])
def test_round_trip_every_type(
    fmt: str, clock: str, logs: dict[str, Path], topics: dict[str, TopicData]
) -> None:
    path = logs[fmt]
    reqs = [FieldRequest(t, f, clock) for t, (_m, fields, _s) in TYPES.items() for f in fields]
    if fmt.startswith("ros") and clock == "publish":
        with pytest.raises(InputError, match="no publish time") as err:
            _read(path, reqs)
        assert str(path) in str(err.value)
        return
    warns: list[str] = []
    result = _read(path, reqs, warns)
    assert warns == []
    assert list(result) == reqs
    for req in reqs:
        td = topics[req.topic]
        series = result[req]
        assert series.request == req
        assert series.t_ns.dtype == np.int64
        assert series.values.dtype == np.float64
        np.testing.assert_array_equal(series.values, expected(td, req.field))
        has_stamp = TYPES[req.topic][2]
        if clock == "header" and has_stamp:
            assert series.clock_used == "header"
            np.testing.assert_array_equal(series.t_ns, td.t_ns)
        elif clock == "publish":
            assert series.clock_used == "publish"
            np.testing.assert_array_equal(series.t_ns, td.publish_times())
        else:
            assert series.clock_used == "log"
            np.testing.assert_array_equal(series.t_ns, td.log_times())


def test_timestamps_are_distinct_per_clock(topics: dict[str, TopicData]) -> None:
    td = topics["/twist_stamped"]
    assert not np.array_equal(td.t_ns, td.log_times())
    assert not np.array_equal(td.log_times(), td.publish_times())


@pytest.mark.parametrize("compression", ["lz4", "zstd", "none"])
def test_mcap_compression(tmp_path: Path, compression: str) -> None:
    path = tmp_path / "c.mcap"
    topics = make_topics(200)
    write_message_log(path, "mcap-ros2", topics, compression=compression, chunk_size=4096)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert len(summary.chunk_indexes) > 3
    want = "" if compression == "none" else compression
    assert {c.compression for c in summary.chunk_indexes} == {want}
    req = FieldRequest("/imu", "angular_velocity.z")
    got = read_mcap(path, [req])[req]
    np.testing.assert_array_equal(got.values, topics[5].fields["angular_velocity.z"])
    np.testing.assert_array_equal(got.t_ns, topics[5].t_ns)


def test_bag_compression_variants(tmp_path: Path) -> None:
    topics = make_topics(50)
    req = FieldRequest("/odom", "pose.covariance.7", "log")
    for fmt, comp in [("ros1bag", "lz4"), ("ros1bag", "none"), ("ros2bag-mcap", "none")]:
        path = tmp_path / f"{fmt}_{comp}{_suffix(fmt)}"
        write_message_log(path, fmt, topics, compression=comp)
        got = read_bag(path, [req])[req]
        np.testing.assert_array_equal(got.values, topics[4].fields["pose.covariance.7"])
        np.testing.assert_array_equal(got.t_ns, topics[4].log_times())
    with pytest.raises(ValueError, match="only zstd"):
        write_message_log(tmp_path / "x", "ros2bag-mcap", topics, compression="lz4")


def test_bare_db3_and_metadata_yaml_paths(
    logs: dict[str, Path], topics: dict[str, TopicData]
) -> None:
    folder = logs["ros2bag-sqlite3"]
    db3 = next(folder.glob("*.db3"))
    req = FieldRequest("/velocity", "longitudinal_velocity")
    for path in (db3, folder / "metadata.yaml", folder):
        got = read_bag(path, [req])[req]
        np.testing.assert_array_equal(got.values, expected(topics["/velocity"], req.field))
        np.testing.assert_array_equal(got.t_ns, topics["/velocity"].t_ns)


def test_folder_with_db3_but_no_metadata(tmp_path: Path, logs: dict[str, Path]) -> None:
    folder = tmp_path / "nometa"
    folder.mkdir()
    shutil.copy(next(logs["ros2bag-sqlite3"].glob("*.db3")), folder / "x.db3")
    warns: list[str] = []
    req = FieldRequest("/f64", "data")
    got = read_bag(folder, [req], warns)[req]
    assert got.values.size == N
    assert len(warns) == 1 and "no metadata.yaml" in warns[0]


def test_ros1_type_names_and_duplicate_requests(tmp_path: Path) -> None:
    t = t_ns(10)
    td = TopicData("/a", "geometry_msgs/TwistStamped", t, {"twist.linear.x": np.arange(10.0)})
    path = tmp_path / "a.bag"
    write_message_log(path, "ros1bag", [td])
    req = FieldRequest("/a", "twist.linear.x")
    got = read_bag(path, [req, req])
    assert list(got) == [req]
    np.testing.assert_array_equal(got[req].values, np.arange(10.0))
    inv = inventory_bag(path)
    assert inv.topics[0].msgtype == "geometry_msgs/msg/TwistStamped"


def test_zero_header_stamps_fall_back_to_log(tmp_path: Path) -> None:
    log_off = t_ns(20)
    td = TopicData(
        "/z",
        "geometry_msgs/msg/TwistStamped",
        np.zeros(20, np.int64),
        {"twist.linear.x": np.arange(20.0)},
        log_offset_ns=log_off,
    )
    path = tmp_path / "z.mcap"
    write_message_log(path, "mcap-ros2", [td])
    warns: list[str] = []
    req = FieldRequest("/z", "twist.linear.x", "header")
    got = read_mcap(path, [req], warns)[req]
    assert got.clock_used == "log"
    np.testing.assert_array_equal(got.t_ns, log_off)
    assert warns == ["/z: every header stamp is zero; using log time instead"]


def test_warnings_go_to_warnings_module_when_no_list(tmp_path: Path) -> None:
    td = TopicData(
        "/z", "geometry_msgs/msg/TwistStamped", np.zeros(3, np.int64), {}, log_offset_ns=t_ns(3)
    )
    path = tmp_path / "z.mcap"
    write_message_log(path, "mcap-json", [td])
    with pytest.warns(UserWarning, match="every header stamp is zero"):
        read_mcap(path, [FieldRequest("/z", "twist.linear.x")])


# ------------------------------------------------------------------- inventory


def test_inventory_mcap(logs: dict[str, Path], topics: dict[str, TopicData]) -> None:
    inv = inventory_mcap(logs["mcap-ros2"])
    assert inv.format == "mcap"
    assert inv.path == str(logs["mcap-ros2"])
    assert inv.warnings == []
    assert [t.topic for t in inv.topics] == sorted(TYPES)
    by = {t.topic: t for t in inv.topics}
    for topic, (msgtype, fields, _s) in TYPES.items():
        info = by[topic]
        assert info.msgtype == msgtype
        assert info.encoding == "ros2msg"
        assert info.count == N
        assert info.start_ns == int(topics[topic].log_times().min())
        assert info.end_ns == int(topics[topic].log_times().max())
        assert set(fields) <= set(info.numeric_fields)
    assert by["/twist_stamped"].numeric_fields == [
        "header.stamp.sec",
        "header.stamp.nanosec",
        "twist.linear.x",
        "twist.linear.y",
        "twist.linear.z",
        "twist.angular.x",
        "twist.angular.y",
        "twist.angular.z",
    ]
    assert by["/steering"].numeric_fields == ["stamp.sec", "stamp.nanosec", "steering_tire_angle"]
    assert by["/f32"].numeric_fields == ["data"]
    imu = by["/imu"].numeric_fields
    assert [f for f in imu if f.startswith("orientation_covariance")] == [
        f"orientation_covariance.{i}" for i in range(9)
    ]
    assert inv.metadata == {"vehicle": {"mass_kg": "1520", "name": "test car"}}


@pytest.mark.parametrize(
    ("fmt", "encoding", "stamp_fields"),
    [
        ("mcap-ros1", "ros1msg", ["header.seq", "header.stamp.secs", "header.stamp.nsecs"]),
        ("mcap-json", "json", ["header.stamp.sec", "header.stamp.nanosec"]),
        ("mcap-protobuf", "protobuf", ["header.stamp.sec", "header.stamp.nanosec"]),
        ("mcap-ros2idl", "ros2idl", ["header.stamp.sec", "header.stamp.nanosec"]),
        ("ros1bag", "ros1msg", ["header.seq", "header.stamp.sec", "header.stamp.nanosec"]),
        ("ros2bag-sqlite3", "cdr", ["header.stamp.sec", "header.stamp.nanosec"]),
        ("ros2bag-mcap", "cdr", ["header.stamp.sec", "header.stamp.nanosec"]),
    ],
)
def test_inventory_other_formats(
    fmt: str,
    encoding: str,
    stamp_fields: list[str],
    logs: dict[str, Path],
    topics: dict[str, TopicData],
) -> None:
    path = logs[fmt]
    inv = inventory_mcap(path) if fmt.startswith("mcap") else inventory_bag(path)
    assert inv.format == {
        "ros1bag": "ros1bag",
        "ros2bag-sqlite3": "ros2bag",
        "ros2bag-mcap": "ros2bag",
    }.get(fmt, "mcap")
    by = {t.topic: t for t in inv.topics}
    assert sorted(by) == sorted(TYPES)
    for topic, (msgtype, _f, _s) in TYPES.items():
        assert by[topic].msgtype == msgtype
        assert by[topic].count == N
        assert by[topic].encoding == encoding
        assert by[topic].start_ns == int(topics[topic].log_times().min())
        assert by[topic].end_ns == int(topics[topic].log_times().max())
    assert by["/wrench"].numeric_fields == [
        *stamp_fields,
        "wrench.force.x",
        "wrench.force.y",
        "wrench.force.z",
        "wrench.torque.x",
        "wrench.torque.y",
        "wrench.torque.z",
    ]
    assert by["/velocity"].numeric_fields[-3:] == [
        "longitudinal_velocity",
        "lateral_velocity",
        "heading_rate",
    ]
    assert inv.warnings == []


def test_metadata_round_trip(logs: dict[str, Path], tmp_path: Path) -> None:
    want = {"vehicle": {"mass_kg": "1520", "name": "test car"}}
    for fmt in MCAP_FORMATS:
        assert mcap_metadata(logs[fmt]) == want
    for fmt in ("ros2bag-sqlite3", "ros2bag-mcap"):
        assert bag_metadata(logs[fmt]) == want
        assert inventory_bag(logs[fmt]).metadata == want
    assert bag_metadata(logs["ros1bag"]) == {}
    with pytest.raises(ValueError, match="cannot carry metadata"):
        write_message_log(tmp_path / "m.bag", "ros1bag", [], metadata=want)
    assert list(tmp_path.iterdir()) == []


def test_mcap_metadata_multiple_records(tmp_path: Path) -> None:
    path = tmp_path / "m.mcap"
    meta = {
        "vehicle": {"wheelbase_m": "2.7"},
        "channel_map": {"speed": "/odom twist.twist.linear.x"},
    }
    write_message_log(path, "mcap-ros2", make_topics(5), metadata=meta)
    assert mcap_metadata(path) == meta


# ------------------------------------------------------------ custom types


@pytest.mark.parametrize(
    "fmt", ["mcap-ros2", "mcap-ros1", "mcap-ros2idl", "mcap-json", "mcap-protobuf", *BAG_FORMATS]
)
def test_custom_type_decoded_from_file_definitions(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / f"p{_suffix(fmt)}"
    td = probe_topic()
    write_message_log(path, fmt, [td], extra_definitions={PROBE: PROBE_MSG})
    reqs = [
        FieldRequest("/probe", "value"),
        FieldRequest("/probe", "count", "log"),
        FieldRequest("/probe", "triple.2"),
    ]
    got = _read(path, reqs)
    np.testing.assert_array_equal(got[reqs[0]].values, td.fields["value"])
    np.testing.assert_array_equal(got[reqs[1]].values, td.fields["count"].astype(float))
    np.testing.assert_array_equal(got[reqs[2]].values, td.fields["triple.2"])
    assert got[reqs[0]].clock_used == "header"
    np.testing.assert_array_equal(got[reqs[0]].t_ns, td.t_ns)


@pytest.mark.parametrize("fmt", BAG_FORMATS)
def test_fresh_typestore_reads_nonstandard_types(logs: dict[str, Path], fmt: str) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = logs[fmt]
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert "steering_tire_angle" in conns["/steering"].msgdef.data
        assert "AckermannDrive" in conns["/ackermann"].msgdef.data
        for topic in ("/steering", "/velocity", "/ackermann"):
            conn = conns[topic]
            _c, _t, raw = next(iter(reader.messages(connections=[conn])))
            msg = reader.deserialize(raw, conn.msgtype)
            assert type(msg).__msgtype__ == TYPES[topic][0]


def test_mcap_schema_carries_nonstandard_definitions(logs: dict[str, Path]) -> None:
    with logs["mcap-ros2"].open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    schemas = {s.name: s.data.decode() for s in summary.schemas.values()}
    assert "float32 steering_angle" in schemas["ackermann_msgs/msg/AckermannDriveStamped"]
    assert "float32 heading_rate" in schemas["autoware_auto_vehicle_msgs/msg/VelocityReport"]


def test_db3_without_definition_unknown_type(tmp_path: Path) -> None:
    folder = tmp_path / "old"
    write_message_log(
        folder,
        "ros2bag-sqlite3",
        [probe_topic(), make_topics(10)[0]],
        extra_definitions={PROBE: PROBE_MSG},
    )
    db3 = next(folder.glob("*.db3"))
    with sqlite3.connect(db3) as con:
        con.execute("DELETE FROM message_definitions WHERE topic_type = ?", (PROBE,))
    with pytest.raises(InputError, match="yawq_test_msgs/msg/Probe is not defined") as err:
        read_bag(folder, [FieldRequest("/probe", "value")])
    assert str(folder) in str(err.value)
    got = read_bag(folder, [FieldRequest("/twist_stamped", "twist.linear.x")])
    assert next(iter(got.values())).values.size == 10
    inv = inventory_bag(folder)
    assert any("Probe is not defined" in w for w in inv.warnings)


def test_db3_without_any_definitions_uses_known_types(tmp_path: Path) -> None:
    folder = tmp_path / "older"
    tds = make_topics(10)
    write_message_log(folder, "ros2bag-sqlite3", tds)
    with sqlite3.connect(next(folder.glob("*.db3"))) as con:
        con.execute("DELETE FROM message_definitions")
    req = FieldRequest("/steering", "steering_tire_angle")
    got = read_bag(folder, [req])[req]
    np.testing.assert_array_equal(got.values, expected(tds[9], req.field))


# ----------------------------------------------------------- writer behaviour


def test_write_is_atomic_and_overwrites(tmp_path: Path) -> None:
    tds = make_topics(5)
    for fmt in FORMATS:
        path = tmp_path / f"o_{fmt}{_suffix(fmt)}"
        write_message_log(path, fmt, tds)
        write_message_log(path, fmt, tds[:2])
        inv = inventory_mcap(path) if fmt.startswith("mcap") else inventory_bag(path)
        assert [t.topic for t in inv.topics] == sorted(td.topic for td in tds[:2])
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    bad = [TopicData("/a", "geometry_msgs/msg/Twist", t_ns(3), {"linear.q": np.zeros(3)})]
    for fmt in FORMATS:
        with pytest.raises(ValueError, match=r"no field 'linear\.q'"):
            write_message_log(tmp_path / f"f{_suffix(fmt)}", fmt, bad)
    unknown = [TopicData("/a", "nope_msgs/msg/Nope", t_ns(3))]
    with pytest.raises(ValueError, match="unknown message type"):
        write_message_log(tmp_path / "u.mcap", "mcap-ros2", unknown)
    assert list(tmp_path.iterdir()) == []


def test_writer_rejects_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown format"):
        write_message_log(tmp_path / "x", "csv", [])
    with pytest.raises(ValueError, match="unknown compression"):
        write_message_log(tmp_path / "x.mcap", "mcap-ros2", [], compression="gzip")
    short = [TopicData("/a", "std_msgs/msg/Float64", t_ns(3), {"data": np.zeros(2)})]
    with pytest.raises(ValueError, match="2 values"):
        write_message_log(tmp_path / "x.mcap", "mcap-ros2", short)


# ------------------------------------------------------------------ MCAP errors


def _mcap_file(tmp_path: Path, compression: str = "zstd") -> tuple[Path, list[TopicData]]:
    path = tmp_path / f"t_{compression}.mcap"
    tds = make_topics(200)
    write_message_log(path, "mcap-ros2", tds, compression=compression, chunk_size=2048)
    return path, tds


def _truncate(src: Path, dst: Path, size: int) -> Path:
    dst.write_bytes(src.read_bytes()[:size])
    return dst


def _summary_start(path: Path) -> int:
    data = path.read_bytes()
    # footer record: opcode(1) length(8) summary_start(8) summary_offset_start(8) crc(4); magic(8)
    return int(struct.unpack("<Q", data[-28:-20])[0])


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_truncated_mid_chunk_recovers_complete_chunks(tmp_path: Path, compression: str) -> None:
    path, tds = _mcap_file(tmp_path, compression)
    size = path.stat().st_size
    req = FieldRequest("/odom", "twist.twist.linear.x")
    for frac in (0.3, 0.5, 0.8):
        cut = _truncate(path, tmp_path / "cut.mcap", int(size * frac))
        warns: list[str] = []
        got = read_mcap(cut, [req], warns)[req]
        k = got.values.size
        assert 0 < k < 200
        np.testing.assert_array_equal(got.values, tds[4].fields[req.field][:k])
        np.testing.assert_array_equal(got.t_ns, tds[4].t_ns[:k])
        assert len(warns) == 1
        assert warns[0].startswith("file is truncated (no footer)")
        assert "before the damage" in warns[0]
        inv = inventory_mcap(cut)
        assert inv.warnings and "truncated" in inv.warnings[0]
        assert {t.topic: t.count for t in inv.topics}["/odom"] >= k


def test_truncated_before_summary_recovers_everything(tmp_path: Path) -> None:
    path, tds = _mcap_file(tmp_path)
    cut = _truncate(path, tmp_path / "cut.mcap", _summary_start(path))
    warns: list[str] = []
    req = FieldRequest("/steering", "steering_tire_angle", "publish")
    got = read_mcap(cut, [req], warns)[req]
    np.testing.assert_array_equal(got.values, expected(tds[9], req.field))
    np.testing.assert_array_equal(got.t_ns, tds[9].publish_times())
    assert len(warns) == 1 and "truncated" in warns[0]
    assert mcap_metadata(cut) == {}


@pytest.mark.parametrize("size", [3, 8, 20])
def test_truncated_inside_header_is_an_error(tmp_path: Path, size: int) -> None:
    path, _ = _mcap_file(tmp_path)
    cut = _truncate(path, tmp_path / "cut.mcap", size)
    with pytest.raises(InputError, match="truncated") as err:
        read_mcap(cut, [FieldRequest("/odom", "twist.twist.linear.x")])
    assert str(cut) in str(err.value)
    with pytest.raises(InputError, match="truncated"):
        inventory_mcap(cut)


def test_damaged_summary_falls_back_to_linear_scan(tmp_path: Path) -> None:
    path, tds = _mcap_file(tmp_path)
    data = bytearray(path.read_bytes())
    start = _summary_start(path)
    data[start : start + 40] = b"\xff" * 40
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    warns: list[str] = []
    req = FieldRequest("/imu", "linear_acceleration.y")
    got = read_mcap(bad, [req], warns)[req]
    np.testing.assert_array_equal(got.values, tds[5].fields[req.field])
    assert len(warns) == 1 and "summary section is damaged" in warns[0]


def test_garbage_and_empty_mcap(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"this is not an mcap file at all" * 10)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    req = [FieldRequest("/a", "b")]
    with pytest.raises(InputError, match="not an MCAP file") as err:
        read_mcap(garbage, req)
    assert str(err.value) == f"{garbage}: not an MCAP file (bad magic bytes at start)"
    with pytest.raises(InputError, match="empty file") as err:
        read_mcap(empty, req)
    assert str(empty) in str(err.value)
    for func in (inventory_mcap, mcap_metadata):
        with pytest.raises(InputError, match="not an MCAP file"):
            func(garbage)
    with pytest.raises(InputError, match="no such file"):
        read_mcap(tmp_path / "missing.mcap", req)
    with pytest.raises(InputError, match="is a folder"):
        read_mcap(tmp_path, req)


def test_missing_topic_lists_topics(logs: dict[str, Path]) -> None:
    path = logs["mcap-ros2"]
    with pytest.raises(InputError) as err:
        read_mcap(path, [FieldRequest("/nope", "data")])
    assert str(err.value) == f"{path}: topic /nope not found; topics: " + ", ".join(sorted(TYPES))


@pytest.mark.parametrize(
    "fmt", ["mcap-ros2", "mcap-json", "mcap-protobuf", "mcap-ros1", *BAG_FORMATS]
)
def test_missing_and_non_numeric_field(logs: dict[str, Path], fmt: str) -> None:
    path = logs[fmt]
    with pytest.raises(InputError) as err:
        _read(path, [FieldRequest("/vector", "vector.q")])
    text = str(err.value)
    assert text.startswith(f"{path}: topic /vector (geometry_msgs/msg/Vector3Stamped) ")
    assert "has no field 'vector.q'; numeric fields: " in text
    assert text.endswith("vector.x, vector.y, vector.z")
    with pytest.raises(InputError, match=r"field 'header\.frame_id' is not numeric"):
        _read(path, [FieldRequest("/vector", "header.frame_id")])
    with pytest.raises(InputError, match=r"has no field 'orientation_covariance\.9'"):
        _read(path, [FieldRequest("/imu", "orientation_covariance.9")])


def test_topic_with_zero_messages(tmp_path: Path) -> None:
    tds = [
        *make_topics(5),
        TopicData("/empty", "std_msgs/msg/Float64", np.zeros(0, np.int64), {"data": np.zeros(0)}),
    ]
    for fmt in ["mcap-ros2", "mcap-json", *BAG_FORMATS]:
        path = tmp_path / f"e_{fmt}{_suffix(fmt)}"
        write_message_log(path, fmt, tds)
        with pytest.raises(InputError) as err:
            _read(path, [FieldRequest("/empty", "data")])
        assert str(err.value) == f"{path}: topic /empty has no messages"
        inv = inventory_mcap(path) if fmt.startswith("mcap") else inventory_bag(path)
        empty = next(t for t in inv.topics if t.topic == "/empty")
        assert (empty.count, empty.start_ns, empty.end_ns, empty.numeric_fields) == (
            0,
            None,
            None,
            [],
        )


def _raw_mcap(path: Path, encoding: str, schema_encoding: str, schema: bytes) -> Path:
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start()
        sid = w.register_schema("pkg/msg/Thing", schema_encoding, schema)
        cid = w.register_channel("/thing", encoding, sid)
        w.add_message(cid, log_time=1, data=b"\x00\x01\x00\x00", publish_time=1)
        w.finish()
    return path


def test_unknown_encoding_and_bad_schema(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    path = _raw_mcap(tmp_path / "u.mcap", "cbor", "cddl", b"thing = {}")
    with pytest.raises(InputError) as err:
        read_mcap(path, [FieldRequest("/thing", "x")])
    assert str(err.value) == (
        f"{path}: topic /thing: unsupported message encoding 'cbor' with schema encoding "
        "'cddl' (supported: ros2msg, ros2idl, ros1msg, json, protobuf)"
    )
    inv = inventory_mcap(path)
    assert inv.topics[0].numeric_fields == []
    assert inv.warnings and "unsupported message encoding 'cbor'" in inv.warnings[0]
    bad = _raw_mcap(tmp_path / "b.mcap", "cdr", "ros2msg", b"floot64 x\n!!! garbage")
    with pytest.raises(InputError, match=r"cannot (parse its ros2msg schema|decode message)") as e2:
        read_mcap(bad, [FieldRequest("/thing", "x")])
    assert str(bad) in str(e2.value)
    assert capfd.readouterr().err == ""  # the vendored parser's own print is swallowed
    idl = _raw_mcap(tmp_path / "i.mcap", "cdr", "ros2idl", b"module { broken")
    with pytest.raises(InputError, match="cannot parse its ros2idl schema"):
        read_mcap(idl, [FieldRequest("/thing", "x")])


def test_undecodable_message(tmp_path: Path) -> None:
    path = tmp_path / "d.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        cid = w.register_channel("/f", "cdr", sid)
        w.add_message(cid, log_time=1, data=b"\x00\x01", publish_time=1)
        w.finish()
    with pytest.raises(InputError, match="topic /f: cannot decode message 0"):
        read_mcap(path, [FieldRequest("/f", "data")])


def test_unknown_clock(logs: dict[str, Path]) -> None:
    with pytest.raises(UsageError, match="unknown clock 'wall'"):
        read_mcap(logs["mcap-ros2"], [FieldRequest("/f64", "data", "wall")])
    with pytest.raises(UsageError, match="unknown clock 'wall'"):
        read_bag(logs["ros1bag"], [FieldRequest("/f64", "data", "wall")])


# -------------------------------------------------------------------- bag errors


def test_damaged_ros1_bag_index(tmp_path: Path, logs: dict[str, Path]) -> None:
    data = logs["ros1bag"].read_bytes()
    req = [FieldRequest("/f64", "data")]
    truncated = tmp_path / "trunc.bag"
    truncated.write_bytes(data[: len(data) // 2])
    damaged = tmp_path / "damaged.bag"
    damaged.write_bytes(data[:-200] + b"\xa5" * 200)
    for path in (truncated, damaged):
        with pytest.raises(InputError, match="cannot open ROS 1 bag: damaged or truncated") as err:
            read_bag(path, req)
        assert str(err.value).startswith(f"{path}: ")
        with pytest.raises(InputError, match="damaged or truncated"):
            inventory_bag(path)


def test_truncated_db3(tmp_path: Path, logs: dict[str, Path]) -> None:
    db3 = next(logs["ros2bag-sqlite3"].glob("*.db3"))
    cut = tmp_path / "cut.db3"
    cut.write_bytes(db3.read_bytes()[:6000])
    with pytest.raises(InputError, match="damaged") as err:
        read_bag(cut, [FieldRequest("/f64", "data")])
    assert str(cut) in str(err.value)


def test_garbage_empty_and_non_bag_paths(tmp_path: Path) -> None:
    req = [FieldRequest("/a", "b")]
    garbage = tmp_path / "garbage.bag"
    garbage.write_bytes(b"\x00garbage" * 100)
    empty = tmp_path / "empty.bag"
    empty.write_bytes(b"")
    folder = tmp_path / "notabag"
    folder.mkdir()
    (folder / "readme.txt").write_text("hello")
    db3 = tmp_path / "garbage.db3"
    db3.write_bytes(b"not sqlite" * 10)
    other = tmp_path / "run.txt"
    other.write_text("x")
    cases = [
        (garbage, "not a ROS 1 bag (bad magic, expected '#ROSBAG V2.0')"),
        (empty, "empty file (0 bytes)"),
        (folder, "not a ROS 2 bag folder (no metadata.yaml)"),
        (db3, "not a ROS 2 .db3 bag (not an SQLite database)"),
        (other, "not a recognised bag (expected a .bag file, a .db3 file or a ROS 2 bag folder)"),
        (tmp_path / "missing.bag", "no such file or folder"),
    ]
    for path, problem in cases:
        with pytest.raises(InputError) as err:
            read_bag(path, req)
        assert str(err.value) == f"{path}: {problem}"
        assert err.value.path == str(path)
        with pytest.raises(InputError):
            inventory_bag(path)


def test_bag_missing_topic_and_broken_metadata(tmp_path: Path, logs: dict[str, Path]) -> None:
    path = logs["ros2bag-mcap"]
    with pytest.raises(InputError) as err:
        read_bag(path, [FieldRequest("/nope", "data")])
    assert str(err.value) == f"{path}: topic /nope not found; topics: " + ", ".join(sorted(TYPES))
    broken = tmp_path / "broken"
    shutil.copytree(logs["ros2bag-sqlite3"], broken)
    (broken / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    with pytest.raises(InputError, match="cannot open ROS 2 bag: damaged or truncated"):
        read_bag(broken, [FieldRequest("/f64", "data")])


def test_inventory_from_index_equals_full_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The MessageIndex shortcut gives exactly what reading every message gives."""
    from yawq.io.formats.mcap import log as mcap_log
    from yawq.samples import message_topics, table1_vehicle
    from yawq.sim import Manoeuvre, simulate

    sig = simulate(table1_vehicle("over"), Manoeuvre(duration=3.0, rate=1000.0))
    path = tmp_path / "multi.mcap"
    write_message_log(path, "mcap-ros2", message_topics(sig), chunk_size=2048)  # many chunks
    fast = mcap_log.inventory_mcap(path)
    monkeypatch.setattr(mcap_log, "_tally_from_index", lambda *a: False)
    slow = mcap_log.inventory_mcap(path)
    key = [(t.topic, t.count, t.start_ns, t.end_ns, t.numeric_fields) for t in fast.topics]
    assert key == [(t.topic, t.count, t.start_ns, t.end_ns, t.numeric_fields) for t in slow.topics]
    assert sum(t.count for t in fast.topics) == 301 + 151 + 601 + 601 + 301


@pytest.mark.parametrize("fmt", ["ros1bag", "ros2bag-sqlite3", "ros2bag-mcap"])
def test_bag_inventory_by_bulk_equals_walk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str
) -> None:
    """Counts and record-time ranges from one bulk field read equal a message walk."""
    from yawq.io.formats.rosbag import bag as ros_bag
    from yawq.samples import message_topics, table1_vehicle
    from yawq.sim import Manoeuvre, simulate

    sig = simulate(table1_vehicle("under"), Manoeuvre(duration=2.0, rate=1000.0))
    path = tmp_path / ("run.bag" if fmt == "ros1bag" else "run_ros2")
    write_message_log(path, fmt, message_topics(sig))
    fast = ros_bag.inventory_bag(path)
    monkeypatch.setattr(ros_bag, "_stats_by_bulk", lambda *a: {})
    slow = ros_bag.inventory_bag(path)
    key = [(t.topic, t.count, t.start_ns, t.end_ns, t.numeric_fields) for t in fast.topics]
    assert key == [(t.topic, t.count, t.start_ns, t.end_ns, t.numeric_fields) for t in slow.topics]
    assert sum(t.count for t in fast.topics) == 201 + 101 + 401 + 401 + 201


def test_a_table_map_given_for_a_message_log_is_named_in_the_error(tmp_path: Path) -> None:
    """A vehicle file whose [channels] name a table's columns, given with an MCAP (one
    vehicle file for a mixed batch): the error says whose map it is and what it names."""
    car = tmp_path / "car.toml"
    car.write_text(
        (SAMPLES / "table1_under.toml").read_text() + '\n[channels]\ntime = "t"\nsteer = "delta"\n'
    )
    res = invoke("analyse", SAMPLES / "table1_under.mcap", "-V", car, "--no-write")
    assert res.exit_code == 2
    line = one_error_line(res)
    assert "car.toml names columns (delta, t), not topics" in line
    assert "table1_under.mcap" in line
