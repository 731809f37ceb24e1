"""yawq: Mavros' transient-handling measures (under-, neutral, over-steer at
every instant) from vehicle logs.

The public API::

    from yawq import read_log, load_vehicle, analyse, Options
    signals = read_log("run.parquet")
    result = analyse(signals, load_vehicle("car.toml"), Options(epsilon=0.05))
    result.totals_s, result.segments
"""

__version__ = "0.1.0"

from .errors import InputError, UsageError, YawqError
from .pipeline import Options, Result, analyse
from .vehicle import Vehicle, load_vehicle

__all__ = [
    "InputError",
    "Options",
    "Result",
    "UsageError",
    "Vehicle",
    "YawqError",
    "__version__",
    "analyse",
    "load_vehicle",
]
