"""``yawq simulate``: the linear bicycle model driven by a steer input (or a user's
steer trace), written as a canonical log with its vehicle embedded."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..arrays import F64
from ..errors import InputError, UsageError
from ..io.readers import read_log
from ..outputs.logs import write_log
from ..signals import Signals
from ..sim import Manoeuvre, simulate
from ..vehicle import load_vehicle_file


def simulate_to_file(
    vehicle_path: str, man: Manoeuvre, out: Path, trace: str | None = None
) -> Signals:
    """``yawq simulate``: load the vehicle (and a steer trace), simulate, write the log."""
    vehicle = load_vehicle_file(vehicle_path).vehicle
    assert vehicle is not None
    steer = None
    if man.steer == "trace":
        if trace is None:
            raise UsageError("--steer trace needs --trace FILE.csv (columns time, steer)")
        steer = _trace_on_grid(trace, man)
    elif trace is not None:
        raise UsageError("--trace is only used with --steer trace")
    signals = simulate(vehicle, man, steer, source=str(out))
    write_log(signals, out, vehicle.to_dict(), extra={"yawq.sim": man.to_dict()})
    return signals


def _trace_on_grid(trace: str, man: Manoeuvre) -> F64:
    """A user's steer trace (time [s], steer [rad]) linearly interpolated on the sim grid."""
    sig = read_log(trace, None, None).signals
    if not sig.has("steer"):
        raise InputError("steer trace needs a 'steer' column (rad)", trace)
    n = round(man.duration * man.rate) + 1
    grid = np.arange(n) / man.rate
    if grid[-1] > sig.time[-1] + 1e-12:
        raise InputError(
            f"steer trace covers {sig.time[-1]:.3f} s, shorter than --duration {man.duration:g} s",
            trace,
        )
    return np.interp(grid, sig.time, sig.get("steer"))
