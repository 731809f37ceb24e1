"""Cut the real-log excerpts under ``tests/real_logs/`` from their public sources.

This is the exact recipe each ``tests/real_logs/<name>/SOURCE.md`` refers to. It is
not run by the tests (they need nothing outside the repository); it documents and
reproduces the cut. Each source is a git directory of the public repository (a
clone, or ``git clone --bare``), read with ``git show <commit>:<path>`` so that the
commit is explicit::

    python scripts/cut_real_logs.py stanford  /path/to/sideslip-angle-vehicle-estimation.git
    python scripts/cut_real_logs.py f1tenth   /path/to/FrictionMaps.git
    python scripts/cut_real_logs.py comma2k19 /path/to/comma2k19.git
    python scripts/cut_real_logs.py aim       "/path/to/CMD_SFJ_Fuji GP Sh_Generic testing_a_0101.csv"
    python scripts/cut_real_logs.py f1tenth-bags tests/real_logs

The AiM export is one file of libxrk's test data (over 4 MiB); that form takes the
file itself. The last form reads no public source: it writes the committed F1/10 CSV
excerpts back as the ROS messages the car logged (:func:`write_frictionmaps_bags`).
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "tests" / "real_logs"

STANFORD_COMMIT = "0446c7659152c4064ea6f520369d3c5b56d222df"
STANFORD_DIR = "datasets/20140222_01_01_03_250lm"
#: the columns kept (single-column text files of the dataset, under their own names)
STANFORD_COLUMNS = (
    "t",
    "delta",
    "vx",
    "vy",
    "yawRate",
    "yawRateFilt",
    "ayCGFilt",
    "axCGFilt",
    "yawAngAccFilt",
)
#: excerpt name -> (start, end) in seconds after the first stamp of the log (t = 149.99 s)
STANFORD_CUTS = {"stanford_corners": (80.0, 110.0), "stanford_straight": (536.0, 550.0)}

FRICTIONMAPS_COMMIT = "6a1b907d68999067960553bcec18fbf70b30bf4e"
#: per file, the columns kept (the first, unnamed column is the pandas index the
#: logger wrote; the quaternions and Euler angles are left out for size)
FRICTIONMAPS_COLUMNS = {
    "commandData.csv": ("", "s", "ns", "V", "delta"),
    "imuData.csv": ("", "s", "ns", "ax", "ay", "az", "wx", "wy", "wz"),
    "pfOdomData.csv": ("", "s", "ns", "vx", "vy"),
}
#: excerpt name -> (data set, start, end) in seconds after the first command stamp
FRICTIONMAPS_CUTS = {"f1tenth_ds1": ("DS1", 2.0, 32.0), "f1tenth_ds2": ("DS2", 88.0, 113.0)}

#: the CSV excerpts written back as ROS bags: bag excerpt -> (CSV excerpt, the
#: yawq.samples.msgwrite format, chunk compression). The car ran ROS 2 (FrictionMaps'
#: stateLogger.py is an rclpy node); the ROS 1 bag is the same messages as a ROS 1
#: recorder writes them, so that both bag kinds hold a real log.
FRICTIONMAPS_BAGS = {
    "f1tenth_ds1_ros2": ("f1tenth_ds1", "ros2bag-mcap", "zstd"),
    "f1tenth_ds2_ros1": ("f1tenth_ds2", "ros1bag", "lz4"),
}
#: per topic: (topic, CSV file, message type, header.frame_id, field path -> CSV column).
#: The topics and types are the ones stateLogger.py subscribes to, except the IMU: the
#: logger read the VESC driver's vesc_msgs/VescImuStamped on /sensors/imu; the same
#: driver (f1tenth/vesc, foxy) publishes the same values, unconverted (g, deg/s) and in
#: the same axes, as sensor_msgs/Imu on /sensors/imu/raw, which is what is written.
#: The frame ids are the publishers' (the particle filter's '/map'; the VESC driver and
#: the controller set none).
FRICTIONMAPS_TOPICS: tuple[tuple[str, str, str, str, dict[str, str]], ...] = (
    (
        "/sensors/imu/raw",
        "imuData.csv",
        "sensor_msgs/msg/Imu",
        "",
        {
            "linear_acceleration.x": "ax",
            "linear_acceleration.y": "ay",
            "linear_acceleration.z": "az",
            "angular_velocity.x": "wx",
            "angular_velocity.y": "wy",
            "angular_velocity.z": "wz",
        },
    ),
    (
        "/pf/pose/odom",
        "pfOdomData.csv",
        "nav_msgs/msg/Odometry",
        "/map",
        {"twist.twist.linear.x": "vx", "twist.twist.linear.y": "vy"},
    ),
    (
        "/ackermann_cmd",
        "commandData.csv",
        "ackermann_msgs/msg/AckermannDriveStamped",
        "",
        {"drive.speed": "V", "drive.steering_angle": "delta"},
    ),
)
#: the bag's receive (record) time is the header stamp plus this: not measured (the CSV
#: export kept only the header stamps), a typical same-host transport delay, so that a
#: reader taking the receive time for the header stamp is seen to differ
FRICTIONMAPS_BAG_LATENCY_NS = 1_000_000

COMMA_COMMIT = "4c7f1a6e1957745beadc1def0e7225f559b09a2a"
COMMA_SEGMENT = "Example_1/b0c9d2329ad1606b|2018-08-02--08-34-47/40/processed_log"
#: seconds after the first speed stamp
COMMA_CUT = (10.0, 50.0)

#: AiM export: seconds of the session kept, and the columns
AIM_CUT = (156.0, 169.0)
AIM_COLUMNS = ("Time", "GPS Speed", "steering", "InlineAcc", "LateralAcc", "YawRate")


def git_show(gitdir: str, commit: str, path: str) -> bytes:
    return subprocess.run(
        ["git", "--git-dir", gitdir, "show", f"{commit}:{path}"],
        check=True,
        capture_output=True,
    ).stdout


def cut_stanford(gitdir: str) -> None:
    """Join the single-column text files into one Parquet table per excerpt."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = {
        c: np.loadtxt(io.BytesIO(git_show(gitdir, STANFORD_COMMIT, f"{STANFORD_DIR}/{c}.txt")))
        for c in STANFORD_COLUMNS
    }
    rel = cols["t"] - cols["t"][0]
    for name, (a, b) in STANFORD_CUTS.items():
        keep = (rel >= a) & (rel < b)
        table = pa.table({c: v[keep] for c, v in cols.items()})
        dest = OUT / name / f"{name}.parquet"
        dest.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, dest, compression="zstd", compression_level=19)


def cut_frictionmaps(gitdir: str) -> None:
    """One CSV per sensor, as the logger wrote them (its text unchanged), the rows in
    the window, the listed columns, and one added column ``stamp_ns`` = s·10⁹ + ns (the
    logger splits its stamps in two columns; yawq takes one time column)."""
    import csv

    for name, (ds, a, b) in FRICTIONMAPS_CUTS.items():
        cmd = git_show(gitdir, FRICTIONMAPS_COMMIT, f"DataSets/{ds}/commandData.csv")
        rows = list(csv.reader(io.StringIO(cmd.decode())))
        t0 = int(rows[1][1]) * 10**9 + int(rows[1][2])
        lo, hi = t0 + int(a * 1e9), t0 + int(b * 1e9)
        for fname, keep in FRICTIONMAPS_COLUMNS.items():
            text = git_show(gitdir, FRICTIONMAPS_COMMIT, f"DataSets/{ds}/{fname}").decode()
            rows = list(csv.reader(io.StringIO(text)))
            head = rows[0]
            idx = [head.index(k) for k in keep]
            out = io.StringIO()
            w = csv.writer(out, lineterminator="\n")
            w.writerow([head[i] for i in idx] + ["stamp_ns"])
            for r in rows[1:]:
                ns = int(r[head.index("s")]) * 10**9 + int(r[head.index("ns")])
                if lo <= ns < hi:
                    w.writerow([r[i] for i in idx] + [str(ns)])
            dest = OUT / name / name / fname
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(out.getvalue())


def write_frictionmaps_bags(corpus: str, out: Path = OUT) -> None:
    """Write the F1/10 CSV excerpts under ``corpus`` (tests/real_logs) into ``out`` as the ROS
    messages the car logged (:data:`FRICTIONMAPS_TOPICS`): header stamps = the CSV's
    ``stamp_ns``, every value the CSV's text parsed as a double (exact; the Ackermann
    command's float32 fields hold the logged float32 values exactly), every field the
    CSV lacks at its default (zero). yawq's message writer builds the messages with
    the message definitions stored in the bag (ackermann_msgs from its public .msg
    text, yawq.io.messages.EXTRA_DEFINITIONS)."""
    import csv

    from yawq.samples.msgwrite import TopicData, write_message_log

    for name, (excerpt, fmt, compression) in FRICTIONMAPS_BAGS.items():
        topics = []
        for topic, fname, msgtype, frame, columns in FRICTIONMAPS_TOPICS:
            text = (Path(corpus) / excerpt / excerpt / fname).read_text()
            rows = list(csv.DictReader(io.StringIO(text)))
            stamps = np.array([int(r["stamp_ns"]) for r in rows], dtype=np.int64)
            fields = {
                path: np.array([float(r[col]) for r in rows], dtype=np.float64)
                for path, col in columns.items()
            }
            topics.append(
                TopicData(
                    topic,
                    msgtype,
                    stamps,
                    fields,
                    log_offset_ns=np.full(len(rows), FRICTIONMAPS_BAG_LATENCY_NS),
                    frame_ids=[frame] * len(rows),
                )
            )
        dest = out / name / (f"{name}.bag" if fmt == "ros1bag" else name)
        dest.parent.mkdir(parents=True, exist_ok=True)
        write_message_log(dest, fmt, topics, compression=compression)


def cut_comma2k19(gitdir: str) -> None:
    """The processed CAN and IMU arrays of the example segment as an MDF4 file: one
    group per source at its own rate, values as float32, units from the dataset's
    README (IMU frame forward, right, down)."""
    from asammdf import MDF, Signal

    def arr(rel: str) -> np.ndarray:
        return np.load(io.BytesIO(git_show(gitdir, COMMA_COMMIT, f"{COMMA_SEGMENT}/{rel}")))

    t_speed = arr("CAN/speed/t")
    start = t_speed[0]
    a, b = start + COMMA_CUT[0], start + COMMA_CUT[1]

    def window(t: np.ndarray) -> np.ndarray:
        return (t >= a) & (t < b)

    mdf = MDF(version="4.10")
    can = []
    for rel, name, unit, comment, col in (
        ("CAN/speed", "car_speed", "m/s", "CAN vehicle speed", 0),
        ("CAN/steering_angle", "steering_angle", "deg", "CAN steering-wheel angle", None),
        ("CAN/wheel_speed", "wheel_speed_fl", "m/s", "CAN wheel speed front left", 0),
        ("CAN/wheel_speed", "wheel_speed_rr", "m/s", "CAN wheel speed rear right", 3),
    ):
        t = arr(f"{rel}/t")
        v = arr(f"{rel}/value")
        v = v if col is None else v.reshape(len(t), -1)[:, col]
        m = window(t)
        can.append(Signal(v[m].astype(np.float32), t[m] - a, name=name, unit=unit, comment=comment))
    mdf.append(can, comment="CAN (panda), processed_log/CAN")
    imu = []
    for rel, base, unit in (
        ("IMU/accelerometer", "accel", "m/s^2"),
        ("IMU/gyro", "gyro", "rad/s"),
    ):
        t = arr(f"{rel}/t")
        v = arr(f"{rel}/value")
        m = window(t)
        for k, axis in enumerate(("forward", "right", "down")):
            imu.append(
                Signal(
                    v[m, k].astype(np.float32),
                    t[m] - a,
                    name=f"{base}_{axis}",
                    unit=unit,
                    comment=f"EON IMU {base}, {axis} axis",
                )
            )
    mdf.append(imu, comment="IMU (EON phone), processed_log/IMU, frame forward-right-down")
    dest = OUT / "comma2k19_rav4_highway" / "comma2k19_rav4_highway.mf4"
    dest.parent.mkdir(parents=True, exist_ok=True)
    mdf.save(dest, overwrite=True, compression=2)


def cut_aim(path: str) -> None:
    """The AiM CSV export's column header and the rows in the window, of the listed
    columns, quoted as AiM writes them (the metadata block and the units row are left
    out: the map gives the units)."""
    import csv

    lines = Path(path).read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('"Time",'))
    head = next(csv.reader([lines[start]]))
    idx = [head.index(c) for c in AIM_COLUMNS]
    out = io.StringIO()
    w = csv.writer(out, quoting=csv.QUOTE_ALL, lineterminator="\n")
    w.writerow(AIM_COLUMNS)
    for line in lines[start + 3 :]:  # header, units, blank line
        if not line:
            continue
        r = next(csv.reader([line]))
        if AIM_CUT[0] <= float(r[0]) < AIM_CUT[1]:
            w.writerow([r[i] for i in idx])
    dest = OUT / "aim_sfj_fuji" / "aim_sfj_fuji.csv"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(out.getvalue())


CUTS = {
    "stanford": cut_stanford,
    "f1tenth": cut_frictionmaps,
    "comma2k19": cut_comma2k19,
    "aim": cut_aim,
    "f1tenth-bags": write_frictionmaps_bags,
}

if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in CUTS:
        sys.exit(f"usage: {sys.argv[0]} {{{','.join(CUTS)}}} SOURCE")
    CUTS[sys.argv[1]](sys.argv[2])
