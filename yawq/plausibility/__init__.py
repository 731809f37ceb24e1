"""Whole-log plausibility: catch a channel mapped with the wrong sign, unit or axis.

A mapping mistake on one channel (a flipped sign, deg/s read as rad/s, g read
as m/s², degrees read as radians, a steering-wheel angle taken for the
road-wheel angle, the longitudinal accelerometer axis taken for the lateral
one) gives confident, wrong verdicts. Rigid-body kinematics tie the channels
together, so over a whole log (``docs/method.md`` § 9):

- lateral acceleration: a_y = U·r + V̇ (``ay_ur``; ``ay_vdot``: V against
  ∫(a_y − U·r) dt, high-passed at 0.05 Hz, since integrated the fit weights
  the low frequencies where V lives and the accelerometer noise is weakest);
- Ackermann steer: δ ≈ l·r/U + K·U·r at moderate a_y (``steer_r``; K from
  the vehicle's cornering stiffnesses, else fitted when the speed varies);
- yaw acceleration: yaw_acc = ṙ (``yaw_acc_rdot``);
- axle forces: F_yf ≈ m·b/l·a_y, F_yr ≈ m·a/l·a_y (``fy_front_ay``,
  ``fy_rear_ay``; without a vehicle only their signs).

Each relation is fitted over the whole log, not only in steady cornering:
the channels are thinned to about 100 Hz (every k-th sample; at most 100 000),
low-passed at 1.5 Hz (:func:`yawq.filters.smooth`, zero phase, numpy: every channel alike), and the samples above
walking pace (U > 2 m/s) enter a least-squares fit (with an intercept, which
absorbs sensor biases, when the regressor varies; one pass drops residuals
beyond 4 robust σ). A fit counts when the regressor is excited above a floor
(a log that never corners says nothing) and its partial correlation is at
least 0.6; a strongly excited regressor with a partial correlation below 0.45
is *uncorrelated* (a channel from the wrong axis). The steer magnitude (99th
percentile beyond 0.8 rad is no road-wheel angle) counts when no Ackermann
fit can be made.

Each fitted slope scales as a product of the channels' scales (a_y/(U·r) as
ay·u⁻¹·r⁻¹), so each single mistake predicts what every fit shows. If the
slopes are all in their correct bands nothing is said; else the single
mistakes that explain every fit are named (one warning: the channel, the
evidence and the fix, e.g. ``set sign = -1 in [channels.v]``); one channel
wrong is preferred to channels flipped together (an IMU upside down), and a
wrong axis is the explanation of last resort. Findings that no single mistake
explains are reported relation by relation. The checks warn; they never
change the data.

Little cornering (a highway, a straight) leaves the regressors below their
floors; the steer and a_y fits are then judged when their slope stands out of
the noise, counted with the independent samples the low-pass leaves
(:data:`WEAK_T`, bands widened by exp(:data:`WEAK_WIDEN`/t)); a_y is fitted
against U·r and U̇ together, so that the longitudinal axis shows whatever the
braking into a corner does. Mistakes that are no scale or sign are told by what
the channel looks like (:func:`channel_faults`): constant while the car moves, a
V that stays near zero while it corners hard, a U that holds its value in steps
as a set point does. :func:`review` also returns a note per check that could not
run, and why; :func:`check` only the warnings.
"""

from __future__ import annotations

from .calibration import Offsets, widened
from .checks import Review, check, review
from .faults import channel_faults
from .relations import Fit, fits

__all__ = ["Fit", "Offsets", "Review", "channel_faults", "check", "fits", "review", "widened"]
