"""MDF4 bus logging: how long yawq takes to read and decode the frames of an MF4 of raw
CAN frames, against asammdf's own ``MDF.extract_bus_logging`` decoding the same file
with the same database (canmatrix), measured in one run.

    python benchmarks/mdf_bus.py                # 10 minutes of a 1 kHz bus (~0.6 M frames)
    python benchmarks/mdf_bus.py --minutes 60

The log is the sample database's drive (``yawq.samples.canwrite``) repeated as in
``benchmarks/can_log.py``: the chassis message at 100 Hz, the steering at 200 Hz, the
rig's forces at 100 Hz, and the rest of a 1 kHz bus as frames the database does not
know. yawq decodes the seven mapped signals (what an analysis reads); asammdf decodes
every signal of the database (it has no way to ask for fewer). Each timing is the best
of ``--repeat`` runs; the result is the ratio ``yawq / asammdf``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks.can_log import bus_messages  # noqa: E402
from yawq.io.readers import read_log  # noqa: E402
from yawq.samples.canwrite import CAN_MAP, DBC, EPOCH_S  # noqa: E402
from yawq.samples.mdfwrite import write_bus_mdf  # noqa: E402


def write_log(path: Path, minutes: float) -> int:
    """An MF4 of ``minutes`` of a 1 kHz bus, the frames of the BLF benchmark
    (:func:`benchmarks.can_log.bus_messages`); returns the frame count."""
    frames = list(bus_messages(minutes))
    write_bus_mdf(path, frames, round(EPOCH_S * 1e9))
    return len(frames)


def yawq_read(path: Path) -> float:
    from yawq.io.mapping import parse_channel_map

    cmap = parse_channel_map(CAN_MAP["channels"], CAN_MAP["align"], "<bench>",
                             str(path.with_suffix(".dbc")))  # fmt: skip
    t0 = time.perf_counter()
    log = read_log(str(path), channel_map=cmap)
    assert log.signals.has("fy_front")
    return time.perf_counter() - t0


def asammdf_extract(path: Path) -> float:
    from asammdf import MDF

    t0 = time.perf_counter()
    with MDF(path) as mdf:
        out = mdf.extract_bus_logging({"CAN": [(str(path.with_suffix(".dbc")), 0)]})
        names = {c.name for g in out.groups for c in g.channels}
        assert {"FyFront", "SteerAngle", "Speed"} <= names, names  # it decoded them
        out.close()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0] if __doc__ else None)
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the log (10)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, best taken (3)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bus.mf4"
        t0 = time.perf_counter()
        n = write_log(path, args.minutes)
        path.with_suffix(".dbc").write_text(DBC, "utf-8")
        print(f"{args.minutes:g} min, {n} frames, {path.stat().st_size / 1e6:.1f} MB "
              f"(written in {time.perf_counter() - t0:.1f} s)")  # fmt: skip
        base = min(asammdf_extract(path) for _ in range(args.repeat))
        ours = min(yawq_read(path) for _ in range(args.repeat))
        print(f"asammdf extract_bus_logging: {base:.2f} s; yawq read + decode: {ours:.2f} s; "
              f"ratio {ours / base:.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
