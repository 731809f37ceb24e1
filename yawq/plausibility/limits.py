"""The thresholds the plausibility checks share: the grid the channels are fitted on,
the speeds and excitations a fit needs, the correlations from which it counts, the
low-excitation rule, and the unit factors (degrees, g)."""

from __future__ import annotations

import math

GRID_HZ = 100.0  # Hz, the channels are thinned to about this rate
MAX_GRID = 100_000  # samples at most: a longer log is thinned further (10 Hz for 10 000 s)
LOWPASS_HZ = 1.5  # Hz, zero-phase low-pass before the fits (at most a quarter of the rate)
MIN_SPEED = 2.0  # m/s, above walking pace: samples below take no part
MODERATE_AY = 6.0  # m/s², the Ackermann fit uses |U·r| up to this
DEFAULT_WHEELBASE = 2.7  # m, when no vehicle is known (inspect)
MIN_SECONDS = 1.5  # s, the fewest seconds of samples a fit needs
VALUE_CORR = 0.6  # |partial correlation| from which a fit counts
UNCORRELATED = 0.45  # |partial correlation| below which a strongly excited fit is "uncorrelated"
MAX_ROAD_WHEEL = 0.8  # rad, no road-wheel angle goes beyond (99th percentile of |δ|)
HIGHPASS_HZ = 0.05  # Hz, the integrated lateral-velocity fit is high-passed here
COLLINEAR = 0.97  # |correlation| of l·r/U and U·r beyond which K·a_y is not fitted
ACCEL_AXIS_CORR = 0.6  # |correlation| with U̇ from which a_y is called the longitudinal axis

# Little excitation (a highway, a straight): the fits above need |U·r| or l·r/U beyond a
# floor; below it a relation is still judged when it stands out of the noise, counted
# with the independent samples the low-pass leaves (2·f_c per second): its slope's
# t-value beyond WEAK_T, its band widened by exp(WEAK_WIDEN / |t|) either way
WEAK_T = 3.0
WEAK_WIDEN = 2.5
WEAK_MIN_CORR = 0.3  # |partial correlation| a low-excitation fit needs besides its t-value
WEAK_MIN_N = 10.0  # independent samples a low-excitation fit needs (3.3 s at 1.5 Hz)
#: a_y that follows U̇ beyond the u·r it should follow: a_y ≈ c·U̇ with |c| in this range,
#: a partial correlation from ACCEL_AXIS_CORR and a t-value from this
UDOT_SLOPE = (0.05, 2.0)
UDOT_T = 6.0
CORNERING_AY = 1.0  # m/s², the notes count the seconds with |a_y| beyond this

DEG = math.pi / 180.0
G = 9.80665
