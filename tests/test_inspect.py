"""``yawq inspect`` on logs named the way real loggers name things: channel and unit
proposals from names (``yawq.naming``) and value ranges, custom message types, a time
column found without its name, the plausibility checks and ``--exact-kinematics`` advice
on the suggested map. Every log is generated here."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pytest

from yawq.inspect import inspect_log, range_unit
from yawq.naming import channel_of, split_name, unit_of
from yawq.samples import table1_vehicle
from yawq.samples.msgwrite import TopicData, write_message_log
from yawq.testing import SensorNoise, random_drive

from .conftest import invoke, vehicle_toml

UNDER = table1_vehicle("under")


@pytest.mark.parametrize(
    ("name", "channel"),
    [("speed", "u"), ("speedo", "u"), ("vel", "u"), ("vx", "u"), ("Vx", "u"),
     ("VehSpd_kph", "u"), ("vehicle_speed", "u"), ("gyro_z", "yaw_rate"),
     ("yaw_rate", "yaw_rate"), ("yawRate", "yaw_rate"), ("YawRate[deg/s]", "yaw_rate"),
     ("yawRateFilt", "yaw_rate"), ("accel_y", "ay"), ("LatAcc", "ay"), ("ayCG", "ay"),
     ("ayCGFilt", "ay"), ("SW_pos", "steering_wheel"), ("steering_wheel_angle", "steering_wheel"),
     ("SWA_deg", "steering_wheel"), ("delta", "steer"), ("steer_deg", "steer"),
     ("deltaFL", "steer_fl"), ("vy_mps", "v"), ("yawAngAccFilt", "yaw_acc"),
     ("Time_ms", "time"), ("t", "time"), ("timestamp", "time"), ("beta_true", "beta"),
     ("speedo_obd", "u"), ("Correvit_slip_angle_COG", "beta"), ("body_slip_deg", "beta"),
     ("slip_angle_fl", None), ("axCG", None), ("gear", None), ("rpm", None)],
)  # fmt: skip
def test_names_real_loggers_use(name: str, channel: str | None) -> None:
    hit = channel_of(name)
    assert (None if hit is None else hit[1]) == channel


@pytest.mark.parametrize(
    ("name", "dimension", "unit"),
    [("VehSpd_kph", "speed", "km/h"), ("speed_kmh", "speed", "km/h"), ("v_mps", "speed", "m/s"),
     ("Speed (km/h)", "speed", "km/h"), ("steer_deg", "angle", "deg"),
     ("yaw_rate_deg", "rate", "deg/s"), ("yaw_rate[deg/s]", "rate", "deg/s"),
     ("gyro_z_dps", "rate", "deg/s"), ("ay_g", "accel", "g"), ("LatAcc[m/s^2]", "accel", "m/s^2"),
     ("yaw_acc_deg", "angacc", "deg/s^2"), ("fy_front_kN", "force", "kN"), ("speed", "speed", None)],
)  # fmt: skip
def test_units_from_name_suffixes(name: str, dimension: str, unit: str | None) -> None:
    assert unit_of(name, dimension) == unit


def test_names_are_split_at_humps_separators_and_filter_words() -> None:
    assert split_name("ayCGFilt").words == ("ay", "cg") and split_name("ayCGFilt").filtered
    assert split_name("yaw_rate[deg/s]").unit == "deg/s"
    assert split_name("SW_pos").base == "sw_pos"


def test_raw_columns_are_preferred_but_filtered_accelerations() -> None:
    names = ("yawRate", "yawRateFilt", "yawAngAcc", "yawAngAccFilt", "ayCG", "ayCGFilt")
    rank = {n: channel_of(n)[0] for n in names}  # type: ignore[index]
    assert rank["yawRate"] < rank["yawRateFilt"]
    assert rank["yawAngAccFilt"] < rank["yawAngAcc"] and rank["ayCGFilt"] < rank["ayCG"]


@pytest.mark.parametrize(
    ("channel", "values", "unit"),
    [("yaw_rate", np.degrees(np.linspace(-0.5, 0.5, 100)), "deg/s"),
     ("yaw_rate", np.linspace(-0.5, 0.5, 100), None),
     ("steer", np.degrees(np.linspace(-0.1, 0.1, 100)), "deg"),
     ("steer", np.linspace(-0.5, 0.5, 100), None),
     ("steering_wheel", np.linspace(-400, 400, 100), "deg"),
     ("steering_wheel", np.linspace(-8, 8, 100), None),
     ("yaw_acc", np.degrees(np.linspace(-2, 2, 100)), "deg/s^2"),
     ("u", np.linspace(50, 130, 100), "km/h"), ("u", np.linspace(5, 60, 100), None)],
)  # fmt: skip
def test_units_from_value_ranges(channel: str, values: np.ndarray, unit: str | None) -> None:
    hint = range_unit(channel, values)
    assert (None if hint is None else hint[0]) == unit


def _drive(seconds: float = 30.0, **kw: object) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    d = random_drive(UNDER, duration=seconds, noise=SensorNoise(), seed=2, **kw)  # type: ignore[arg-type]
    return d.logged.time, dict(d.logged.channels)


def _csv(path: Path, cols: dict[str, np.ndarray]) -> Path:
    pacsv.write_csv(pa.table(cols), path)
    return path


@pytest.fixture(scope="module")
def drive() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    return _drive(speed_range=(8.0, 16.0))


def test_a_logger_csv_gets_a_map_that_analyses_without_warnings(
    drive: tuple[np.ndarray, dict[str, np.ndarray]], tmp_path: Path
) -> None:
    """Names and units as a data logger writes them; the suggested map, pasted, works."""
    t, ch = drive
    log = _csv(tmp_path / "logger.csv", {
        "Time_ms": np.round(t * 1000.0), "VehSpd_kph": ch["u"] * 3.6,
        "gyro_z": np.degrees(ch["yaw_rate"]), "LatAcc": ch["ay"], "delta": ch["steer"],
        "vy_mps": ch["v"], "rpm": np.full(t.size, 2000.0),
    })  # fmt: skip
    res = invoke("inspect", str(log), "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["suggested_map"]["channels"] == {
        "time": {"field": "Time_ms"},
        "u": {"field": "VehSpd_kph", "unit": "km/h"},
        "yaw_rate": {"field": "gyro_z", "unit": "deg/s"},
        "ay": {"field": "LatAcc"},
        "steer": {"field": "delta"},
        "v": {"field": "vy_mps"},
    }
    assert "yaw rate beyond 3 rad/s" in info["unit_notes"]["yaw_rate"]
    assert info["span_s"] == pytest.approx(30.0) and info["rate_hz"] == pytest.approx(100.0)
    assert not [w for w in info["warnings"] if w.startswith("plausibility")], info["warnings"]
    text = invoke("inspect", str(log)).stdout
    m = tmp_path / "map.toml"
    m.write_text(text[text.index("[channels]") :])
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(UNDER))
    res = invoke("analyse", str(log), "--vehicle", str(car), "--map", str(m),
                              "--json", "--no-write", "--no-classic")  # fmt: skip
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    assert not [w for w in summ["warnings"] if w.startswith("plausibility")]
    assert summ["totals_s"]["under"] > 10.0


def test_inspect_warns_about_a_flipped_channel_under_its_suggested_map(
    drive: tuple[np.ndarray, dict[str, np.ndarray]], tmp_path: Path
) -> None:
    t, ch = drive
    log = _csv(tmp_path / "flip.csv", {"t": t, "vx": ch["u"], "yawRate": ch["yaw_rate"],
                                        "ayCG": -ch["ay"], "delta": ch["steer"]})  # fmt: skip
    info = inspect_log(str(log))
    (w,) = [x for x in info["warnings"] if x.startswith("plausibility")]
    assert w.startswith("plausibility: ay flipped") and "set sign = -1 in [channels.ay]" in w


def test_span_and_rate_without_a_time_column_name(
    drive: tuple[np.ndarray, dict[str, np.ndarray]], tmp_path: Path
) -> None:
    t, ch = drive
    log = _csv(
        tmp_path / "clock.csv", {"speed": ch["u"], "clock": t + 50.0, "yaw_rate": ch["yaw_rate"]}
    )
    info = inspect_log(str(log))
    assert info["time_guessed"] == "clock" and info["suggested_map"]["channels"]["time"] == {
        "field": "clock"
    }
    assert info["span_s"] == pytest.approx(30.0) and info["rate_hz"] == pytest.approx(100.0)
    assert any("'clock' increases strictly" in w for w in info["warnings"])
    none = _csv(tmp_path / "none.csv", {"speed": ch["u"], "yaw_rate": ch["yaw_rate"]})
    info = inspect_log(str(none))
    assert info.get("span_s") is None and any(
        "none increases strictly" in w for w in info["warnings"]
    )


def test_alternatives_are_shown_with_their_likely_unit(
    drive: tuple[np.ndarray, dict[str, np.ndarray]], tmp_path: Path
) -> None:
    """The real track log's columns: a filtered yaw rate in deg/s beside the SI one."""
    t, ch = drive
    log = _csv(tmp_path / "track.csv", {"t": t, "vx": ch["u"], "yawRate": ch["yaw_rate"],
                                         "yawRateFilt": np.degrees(ch["yaw_rate"])})  # fmt: skip
    text = invoke("inspect", str(log)).stdout
    assert "yawRateFilt" in text and "(not used: the map takes 'yawRate'; in deg/s?)" in text
    assert 'yaw_rate = { field = "yawRate" }' in text


CAR_STATE = "my_car_msgs/msg/VehicleState"
CAR_STATE_MSG = (
    "std_msgs/Header header\nfloat64 speed\nfloat64 yaw_rate\nfloat64 steering_angle\n"
    "float64 lat_acc\nfloat64 vy\nint32 gear\n"
)


def _custom_mcap(path: Path, seconds: float, lat_sign: float, **kw: object) -> Path:
    t, ch = _drive(seconds, **kw)
    t_ns = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    fields = {"speed": ch["u"], "yaw_rate": np.degrees(ch["yaw_rate"]),
              "steering_angle": ch["steer"], "lat_acc": lat_sign * ch["ay"], "vy": ch["v"],
              "gear": np.full(t.size, 3, dtype=np.int64)}  # fmt: skip
    td = TopicData("/vehicle/state", CAR_STATE, t_ns, fields)
    return write_message_log(path, "mcap-ros2", [td], extra_definitions={CAR_STATE: CAR_STATE_MSG})


def test_custom_message_type_fields_units_checks_and_advice(tmp_path: Path) -> None:
    """A car's own message type: its fields are listed and mapped by name, the yaw rate
    (in deg/s) by its range; the flipped a_y is warned about; a slow, tight drive gets the
    --exact-kinematics advice."""
    log = _custom_mcap(tmp_path / "car.mcap", 30.0, -1.0, speed_range=(2.0, 8.0), ay_max=2.5)
    res = invoke("inspect", str(log))
    assert res.exit_code == 0, res.output
    text = res.stdout
    for line in ("    speed  → u", "    yaw_rate  → yaw_rate", "    steering_angle  → steer",
                 "    lat_acc  → ay", "    vy  → v", "    gear\n"):  # fmt: skip
        assert line in text, text
    assert "header.stamp" not in text
    assert 'yaw_rate = { topic = "/vehicle/state", field = "yaw_rate", unit = "deg/s" }' in text
    assert "warning: plausibility: ay flipped" in text
    assert "suggestion: the steer reaches" in text and "consider --exact-kinematics" in text


def test_no_advice_and_no_warning_on_a_fast_correct_log(tmp_path: Path) -> None:
    log = _custom_mcap(tmp_path / "fast.mcap", 30.0, 1.0, speed_range=(12.0, 18.0))
    info = inspect_log(str(log))
    assert info["suggestions"] == []
    assert not [w for w in info["warnings"] if w.startswith("plausibility")], info["warnings"]


def test_a_filtered_acceleration_is_used_only_if_it_does_not_lag(
    drive: tuple[np.ndarray, dict[str, np.ndarray]], tmp_path: Path
) -> None:
    """A zero-phase filtered a_y beside the raw one is taken; one that lags is not."""
    from yawq.filters import lowpass

    t, ch = drive
    base = {"t": t, "vx": ch["u"], "yawRate": ch["yaw_rate"], "ayCG": ch["ay"]}
    zero = _csv(tmp_path / "zero.csv", {**base, "ayCGFilt": lowpass(t, ch["ay"], 2.0)})
    info = inspect_log(str(zero))
    assert info["suggested_map"]["channels"]["ay"] == {"field": "ayCGFilt"}
    late = np.concatenate([np.zeros(20), lowpass(t, ch["ay"], 2.0)[:-20]])  # 0.2 s behind
    lagged = _csv(tmp_path / "lagged.csv", {**base, "ayCGFilt": late})
    info = inspect_log(str(lagged))
    assert info["suggested_map"]["channels"]["ay"] == {"field": "ayCG"}
    assert any("'ayCGFilt' looks like a filtered 'ayCG' but it lags by 0.2 s" in w
               for w in info["warnings"])  # fmt: skip


DEBUG_STATE = "my_car_msgs/msg/DebugState"
DEBUG_STATE_MSG = (
    "uint8 MODE_MANUAL=0\nuint8 MODE_AUTO=1\nstd_msgs/Header header\nuint8 mode\n"
    "std_msgs/ColorRGBA color\nfloat64 u\nfloat64 r\n"
)


@pytest.mark.parametrize("fmt", ["ros1bag", "mcap-ros2"])
def test_message_constants_and_colours_are_no_channels(tmp_path: Path, fmt: str) -> None:
    """A custom type with constants (``uint8 MODE_AUTO=1``) and a colour beside a yaw
    rate named ``r``, as real debug and marker topics carry: the constants are not listed
    as fields (they are no data), ``color.r`` is not proposed for the yaw rate and ``r``
    is; a visualization_msgs Marker's colour is not proposed either."""
    t, ch = _drive(20.0, speed_range=(8.0, 14.0))
    t_ns = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    grey = np.full(t.size, 0.5)
    state = TopicData("/debug/state", DEBUG_STATE, t_ns, {
        "mode": np.ones(t.size, dtype=np.uint8), "color.r": 0.2 + 0.1 * np.sign(ch["yaw_rate"]),
        "color.g": grey, "u": ch["u"], "r": ch["yaw_rate"]})  # fmt: skip
    marker = TopicData("/car_marker", "visualization_msgs/msg/Marker", t_ns[::5],
                       {"color.r": np.linspace(0.0, 1.0, t_ns[::5].size)})  # fmt: skip
    suffix = ".bag" if fmt == "ros1bag" else ".mcap"
    log = write_message_log(tmp_path / f"debug{suffix}", fmt, [state, marker],
                            extra_definitions={DEBUG_STATE: DEBUG_STATE_MSG})  # fmt: skip
    info = inspect_log(str(log))
    fields = {t["topic"]: t["numeric_fields"] for t in info["topics"]}
    assert "mode" in fields["/debug/state"] and "color.r" in fields["/debug/state"]
    listed = fields["/debug/state"] + fields["/car_marker"]
    assert not [f for f in listed if f.split(".")[-1].isupper()], listed
    assert info["suggested_map"]["channels"]["yaw_rate"] == {"topic": "/debug/state", "field": "r"}
    proposed = [t["suggested"] for t in info["topics"]]
    assert not [s for s in proposed if "color.r" in s], proposed


def test_a_motor_speed_in_erpm_is_not_proposed_as_the_speed(tmp_path: Path) -> None:
    """A VESC's motor speed (std_msgs/Float64 on /commands/motor/speed, in ERPM up to
    1.2e4) reads as neither m/s nor km/h: not proposed for u, with a note saying why; the
    same drive's speed in km/h (100-130) is still proposed with its unit."""
    t, ch = _drive(20.0, speed_range=(28.0, 36.0))
    t_ns = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    erpm = TopicData(
        "/commands/motor/speed", "std_msgs/msg/Float64", t_ns, {"data": 340.0 * ch["u"]}
    )
    log = write_message_log(tmp_path / "vesc.mcap", "mcap-ros2", [erpm])
    info = inspect_log(str(log))
    assert "u" not in info["suggested_map"]["channels"], info["suggested_map"]
    assert any(n.startswith("u: 'data' reaches 1.") and "no speed in m/s or km/h" in n
               for n in info["notes"]), info["notes"]  # fmt: skip
    kmh = TopicData("/vehicle/speed", "std_msgs/msg/Float64", t_ns, {"data": 3.6 * ch["u"]})
    info = inspect_log(str(write_message_log(tmp_path / "kmh.mcap", "mcap-ros2", [kmh])))
    assert info["suggested_map"]["channels"]["u"] == {
        "topic": "/vehicle/speed", "field": "data", "unit": "km/h"}  # fmt: skip


def _odometry_and_imu(tmp_path: Path, odom_r: np.ndarray, imu_r: np.ndarray) -> Path:
    """A particle filter's odometry (its speed, angular.z as given) and an IMU (its yaw
    rate as given, a_y on y) of one drive, as ROS 2 messages."""
    t, ch = _drive(20.0, speed_range=(8.0, 14.0))
    t_ns = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    odom = TopicData("/pf/pose/odom", "nav_msgs/msg/Odometry", t_ns, {
        "twist.twist.linear.x": ch["u"], "twist.twist.angular.z": odom_r(ch)})  # fmt: skip
    imu = TopicData("/sensors/imu/raw", "sensor_msgs/msg/Imu", t_ns, {
        "angular_velocity.z": imu_r(ch), "linear_acceleration.y": ch["ay"]})  # fmt: skip
    return write_message_log(tmp_path / "car.mcap", "mcap-ros2", [odom, imu])


def test_an_all_zero_field_gives_way_to_the_next_proposed_for_its_channel(tmp_path: Path) -> None:
    """An odometry whose twist.angular.z is never filled outranks the IMU's yaw rate by
    its type; found all zero, the IMU's angular_velocity.z is proposed instead (with a
    note), so the checks run; when that is zero too, no yaw rate is proposed."""
    zero = lambda ch: np.zeros_like(ch["u"])  # noqa: E731
    info = inspect_log(str(_odometry_and_imu(tmp_path, zero, lambda ch: ch["yaw_rate"])))
    chans = info["suggested_map"]["channels"]
    assert chans["yaw_rate"] == {"topic": "/sensors/imu/raw", "field": "angular_velocity.z"}
    assert "yaw_rate: 'twist.twist.angular.z' is all zero throughout: not proposed " \
        "(map a channel that varies)" in info["notes"]  # fmt: skip
    assert "yaw_rate: proposed 'angular_velocity.z' of /sensors/imu/raw instead" in info["notes"]
    assert not [n for n in info["notes"] if n.startswith("plausibility: not checked")]
    assert info["warnings"] == []
    info = inspect_log(str(_odometry_and_imu(tmp_path, zero, zero)))
    assert "yaw_rate" not in info["suggested_map"]["channels"]
    zeros = [n for n in info["notes"] if n.startswith("yaw_rate:") and "all zero throughout" in n]
    assert len(zeros) == 2, info["notes"]


@pytest.mark.parametrize(("unit", "scale"), [("g", 1 / 9.80665), (None, 1.0)])
def test_an_imu_turned_by_90_degrees_gets_its_other_axis_named(
    tmp_path: Path, unit: str | None, scale: float
) -> None:
    """A 1:10 car's IMU mounted turned by 90°: linear_acceleration.y holds the
    longitudinal acceleration, x the lateral one. The warning names the field to map
    instead (not 'the y axis', which is what is mapped), and unit = "g" when the values
    read in g (a_y ≈ u̇/g)."""
    d = random_drive(UNDER, seed=11, duration=60.0, noise=SensorNoise(), speed_range=(10.0, 30.0),
                     steer="corners")  # fmt: skip
    t, tr, ch = d.truth.time, d.truth.channels, d.logged.channels
    ax = np.gradient(tr["u"], t) - tr["v"] * tr["yaw_rate"]
    ax += 0.3 * np.random.default_rng(3).standard_normal(t.size)
    t_ns = 1_700_000_000_000_000_000 + np.round(t * 1e9).astype(np.int64)
    twist = TopicData("/vehicle/twist", "geometry_msgs/msg/TwistStamped", t_ns, {
        "twist.linear.x": ch["u"], "twist.angular.z": ch["yaw_rate"]})  # fmt: skip
    imu = TopicData("/imu", "sensor_msgs/msg/Imu", t_ns, {
        "linear_acceleration.x": -scale * ch["ay"], "linear_acceleration.y": scale * ax})  # fmt: skip
    steer = TopicData("/steer", "ackermann_msgs/msg/AckermannDriveStamped", t_ns,
                      {"drive.steering_angle": ch["steer"]})  # fmt: skip
    info = inspect_log(
        str(write_message_log(tmp_path / "imu90.mcap", "mcap-ros2", [twist, imu, steer]))
    )
    assert info["suggested_map"]["channels"]["ay"]["field"] == "linear_acceleration.y"
    (w,) = info["warnings"]
    assert w.startswith("plausibility: ay is the longitudinal acceleration"), w
    tail = ' with unit = "g" (it reads in g: a_y ≈ u̇/g)' if unit else ""
    assert w.endswith(
        "'linear_acceleration.y' is the IMU's longitudinal axis here: map its other horizontal "
        f"axis 'linear_acceleration.x' as ay in [channels.ay]{tail}, and check its sign"
    ), w
