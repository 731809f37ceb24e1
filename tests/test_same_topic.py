"""Several log channels (MCAP) or connections (ROS 1) on one topic are an input error
naming them, unless the map picks one with ``type`` or ``channel_id``. Several yawq
channels read from one topic (u, v, yaw_rate from /vehicle/twist) stay normal."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from yawq.io.messages import make_typestore
from yawq.io.readers import read_log
from yawq.samples import MESSAGE_MAP, map_toml

from .bad_input_corpus import CAR, message_log
from .conftest import invoke

TWIST = "geometry_msgs/msg/TwistStamped"
T0 = 1_765_530_000_000_000_000


def _twist_msgs(store: object, n: int, scale: float, ros1: bool = False) -> list[object]:
    types = store.types  # type: ignore[attr-defined]
    out = []
    for i in range(n):
        stamp = types["builtin_interfaces/msg/Time"](sec=i, nanosec=0)
        seq = {"seq": i} if ros1 else {}
        hdr = types["std_msgs/msg/Header"](stamp=stamp, frame_id="base", **seq)
        vec = types["geometry_msgs/msg/Vector3"]
        twist = types["geometry_msgs/msg/Twist"](
            linear=vec(x=10.0 * scale, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.1)
        )
        out.append(types[TWIST](header=hdr, twist=twist))
    return out


def twin_twist_mcap(d: Path, other_schema: bool = False) -> Path:
    """The sample log plus a second channel on /vehicle/twist (same type, or
    TwistStamped in a second schema of its own)."""
    src = message_log(d, "mcap-ros2", "src.mcap")
    from mcap.reader import make_reader

    p = d / "run.mcap"
    store = make_typestore(2)
    with src.open("rb") as fin, p.open("wb") as fout:
        reader = make_reader(fin)
        w = Writer(fout, compression=CompressionType.NONE)
        w.start(profile="ros2")
        schemas: dict[int, int] = {}
        chans: dict[int, int] = {}
        twist_sid = None
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
                if schema.name == TWIST:
                    twist_sid = schema
            if channel.id not in chans:
                chans[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id]
                )
            w.add_message(chans[channel.id], msg.log_time, msg.data, msg.publish_time)
        assert twist_sid is not None
        sid = schemas[twist_sid.id]
        if other_schema:
            sid = w.register_schema(twist_sid.name, twist_sid.encoding, twist_sid.data + b"\n")
        extra = w.register_channel("/vehicle/twist", "cdr", sid)
        for i, m in enumerate(_twist_msgs(store, 7, 2.0)):
            t = T0 + i * 100_000_000
            w.add_message(extra, t, bytes(store.serialize_cdr(m, TWIST)), t)
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        w.finish()
    return p


def twin_twist_bag(d: Path) -> tuple[Path, int]:
    """A ROS 1 bag with /vehicle/twist from two publishers (callerids)."""
    from rosbags.rosbag1 import Writer as Bag1Writer

    store = make_typestore(1)
    p = d / "run.bag"
    with Bag1Writer(p) as bw:
        conns = [
            bw.add_connection("/vehicle/twist", TWIST, typestore=store, callerid=c)
            for c in ("/a", "/b")
        ]
        for k, conn in enumerate(conns):
            for i, m in enumerate(_twist_msgs(store, 5, 1.0 + k, ros1=True)):
                bw.write(conn, T0 + i * 10_000_000 + k, bytes(store.serialize_ros1(m, TWIST)))
    return p, conns[1].id


def analyse(log: Path, map_text: str) -> tuple[int, list[str], Path]:
    car = log.parent / "car.toml"
    car.write_text(CAR + "\n" + map_text)
    out = log.parent / "out"
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(out))
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stderr.splitlines(), out


def with_pick(cmap: dict, topic: str, **pick: object) -> dict:
    chans = {k: ({**v, **pick} if v["topic"] == topic else v) for k, v in cmap["channels"].items()}
    return {**cmap, "channels": chans}


@pytest.mark.parametrize("other_schema", [False, True], ids=["same-schema", "other-schema"])
@pytest.mark.parametrize("decoder", ["auto", "library"])
def test_two_mcap_channels_on_one_topic(
    other_schema: bool, decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("YAWQ_DECODER", decoder)
    log = twin_twist_mcap(tmp_path, other_schema)
    code, lines, out = analyse(log, map_toml(MESSAGE_MAP))
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"yawq: error: {log}: topic /vehicle/twist has 2 channels ("), lines
    assert "id 1: " in lines[0] and f"{TWIST}, ros2msg, 101 messages" in lines[0], lines
    assert "7 messages" in lines[0] and "channel_id = N" in lines[0], lines
    assert not out.exists() or list(out.iterdir()) == []

    # the map picks the logger's channel: the same result as the log without the extra one
    ref = read_log(str(tmp_path / "src.mcap")).signals
    twist_id = next(int(w.split(":")[0][3:]) for w in lines[0].split("(")[1].split("; "))
    picked = with_pick(MESSAGE_MAP, "/vehicle/twist", channel_id=twist_id)
    code, lines, out = analyse(log, map_toml(picked))
    assert code == 0, lines
    summ = json.loads((out / "run.summary.json").read_text())
    assert summ["samples"] == len(ref)
    got = read_log(str(log), channel_map=_cmap(picked)).signals
    for name in ("u", "v", "yaw_rate"):
        assert np.array_equal(got.channels[name], ref.channels[name], equal_nan=True)


def _cmap(d: dict):  # type: ignore[no-untyped-def]
    from yawq.io.mapping import parse_channel_map

    return parse_channel_map(d["channels"], d.get("align"), "map")


def test_pick_by_type_is_ambiguous_for_one_type_and_must_match(tmp_path: Path) -> None:
    log = twin_twist_mcap(tmp_path)
    code, lines, _ = analyse(log, map_toml(with_pick(MESSAGE_MAP, "/vehicle/twist", type=TWIST)))
    assert code == 2 and f"2 channels with type {TWIST}" in lines[0], lines
    code, lines, _ = analyse(
        log, map_toml(with_pick(MESSAGE_MAP, "/vehicle/twist", type="geometry_msgs/msg/Twist"))
    )
    assert code == 2 and "has no channel with type geometry_msgs/msg/Twist" in lines[0], lines


def test_entries_of_one_topic_must_pick_alike(tmp_path: Path) -> None:
    log = twin_twist_mcap(tmp_path)
    cmap = with_pick(MESSAGE_MAP, "/vehicle/twist", channel_id=1)
    cmap["channels"]["u"] = {**cmap["channels"]["u"], "channel_id": 2}
    code, lines, _ = analyse(log, map_toml(cmap))
    assert code == 2 and "pick different channels" in lines[0], lines


@pytest.mark.parametrize("decoder", ["auto", "library"])
def test_two_ros1_connections_on_one_topic(
    decoder: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from yawq.errors import InputError
    from yawq.io.formats.rosbag.bag import read_bag
    from yawq.io.raw import FieldRequest

    bag, second = twin_twist_bag(tmp_path)
    req = FieldRequest("/vehicle/twist", "twist.linear.x", "log")
    with pytest.raises(InputError, match="topic /vehicle/twist has 2 channels") as err:
        read_bag(bag, [req], [], decoder=decoder)
    assert "callerid /a" in str(err.value) and "5 messages" in str(err.value)
    picked = FieldRequest("/vehicle/twist", "twist.linear.x", "log", channel_id=second)
    got = read_bag(bag, [picked], [], decoder=decoder)[picked]
    assert got.values.tolist() == [20.0] * 5


def test_several_yawq_channels_from_one_topic_still_work(tmp_path: Path) -> None:
    log = message_log(tmp_path, "mcap-ros2", "run.mcap")
    code, lines, _ = analyse(log, map_toml(MESSAGE_MAP))
    assert code in (0, 1), lines


def test_map_keys_are_checked(tmp_path: Path) -> None:
    log = message_log(tmp_path, "mcap-ros2", "run.mcap")
    for bad, words in (({"channel_id": -1}, "channel_id"), ({"type": 3}, "type must be text")):
        code, lines, _ = analyse(log, map_toml(with_pick(MESSAGE_MAP, "/imu", **bad)))
        assert code == 2 and words in lines[-1], lines
