"""The channel registry: one table of every canonical channel yawq knows.

Each row says what a channel is (dimension, SI unit, meaning), whether it
changes sign between SAE J670 and ISO 8855 (``lateral``: y and z flip, see
``docs/method.md`` § 1) and whether the optional low-pass filter applies to
it (``filtered``). The channel maps, the unit conversions, the sign
convention, the filter and the annotated output all read this table; no
other module lists channels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

G = 9.80665  # m/s^2, standard gravity
DEG = math.pi / 180.0

#: unit name → factor to SI, per physical dimension (the first name is the SI unit)
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    "angle": {"rad": 1.0, "deg": DEG},
    "speed": {"m/s": 1.0, "km/h": 1.0 / 3.6, "kph": 1.0 / 3.6, "mph": 0.44704},
    "rate": {"rad/s": 1.0, "deg/s": DEG},
    "force": {"N": 1.0, "kN": 1000.0},
    "accel": {"m/s^2": 1.0, "m/s2": 1.0, "g": G},
    "angacc": {"rad/s^2": 1.0, "rad/s2": 1.0, "deg/s^2": DEG, "deg/s2": DEG},
}


@dataclass(frozen=True)
class Channel:
    """One canonical channel."""

    name: str
    dimension: str  # a key of UNITS
    meaning: str
    lateral: bool  # flips sign between SAE J670 and ISO 8855
    filtered: bool  # the --lowpass-hz filter applies to it
    core: bool = True  # False: per-wheel or alternative inputs, derived into core channels

    @property
    def unit(self) -> str:
        """The SI unit yawq works in."""
        return next(iter(UNITS[self.dimension]))


def _rows() -> list[Channel]:
    rows = [
        Channel("time", "time", "time stamp", lateral=False, filtered=False),
        Channel("steer", "angle", "front road-wheel steer angle", True, True),
        Channel("steer_rear", "angle", "rear road-wheel steer angle", True, True),
        Channel("u", "speed", "forward velocity at the c.g.", False, False),
        Channel("v", "speed", "lateral velocity at the c.g.", True, True),
        Channel("yaw_rate", "rate", "yaw rate", True, True),
        Channel("fy_front", "force", "front axle lateral force", True, True),
        Channel("fy_rear", "force", "rear axle lateral force", True, True),
        Channel("ay", "accel", "lateral acceleration at the c.g.", True, True),
        Channel("yaw_acc", "angacc", "yaw acceleration", True, True),
    ]
    for c in ("fl", "fr", "rl", "rr"):
        rows += [
            Channel(f"fy_{c}", "force", f"lateral force, wheel {c}", True, True, core=False),
            Channel(f"fx_{c}", "force", f"longitudinal force, wheel {c}", False, True, core=False),
            Channel(
                f"steer_{c}", "angle", f"road-wheel steer angle, wheel {c}", True, False, core=False
            ),
        ]
    rows += [
        Channel("steering_wheel", "angle", "steering-wheel angle", True, False, core=False),
        Channel("beta", "angle", "side-slip angle at the c.g.", True, False, core=False),
    ]
    return rows


#: every canonical channel by name, in a fixed order (time, the core inputs, the rest)
REGISTRY: dict[str, Channel] = {c.name: c for c in _rows()}
#: channels that change sign between SAE J670 and ISO 8855
LATERAL: tuple[str, ...] = tuple(n for n, c in REGISTRY.items() if c.lateral)
#: channels the low-pass filter applies to
FILTERED: tuple[str, ...] = tuple(n for n, c in REGISTRY.items() if c.filtered)
#: the channels the measures need when axle forces are logged
REQUIRED = ("steer", "u", "v", "yaw_rate", "fy_front", "fy_rear")
