"""Axle lateral forces F_yf, F_yr in the vehicle frame, from what the log has.

Sources, in the order ``auto`` tries them:

- ``logged``: the log has ``fy_front`` and ``fy_rear``;
- ``wheels``: per-wheel forces ``fy_fl, fy_fr, fy_rl, fy_rr`` (optionally
  ``fx_*`` and per-wheel steer ``steer_*``), projected on the vehicle y axis,
  F_y = F_y,wheel·cos δ_i + F_x,wheel·sin δ_i, and summed per axle;
- ``accel``: lateral acceleration a_y and yaw acceleration ṙ with the
  vehicle's m, I_zz, a, b (METHOD.md)::

      F_yf = (b·m·a_y + I_zz·ṙ) / l,    F_yr = (a·m·a_y − I_zz·ṙ) / l
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InputError
from .signals import Signals
from .vehicle import Vehicle

F64 = NDArray[np.float64]
METHODS = ("auto", "logged", "wheels", "accel")
CORNERS = {"front": ("fl", "fr"), "rear": ("rl", "rr")}


@dataclass
class AxleForces:
    """Axle forces and how they were obtained (recorded in the outputs)."""

    front: F64
    rear: F64
    method: str
    details: dict[str, Any] = field(default_factory=dict)


def wheel_to_axle(signals: Signals, axle: str) -> F64:
    """Sum of the two wheels' forces of ``axle`` projected on the vehicle y axis."""
    total = np.zeros(len(signals))
    for c in CORNERS[axle]:
        fy = signals.get(f"fy_{c}")
        fx = signals.get(f"fx_{c}", 0.0)
        default = signals.get("steer", 0.0) if axle == "front" else signals.get("steer_rear", 0.0)
        delta = signals.channels.get(f"steer_{c}", default)
        total = total + fy * np.cos(delta) + fx * np.sin(delta)
    return total


def accel_to_axle(ay: F64, yaw_acc: F64, vehicle: Vehicle) -> tuple[F64, F64]:
    """F_yf, F_yr [N] from a_y [m/s²] and ṙ [rad/s²] (rigid-body equations)."""
    m, izz, a, b = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b
    wb = vehicle.wheelbase
    return (b * m * ay + izz * yaw_acc) / wb, (a * m * ay - izz * yaw_acc) / wb


def available(signals: Signals) -> list[str]:
    """The force sources this log supports, in ``auto`` order."""
    out = []
    if signals.has("fy_front") and signals.has("fy_rear"):
        out.append("logged")
    if all(signals.has(f"fy_{c}") for c in ("fl", "fr", "rl", "rr")):
        out.append("wheels")
    if signals.has("ay") and signals.has("yaw_acc"):
        out.append("accel")
    return out


def axle_forces(signals: Signals, vehicle: Vehicle, method: str = "auto") -> AxleForces:
    """Axle forces by ``method`` (see module docstring); ``auto`` picks the first available."""
    have = available(signals)
    if method == "auto":
        if not have:
            raise InputError(
                "no axle forces: the log needs fy_front and fy_rear, per-wheel fy_fl, fy_fr, "
                "fy_rl, fy_rr, or ay and yaw_acc (have: "
                + ", ".join(sorted(signals.channels))
                + ")",
                signals.source,
            )
        method = have[0]
    elif method not in have:
        raise InputError(
            f"force source '{method}' is not available in this log (available: "
            + (", ".join(have) or "none")
            + ")",
            signals.source,
        )
    if method == "logged":
        return AxleForces(signals.get("fy_front"), signals.get("fy_rear"), "logged")
    if method == "wheels":
        return AxleForces(wheel_to_axle(signals, "front"), wheel_to_axle(signals, "rear"), "wheels")
    front, rear = accel_to_axle(signals.get("ay"), signals.get("yaw_acc"), vehicle)
    return AxleForces(front, rear, "accel")
