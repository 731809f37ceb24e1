"""Hostile input through the real CLI (``yawq analyse``), one case per problem.

Every case ends in one of two ways:

* (a) the log (or vehicle, map, output folder) cannot be used: exactly one
  line ``yawq: error: <file>: <problem>`` on stderr, exit code 2, no
  traceback, no output file and no temporary file left behind;
* (b) the data is usable: exit 0 with complete outputs whose summary
  ``warnings`` name the problem — or exit 1 when too little of the log could
  be assessed to pass ``--min-defined-fraction``, with a FAIL line that says so
  (never a silent ``neutral`` or a pass).

In every case the input files are byte-for-byte unchanged, every stderr line
is a ``yawq:`` line (no Python warnings, no traceback), and ``yawq inspect``
on the same log also ends in a result or a one-line error.

All inputs are generated here, small: a 2 s simulated under-steer step at
100 Hz for tables, a 1 s one at 1 kHz split into topics for message logs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from yawq.samples import message_topics
from yawq.samples.msgwrite import write_message_log

from .bad_input_corpus import (
    CAR,
    CAR_MAP,
    COLS,
    MIN_DEF,
    S1K,
    S100,
    THING_MAP,
    Case,
    V,
    a_file,
    all_cells,
    car,
    check_case,
    check_complete_outputs,
    check_inspect,
    chunked_mcap,
    constant_csv,
    corrupt,
    csv_bytes,
    csv_case,
    csv_cols,
    cut,
    fill_the_disk,
    good_parquet,
    mcap_summary_start,
    message_log,
    msg_case,
    named,
    parquet,
    parquet_cols,
    probe_bag,
    put,
    raw_mcap,
    ros2_db3_edit,
    ros2_meta,
    set_cell,
    vehicle_text,
    with_car,
    write_csv,
)
from .conftest import invoke

CASES = [
    # ---- paths -------------------------------------------------------------
    Case(
        "missing-path",
        "path",
        lambda d, mp: [str(d / "nope.csv"), "--vehicle", str(car(d))],
        2,
        "file not found",
    ),
    Case(
        "missing-glob",
        "path",
        lambda d, mp: [str(d / "nope*.csv"), "--vehicle", str(car(d))],
        2,
        "file not found",
    ),
    Case(
        "folder-without-logs",
        "path",
        lambda d, mp: [str((d / "empty").mkdir() or d / "empty"), "--vehicle", str(car(d))],
        2,
        "is a folder with no logs in it",
    ),
    Case(
        "unknown-binary-format",
        "path",
        lambda d, mp: [str(put(d / "run.dat", b"\xff\xfe\x00\x01" * 64)), "--vehicle", str(car(d))],
        2,
        "unknown log format (use --format",
    ),
    # ---- CSV ---------------------------------------------------------------
    Case(
        "csv-zero-bytes",
        "csv",
        lambda d, mp: with_car(d, put(d / "run.csv", b"")),
        2,
        "file is empty",
    ),
    Case(
        "csv-whitespace-only",
        "csv",
        lambda d, mp: with_car(d, put(d / "run.csv", b"\n  \n\n")),
        2,
        "file is empty",
    ),
    Case(
        "csv-binary-garbage",
        "csv",
        lambda d, mp: with_car(d, put(d / "run.csv", bytes(range(256)) * 4)),
        2,
        "not a CSV file (binary data)",
    ),
    Case(
        "csv-header-no-rows",
        "csv",
        lambda d, mp: with_car(d, put(d / "run.csv", ",".join(COLS) + "\n")),
        2,
        "no data rows (columns: time, steer, u, v, yaw_rate, fy_front, fy_rear)",
    ),
    Case(
        "csv-text-in-numeric-column",
        "csv",
        lambda d, mp: csv_case(d, u=set_cell(5, "fast")),
        2,
        "column 'u' (u) is not numeric: 'fast' at row 6 (line 7)",
    ),
    Case(
        "csv-ragged-row",
        "csv",
        lambda d, mp: csv_case(d, v=set_cell(7, "0.1,0.2")),
        2,
        "not a readable CSV file (CSV parse error: Expected 7 columns, got 8",
    ),
    Case(
        "csv-not-utf8",
        "csv",
        lambda d, mp: with_car(d, put(d / "run.csv", b"time,st\xe9er\n0,1\n")),
        2,
        "not a readable CSV file",
    ),
    Case(
        "csv-nan-value",
        "csv",
        lambda d, mp: csv_case(d, yaw_rate=set_cell(50, "nan")),
        0,
        "1 sample(s) with missing or non-finite inputs are undefined",
    ),
    Case(
        "csv-infinite-value",
        "csv",
        lambda d, mp: csv_case(d, fy_rear=set_cell(60, "-inf")),
        0,
        "1 sample(s) with missing or non-finite inputs are undefined",
    ),
    Case(
        "csv-empty-cells",
        "csv",
        lambda d, mp: csv_case(d, steer=set_cell(10, ""), v=set_cell(11, "")),
        0,
        "2 sample(s) with missing or non-finite inputs are undefined",
    ),
    Case(
        "csv-nan-time",
        "csv",
        lambda d, mp: csv_case(d, time=set_cell(5, "nan")),
        2,
        "1 time stamp(s) are missing or not finite, first at row 6",
    ),
    Case(
        "csv-duplicate-time",
        "csv",
        lambda d, mp: csv_case(d, time=set_cell(5, "0.04")),
        2,
        "0 backward step(s) and 1 repeated stamp(s), first at row 6 (t = 0.04); rejected",
    ),
    Case(
        "csv-backward-time",
        "csv",
        lambda d, mp: csv_case(d, time=set_cell(5, "0.01")),
        2,
        "1 backward step(s) and 0 repeated stamp(s), first at row 6 (t = 0.01); rejected",
    ),
    Case(
        "csv-backward-time-sorted",
        "csv",
        lambda d, mp: [*csv_case(d, time=set_cell(5, "0.065")), "--sort-time"],
        0,
        "time stamps sorted (1 backward step(s) and 0 repeated stamp(s)); 0 repeated",
    ),
    Case(
        "csv-one-sample",
        "csv",
        lambda d, mp: with_car(d, put(d / "run.csv", csv_bytes(csv_cols(1)))),
        2,
        "only 1 sample: a log needs at least 2 samples",
    ),
    Case(
        "csv-zero-speed",
        "csv",
        lambda d, mp: [*csv_case(d, u=all_cells("0.0")), *MIN_DEF],
        1,
        "no defined time: the log could not be assessed",
        warning="no sample could be assessed",
    ),
    Case(
        "csv-negative-speed",
        "csv",
        lambda d, mp: [*csv_case(d, u=all_cells("-10.0")), *MIN_DEF],
        1,
        "no defined time: the log could not be assessed",
        warning="no sample could be assessed",
    ),
    Case(
        "csv-constant-zero-steer",
        "csv",
        lambda d, mp: [
            *with_car(
                d,
                constant_csv(
                    d, "run.csv", steer=0.0, v=0.0, yaw_rate=0.0, fy_front=0.0, fy_rear=0.0, ay=0.0
                ),
            ),
            *MIN_DEF,
        ],
        1,
        "no defined time: the log could not be assessed",
        warning="no sample could be assessed",
    ),
    Case(
        "csv-zero-speed-gated-on-over-steer",
        "csv",
        lambda d, mp: [*csv_case(d, u=all_cells("0.0")), "--max-over", "1.0"],
        1,
        "longest over-steer segment could not be assessed: no defined time",
        warning="no sample could be assessed",
    ),
    Case(
        "csv-mostly-undefined",
        "csv",
        lambda d, mp: [
            *csv_case(d, u=lambda c: c.__setitem__(slice(0, 150), ["0.5"] * 150)),
            *MIN_DEF,
        ],
        1,
        "defined time could not be assessed: only 0.50 s decided (needs 1 s)",
    ),
    Case(
        "csv-empty-column",
        "csv",
        lambda d, mp: [*csv_case(d, yaw_rate=all_cells("")), *MIN_DEF],
        1,
        "no defined time",
        warning="201 sample(s) with missing or non-finite inputs",
    ),
    Case(
        "csv-steer-degrees-as-radians",
        "csv",
        lambda d, mp: with_car(d, constant_csv(d, "run.csv", steer=1.146)),
        0,
        'degrees read as radians (set unit = "deg" in [channels.steer])',
    ),
    Case(
        "csv-yaw-rate-deg-per-s-as-rad",
        "csv",
        lambda d, mp: with_car(d, constant_csv(d, "run.csv", yaw_rate=0.15 * 57.29577951)),
        0,
        "plausibility: yaw_rate logged in deg/s but read as rad/s? (",
    ),
    Case(
        "csv-missing-channel",
        "csv",
        lambda d, mp: with_car(
            d,
            put(d / "run.csv", csv_bytes({k: v for k, v in csv_cols().items() if k != "yaw_rate"})),
        ),
        2,
        "column 'yaw_rate' missing (have: time, steer, u, v, fy_front, fy_rear)",
    ),
    Case(
        "csv-missing-time",
        "csv",
        lambda d, mp: with_car(
            d, put(d / "run.csv", csv_bytes({k: v for k, v in csv_cols().items() if k != "time"}))
        ),
        2,
        "column 'time' (time) missing (have: steer, u, v,",
    ),
    Case(
        "csv-half-force-pair",
        "csv",
        lambda d, mp: with_car(
            d,
            put(d / "run.csv", csv_bytes({k: v for k, v in csv_cols().items() if k != "fy_rear"})),
        ),
        0,
        "only fy_front is logged (no fy_rear): it is ignored and the axle forces come from 'accel'",
    ),
    Case(
        "csv-map-missing-column",
        "csv",
        lambda d, mp: [
            *csv_case(d),
            "--map",
            str(car(d, '[channels.u]\nfield = "Speed"\nunit = "km/h"\n', "map.toml")),
        ],
        2,
        "column 'Speed' (u) missing (have: time, steer, u, v, yaw_rate, fy_front, fy_rear)",
    ),
    Case(
        "csv-map-bad-unit",
        "csv",
        lambda d, mp: [
            *csv_case(d),
            "--map",
            str(car(d, '[channels.u]\nfield = "u"\nunit = "furlong"\n', "map.toml")),
        ],
        2,
        "channels.u.unit 'furlong' is not a unit of speed",
        names=named("map.toml"),
    ),
    Case(
        "csv-map-not-toml",
        "csv",
        lambda d, mp: [*csv_case(d), "--map", str(car(d, "[channels.u\nfield =", "map.toml"))],
        2,
        "not valid TOML",
        names=named("map.toml"),
    ),
    Case(
        "csv-map-missing-file",
        "csv",
        lambda d, mp: [*csv_case(d), "--map", str(d / "nomap.toml")],
        2,
        "not found",
        names=named("nomap.toml"),
    ),
    Case(
        "stdin-empty",
        "csv",
        lambda d, mp: ["-", "--format", "csv", "--vehicle", str(car(d))],
        2,
        "file is empty",
        names=lambda d: "-",
    ),
    # ---- vehicle file ------------------------------------------------------
    Case(
        "vehicle-missing-value",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(mass=None)))],
        2,
        "vehicle is missing mass (kg)",
        names=named("car.toml"),
    ),
    Case(
        "vehicle-negative-value",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(b="-1.4")))],
        2,
        "vehicle.b must be positive (m), got -1.4",
        names=named("car.toml"),
    ),
    Case(
        "vehicle-zero-value",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(yaw_inertia="0")))],
        2,
        "vehicle.yaw_inertia must be positive",
        names=named("car.toml"),
    ),
    Case(
        "vehicle-non-numeric-value",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(mass='"heavy"')))],
        2,
        "vehicle.mass must be a number in kg, got 'heavy'",
        names=named("car.toml"),
    ),
    Case(
        "vehicle-nan-value",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, vehicle_text(a="nan")))],
        2,
        "vehicle.a must be positive (m), got nan",
        names=named("car.toml"),
    ),
    Case(
        "vehicle-not-toml",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(car(d, "[vehicle\nmass = "))],
        2,
        "not valid TOML",
        names=named("car.toml"),
    ),
    Case(
        "vehicle-file-missing",
        "vehicle",
        lambda d, mp: [str(write_csv(d)), "--vehicle", str(d / "none.toml")],
        2,
        "vehicle file not found",
        names=named("none.toml"),
    ),
    Case(
        "vehicle-none-at-all",
        "vehicle",
        lambda d, mp: [str(write_csv(d))],
        2,
        "no vehicle data: give --vehicle FILE",
    ),
    # ---- Parquet -----------------------------------------------------------
    Case(
        "parquet-zero-bytes",
        "parquet",
        lambda d, mp: with_car(d, put(d / "run.parquet", b"")),
        2,
        "not a readable Parquet file",
    ),
    Case(
        "parquet-binary-garbage",
        "parquet",
        lambda d, mp: with_car(d, put(d / "run.parquet", b"PAR1" + bytes(range(256)) * 3)),
        2,
        "not a readable Parquet file",
    ),
    Case(
        "parquet-truncated",
        "parquet",
        lambda d, mp: with_car(
            d,
            cut(
                good_parquet(d, "full.parquet"),
                d / "run.parquet",
                (d / "full.parquet").stat().st_size // 2,
            ),
        ),
        2,
        "not a readable Parquet file",
    ),
    Case(
        "parquet-text-in-numeric-column",
        "parquet",
        lambda d, mp: with_car(
            d,
            parquet(
                d,
                pa.table(
                    {
                        **parquet_cols(),
                        "u": pa.array(["10.0"] * 7 + ["fast"] + ["10.0"] * (len(S100) - 8)),
                    }
                ),
            ),
        ),
        2,
        "column 'u' (u) is not numeric: 'fast' at row 8",
    ),
    Case(
        "parquet-non-numeric-type",
        "parquet",
        lambda d, mp: with_car(
            d, parquet(d, pa.table({**parquet_cols(), "v": pa.array([[0.0, 1.0]] * len(S100))}))
        ),
        2,
        "column 'v' (v) is not numeric (type list<",
    ),
    Case(
        "parquet-no-rows",
        "parquet",
        lambda d, mp: with_car(d, parquet(d, pa.table(parquet_cols()).slice(0, 0))),
        2,
        "no data rows (columns: time, steer, u, v, yaw_rate, fy_front, fy_rear)",
    ),
    Case(
        "parquet-nan-and-inf",
        "parquet",
        lambda d, mp: with_car(
            d,
            parquet(
                d,
                pa.table(
                    {
                        **parquet_cols(),
                        "steer": np.where(
                            np.arange(len(S100)) % 50 == 7, np.nan, S100.get("steer")
                        ),
                        "u": np.where(np.arange(len(S100)) == 99, np.inf, S100.get("u")),
                    }
                ),
            ),
        ),
        0,
        "5 sample(s) with missing or non-finite inputs are undefined",
    ),
    Case(
        "parquet-repeated-timestamps",
        "parquet",
        lambda d, mp: with_car(
            d,
            parquet(
                d,
                pa.table(
                    {
                        **parquet_cols(),
                        "time": pa.array(
                            (np.arange(len(S100)) // 2 * 10_000_000).astype("datetime64[ns]")
                        ),
                    }
                ),
            ),
        ),
        2,
        "0 backward step(s) and 100 repeated stamp(s), first at row 2",
    ),
    Case(
        "parquet-embedded-vehicle-not-json",
        "parquet",
        lambda d, mp: [
            str(
                parquet(
                    d,
                    pa.table(parquet_cols()).replace_schema_metadata(
                        {"yawq.vehicle": "{mass: 1300"}
                    ),
                )
            )
        ],
        2,
        "metadata 'yawq.vehicle' is not valid JSON",
    ),
    Case(
        "parquet-embedded-vehicle-negative-mass",
        "parquet",
        lambda d, mp: [
            str(
                parquet(
                    d,
                    pa.table(parquet_cols()).replace_schema_metadata(
                        {"yawq.vehicle": json.dumps({**V.to_dict(), "mass": -1300.0})}
                    ),
                )
            )
        ],
        2,
        "vehicle.mass must be positive (kg), got -1300",
        names=named("run.parquet (embedded vehicle)"),
    ),
    # ---- MCAP --------------------------------------------------------------
    Case(
        "mcap-zero-bytes",
        "mcap",
        lambda d, mp: msg_case(d, put(d / "run.mcap", b"")),
        2,
        "empty file",
    ),
    Case(
        "mcap-binary-garbage",
        "mcap",
        lambda d, mp: msg_case(d, put(d / "run.mcap", bytes(range(256)) * 4)),
        2,
        "not an MCAP file (bad magic bytes at start)",
    ),
    Case(
        "mcap-truncated-in-magic",
        "mcap",
        lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 5)),
        2,
        "truncated MCAP file: it ends inside the header",
    ),
    Case(
        "mcap-truncated-in-header-record",
        "mcap",
        lambda d, mp: msg_case(
            d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 30)
        ),
        2,
        "file is truncated (no footer); the record at byte 8 is incomplete; no complete record",
    ),
    Case(
        "mcap-truncated-mid-chunk-early",
        "mcap",
        lambda d, mp: msg_case(
            d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 2000)
        ),
        2,
        "no complete record could be read",
    ),
    Case(
        "mcap-truncated-after-magic",
        "mcap",
        lambda d, mp: msg_case(d, cut(message_log(d, "mcap-ros2", "full.mcap"), d / "run.mcap", 8)),
        2,
        "truncated",
    ),
    Case(
        "mcap-truncated-mid-chunk",
        "mcap",
        lambda d, mp: msg_case(
            d,
            cut(
                chunked_mcap(d, "mcap-ros2", "full.mcap"),
                d / "run.mcap",
                (d / "full.mcap").stat().st_size // 2,
            ),
        ),
        0,
        "file is truncated (no footer)",
    ),
    Case(
        "mcap-truncated-before-summary",
        "mcap",
        lambda d, mp: msg_case(
            d,
            cut(
                message_log(d, "mcap-ros2", "full.mcap"),
                d / "run.mcap",
                mcap_summary_start((d / "full.mcap").read_bytes()),
            ),
        ),
        0,
        "file is truncated (no footer)",
    ),
    Case(
        "mcap-json-truncated-mid-chunk",
        "mcap",
        lambda d, mp: msg_case(
            d,
            cut(
                chunked_mcap(d, "mcap-json", "full.mcap"),
                d / "run.mcap",
                (d / "full.mcap").stat().st_size * 2 // 3,
            ),
        ),
        0,
        "file is truncated (no footer)",
    ),
    Case(
        "mcap-ros1-truncated-mid-chunk",
        "mcap",
        lambda d, mp: msg_case(
            d,
            cut(
                chunked_mcap(d, "mcap-ros1", "full.mcap"),
                d / "run.mcap",
                (d / "full.mcap").stat().st_size * 3 // 5,
            ),
        ),
        0,
        "file is truncated (no footer)",
    ),
    Case(
        "mcap-unknown-encoding",
        "mcap",
        lambda d, mp: msg_case(
            d, raw_mcap(d, "run.mcap", "cbor", "cddl", b"thing = {}", b"\xa0"), CAR + THING_MAP
        ),
        2,
        "topic /thing: unsupported message encoding 'cbor' with schema encoding 'cddl'",
    ),
    Case(
        "mcap-broken-schema",
        "mcap",
        lambda d, mp: msg_case(
            d,
            raw_mcap(
                d,
                "run.mcap",
                "cdr",
                "ros2msg",
                b"floot64 x\n!!! bad",
                b"\x00\x01\x00\x00" + bytes(8),
            ),
            CAR + THING_MAP,
        ),
        2,
        "topic /thing: cannot",
    ),
    Case(
        "mcap-type-without-definition",
        "mcap",
        lambda d, mp: msg_case(
            d,
            raw_mcap(d, "run.mcap", "cdr", "ros2msg", b"", b"\x00\x01\x00\x00" + bytes(8)),
            CAR + THING_MAP,
        ),
        2,
        "pkg/msg/Thing is not defined",
    ),
    Case(
        "mcap-undecodable-message",
        "mcap",
        lambda d, mp: msg_case(
            d,
            raw_mcap(
                d, "run.mcap", "cdr", "ros2msg", b"float64 x\n", b"\x00\x01", "std_msgs/msg/Float64"
            ),
            CAR + THING_MAP,
        ),
        2,
        "topic /thing: cannot decode message 0",
    ),
    Case(
        "mcap-json-not-json",
        "mcap",
        lambda d, mp: msg_case(
            d,
            raw_mcap(d, "run.mcap", "json", "jsonschema", b'{"type": "object"}', b"{not json"),
            CAR + THING_MAP,
        ),
        2,
        "topic /thing: cannot decode message 0",
    ),
    Case(
        "mcap-map-missing-topic",
        "mcap",
        lambda d, mp: msg_case(
            d,
            message_log(d, "mcap-ros2", "run.mcap"),
            CAR_MAP.replace('"/vehicle/twist"', '"/nope"'),
        ),
        2,
        "topic /nope not found; topics: /axle/front/wrench, /axle/rear/wrench, /imu,",
    ),
    Case(
        "mcap-map-missing-field",
        "mcap",
        lambda d, mp: msg_case(
            d,
            message_log(d, "mcap-ros2", "run.mcap"),
            CAR_MAP.replace('"twist.linear.y"', '"twist.linear.q"'),
        ),
        2,
        "has no field 'twist.linear.q'; numeric fields: ",
    ),
    Case(
        "mcap-map-text-field",
        "mcap",
        lambda d, mp: msg_case(
            d,
            message_log(d, "mcap-ros2", "run.mcap"),
            CAR_MAP.replace('"twist.linear.y"', '"header.frame_id"'),
        ),
        2,
        "field 'header.frame_id' is not numeric",
    ),
    Case(
        "mcap-ros1-no-map",
        "mcap",
        lambda d, mp: msg_case(
            d, write_message_log(d / "run.mcap", "mcap-ros1", message_topics(S1K)), CAR
        ),
        2,
        "a message log needs a channel map naming topics and fields",
    ),
    Case(
        "mcap-table-map",
        "mcap",
        lambda d, mp: msg_case(
            d,
            write_message_log(d / "run.mcap", "mcap-ros2", message_topics(S1K)),
            CAR + '[channels.u]\nfield = "u"\n',
        ),
        2,
        "a message log needs a channel map naming topics and fields",
    ),
    # ---- ROS 1 bag ---------------------------------------------------------
    Case(
        "bag-zero-bytes",
        "bag",
        lambda d, mp: msg_case(d, put(d / "run.bag", b"")),
        2,
        "empty file (0 bytes)",
    ),
    Case(
        "bag-binary-garbage",
        "bag",
        lambda d, mp: msg_case(d, put(d / "run.bag", b"\x00garbage" * 100)),
        2,
        "not a ROS 1 bag (bad magic, expected '#ROSBAG V2.0')",
    ),
    Case(
        "bag-damaged-index",
        "bag",
        lambda d, mp: msg_case(
            d,
            corrupt(
                message_log(d, "ros1bag", "run.bag"), (d / "run.bag").stat().st_size - 200, 200
            ),
        ),
        2,
        "cannot open ROS 1 bag: damaged or truncated",
    ),
    Case(
        "bag-truncated",
        "bag",
        lambda d, mp: msg_case(
            d,
            cut(
                message_log(d, "ros1bag", "full.bag"),
                d / "run.bag",
                (d / "full.bag").stat().st_size // 2,
            ),
        ),
        2,
        "cannot open ROS 1 bag: damaged or truncated",
    ),
    Case(
        "bag-no-map",
        "bag",
        lambda d, mp: msg_case(d, message_log(d, "ros1bag", "run.bag"), CAR),
        2,
        "a message log needs a channel map naming topics and fields",
    ),
    Case(
        "bag-map-missing-topic",
        "bag",
        lambda d, mp: msg_case(
            d, message_log(d, "ros1bag", "run.bag"), CAR_MAP.replace('"/imu"', '"/gps"')
        ),
        2,
        "topic /gps not found; topics: ",
    ),
    # ---- ROS 2 bag ---------------------------------------------------------
    Case(
        "db3-zero-bytes",
        "ros2",
        lambda d, mp: msg_case(d, put(d / "run.db3", b"")),
        2,
        "empty file (0 bytes)",
    ),
    Case(
        "db3-binary-garbage",
        "ros2",
        lambda d, mp: msg_case(d, put(d / "run.db3", b"not sqlite" * 50)),
        2,
        "not a ROS 2 .db3 bag (not an SQLite database)",
    ),
    Case(
        "ros2-truncated-db3",
        "ros2",
        lambda d, mp: msg_case(d, ros2_db3_edit(d, lambda p: cut(p, p, 6000))),
        2,
        "cannot open ROS 2 bag: damaged or truncated",
    ),
    Case(
        "ros2-damaged-index-pages",
        "ros2",
        lambda d, mp: msg_case(d, ros2_db3_edit(d, lambda p: corrupt(p, 4096, 8192, 0xFF))),
        2,
        "cannot open ROS 2 bag: damaged or truncated",
    ),
    Case(
        "ros2-broken-metadata",
        "ros2",
        lambda d, mp: msg_case(d, ros2_meta(d, "rosbag2_bagfile_information: {version: 9}\n")),
        2,
        "cannot open ROS 2 bag: damaged or truncated",
    ),
    Case(
        "ros2-metadata-not-yaml",
        "ros2",
        lambda d, mp: msg_case(d, ros2_meta(d, "rosbag2_bagfile_information: [\n  {")),
        2,
        "cannot open ROS 2 bag",
    ),
    Case(
        "ros2-type-without-definition",
        "ros2",
        lambda d, mp: msg_case(
            d, probe_bag(d), CAR + THING_MAP.replace('field = "x"', 'field = "value"')
        ),
        2,
        "yawq_test_msgs/msg/Probe is not defined",
    ),
    Case(
        "ros2-no-map",
        "ros2",
        lambda d, mp: msg_case(
            d, write_message_log(d / "run_ros2", "ros2bag-sqlite3", message_topics(S1K)), CAR
        ),
        2,
        "a message log needs a channel map naming topics and fields",
    ),
    # ---- outputs -----------------------------------------------------------
    Case(
        "out-parent-is-a-file",
        "output",
        lambda d, mp: [*csv_case(d), "--out", str(a_file(d / "blocker") / "out")],
        2,
        "cannot write output folder (Not a directory)",
        names=named("blocker/out"),
    ),
    Case(
        "out-is-a-file",
        "output",
        lambda d, mp: [*csv_case(d), "--out", str(a_file(d / "blocker"))],
        2,
        "cannot write output folder (it is a file, not a folder)",
        names=named("blocker"),
    ),
    Case(
        "out-disk-full",
        "output",
        lambda d, mp: fill_the_disk(mp) or csv_case(d),
        2,
        "cannot write output (No space left on device)",
        names=named("out/run.summary.json"),
    ),
]
# fmt: on


@pytest.mark.parametrize("case", [c.param() for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    check_case(case, tmp_path, monkeypatch)


#: the cases whose first argument is a log ``yawq inspect`` can be pointed at
INSPECTABLE = [c for c in CASES if c.fmt in ("csv", "parquet", "mcap", "bag", "ros2")
               and c.id != "stdin-empty"]  # fmt: skip


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in INSPECTABLE])
def test_inspect_bad_input(case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``yawq inspect`` on the same log: a report (exit 0) or one error line (exit 2)."""
    check_inspect(case, tmp_path, monkeypatch)


def test_corpus_covers_every_format() -> None:
    counts: dict[str, int] = {}
    for c in CASES:
        counts[c.fmt] = counts.get(c.fmt, 0) + 1
    assert len(CASES) >= 40
    assert set(counts) == {"path", "csv", "vehicle", "parquet", "mcap", "bag", "ros2", "output"}
    assert all(n >= 3 for n in counts.values()), counts


def test_a_bug_on_one_log_is_one_error_line_naming_it_and_the_others_still_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import yawq.app.run as run

    real = run.analyse

    def flaky(signals, vehicle, options=None, progress=None):  # type: ignore[no-untyped-def]
        if signals.source.endswith("bad.csv"):
            raise ZeroDivisionError("float division by zero")
        return real(signals, vehicle, options, progress)

    monkeypatch.setattr(run, "analyse", flaky)
    good, bad = write_csv(tmp_path, "good.csv"), write_csv(tmp_path, "bad.csv")
    out = tmp_path / "out"
    res = invoke("analyse", str(bad), str(good), "--vehicle", str(car(tmp_path)),
                              "--out", str(out))  # fmt: skip
    assert res.exit_code == 2
    errors = [line for line in res.stderr.splitlines() if line.startswith("yawq: error: ")]
    assert errors == [
        f"yawq: error: {bad}: internal error (ZeroDivisionError: float division by zero); "
        "please report it, --debug shows the traceback"
    ]
    assert "Traceback" not in res.output
    check_complete_outputs(out, "good")
