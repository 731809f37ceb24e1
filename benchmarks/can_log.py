"""Raw CAN: how long yawq takes to analyse a BLF log, against python-can alone iterating
the same file (the floor: yawq cannot read the frames faster than python-can yields
them), measured in one run.

    python benchmarks/can_log.py                 # 10 minutes of a 1 kHz bus (~0.7 M frames)
    python benchmarks/can_log.py --minutes 60    # the 1-hour log (~4 M frames)

The log is the sample database's drive (``yawq.samples.canwrite``) repeated: the
chassis message at 100 Hz, the steering at 200 Hz, the rig's forces at 100 Hz, and
the rest of a 1 kHz bus as frames the database does not know. Each timing is the
best of ``--repeat`` runs; the result is the ratio ``yawq / python-can`` (the target:
at most 3, so that decoding and analysis never dominate the reading).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from yawq.io.readers import read_log  # noqa: E402
from yawq.pipeline import Options, analyse  # noqa: E402
from yawq.samples import map_toml, table1_vehicle, vehicle_toml  # noqa: E402
from yawq.samples.canwrite import CAN_MAP, DBC, EPOCH_S  # noqa: E402


def bus_messages(minutes: float) -> Iterator[Any]:
    """``minutes`` of a 1 kHz bus as python-can messages: every 10 ms one VEHICLE_DYN,
    both STEERING pages, one AXLE_FORCES (extended ID) and 6 frames no database knows."""
    import can
    import cantools

    db = cantools.database.load_string(DBC, strict=False)
    dyn, steer, axle = (
        db.get_message_by_name(n) for n in ("VEHICLE_DYN", "STEERING", "AXLE_FORCES")
    )
    known = [
        (dyn.frame_id, dyn.encode({"Speed": 36.0, "YawRate": 5.0, "LatAcc": 0.1, "LatVel": 0.1}),
         False),
        (steer.frame_id, steer.encode({"Page": 0, "SteerAngle": 1.0}), False),
        (steer.frame_id, steer.encode({"Page": 1, "SteerRate": 0.0}), False),
        (axle.frame_id, axle.encode({"FyFront": 1500.0, "FyRear": 1700.0}), True),
    ]  # fmt: skip
    noise = np.random.default_rng(0).integers(0, 256, (64, 8), dtype=np.uint8)
    for k in range(round(minutes * 60 * 100)):
        ts = EPOCH_S + k * 0.01
        period = known + [(0x400 + j, bytes(noise[(k + j) % 64]), False) for j in range(6)]
        for i, (fid, data, ext) in enumerate(period):
            yield can.Message(timestamp=ts + i * 1e-3, arbitration_id=fid, is_extended_id=ext,
                              data=data)  # fmt: skip


def write_log(path: Path, minutes: float) -> int:
    """A BLF of ``minutes`` of a 1 kHz bus (:func:`bus_messages`); returns the frame count."""
    import can

    w = can.BLFWriter(str(path))
    n = 0
    for msg in bus_messages(minutes):
        w.on_message_received(msg)
        n += 1
    w.stop()
    return n


def python_can_alone(path: Path) -> float:
    import can

    t0 = time.perf_counter()
    n = sum(1 for _ in can.LogReader(str(path)))
    assert n > 0
    return time.perf_counter() - t0


def yawq_analyse(path: Path) -> float:
    from yawq.io.mapping import parse_channel_map

    cmap = parse_channel_map(CAN_MAP["channels"], CAN_MAP["align"], "<bench>",
                             str(path.with_suffix(".dbc")))  # fmt: skip
    t0 = time.perf_counter()
    log = read_log(str(path), channel_map=cmap)
    analyse(log.signals, table1_vehicle("under"), Options(classic=False))
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the log (10)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, best taken (3)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bus.blf"
        t0 = time.perf_counter()
        n = write_log(path, args.minutes)
        path.with_suffix(".dbc").write_text(DBC, "utf-8")
        (Path(tmp) / "car.toml").write_text(
            vehicle_toml(table1_vehicle("under")) + map_toml(CAN_MAP), "utf-8"
        )
        print(f"{args.minutes:g} min, {n} frames, {path.stat().st_size / 1e6:.1f} MB "
              f"(written in {time.perf_counter() - t0:.1f} s)")  # fmt: skip
        base = min(python_can_alone(path) for _ in range(args.repeat))
        ours = min(yawq_analyse(path) for _ in range(args.repeat))
        print(f"python-can iterating: {base:.2f} s; yawq read + decode + analyse: {ours:.2f} s; "
              f"ratio {ours / base:.2f} (target <= 3)")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
