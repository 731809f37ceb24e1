"""Units as files write them (MDF channel units, the units row of a logger's CSV
export): their spellings → yawq's unit names (:data:`yawq.channels.UNITS`)."""

from __future__ import annotations

from yawq.channels import REGISTRY as CHANNELS
from yawq.channels import UNITS
from yawq.errors import InputError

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


def unit_in_force(
    channel: str, map_unit: str | None, written: str, source: str, notes: list[str], *,
    what: str, where: str, whose: str,
) -> str:  # fmt: skip
    """The unit ``channel`` is read in: the map's, else the one the file wrote (``written``,
    "" for none: SI). A map's unit that differs from a written one wins, with a note in
    ``notes``; a written unit yawq does not know, with no map unit, is an error.

    For the messages: ``what`` names the values (``column 'Speed'``), ``where`` the place
    their unit is written (``the file's units row``), ``whose`` its owner (``file``)."""
    dim = CHANNELS[channel].dimension
    known = yawq_unit(written, dim)
    if map_unit is not None:
        if written.strip() and known is not None and UNITS[dim][known] != UNITS[dim][map_unit]:
            notes.append(
                f"{what} ({channel}): the map's unit {map_unit} overrides the {whose}'s {written}"
            )
        return map_unit
    if known is None:
        raise InputError(
            f"{what} ({channel}) has unit '{written}' in {where}, not a unit of {dim} yawq "
            f"knows ({' | '.join(UNITS[dim])}); give unit (and scale) in [channels.{channel}]",
            source,
        )
    return known
