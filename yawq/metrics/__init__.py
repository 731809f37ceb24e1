"""Classic handling metrics, computed beside Mavros' measures for comparison.

Two families of open-loop handling metrics that vehicle-dynamics engineers
already know, so that a yawq result can be put next to them
(``docs/method.md`` § 8):

- **ISO 7401:2011** step steer input (:mod:`yawq.metrics.step`): step
  detection, then the yaw-rate response time, peak response time,
  overshoot and steady-state yaw-rate gain, with t0 the instant the steer
  has made 50 % of its change;
- **SAE J266** / **ISO 4138** (:mod:`yawq.metrics.understeer`): the
  under-steer gradient, the slope of ``δ − l·r/u`` against lateral
  acceleration over quasi-steady samples;

and :func:`assess_classic` (:mod:`yawq.metrics.classic`), both for one log
as a typed :class:`ClassicMetrics` (its JSON: :func:`yawq.report_classic.classic_json`).

For the linear bicycle model (``yawq.sim``) the steady state obeys exactly

    δ − l·r/u = K_us·a_y/g,    r/δ = u/(l + K_us·u²/g),

with ``K_us = (m·g/l)·(b/C_f − a/C_r)`` in rad per g (``docs/method.md`` § 4, the paper's eq. 13,
:attr:`yawq.vehicle.Vehicle.k_us`), which the tests use as the oracle.

Units: time s, angles rad (reported also in deg where the key says so), yaw
rate rad/s, speed m/s, lateral acceleration m/s². Sign conventions do not
matter as long as steer, yaw rate and lateral acceleration share one: every
metric is a ratio of changes, or a slope, that flips with the lateral axis.

All functions are pure and vectorised over numpy arrays (no per-sample
Python loops). Where a metric cannot be determined it is ``None`` and a
sentence says why (``reason`` of :class:`StepDetection` and
:class:`GradientFit`, ``notes`` of the results); nothing is silently guessed.
The settings are typed dataclasses (:class:`StepOptions`,
:class:`GradientOptions`, :class:`ClassicOptions`) whose field defaults are
the defaults.
"""

from ._common import DEG_PER_RAD
from .classic import (
    ClassicMetrics,
    ClassicOptions,
    GradientReport,
    StepReport,
    assess_classic,
)
from .step import (
    AUTO_SMOOTH_NOISE,
    AUTO_SMOOTH_S,
    StepDetection,
    StepInfo,
    StepMetrics,
    StepOptions,
    find_step,
)
from .step_response import measure_step_response
from .understeer import (
    MIN_AY_SPAN,
    GradientFit,
    GradientOptions,
    UndersteerGradient,
    fit_understeer_gradient,
)

__all__ = [
    "AUTO_SMOOTH_NOISE",
    "AUTO_SMOOTH_S",
    "DEG_PER_RAD",
    "MIN_AY_SPAN",
    "ClassicMetrics",
    "ClassicOptions",
    "GradientFit",
    "GradientOptions",
    "GradientReport",
    "StepDetection",
    "StepInfo",
    "StepMetrics",
    "StepOptions",
    "StepReport",
    "UndersteerGradient",
    "assess_classic",
    "find_step",
    "fit_understeer_gradient",
    "measure_step_response",
]
