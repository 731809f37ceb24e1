"""Vehicle parameters and the vehicle file (TOML): loading and validation.

A vehicle file has a ``[vehicle]`` table and may carry, so that one file
describes a car and its logger, ``[analysis]`` (thresholds, ε), ``[channels]``
and ``[align]`` (the channel map) and ``[criteria]`` (pass/fail limits)::

    [vehicle]
    name = "Table 1, under-steer"   # optional
    mass = 1300.0         # kg
    yaw_inertia = 2000.0  # kg m^2
    a = 1.2               # m, c.g. to front axle
    b = 1.4               # m, c.g. to rear axle
    cf = 52500.0          # N/rad, optional (eps_k, K_us; needs cr)
    cr = 60000.0          # N/rad, optional (alone: the lateral-velocity estimate)

    [vehicle.tolerances]  # optional: what the sensors and the data may be off by
    steer_offset = 0.0035 # rad, the steer's zero (road wheel)
    yaw_rate_bias = 0.005 # rad/s, the gyro's zero
    sideslip = 0.0026     # rad, the lateral velocity's zero as a side-slip angle
    ay_bias = 0.2         # m/s², the accelerometer's zero, road bank and mounting
    yaw_inertia = 0.2     # share, how well I_zz is known
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from .channels import G
from .errors import InputError, check_keys


@dataclass(frozen=True)
class Tolerances:
    """What the inputs and the vehicle data may be off by, beyond their white noise:
    constant errors (a sensor's zero, the road's bank) and model data known only
    so well. They are propagated to the verdict's σ_D with the noise
    (:mod:`yawq.uncertainty`, ``docs/method.md`` § 12), so a call that a
    plausible bias could flip is ``uncertain``. All 0 turns this off.

    The defaults are those of a calibrated test car (``docs/method.md`` § 12 says
    where each comes from)."""

    steer_offset: float = 0.0035  # rad (0.2°), road-wheel steer zero: alignment, toe
    yaw_rate_bias: float = 0.005  # rad/s (0.29 °/s), a MEMS gyro zeroed at standstill
    sideslip: float = 0.0026  # rad (0.15°), V's zero as v/U: a GNSS/INS or optical sensor
    ay_bias: float = 0.2  # m/s², road crossfall (2.5 % on roads) and IMU mounting
    yaw_inertia: float = 0.2  # -, relative: I_zz is rarely measured
    cg_position: float = 0.02  # -, share of the wheelbase: a (and b = l − a) from axle loads

    @classmethod
    def none(cls) -> Tolerances:
        """No constant errors: a noise-free simulated log's truth."""
        return cls(**dict.fromkeys(TOLERANCE_UNITS, 0.0))

    @property
    def any(self) -> bool:
        """Whether any tolerance is non-zero."""
        return any(v > 0 for v in asdict(self).values())


#: the unit of each tolerance, for messages and the docs
TOLERANCE_UNITS = {
    "steer_offset": "rad",
    "yaw_rate_bias": "rad/s",
    "sideslip": "rad",
    "ay_bias": "m/s^2",
    "yaw_inertia": "share of I_zz",
    "cg_position": "share of the wheelbase",
}


@dataclass(frozen=True)
class Vehicle:
    """Rigid-body and axle data of one vehicle (SI units)."""

    mass: float  # kg
    yaw_inertia: float  # kg m^2
    a: float  # m, c.g. to front axle
    b: float  # m, c.g. to rear axle
    cf: float | None = None  # N/rad, front axle cornering stiffness
    cr: float | None = None  # N/rad, rear axle cornering stiffness
    name: str = ""
    steering_ratio: float | None = None  # -, steering-wheel / road-wheel angle
    #: (steering-wheel deg, road-wheel deg) pairs, increasing; odd-symmetric
    steering_table_deg: tuple[tuple[float, float], ...] | None = None
    tolerances: Tolerances = field(default_factory=Tolerances)

    def __post_init__(self) -> None:
        if isinstance(self.tolerances, dict):  # Vehicle(**v.to_dict()) round-trips
            object.__setattr__(self, "tolerances", Tolerances(**self.tolerances))

    def exact(self) -> Vehicle:
        """This vehicle with no tolerances (:meth:`Tolerances.none`)."""
        return replace(self, tolerances=Tolerances.none())

    @property
    def wheelbase(self) -> float:
        """l = a + b [m]."""
        return self.a + self.b

    @property
    def rho(self) -> float | None:
        """ρ = b·C_r / (a·C_f) [-], eq. (14); None without stiffnesses."""
        if self.cf is None or self.cr is None:
            return None
        return self.b * self.cr / (self.a * self.cf)

    @property
    def k_us(self) -> float | None:
        """Under-steer coefficient K_us = (m·g/l)·(b/C_f − a/C_r) [rad per g], eq. (13)."""
        if self.cf is None or self.cr is None:
            return None
        return self.mass * G / self.wheelbase * (self.b / self.cf - self.a / self.cr)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for metadata and JSON (None values dropped)."""
        d = {k: v for k, v in asdict(self).items() if v is not None and v != ""}
        if self.tolerances == Tolerances():  # the defaults: said once, in the docs
            del d["tolerances"]
        if "steering_table_deg" in d:
            d["steering_table_deg"] = [list(r) for r in d["steering_table_deg"]]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | Path = "<vehicle>") -> Vehicle:
        """Validate and build; raises :class:`InputError` naming ``source``."""
        return _parse_vehicle(data, source)


_REQUIRED = {"mass": "kg", "yaw_inertia": "kg m^2", "a": "m", "b": "m"}
_OPTIONAL = {"cf": "N/rad", "cr": "N/rad", "steering_ratio": "-"}


def _number(data: dict[str, Any], key: str, unit: str, source: str | Path) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"vehicle.{key} must be a number in {unit}, got {value!r}", source)
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"vehicle.{key} must be positive ({unit}), got {value:g}", source)
    return value


def _parse_vehicle(data: dict[str, Any], source: str | Path) -> Vehicle:
    if not isinstance(data, dict):
        raise InputError("[vehicle] must be a table", source)
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise InputError(
            "vehicle is missing " + ", ".join(f"{k} ({_REQUIRED[k]})" for k in missing), source
        )
    known = set(_REQUIRED) | set(_OPTIONAL) | {"name", "steering_table_deg", "tolerances"}
    check_keys(data, known, "vehicle key", source)
    values = {k: _number(data, k, u, source) for k, u in _REQUIRED.items()}
    for k, u in _OPTIONAL.items():
        if k in data:
            values[k] = _number(data, k, u, source)
    if "cf" in values and "cr" not in values:  # cr alone is enough for the v estimate
        raise InputError(
            "vehicle.cf needs cr as well (nothing uses cf alone): give both cf and cr, "
            "cr alone, or neither",
            source,
        )
    name = data.get("name", "")
    if not isinstance(name, str):
        raise InputError(f"vehicle.name must be text, got {name!r}", source)
    table = _steering_table(data.get("steering_table_deg"), source)
    tol = _tolerances(data.get("tolerances", {}), source)
    return Vehicle(name=name, steering_table_deg=table, tolerances=tol, **values)


def _tolerances(data: Any, source: str | Path) -> Tolerances:
    """Validate ``[vehicle.tolerances]``: each a finite number ≥ 0 in its unit."""
    if not isinstance(data, dict):
        raise InputError("vehicle.tolerances must be a table", source)
    check_keys(data, set(TOLERANCE_UNITS), "key in [vehicle.tolerances]", source)
    values: dict[str, float] = {}
    for key, value in data.items():
        unit = TOLERANCE_UNITS[key]
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or value < 0:
            raise InputError(
                f"vehicle.tolerances.{key} must be a number >= 0 ({unit}), got {value!r}", source
            )
        values[key] = float(value)
    return Tolerances(**values)


def _steering_table(value: Any, source: str | Path) -> tuple[tuple[float, float], ...] | None:
    """Validate ``steering_table_deg = [[sw_deg, road_deg], ...]``."""
    if value is None:
        return None
    ok = isinstance(value, list) and len(value) >= 2 and all(
        isinstance(row, list) and len(row) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in row)
        for row in value
    )  # fmt: skip
    if not ok:
        raise InputError(
            "vehicle.steering_table_deg must be a list of [steering-wheel deg, road-wheel deg] pairs",
            source,
        )
    rows = tuple((float(a), float(b)) for a, b in value)
    sw = [r[0] for r in rows]
    if sw[0] != 0 or any(b <= a for a, b in itertools.pairwise(sw)):
        raise InputError(
            "vehicle.steering_table_deg must start at 0 and increase in steering-wheel angle",
            source,
        )
    return rows


@dataclass
class VehicleFile:
    """The parsed vehicle file: the vehicle plus optional sections for later stages."""

    path: str
    vehicle: Vehicle | None
    analysis: dict[str, Any] = field(default_factory=dict)
    channels: dict[str, Any] = field(default_factory=dict)
    align: dict[str, Any] = field(default_factory=dict)
    criteria: dict[str, Any] = field(default_factory=dict)


#: the sections a vehicle file may hold (anything else is an error, so that a
#: misspelt ``[critera]`` cannot silently drop a gate)
SECTIONS = ("vehicle", "analysis", "channels", "align", "criteria")


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Read a TOML file; any problem is an :class:`InputError` naming it."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} file not found", p) from None
    except IsADirectoryError:
        raise InputError(f"{what} file is a directory", p) from None
    except UnicodeDecodeError:
        raise InputError(f"{what} file is not UTF-8 text", p) from None
    except OSError as exc:
        raise InputError(f"cannot read {what} file ({exc.strerror})", p) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML ({exc})", p) from None


def parse_vehicle_file(data: dict[str, Any], source: str | Path) -> VehicleFile:
    """Split a vehicle-file dict into its sections, validating ``[vehicle]``."""
    check_keys(data, SECTIONS, "section", source)
    for key in SECTIONS[1:]:
        if key in data and not isinstance(data[key], dict):
            raise InputError(f"[{key}] must be a table", source)
    vehicle = _parse_vehicle(data["vehicle"], source) if "vehicle" in data else None
    return VehicleFile(
        path=str(source),
        vehicle=vehicle,
        analysis=dict(data.get("analysis", {})),
        channels=dict(data.get("channels", {})),
        align=dict(data.get("align", {})),
        criteria=dict(data.get("criteria", {})),
    )


def load_vehicle_file(path: str | Path) -> VehicleFile:
    """Load and validate a vehicle file; it must contain ``[vehicle]``."""
    vf = parse_vehicle_file(read_toml(path, "vehicle"), path)
    if vf.vehicle is None:
        raise InputError("no [vehicle] table", path)
    return vf


def load_vehicle(path: str | Path) -> Vehicle:
    """Load only the vehicle of a vehicle file."""
    vehicle = load_vehicle_file(path).vehicle
    assert vehicle is not None
    return vehicle
