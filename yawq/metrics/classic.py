"""The classic metrics of one log (typed; :func:`yawq.report_classic.classic_json` is their JSON).

Combines the ISO 7401 step metrics (:mod:`yawq.metrics.step`) and the SAE
J266 / ISO 4138 under-steer gradient (:mod:`yawq.metrics.understeer`) of a
:class:`~yawq.signals.Signals` (``docs/method.md`` § 8).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any, NamedTuple

import numpy as np

from ..arrays import F64
from ..blocks import all_finite
from ..signals import Signals
from ..vehicle import Vehicle
from ._common import DEG_PER_RAD, json_number
from .step import StepInfo, StepMetrics, StepOptions, find_step
from .step_response import measure_step_response
from .understeer import GradientOptions, UndersteerGradient, fit_understeer_gradient

_STEP_NAMES = frozenset(f.name for f in fields(StepOptions))
_GRADIENT_NAMES = frozenset(f.name for f in fields(GradientOptions))

#: quasi-steady cornering needs no more than ~200 Hz: longer, faster logs
#: are thinned by a stride before the under-steer gradient
GRADIENT_RATE_HZ = 200.0
GRADIENT_THIN_ABOVE = 200_000  # samples


@dataclass(frozen=True)
class ClassicOptions:
    """The settings of :func:`assess_classic`: the step's and the gradient's."""

    step: StepOptions = field(default_factory=StepOptions)
    gradient: GradientOptions = field(default_factory=GradientOptions)

    def with_names(self, **names: Any) -> ClassicOptions:
        """A copy with settings given by field name (of :class:`StepOptions`
        or :class:`GradientOptions`); TypeError for an unknown name."""
        unknown = sorted(set(names) - _STEP_NAMES - _GRADIENT_NAMES)
        if unknown:
            raise TypeError(f"unknown option(s): {', '.join(unknown)}")
        step = {k: v for k, v in names.items() if k in _STEP_NAMES}
        gradient = {k: v for k, v in names.items() if k in _GRADIENT_NAMES}
        return ClassicOptions(replace(self.step, **step), replace(self.gradient, **gradient))


class _Samples(NamedTuple):
    """The channels the classic metrics use, finite samples only."""

    t: F64
    steer: F64
    yaw_rate: F64
    u: F64
    ay: F64 | None
    yaw_acc: F64 | None


@dataclass(frozen=True)
class StepReport:
    """A step steer and its ISO 7401 response."""

    info: StepInfo
    metrics: StepMetrics


@dataclass(frozen=True)
class GradientReport:
    """The under-steer gradient, with the selection that produced it."""

    gradient: UndersteerGradient
    options: GradientOptions
    logged_yaw_acc: bool  # the quasi-steady selection used a logged yaw_acc


@dataclass
class ClassicMetrics:
    """The classic metrics of one log (:func:`assess_classic`)."""

    step: StepReport | None  # None: no step steer found
    understeer_gradient: GradientReport | None  # None: no quasi-steady cornering
    vehicle_k_us_deg_per_g: float | None  # (m·g/l)(b/C_f − a/C_r), from the vehicle file
    notes: list[str]


def assess_classic(
    signals: Signals,
    vehicle: Vehicle,
    declared_step_t0: float | None = None,
    *,
    options: ClassicOptions | None = None,
    **names: Any,
) -> ClassicMetrics:
    """ISO 7401 step metrics and the SAE J266 / ISO 4138 under-steer gradient.

    Needs channels ``steer``, ``yaw_rate`` and ``u``; ``ay`` is optional
    (without it the under-steer gradient uses u·r, noted); a logged
    ``yaw_acc`` is used for the quasi-steady selection. Samples with a
    missing (non-finite) value are left out, noted. The settings are
    ``options``, with any field of :class:`StepOptions` (``min_step``,
    ``hold_tol``, ``max_rise_s``, ``min_hold_s``, ``initial_steer``,
    ``steady_fraction``, ``steady_window_s``, ``settle_tol``,
    ``min_overshoot``, ``smooth_s``) or :class:`GradientOptions` (the
    ``min_*`` / ``max_*`` selection thresholds, ``deriv_window_s``,
    ``intercept``, ...) given by name on top.

    Returns
    -------
    dict
        JSON-able; every number carries its unit in its key::

            {"standards": {...},
             "step": None | {"detected", "declared", "t0_s", "steer_initial_rad",
                      "steer_final_rad", "steer_step_rad", "steer_rise_time_s",
                      "response_time_s", "peak_response_time_s",
                      "overshoot_fraction", "yaw_rate_gain_per_s",
                      "yaw_rate_initial_rad_per_s", "yaw_rate_steady_rad_per_s",
                      "yaw_rate_peak_rad_per_s", "steer_steady_rad",
                      "speed_m_per_s", "steady_window_s": [start, end],
                      "settled", "yaw_rate_noise_rad_per_s", "smoothing_s",
                      "notes": [...]},
             "understeer_gradient": None | {"k_us_deg_per_g", "k_us_rad_per_g",
                      "k_us_rad_per_m_s2", "k_us_std_err_deg_per_g",
                      "intercept_rad", "r_squared", "samples",
                      "ay_min_m_per_s2", "ay_max_m_per_s2", "ay_source",
                      "thresholds": {...}, "notes": [...]},
             "vehicle_k_us_deg_per_g": float | None,   # (m·g/l)(b/C_f − a/C_r)
             "notes": [...]}
    """
    signals.require(["steer", "yaw_rate", "u"])
    opts = (options or ClassicOptions()).with_names(**names)
    x, notes = _finite_samples(signals)
    if x.ay is None:
        notes.append("no 'ay' channel: the under-steer gradient uses a_y = u·r (quasi-steady)")
    found = find_step(x.t, x.steer, opts.step, t0=declared_step_t0)
    step: StepReport | None = None
    if found.step is None:
        notes.append(str(found.reason))
    else:
        m = measure_step_response(x.t, x.steer, x.yaw_rate, x.u, found.step, opts.step)
        step = StepReport(found.step, m)
    grad, grad_notes = _gradient(x, vehicle.wheelbase, opts.gradient)
    notes += grad_notes
    k_ref = vehicle.k_us
    return ClassicMetrics(
        step=step,
        understeer_gradient=grad,
        vehicle_k_us_deg_per_g=None if k_ref is None else json_number(k_ref * DEG_PER_RAD),
        notes=notes,
    )


def _finite_samples(signals: Signals) -> tuple[_Samples, list[str]]:
    """The channels, without the samples where one of them is not finite
    (and a note saying how many were left out)."""
    t = signals.time
    d, r, u = signals.get("steer"), signals.get("yaw_rate"), signals.get("u")
    ay = signals.get("ay") if signals.has("ay") else None
    racc = signals.get("yaw_acc") if signals.has("yaw_acc") else None
    channels = [c for c in (t, d, r, u, ay, racc) if c is not None]
    if all(all_finite(c) for c in channels):  # the usual case: no mask to build
        return _Samples(t, d, r, u, ay, racc), []
    ok = np.isfinite(t) & np.isfinite(d) & np.isfinite(r) & np.isfinite(u)
    for extra in (ay, racc):
        if extra is not None:
            ok &= np.isfinite(extra)
    note = f"{int((~ok).sum())} sample(s) with a missing value left out"
    kept = _Samples(
        t[ok],
        d[ok],
        r[ok],
        u[ok],
        None if ay is None else ay[ok],
        None if racc is None else racc[ok],
    )
    return kept, [note]


def _gradient(
    x: _Samples, wheelbase: float, opts: GradientOptions
) -> tuple[GradientReport | None, list[str]]:
    """The under-steer gradient (None: not determined) and the notes
    for the summary (thinning, or why there is no gradient)."""
    notes: list[str] = []
    stride = 1
    if x.t.size > GRADIENT_THIN_ABOVE:
        rate = (x.t.size - 1) / max(float(x.t[-1] - x.t[0]), 1e-12)
        stride = max(1, int(rate // GRADIENT_RATE_HZ))
    if stride > 1:
        notes.append(f"under-steer gradient from every {stride}th sample (~200 Hz)")
    fit = fit_understeer_gradient(
        x.steer[::stride],
        x.yaw_rate[::stride],
        x.u[::stride],
        None if x.ay is None else x.ay[::stride],
        wheelbase,
        opts,
        time=x.t[::stride],
        yaw_acc=None if x.yaw_acc is None else x.yaw_acc[::stride],
    )
    if fit.gradient is None:
        return None, [*notes, str(fit.reason)]
    return GradientReport(fit.gradient, opts, logged_yaw_acc=x.yaw_acc is not None), notes
