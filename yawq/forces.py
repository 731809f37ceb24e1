"""Axle lateral forces F_yf, F_yr in the vehicle frame, from what the log has.

Sources, in the order ``auto`` tries them:

- ``logged``: the log has ``fy_front`` and ``fy_rear``;
- ``wheels``: per-wheel forces ``fy_fl, fy_fr, fy_rl, fy_rr`` (optionally
  ``fx_*`` and per-wheel steer ``steer_*``), projected on the vehicle y axis,
  F_y = F_y,wheel·cos δ_i + F_x,wheel·sin δ_i, and summed per axle;
- ``accel``: lateral acceleration a_y and yaw acceleration ṙ with the
  vehicle's m, I_zz, a, b (``docs/method.md`` § 3)::

      F_yf = (b·m·a_y + I_zz·ṙ) / l,    F_yr = (a·m·a_y − I_zz·ṙ) / l
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .arrays import F64
from .blocks import blockwise
from .errors import InputError
from .filters import derivative
from .signals import Signals
from .vehicle import Vehicle

CORNERS = {"front": ("fl", "fr"), "rear": ("rl", "rr")}


@dataclass
class AxleForces:
    """Axle forces and how they were obtained (recorded in the outputs)."""

    front: F64
    rear: F64
    method: str
    details: dict[str, Any] = field(default_factory=dict)
    accelerations: tuple[F64, F64] | None = None  # (a_y, ṙ) for method "accel"


def wheel_to_axle(signals: Signals, axle: str) -> F64:
    """Sum of the two wheels' forces of ``axle`` projected on the vehicle y axis
    (block by block: no full-length temporary)."""
    wheels: list[Any] = []
    for c in CORNERS[axle]:
        # an absent channel is the scalar 0.0, not a full array of it: the same numbers
        ch = signals.channels
        default = ch.get("steer", 0.0) if axle == "front" else ch.get("steer_rear", 0.0)
        wheels += [signals.get(f"fy_{c}"), ch.get(f"fx_{c}", 0.0), ch.get(f"steer_{c}", default)]

    def kernel(*cols: Any) -> F64:
        total: F64 = np.zeros(np.shape(cols[0]))
        for i in range(0, len(cols), 3):
            fy, fx, delta = cols[i : i + 3]
            total = total + fy * np.cos(delta) + fx * np.sin(delta)
        return total

    if len(signals) == 0:
        return kernel(*wheels)
    out: F64 = blockwise(kernel, *wheels)
    return out


def accel_to_axle(ay: F64, yaw_acc: F64, vehicle: Vehicle) -> tuple[F64, F64]:
    """F_yf, F_yr [N] from a_y [m/s²] and ṙ [rad/s²] (rigid-body equations);
    block by block for arrays (:func:`yawq.blocks.blockwise`), the same numbers."""
    m, izz, a, b = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b
    wb = vehicle.wheelbase

    def kernel(ay: F64, yaw_acc: F64) -> tuple[F64, F64]:
        return (b * m * ay + izz * yaw_acc) / wb, (a * m * ay - izz * yaw_acc) / wb

    if np.ndim(ay) == 1 and np.shape(ay) == np.shape(yaw_acc):
        forces: tuple[F64, F64] = blockwise(kernel, ay, yaw_acc, dtypes=(np.float64, np.float64))
        return forces
    return kernel(ay, yaw_acc)


def available(signals: Signals) -> list[str]:
    """The force sources this log supports, in ``auto`` order."""
    out = []
    if signals.has("fy_front") and signals.has("fy_rear"):
        out.append("logged")
    if all(signals.has(f"fy_{c}") for c in ("fl", "fr", "rl", "rr")):
        out.append("wheels")
    has_ay = signals.has("ay") or all(signals.has(c) for c in ("v", "u", "yaw_rate"))
    if has_ay and (signals.has("yaw_acc") or signals.has("yaw_rate")):
        out.append("accel")
    return out


def accelerations(signals: Signals, window_s: float) -> tuple[F64, F64, dict[str, Any]]:
    """a_y and ṙ: logged, or differentiated (zero-phase Savitzky-Golay, ``window_s``)."""
    details: dict[str, Any] = {}
    sg = {"method": "Savitzky-Golay derivative, cubic", "window_s": window_s}
    if signals.has("yaw_acc"):
        yaw_acc = signals.get("yaw_acc")
        details["yaw_acc"] = "logged"
    else:
        yaw_acc = derivative(signals.time, signals.get("yaw_rate"), window_s)
        details["yaw_acc"] = {"from": "d(yaw_rate)/dt", **sg}
    if signals.has("ay"):
        ay = signals.get("ay")
        details["ay"] = "logged"
    else:
        vdot = derivative(signals.time, signals.get("v"), window_s)
        ay = blockwise(lambda a, u, r: a + u * r, vdot, signals.get("u"), signals.get("yaw_rate"))
        details["ay"] = {"from": "dv/dt + u*yaw_rate", **sg}
    return ay, yaw_acc, details


def axle_forces(
    signals: Signals, vehicle: Vehicle, method: str = "auto", derivative_window_s: float = 0.05
) -> AxleForces:
    """Axle forces by ``method`` (see module docstring); ``auto`` picks the first available."""
    have = available(signals)
    if method == "auto":
        if not have:
            raise InputError(
                "no axle forces: the log needs fy_front and fy_rear, per-wheel fy_fl, fy_fr, "
                "fy_rl, fy_rr, or ay (or v) and yaw_acc (or yaw_rate)",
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
    try:
        ay, yaw_acc, details = accelerations(signals, derivative_window_s)
    except InputError as exc:
        raise InputError(exc.problem, signals.source) from None
    front, rear = accel_to_axle(ay, yaw_acc, vehicle)
    return AxleForces(front, rear, "accel", details, (ay, yaw_acc))
