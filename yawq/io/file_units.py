"""Units as files write them (MDF channel units, the units row of a logger's CSV
export): their spellings → yawq's unit names (:data:`yawq.channels.UNITS`)."""

from __future__ import annotations

from yawq.channels import UNITS

#: units as files write them (lower case, no spaces, ``°`` → ``deg``, ``²`` → ``^2``)
#: → yawq's unit names (:data:`yawq.channels.UNITS`)
UNIT_ALIASES: dict[str, str] = {
    "rad": "rad", "radian": "rad", "radians": "rad",
    "deg": "deg", "degree": "deg", "degrees": "deg",
    "m/s": "m/s", "m/sec": "m/s", "mps": "m/s",
    "km/h": "km/h", "kph": "km/h", "kmh": "km/h", "km/hr": "km/h", "mph": "mph",
    "rad/s": "rad/s", "rad/sec": "rad/s", "1/s": "rad/s",
    "deg/s": "deg/s", "deg/sec": "deg/s", "dps": "deg/s",
    "n": "N", "kn": "kN",
    "m/s^2": "m/s^2", "m/s2": "m/s^2", "m/s/s": "m/s^2", "m/sec^2": "m/s^2", "g": "g",
    "rad/s^2": "rad/s^2", "rad/s2": "rad/s^2", "deg/s^2": "deg/s^2", "deg/s2": "deg/s^2",
    "s": "s", "sec": "s", "ms": "ms", "us": "us", "ns": "ns",
}  # fmt: skip


def normalized_unit(text: str) -> str:
    """A unit as written in a file, in the spelling :data:`UNIT_ALIASES` is keyed by."""
    s = text.strip().replace("°", "deg").replace("²", "^2").replace("**", "^").replace("µ", "u")
    return "".join(s.split()).lower()


def yawq_unit(text: str, dimension: str) -> str | None:
    """yawq's name of the unit ``text`` (from a file) for ``dimension``; None if unknown
    or not a unit of that dimension. An empty unit is the SI unit."""
    if not text.strip():
        return next(iter(UNITS[dimension]))
    unit = UNIT_ALIASES.get(normalized_unit(text))
    return unit if unit in UNITS[dimension] else None
