"""ROS CSV exports: their clock columns read without a map, a seconds + nanoseconds
pair joined by ``time = { sec, nanosec }``, and a split clock never "sorted".

The exports are rebuilt from a simulated drive as the tools write them
(``rostopic echo -p``: ``%time`` and ``field.header.stamp`` in ns; ROS 2:
``header.stamp.sec`` + ``header.stamp.nanosec``) and must give the verdict of
the same signals read from a plain table.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from yawq.errors import InputError
from yawq.io.mapping import parse_channel_map
from yawq.io.readers import read_log
from yawq.pipeline import analyse

from .conftest import invoke, one_error_line, sim

EPOCH_NS = 1_765_530_000_123_456_789  # odd nanoseconds: lost if joined in float64
FIELDS = {"steer": "field.steer", "u": "field.u", "v": "field.v", "yaw_rate": "field.r",
          "fy_front": "field.fyf", "fy_rear": "field.fyr"}  # fmt: skip


def channels_map(extra: dict[str, object] | None = None) -> object:
    return parse_channel_map({**FIELDS, **(extra or {})}, None, "<map>")


def export(tmp_path: Path, clock: str) -> tuple[Path, np.ndarray]:
    """A 200 Hz drive as one ROS CSV export; ``clock``: ros1, ros2 or record."""
    _, s = sim("under", rate=200.0)
    t_ns = EPOCH_NS + np.round(s.time * 1e9).astype(np.int64)
    cols: dict[str, object] = {}
    if clock in ("ros1", "record"):
        cols["%time"] = t_ns + 1_500_000  # recorded 1.5 ms after the stamp
    if clock == "ros1":
        cols["field.header.stamp"] = t_ns
    if clock == "ros2":
        cols["header.stamp.sec"] = t_ns // 1_000_000_000
        cols["header.stamp.nanosec"] = t_ns % 1_000_000_000
    cols |= {col: s.get(ch) for ch, col in FIELDS.items()}
    path = tmp_path / f"{clock}.csv"
    pd.DataFrame(cols).to_csv(path, index=False, float_format="%.17g")
    return path, s.time


@pytest.mark.parametrize(
    ("clock", "field"),
    [("ros1", "field.header.stamp"), ("ros2", "header.stamp.sec+header.stamp.nanosec"),
     ("record", "%time")],
)  # fmt: skip
def test_a_ros_export_needs_no_time_in_its_map(tmp_path: Path, clock: str, field: str) -> None:
    path, t = export(tmp_path, clock)
    sig = read_log(str(path), channel_map=channels_map()).signals
    assert sig.provenance["time"]["field"] == field  # the header stamp before %time
    np.testing.assert_allclose(sig.time, t - t[0], rtol=0, atol=1e-9)
    origin = (EPOCH_NS + (1_500_000 if clock == "record" else 0)) / 1e9
    assert sig.time_origin == pytest.approx(origin, abs=1e-6)
    v, s = sim("under", rate=200.0)
    assert analyse(sig, v).totals_s == pytest.approx(analyse(s, v).totals_s, abs=1e-9)


def test_sec_and_nanosec_columns_of_any_name_are_joined_exactly(tmp_path: Path) -> None:
    path, t = export(tmp_path, "ros2")
    text = path.read_text().replace("header.stamp.sec,header.stamp.nanosec", "s,ns", 1)
    path.write_text(text)
    cmap = channels_map({"time": {"sec": "s", "nanosec": "ns"}})
    sig = read_log(str(path), channel_map=cmap).signals
    assert sig.provenance["time"]["field"] == "s+ns"
    # joined in integers: every step exact to the nanosecond (as float64 seconds at
    # epoch scale, steps would be off by up to ~0.1 µs)
    np.testing.assert_allclose(sig.time, t - t[0], rtol=0, atol=1e-9)


def test_the_seconds_column_alone_is_refused_with_the_map_that_joins_it(
    tmp_path: Path,
) -> None:
    """The reported case: the error suggested --sort-time, which would keep one sample
    per second (about 99.5 % of them dropped at 200 Hz)."""
    path, _ = export(tmp_path, "ros2")
    car = tmp_path / "car.toml"
    v, _ = sim("under")
    car.write_text(
        f"[vehicle]\nmass = {v.mass}\nyaw_inertia = {v.yaw_inertia}\na = {v.a}\nb = {v.b}\n"
        '[channels]\ntime = "header.stamp.sec"\n'
        + "".join(f'{k} = "{c}"\n' for k, c in FIELDS.items())
    )
    res = invoke("analyse", str(path), "--vehicle", str(car), "--no-write")
    assert res.exit_code == 2
    line = one_error_line(res)
    assert "'header.stamp.sec' holds whole seconds" in line
    assert 'time = { sec = "header.stamp.sec", nanosec = "header.stamp.nanosec" }' in line
    assert "--sort-time" not in line


@pytest.mark.parametrize(
    ("body", "message"),
    [({"sec": "s"}, "channels.time.nanosec must be text"),
     ({"sec": "s", "nanosec": "ns", "field": "t"}, "field, or sec and nanosec, not both"),
     ({"sec": "s", "nanosec": "ns", "unit": "ms"}, "takes no unit or scale")],
)  # fmt: skip
def test_a_wrong_split_clock_in_the_map(body: dict[str, str], message: str) -> None:
    with pytest.raises(InputError, match=re.escape(message)):
        parse_channel_map({"time": body}, None, "<map>")
    with pytest.raises(InputError, match=r"only channels\.time does"):
        parse_channel_map({"u": {"sec": "s", "nanosec": "ns"}}, None, "<map>")


def test_nanoseconds_out_of_range_name_the_row(tmp_path: Path) -> None:
    path, _ = export(tmp_path, "ros2")
    df = pd.read_csv(path)
    df.loc[7, "header.stamp.nanosec"] = 1_000_000_000
    df.to_csv(path, index=False)
    with pytest.raises(InputError, match=r"must lie in 0 … 999999999: 1000000000 at row 8"):
        read_log(str(path), channel_map=channels_map())


def test_one_export_per_topic_in_a_run_folder(tmp_path: Path) -> None:
    """``rostopic echo -p`` per topic: each file its own header stamps and rate."""
    _, s = sim("under", rate=200.0)
    t_ns = EPOCH_NS + np.round(s.time * 1e9).astype(np.int64)
    run = tmp_path / "run"
    run.mkdir()
    files = {"twist.csv": ("steer", "u", "v", "yaw_rate"), "axles.csv": ("fy_front", "fy_rear")}
    for k, (name, chans) in enumerate(files.items()):
        every = 1 + k  # the axle topic at half the rate
        cols = {"%time": t_ns[::every] + 2_000_000, "field.header.stamp": t_ns[::every]}
        cols |= {FIELDS[c]: s.get(c)[::every] for c in chans}
        pd.DataFrame(cols).to_csv(run / name, index=False, float_format="%.17g")
    spec = {c: {"file": f, "field": FIELDS[c]} for f, chans in files.items() for c in chans}
    sig = read_log(str(run), channel_map=parse_channel_map(spec, {"rate_hz": 200.0}, "<m>")).signals
    times = sig.provenance["time"]
    assert {v["field"] for v in times.values()} == {"field.header.stamp"}
    assert sig.time[0] == 0.0 and sig.time[-1] == pytest.approx(s.time[-1], abs=1e-9)
    np.testing.assert_allclose(sig.get("u"), s.get("u"), rtol=1e-12)
