"""The bulk (numpy) decoders give exactly what the per-message library decoders give.

``decoder="bulk"`` raises instead of falling back, so a test that passes with
it proves the bulk path was taken; ``decoder="library"`` is the reference.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from yawq.errors import InputError
from yawq.io.bulk import core as bulk_core
from yawq.io.bulk import ros2_db3
from yawq.io.bulk.core import BulkUnavailableError, resolve_decoder
from yawq.io.formats.mcap.log import read_mcap
from yawq.io.formats.rosbag.bag import read_bag
from yawq.io.raw import FieldRequest, RawSeries
from yawq.samples.msgwrite import TopicData, write_message_log

from .message_topics import TYPES, make_topics

T0 = 1_700_000_000_123_456_789
DT = 10_000_000
N = 800  # enough for several chunks in every format (rosbags writes 1 MiB mcap chunks)

#: frame ids whose lengths cover every CDR alignment phase, including empty
FRAMES = ["", "a", "ab", "abc", "base", "odom_", "map_00", "imu_lnk", "base_link", "x" * 17]

#: (format, compression) pairs: every chunk compression each writer supports
CASES = [
    ("mcap-ros2", "zstd"),
    ("mcap-ros2", "lz4"),
    ("mcap-ros2", "none"),
    ("mcap-ros1", "lz4"),
    ("mcap-ros1", "none"),
    ("mcap-ros2idl", "zstd"),
    ("ros1bag", "lz4"),
    ("ros1bag", "none"),
    ("ros2bag-sqlite3", "none"),
    ("ros2bag-mcap", "zstd"),
    ("ros2bag-mcap", "none"),
]

ALL_REQUESTS = [
    FieldRequest(topic, f, clock)
    for clock in ("header", "log", "publish")
    for topic, (_m, fields, _s) in TYPES.items()
    for f in fields
]


def _suffix(fmt: str) -> str:
    return ".mcap" if fmt.startswith("mcap") else ".bag" if fmt == "ros1bag" else ""


def _topics(n: int = N, *, varying_frames: bool = True) -> list[TopicData]:
    tds = make_topics(n)
    if varying_frames:
        rng = np.random.default_rng(3)
        for td in tds:
            if TYPES[td.topic][2] and td.msgtype != "autoware_auto_vehicle_msgs/msg/SteeringReport":
                td.frame_ids = [FRAMES[i] for i in rng.integers(0, len(FRAMES), n)]
    return tds


def _read(path: Path, reqs: list[FieldRequest], decoder: str, warns: list[str] | None = None):
    if path.suffix == ".mcap":
        return read_mcap(path, reqs, warns, decoder=decoder)
    return read_bag(path, reqs, warns, decoder=decoder)


def _requests(fmt: str) -> list[FieldRequest]:
    if fmt.startswith("ros"):
        return [r for r in ALL_REQUESTS if r.clock != "publish"]
    return ALL_REQUESTS


def assert_same(got: dict[FieldRequest, RawSeries], want: dict[FieldRequest, RawSeries]) -> None:
    assert list(got) == list(want)
    for req, w in want.items():
        g = got[req]
        assert g.request == w.request
        assert g.clock_used == w.clock_used, req
        assert g.values.dtype == np.float64 and g.t_ns.dtype == np.int64
        np.testing.assert_array_equal(g.values, w.values, err_msg=str(req))
        np.testing.assert_array_equal(g.t_ns, w.t_ns, err_msg=str(req))


def compare(path: Path, reqs: list[FieldRequest]) -> dict[FieldRequest, RawSeries]:
    """Bulk (forced) equals library; returns the bulk result."""
    warns_bulk: list[str] = []
    warns_lib: list[str] = []
    got = _read(path, reqs, "bulk", warns_bulk)
    want = _read(path, reqs, "library", warns_lib)
    assert_same(got, want)
    assert warns_bulk == warns_lib
    auto = _read(path, reqs, "auto", [])
    assert_same(auto, want)
    return got


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], Path]:
    base = tmp_path_factory.mktemp("bulk")
    topics = _topics()
    out: dict[tuple[str, str], Path] = {}
    for fmt, comp in CASES:
        path = base / f"run_{fmt}_{comp}{_suffix(fmt)}"
        write_message_log(path, fmt, topics, compression=comp, chunk_size=16_384)
        out[(fmt, comp)] = path
    return out


# --------------------------------------------------------------- equality


@pytest.mark.slow
@pytest.mark.parametrize(("fmt", "comp"), CASES)
def test_bulk_equals_library_every_type(
    fmt: str, comp: str, logs: dict[tuple[str, str], Path]
) -> None:
    path = logs[(fmt, comp)]
    reqs = _requests(fmt)
    got = compare(path, reqs)
    tds = {td.topic: td for td in _topics()}
    for req in reqs:  # and both equal what was written
        td = tds[req.topic]
        want = np.asarray(td.fields[req.field], dtype=np.float64)
        if TYPES[req.topic][1][req.field]:
            want = want.astype(np.float32).astype(np.float64)
        np.testing.assert_array_equal(got[req].values, want)
        if req.clock == "header" and TYPES[req.topic][2]:
            np.testing.assert_array_equal(got[req].t_ns, td.t_ns)
        elif req.clock == "publish":
            np.testing.assert_array_equal(got[req].t_ns, td.publish_times())
        else:
            np.testing.assert_array_equal(got[req].t_ns, td.log_times())


def test_fixture_has_many_chunks_and_varying_frames(logs: dict[tuple[str, str], Path]) -> None:
    from mcap.reader import make_reader
    from rosbags.rosbag1 import Reader

    with logs[("mcap-ros2", "zstd")].open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 20
    with Reader(logs[("ros1bag", "lz4")]) as reader:
        assert len(reader.chunk_infos) >= 1
    from rosbags.highlevel import AnyReader

    with AnyReader([logs[("ros2bag-mcap", "zstd")]]) as reader:
        assert len(reader.readers[0].storage.storages[0].chunks) > 1
    with AnyReader([logs[("ros2bag-sqlite3", "none")]]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/imu")
        frames = {
            reader.deserialize(raw, conn.msgtype).header.frame_id
            for _c, _t, raw in reader.messages([conn])
        }
    assert frames == set(FRAMES)


@pytest.mark.parametrize("fmt", ["mcap-ros2", "ros1bag", "ros2bag-mcap", "ros2bag-sqlite3"])
def test_small_batches(
    fmt: str, logs: dict[tuple[str, str], Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Many batches (time ordering across batch boundaries, concatenation)."""
    monkeypatch.setattr(bulk_core, "BATCH_BYTES", 5000)
    comp = {"mcap-ros2": "lz4", "ros1bag": "lz4", "ros2bag-mcap": "zstd"}.get(fmt, "none")
    compare(logs[(fmt, comp)], _requests(fmt))


def test_ros1bag_many_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rosbags.rosbag1

    class SmallChunks(rosbags.rosbag1.Writer):
        def __init__(self, path: Path) -> None:
            super().__init__(path)
            self.chunk_threshold = 4096

    monkeypatch.setattr(rosbags.rosbag1, "Writer", SmallChunks)
    path = tmp_path / "chunks.bag"
    for comp in ("lz4", "none"):
        write_message_log(path, "ros1bag", _topics(200), compression=comp)
        with rosbags.rosbag1.Reader(path) as reader:
            assert len(reader.chunk_infos) > 10
        compare(path, _requests("ros1bag"))


@pytest.mark.parametrize(
    "fmt", ["mcap-ros2", "mcap-ros1", "ros1bag", "ros2bag-sqlite3", "ros2bag-mcap"]
)
def test_ties_in_log_time_keep_library_order(tmp_path: Path, fmt: str) -> None:
    n = 90
    t = T0 + np.arange(n, dtype=np.int64) * DT
    log_off = -(np.arange(n) % 3).astype(np.int64) * DT  # log times repeat
    td = TopicData(
        "/tw",
        "geometry_msgs/msg/TwistStamped",
        t,
        {"twist.linear.x": np.arange(n, dtype=float)},
        log_offset_ns=log_off,
        frame_ids=[FRAMES[i % len(FRAMES)] for i in range(n)],
    )
    assert len(np.unique(td.log_times())) < n
    path = tmp_path / f"ties{_suffix(fmt)}"
    write_message_log(path, fmt, [td], chunk_size=1024)
    reqs = [FieldRequest("/tw", "twist.linear.x", c) for c in ("header", "log")]
    compare(path, reqs)


def test_zero_stamps_warn_like_library(tmp_path: Path) -> None:
    td = TopicData(
        "/z",
        "geometry_msgs/msg/TwistStamped",
        np.zeros(20, np.int64),
        {"twist.linear.x": np.arange(20.0)},
        log_offset_ns=T0 + np.arange(20, dtype=np.int64),
    )
    for fmt in ("mcap-ros2", "ros1bag", "ros2bag-sqlite3"):
        path = tmp_path / f"z{_suffix(fmt)}"
        write_message_log(path, fmt, [td])
        req = FieldRequest("/z", "twist.linear.x")
        warns: list[str] = []
        got = _read(path, [req], "bulk", warns)[req]
        assert got.clock_used == "log"
        assert warns == ["/z: every header stamp is zero; using log time instead"]
        compare(path, [req])


def test_same_field_on_two_clocks_gets_separate_arrays(logs: dict[tuple[str, str], Path]) -> None:
    path = logs[("mcap-ros2", "zstd")]
    reqs = [FieldRequest("/imu", "angular_velocity.z", c) for c in ("header", "log")]
    reqs.append(FieldRequest("/imu", "linear_acceleration.y", "header"))
    got = read_mcap(path, reqs, decoder="bulk")
    arrays = [a for s in got.values() for a in (s.values, s.t_ns)]
    for i, a in enumerate(arrays):
        for b in arrays[i + 1 :]:
            assert not np.shares_memory(a, b)


# --------------------------------------------------------- custom layouts

ALL_PRIMS = "yawq_test_msgs/msg/AllPrims"
ALL_PRIMS_MSG = """std_msgs/Header header
bool flag
int8 i8
uint8 u8
byte b
char c
int16 i16
uint16 u16
int32 i32
uint32 u32
int64 i64
uint64 u64
float32 f32
float64 f64
string note
float64[4] quad
int16[] shorts
float64 after
"""
PRIM_FIELDS = ["flag", "i8", "u8", "i16", "u16", "i32", "u32", "i64", "u64", "f32", "f64"]


def _all_prims(n: int = 60) -> TopicData:
    rng = np.random.default_rng(11)
    fields: dict[str, np.ndarray] = {
        "flag": rng.integers(0, 2, n),
        "i8": rng.integers(-128, 128, n),
        "u8": rng.integers(0, 256, n),
        "b": rng.integers(-128, 128, n),
        "c": rng.integers(0, 256, n),
        "i16": rng.integers(-30000, 30000, n),
        "u16": rng.integers(0, 65000, n),
        "i32": rng.integers(-(2**31), 2**31 - 1, n),
        "u32": rng.integers(0, 2**32 - 1, n, dtype=np.uint64),
        "i64": rng.integers(-(2**62), 2**62, n),
        "u64": rng.integers(0, 2**63, n, dtype=np.uint64),
        "f32": rng.normal(size=n),
        "f64": rng.normal(size=n),
        "quad.3": rng.normal(size=n),
        "shorts.1": rng.integers(-5, 5, n),
        "after": rng.normal(size=n),
    }
    t = T0 + np.arange(n, dtype=np.int64) * DT
    return TopicData("/prims", ALL_PRIMS, t, fields, frame_ids=[FRAMES[i % 10] for i in range(n)])


@pytest.mark.parametrize(
    "fmt", ["mcap-ros2", "mcap-ros1", "mcap-ros2idl", "ros1bag", "ros2bag-sqlite3"]
)
def test_every_primitive_type(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / f"p{_suffix(fmt)}"
    write_message_log(path, fmt, [_all_prims()], extra_definitions={ALL_PRIMS: ALL_PRIMS_MSG})
    fields = [*PRIM_FIELDS, "quad.3", "quad.0", "shorts.1", "shorts.0", "after"]
    reqs = [FieldRequest("/prims", f, c) for f in fields for c in ("header", "log")]
    compare(path, reqs)
    # byte/char: rosbags (bags, ros2idl) decode them like the bulk path; the
    # mcap_ros2/genpy decoders differ in signedness, so those are left to them
    odd = [FieldRequest("/prims", "b"), FieldRequest("/prims", "c")]
    if fmt in ("mcap-ros2", "mcap-ros1"):
        with pytest.raises(BulkUnavailableError, match="left to the library decoder"):
            _read(path, odd, "bulk")
        assert_same(_read(path, odd, "auto"), _read(path, odd, "library"))
    else:
        compare(path, odd)


def _write_custom_mcap(
    path: Path, msgtype: str, msgdef: str, messages: list[object], ros1: bool = False
) -> None:
    """An MCAP with arbitrary message objects (e.g. sequences of varying length)."""
    from mcap.writer import Writer

    from yawq.io.messages import make_typestore, ros1_msgtype

    store = make_typestore(1 if ros1 else 2, {msgtype: msgdef})
    with path.open("wb") as f:
        w = Writer(f, chunk_size=2048)
        w.start(profile="ros1" if ros1 else "ros2", library="test")
        text = store.generate_msgdef(msgtype, ros_version=1 if ros1 else 2)[0]
        if ros1:
            sid = w.register_schema(ros1_msgtype(msgtype), "ros1msg", text.encode())
        else:
            sid = w.register_schema(msgtype, "ros2msg", text.encode())
        cid = w.register_channel("/c", "ros1" if ros1 else "cdr", sid)
        for i, msg in enumerate(messages):
            data = store.serialize_ros1(msg, msgtype) if ros1 else store.serialize_cdr(msg, msgtype)
            w.add_message(cid, log_time=T0 + i * DT, data=bytes(data), publish_time=T0 + i)
        w.finish()


SEQ = "yawq_test_msgs/msg/Seq"
SEQ_MSG = "std_msgs/Header header\nfloat64[] samples\nuint8 tag\nstring label\nfloat64 value\n"


@pytest.mark.parametrize("ros1", [False, True])
def test_sequences_of_varying_length_before_the_field(tmp_path: Path, ros1: bool) -> None:
    """Sequences of numbers are walked per message (aligned only when not empty)."""
    from yawq.io.messages import make_typestore

    store = make_typestore(1 if ros1 else 2, {SEQ: SEQ_MSG})
    cls = store.types[SEQ]
    header_t = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    msgs = []
    for i in range(200):
        kw = {"seq": i} if ros1 else {}
        header = header_t(
            stamp=time_t(sec=1_700_000_000 + i, nanosec=i), frame_id="f" * (i % 5), **kw
        )
        samples = np.arange(i % 4, dtype=np.float64) * 0.5
        msgs.append(
            cls(header=header, samples=samples, tag=i % 7, label="l" * (i % 6), value=i * 1.5)
        )
    path = tmp_path / "seq.mcap"
    _write_custom_mcap(path, SEQ, SEQ_MSG, msgs, ros1=ros1)
    reqs = [
        FieldRequest("/c", f, c) for f in ("value", "tag") for c in ("header", "log", "publish")
    ]
    got = compare(path, reqs)
    np.testing.assert_array_equal(got[reqs[0]].values, np.arange(200) * 1.5)
    # an element that not every message has: left to the library (which reports it)
    with pytest.raises(BulkUnavailableError, match="no element"):
        read_mcap(path, [FieldRequest("/c", "samples.2")], decoder="bulk")
    with pytest.raises(InputError, match=r"has no field 'samples\.2'"):
        read_mcap(path, [FieldRequest("/c", "samples.2")])


NAMES = "yawq_test_msgs/msg/Names"
NAMES_MSG = "std_msgs/Header header\nstring[] names\nfloat64 value\n"


def test_fallback_for_layout_that_is_not_fixed(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """A variable-length array of strings before the field: the library path, same result."""
    n = 50
    names = [[f"n{j}" * (i % 3 + 1) for j in range(i % 4)] for i in range(n)]
    from yawq.io.messages import make_typestore

    store = make_typestore(2, {NAMES: NAMES_MSG})
    cls = store.types[NAMES]
    msgs = [
        cls(
            header=store.types["std_msgs/msg/Header"](
                stamp=store.types["builtin_interfaces/msg/Time"](sec=100 + i, nanosec=7),
                frame_id="base",
            ),
            names=names[i],
            value=float(i),
        )
        for i in range(n)
    ]
    path = tmp_path / "names.mcap"
    _write_custom_mcap(path, NAMES, NAMES_MSG, msgs)
    reqs = [FieldRequest("/c", "value", "header"), FieldRequest("/c", "header.stamp.sec", "log")]
    with pytest.raises(BulkUnavailableError, match="variable-length array names"):
        read_mcap(path, reqs, decoder="bulk")
    with caplog.at_level(logging.DEBUG, logger="yawq.io.bulk"):
        auto = read_mcap(path, reqs, decoder="auto")
    assert "using the library decoder" in caplog.text
    assert_same(auto, read_mcap(path, reqs, decoder="library"))
    np.testing.assert_array_equal(auto[reqs[0]].values, np.arange(n, dtype=float))
    # a field before the variable part is still at a fixed position
    compare(path, [FieldRequest("/c", "header.stamp.nanosec", "publish")])


def test_fallback_in_a_bag_and_mixed_topics(tmp_path: Path) -> None:
    """One topic falls back, the other is bulk-decoded, in the same file."""
    n = 40
    t = T0 + np.arange(n, dtype=np.int64) * DT
    tds = [
        TopicData("/names", NAMES, t, {"value": np.arange(n, dtype=float)}),
        *make_topics(n)[:2],
    ]
    for fmt in ("ros1bag", "ros2bag-sqlite3", "mcap-ros2"):
        path = tmp_path / f"mixed_{fmt}{_suffix(fmt)}"
        write_message_log(path, fmt, tds, extra_definitions={NAMES: NAMES_MSG})
        reqs = [
            FieldRequest("/names", "value"),
            FieldRequest("/twist_stamped", "twist.linear.x"),
            FieldRequest("/twist", "angular.z", "log"),
        ]
        with pytest.raises(BulkUnavailableError):
            _read(path, reqs, "bulk")
        _read(path, reqs[1:], "bulk")  # the fixed topics alone are bulk
        assert_same(_read(path, reqs, "auto"), _read(path, reqs, "library"))


def test_big_endian_cdr_falls_back(tmp_path: Path) -> None:
    from mcap.writer import Writer

    from yawq.io.messages import make_typestore

    store = make_typestore(2)
    typ = "geometry_msgs/msg/Vector3Stamped"
    cls = store.types[typ]
    path = tmp_path / "be.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2")
        text = store.generate_msgdef(typ, ros_version=2)[0]
        cid = w.register_channel("/v", "cdr", w.register_schema(typ, "ros2msg", text.encode()))
        for i in range(10):
            msg = cls(
                header=store.types["std_msgs/msg/Header"](
                    stamp=store.types["builtin_interfaces/msg/Time"](sec=5, nanosec=i),
                    frame_id="x",
                ),
                vector=store.types["geometry_msgs/msg/Vector3"](x=i, y=2.0, z=3.0),
            )
            data = bytes(store.serialize_cdr(msg, typ, little_endian=False))
            w.add_message(cid, log_time=T0 + i, data=data, publish_time=T0 + i)
        w.finish()
    req = [FieldRequest("/v", "vector.x")]
    with pytest.raises(BulkUnavailableError, match="little-endian"):
        read_mcap(path, req, decoder="bulk")
    assert_same(read_mcap(path, req), read_mcap(path, req, decoder="library"))


# ---------------------------------------------------------- paths & errors


def test_db3_row_fetch_fallback(
    logs: dict[tuple[str, str], Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """When SQLite's aggregates do not add up, rows are fetched one by one (same result)."""
    monkeypatch.setattr(ros2_db3, "_db3_aggregated", lambda *a: None)
    compare(logs[("ros2bag-sqlite3", "none")], _requests("ros2bag-sqlite3"))


def test_db3_rows_out_of_time_order(tmp_path: Path) -> None:
    """Rows stored out of timestamp order, with ties: sorted like rosbags' ORDER BY timestamp."""
    import sqlite3

    folder = tmp_path / "shuffled"
    tds = _topics(60)[:6]
    write_message_log(folder, "ros2bag-sqlite3", tds)
    with sqlite3.connect(next(folder.glob("*.db3"))) as con:
        con.execute("UPDATE messages SET timestamp = ? - (id % 7) * 1000 - (id % 2)", (T0,))
    reqs = [FieldRequest(td.topic, f, "log") for td in tds for f in td.fields]
    reqs += [FieldRequest(td.topic, f, "header") for td in tds for f in td.fields]
    got = compare(folder, reqs)
    assert not (np.diff(got[reqs[0]].t_ns) > 0).all()  # ties are there
    np.testing.assert_array_equal(np.sort(got[reqs[0]].t_ns), got[reqs[0]].t_ns)


def test_truncated_mcap_is_library_only(tmp_path: Path) -> None:
    path = tmp_path / "t.mcap"
    tds = _topics(100)
    write_message_log(path, "mcap-ros2", tds, chunk_size=2048)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    req = [FieldRequest("/odom", "twist.twist.linear.x")]
    with pytest.raises(BulkUnavailableError, match="truncated"):
        read_mcap(cut, req, decoder="bulk")
    warns: list[str] = []
    got = read_mcap(cut, req, warns)  # auto: the existing recovery, with its warning
    assert 0 < got[req[0]].values.size < 100
    assert len(warns) == 1 and warns[0].startswith("file is truncated")


def test_errors_are_unchanged_in_auto_mode(logs: dict[tuple[str, str], Path]) -> None:
    for (fmt, _comp), path in logs.items():
        with pytest.raises(InputError, match=r"has no field 'vector\.q'"):
            _read(path, [FieldRequest("/vector", "vector.q")], "auto")
        with pytest.raises(InputError, match="topic /nope not found"):
            _read(path, [FieldRequest("/nope", "data")], "auto")
        with pytest.raises(InputError, match="not numeric"):
            _read(path, [FieldRequest("/vector", "header.frame_id")], "auto")
        if fmt.startswith("ros"):
            with pytest.raises(InputError, match="no publish time"):
                _read(path, [FieldRequest("/f64", "data", "publish")], "auto")


def test_decoder_switch(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("YAWQ_DECODER", raising=False)
    assert resolve_decoder(None) == "auto"
    assert resolve_decoder("library") == "library"
    monkeypatch.setenv("YAWQ_DECODER", "library")
    assert resolve_decoder(None) == "library"
    assert resolve_decoder("bulk") == "bulk"
    monkeypatch.setattr(bulk_core, "DEFAULT_DECODER", "bulk")
    monkeypatch.delenv("YAWQ_DECODER")
    assert resolve_decoder(None) == "bulk"
    with pytest.raises(ValueError, match="unknown decoder"):
        resolve_decoder("fast")
    path = tmp_path / "x.mcap"
    write_message_log(path, "mcap-json", make_topics(3)[:1])
    with pytest.raises(BulkUnavailableError, match="no bulk decoder"):  # default is now bulk
        read_mcap(path, [FieldRequest("/twist_stamped", "twist.linear.x")])
    got = read_mcap(path, [FieldRequest("/twist_stamped", "twist.linear.x")], decoder="auto")
    assert next(iter(got.values())).values.size == 3


def test_topic_on_several_channels(tmp_path: Path) -> None:
    """Two channels/connections on one topic, interleaved, with equal times across them:
    an error on both paths unless the map picks one (``channel_id``), which both read alike."""
    from mcap.writer import Writer
    from rosbags.rosbag1 import Writer as Bag1Writer

    from yawq.io.messages import make_typestore

    typ = "geometry_msgs/msg/Vector3Stamped"
    reqs = [FieldRequest("/v", "vector.x", c) for c in ("header", "log")]
    for ros1 in (False, True):
        store = make_typestore(1 if ros1 else 2)
        cls = store.types[typ]

        def message(i: int, store: Any = store, cls: Any = cls, ros1: bool = ros1) -> Any:
            hdr = store.types["std_msgs/msg/Header"]
            stamp = store.types["builtin_interfaces/msg/Time"](sec=10 + i, nanosec=3)
            kw = {"seq": i} if ros1 else {}
            vec = store.types["geometry_msgs/msg/Vector3"](x=float(i), y=0.0, z=0.0)
            return cls(header=hdr(stamp=stamp, frame_id="ab"[: i % 3], **kw), vector=vec)

        times = [T0 + (i // 2) * DT for i in range(60)]  # pairs of equal log times
        mcap_path = tmp_path / f"two_{ros1}.mcap"
        with mcap_path.open("wb") as f:
            w = Writer(f, chunk_size=700)
            w.start(profile="ros1" if ros1 else "ros2")
            text = store.generate_msgdef(typ, ros_version=1 if ros1 else 2)[0]
            name = "geometry_msgs/Vector3Stamped" if ros1 else typ
            sid = w.register_schema(name, "ros1msg" if ros1 else "ros2msg", text.encode())
            enc = "ros1" if ros1 else "cdr"
            cids = [w.register_channel("/v", enc, sid), w.register_channel("/v", enc, sid)]
            for i, t in enumerate(times):
                msg = message(i)
                data = store.serialize_ros1(msg, typ) if ros1 else store.serialize_cdr(msg, typ)
                w.add_message(cids[(i // 3) % 2], log_time=t, data=bytes(data), publish_time=t)
            w.finish()
        for decoder in ("bulk", "library"):
            with pytest.raises(InputError, match="topic /v has 2 channels"):
                read_mcap(mcap_path, reqs, [], decoder=decoder)
        picked = [FieldRequest("/v", "vector.x", c, channel_id=cids[1]) for c in CLOCKS3]
        got = compare(mcap_path, picked)
        assert got[picked[0]].values.tolist() == [float(i) for i in range(60) if (i // 3) % 2]
        if ros1:
            bag = tmp_path / "two.bag"
            with Bag1Writer(bag) as bw:
                conns = [
                    bw.add_connection("/v", typ, typestore=store, callerid=c) for c in ("/a", "/b")
                ]
                for i, t in enumerate(times):
                    bw.write(conns[(i // 3) % 2], t, bytes(store.serialize_ros1(message(i), typ)))
            for decoder in ("auto", "library"):
                with pytest.raises(InputError, match="topic /v has 2 channels"):
                    read_bag(bag, reqs, [], decoder=decoder)
            picked = [
                FieldRequest("/v", "vector.x", c, channel_id=conns[0].id) for c in CLOCKS3[:2]
            ]
            got = compare(bag, picked)
            assert got[picked[0]].values.tolist() == [
                float(i) for i in range(60) if not (i // 3) % 2
            ]


CLOCKS3 = ("header", "log", "publish")


# ------------------------------------------------- direct sqlite3 (no rosbags reader)


def _direct_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the AnyReader path fail, so a read that succeeds took the direct db3 path."""
    from yawq.io.formats.rosbag import bag as ros_bag

    def no_anyreader(path: Any) -> Any:
        raise AssertionError(f"AnyReader path taken for {path}")

    monkeypatch.setattr(ros_bag, "_open", no_anyreader)


def _compare_direct(path: Path, reqs: list[FieldRequest], monkeypatch: pytest.MonkeyPatch) -> None:
    want_warns: list[str] = []
    want = read_bag(path, reqs, want_warns, decoder="library")
    with monkeypatch.context() as m:
        _direct_only(m)
        for decoder in ("bulk", "auto"):
            warns: list[str] = []
            assert_same(read_bag(path, reqs, warns, decoder=decoder), want)
            assert warns == want_warns


def test_db3_direct_path_equals_library(
    tmp_path: Path, logs: dict[tuple[str, str], Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    import shutil

    folder = logs[("ros2bag-sqlite3", "none")]
    db3 = next(folder.glob("*.db3"))
    loose = tmp_path / "loose"
    loose.mkdir()
    shutil.copy(db3, loose / "x.db3")  # folder without metadata.yaml: read with a note
    reqs = _requests("ros2bag-sqlite3")
    for path in (folder, folder / "metadata.yaml", db3, loose):
        _compare_direct(path, reqs, monkeypatch)


def test_db3_direct_path_registers_stored_definitions(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sqlite3

    from .message_topics import PROBE, PROBE_MSG, probe_topic

    ack = next(td for td in _topics(60) if td.msgtype == "ackermann_msgs/msg/AckermannDriveStamped")
    folder = tmp_path / "defs"
    write_message_log(
        folder,
        "ros2bag-sqlite3",
        [ack, probe_topic()],
        compression="none",
        extra_definitions={PROBE: PROBE_MSG},
    )
    db3 = next(folder.glob("*.db3"))
    with sqlite3.connect(db3) as con:
        stored = {r[0] for r in con.execute("SELECT topic_type FROM message_definitions")}
    assert {ack.msgtype, PROBE} <= stored
    reqs = [
        FieldRequest("/ackermann", "drive.speed"),
        FieldRequest("/ackermann", "drive.steering_angle", "log"),
        FieldRequest("/probe", "value"),
        FieldRequest("/probe", "triple.2", "log"),
    ]
    for path in (folder, db3):
        _compare_direct(path, reqs, monkeypatch)
    with sqlite3.connect(db3) as con:  # no stored definition: yawq's known types
        con.execute("DELETE FROM message_definitions WHERE topic_type = ?", (ack.msgtype,))
    for path in (folder, db3):
        _compare_direct(path, reqs[:2], monkeypatch)


def test_db3_direct_path_leaves_errors_to_anyreader(
    tmp_path: Path, logs: dict[tuple[str, str], Path]
) -> None:
    import shutil
    import sqlite3

    from yawq.io.formats.rosbag import bag as ros_bag
    from yawq.io.formats.rosbag import ros2_direct

    folder = tmp_path / "bag"
    shutil.copytree(logs[("ros2bag-sqlite3", "none")], folder)
    db3 = next(folder.glob("*.db3"))
    with sqlite3.connect(db3) as con:
        con.execute(
            "DELETE FROM messages WHERE topic_id = (SELECT id FROM topics WHERE name = '/f64')"
        )
    cases = [
        ([FieldRequest("/f64", "data")], "topic /f64 has no messages"),
        (
            [FieldRequest("/nope", "data")],
            "topic /nope not found; topics: " + ", ".join(sorted(TYPES)),
        ),
        ([FieldRequest("/vector", "vector.q")], "has no field 'vector.q'"),
    ]
    for path in (folder, db3):
        for reqs, problem in cases:
            by_topic = {r.topic: [r] for r in reqs}
            assert ros2_direct.db3_direct(ros_bag._resolve(path, [])[0], by_topic) is None
            for decoder in ("auto", "library"):
                with pytest.raises(InputError) as err:
                    read_bag(path, reqs, decoder=decoder)
                assert problem in str(err.value)
    by_topic = {"/f32": [FieldRequest("/f32", "data")]}
    assert ros2_direct.db3_direct(folder, by_topic) is not None
    assert ros2_direct.db3_direct(logs[("ros2bag-mcap", "none")], by_topic) is None
    meta = folder / "metadata.yaml"
    text = meta.read_text()
    assert "compression_mode: ''" in text
    meta.write_text(text.replace("compression_mode: ''", "compression_mode: message"))
    assert ros2_direct.db3_direct(folder, by_topic) is None  # AnyReader decompresses
