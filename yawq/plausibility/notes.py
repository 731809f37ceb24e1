"""The notes of the plausibility checks that could not run (u or yaw_rate not logged,
too short a log, too little speed or cornering, a relation too loose to tell), and why."""

from __future__ import annotations

import math

from ..signals import Signals
from .limits import (
    CORNERING_AY,
    MIN_SECONDS,
    MIN_SPEED,
    VALUE_CORR,
    WEAK_MIN_CORR,
    WEAK_T,
)
from .relations import Fit

#: fit → what it checks, as a note names it
_CHECKS = {
    "steer_r": "the steer's sign and scale against the Ackermann angle l·r/u",
    "ay_ur": "the signs and units of ay, yaw_rate and u against a_y ≈ u·r",
    "ay_vdot": "v against a_y − u·r",
    "yaw_acc_rdot": "yaw_acc against ṙ",
    "fy_front_ay": "fy_front against a_y",
    "fy_rear_ay": "fy_rear against a_y",
}


def skip_notes(sig: Signals, fitted: list[Fit], facts: dict[str, float]) -> list[str]:
    """One line per check that could not run, and why."""
    span = float(sig.time[-1] - sig.time[0]) if len(sig) > 1 else 0.0
    if not (sig.has("u") and sig.has("yaw_rate")):
        return ["plausibility: not checked: the checks need u and yaw_rate"]
    if "moving_s" not in facts:
        return [
            f"plausibility: not checked: the log is too short or its time stamps too irregular "
            f"({len(sig)} samples over {span:.3g} s)"
        ]
    moving = facts["moving_s"]
    if moving < MIN_SECONDS:
        return [
            f"plausibility: not checked: above {MIN_SPEED:g} m/s for {moving:.1f} s of "
            f"{span:.1f} s (the checks need {MIN_SECONDS:g} s)"
        ]
    corner = facts.get("cornering_s")
    how = (
        f"|a_y| > {CORNERING_AY:g} m/s² for {corner:.1f} s of {moving:.1f} s above "
        f"{MIN_SPEED:g} m/s"
        if corner is not None
        else f"{moving:.1f} s above {MIN_SPEED:g} m/s"
    )
    out = []
    for f in fitted:
        if f.state != "skip" or f.key not in _CHECKS:
            continue
        why = how if f.key in ("steer_r", "ay_ur") else f"{moving:.1f} s above {MIN_SPEED:g} m/s"
        if not math.isfinite(f.value):  # the regressor hardly varies
            little = {
                "ay_vdot": "V varies too little (beyond a slow drift)",
                "yaw_acc_rdot": "the yaw rate changes too little",
            }.get(f.key, "too little cornering")
            out.append(f"plausibility: {little} to check {_CHECKS[f.key]} ({why})")
            continue
        if f.weak is not None and math.isfinite(f.weak[0]):
            n_eff = f.weak[1]
            need = max(WEAK_T / math.sqrt(WEAK_T**2 + max(n_eff - 2.0, 1.0)), WEAK_MIN_CORR)
            loose = f"correlation {f.corr:+.2f} over about {n_eff:.0f} independent samples"
        else:
            need, loose = VALUE_CORR, f"partial correlation {f.corr:+.2f}"
        lhs = f.text.split(" ≈")[0]
        out.append(
            f"plausibility: could not check {_CHECKS[f.key]}: {lhs} follows {f.regressor} too "
            f"loosely to tell ({loose}; needs ±{need:.2f}; {why})"
        )
    return out
