"""The raw-CAN sample: a CAN database (DBC) and the frames of a simulated drive as a
Vector BLF, an ASC and a candump log (python-can's writers; cantools encodes) and an
MDF4 bus-logging file (asammdf).

The database is what a vehicle's chassis bus might carry: the speed and the IMU
in one message (Intel signals), the steer in a multiplexed message (Motorola,
signed), the axle forces from a test rig in an extended-ID message, and a frame
the database does not know (the logger's heartbeat), so that every decoding path
and the unknown-frame count are exercised.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np

from ..signals import Signals

EPOCH_S = 1_765_530_000.0

DBC = """VERSION ""

NS_ :

BS_:

BU_: CHASSIS RIG

BO_ 288 VEHICLE_DYN: 8 CHASSIS
 SG_ Speed : 0|16@1+ (0.01,0) [0|655.35] "km/h" Vector__XXX
 SG_ YawRate : 16|16@1- (0.01,0) [-327.68|327.67] "deg/s" Vector__XXX
 SG_ LatAcc : 32|16@1- (0.0001,0) [-3.2768|3.2767] "g" Vector__XXX
 SG_ LatVel : 48|16@1- (0.001,0) [-32.768|32.767] "m/s" Vector__XXX

BO_ 512 STEERING: 8 CHASSIS
 SG_ Page M : 7|8@0+ (1,0) [0|255] "" Vector__XXX
 SG_ SteerAngle m0 : 15|16@0- (0.0001,0) [-3.2768|3.2767] "deg" Vector__XXX
 SG_ SteerRate m1 : 15|16@0- (0.01,0) [-327.68|327.67] "deg/s" Vector__XXX

BO_ 2566848528 AXLE_FORCES: 8 RIG
 SG_ FyFront : 0|32@1- (0.01,0) [-21474836.48|21474836.47] "N" Vector__XXX
 SG_ FyRear : 32|32@1- (0.01,0) [-21474836.48|21474836.47] "N" Vector__XXX
"""

#: the channel map of the sample (message and signal per channel)
CAN_MAP: dict[str, Any] = {
    "channels": {
        "u": {"message": "VEHICLE_DYN", "signal": "Speed"},
        "v": {"message": "VEHICLE_DYN", "signal": "LatVel"},
        "yaw_rate": {"message": "VEHICLE_DYN", "signal": "YawRate"},
        "ay": {"message": "VEHICLE_DYN", "signal": "LatAcc"},
        "steer": {"message": "STEERING", "signal": "SteerAngle"},
        "fy_front": {"message": "AXLE_FORCES", "signal": "FyFront"},
        "fy_rear": {"message": "AXLE_FORCES", "signal": "FyRear"},
    },
    "align": {"rate_hz": 100.0},
}


def _frames(sig: Signals, db: Any) -> list[Any]:
    """(time, message) pairs of the drive: VEHICLE_DYN at 100 Hz, STEERING at 200 Hz
    alternating its two pages, AXLE_FORCES at 100 Hz, a heartbeat at 10 Hz."""
    import can

    t = sig.time
    rate = 1.0 / float(np.median(np.diff(t)))
    step = max(round(rate / 200.0), 1)
    deg, kmh, g = 180.0 / np.pi, 3.6, 9.80665
    dyn, steer, axle = (
        db.get_message_by_name(n) for n in ("VEHICLE_DYN", "STEERING", "AXLE_FORCES")
    )
    out: list[Any] = []
    for k, i in enumerate(range(0, t.size, step)):
        ts = EPOCH_S + float(t[i])
        page = k % 2
        body = {"Page": page, "SteerAngle" if page == 0 else "SteerRate": (
            float(sig.get("steer")[i]) * deg if page == 0 else 0.0)}  # fmt: skip
        out.append(can.Message(timestamp=ts, arbitration_id=steer.frame_id,
                               is_extended_id=False, data=steer.encode(body, strict=False)))  # fmt: skip
        if k % 2:
            continue
        data = dyn.encode({
            "Speed": float(sig.get("u")[i]) * kmh, "YawRate": float(sig.get("yaw_rate")[i]) * deg,
            "LatAcc": float(sig.get("ay")[i]) / g, "LatVel": float(sig.get("v")[i]),
        }, strict=False)  # fmt: skip
        out.append(can.Message(timestamp=ts + 1e-4, arbitration_id=dyn.frame_id,
                               is_extended_id=False, data=data))  # fmt: skip
        forces = {"FyFront": float(sig.get("fy_front")[i]), "FyRear": float(sig.get("fy_rear")[i])}
        out.append(can.Message(timestamp=ts + 2e-4, arbitration_id=axle.frame_id & 0x1FFFFFFF,
                               is_extended_id=True, data=axle.encode(forces, strict=False)))  # fmt: skip
        if k % 40 == 0:
            out.append(can.Message(timestamp=ts + 3e-4, arbitration_id=0x7FF,
                                   is_extended_id=False, data=bytes([k % 256])))  # fmt: skip
    return out


def write_can_sample(sig: Signals, out: Path) -> list[Path]:
    """``table1_under_can.dbc``, ``.blf``, ``.asc``, ``.log`` (candump -L) and, with
    asammdf, ``.mf4`` (MDF4 bus logging) in ``out``: the same frames each; returns the
    paths."""
    import can
    import cantools

    dbc = out / "table1_under_can.dbc"
    dbc.write_text(DBC, "utf-8")
    frames = _frames(sig, cantools.database.load_string(DBC, strict=False))
    paths = [dbc]
    writers: tuple[tuple[str, Any, dict[str, str]], ...] = (
        (".blf", can.BLFWriter, {}), (".asc", can.ASCWriter, {}),
        (".log", can.CanutilsLogWriter, {"channel": "can0"}),
    )  # fmt: skip
    for suffix, writer, kw in writers:
        path = out / f"table1_under_can{suffix}"
        w = writer(str(path), **kw)
        for msg in frames:
            w.on_message_received(msg)
        w.stop()
        paths.append(path)
    _fixed_date(out / "table1_under_can.asc")
    if importlib.util.find_spec("asammdf") is not None:  # the extra yawq[mdf]
        from .mdfwrite import write_bus_mdf

        mf4 = out / "table1_under_can.mf4"
        paths.append(write_bus_mdf(mf4, frames, round(EPOCH_S * 1e9)))
    return paths


def _fixed_date(asc: Path) -> None:
    """The ASC header's ``date`` line is the time of writing: the drive's start instead,
    as its ``Begin Triggerblock`` line says, so that the sample is the same every time."""
    lines = asc.read_text("utf-8").splitlines(keepends=True)
    begin = next(ln for ln in lines if ln.startswith("Begin Triggerblock "))
    lines[0] = "date " + begin.removeprefix("Begin Triggerblock ")
    asc.write_text("".join(lines), "utf-8")
