"""yawq: Mavros' transient-handling measures (under-, neutral, over-steer at
every instant) from vehicle logs.

The public API::

    from yawq import read_log, load_vehicle, analyse, summarise, Options
    signals = read_log("run.parquet").signals
    result = analyse(signals, load_vehicle("car.toml"), Options(epsilon=0.05))
    result.totals_s, result.segments
    summarise(result).fractions_of_defined

The method, with every decision yawq made where the paper is silent, is
``docs/method.md`` in the repository.

The names are imported on first use, so that ``import yawq`` (and the
command line's signal handlers, :mod:`yawq.entry`) come before numpy.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

from .errors import InputError, UsageError, YawqError

if TYPE_CHECKING:
    from .io.readers import read_log
    from .options import Options
    from .pipeline import Result, analyse
    from .summary import Summary, summarise
    from .vehicle import Vehicle, load_vehicle

_LAZY = {
    "Options": ".options",
    "Result": ".pipeline",
    "analyse": ".pipeline",
    "Vehicle": ".vehicle",
    "load_vehicle": ".vehicle",
    "read_log": ".io.readers",
    "Summary": ".summary",
    "summarise": ".summary",
}

__all__ = [
    "InputError",
    "Options",
    "Result",
    "Summary",
    "UsageError",
    "Vehicle",
    "YawqError",
    "__version__",
    "analyse",
    "load_vehicle",
    "read_log",
    "summarise",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
