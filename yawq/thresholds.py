"""The thresholds an analysis actually used, resolved from the options, the
vehicle and the noise the log carries (``docs/method.md`` § 13).

- **Yaw-moment floor.** ε_d is 0/0 where a·F_yf + b·F_yr vanishes. The floor is
  set as a lateral acceleration: in a steady turn at a_y the axle forces are
  F_yf = m·a_y·b/l, F_yr = m·a_y·a/l, so a·F_yf + b·F_yr = (2·m·a·b/l)·a_y.
  ``min_moment`` (N·m) = (2·m·a·b/l)·``min_lateral_acc``, the same excitation
  for a 3 kg model car and a truck. Default ``min_lateral_acc``:
  :data:`MIN_AY_CLEAN` on a log without white noise (≈ the former fixed 50 N·m
  on the Table 1 car) and :data:`MIN_AY_NOISY` on a measured (noisy) log, where
  straight running and gentle corrections are dominated by what the white
  noise σ does not describe — sensor offsets, crossfall, an uncertain I_zz —
  and would otherwise be called over-steer.
- **Slip-sum floor.** |α_f + α_r| below ``min_slip`` (rad): ε_n is 0/0.
  Default :data:`MIN_SLIP`, and on a noisy log at least :data:`SLIP_NOISE_K` ×
  the σ of α_f + α_r that the conditioned δ, V and r noise gives at the log's
  median speed.
- **Minimum segment.** A low-pass at f_c does not resolve a change of state
  faster than a fraction of its period: the default ``min_segment_s`` is
  :data:`MIN_SEGMENT_PERIODS` / f_c for low-passed inputs, 0 for raw ones.
- **Firm calls.** A run shorter than the minimum is kept when one of its
  samples is called beyond :data:`FIRM_K` σ of the decision.
- **Gaps.** A step between stamps is a gap (undefined time) only when it is
  longer than what the verdict resolves anyway (:func:`gap_bridge_s`): its time
  resolution, capped at :data:`MAX_GAP_BRIDGE_S`, and never less than
  :data:`GAP_MEDIAN_STEPS` median steps.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .arrays import F64
from .blocks import BLOCK, SAMPLE_BLOCKS, median
from .noise import BANDWIDTH_FACTOR, MIN_CUTOFF_HZ, NoiseEstimate
from .signals import Signals, lowpass_cutoff
from .uncertainty import noise_gain
from .vehicle import Vehicle

MIN_AY_CLEAN = 0.03  # m/s², a log without white noise (a simulation, a filtered export)
MIN_AY_NOISY = 0.2  # m/s², a measured log
MIN_SLIP = 5e-4  # rad, the slip-sum floor of a clean log
SLIP_NOISE_K = 2.0  # -, the slip-sum floor in σ of α_f + α_r on a noisy log
MIN_SEGMENT_PERIODS = 0.25  # -, the auto minimum segment in periods of the low-pass cut-off
FIRM_K = 2.0  # -, |D| ≥ FIRM_K·σ_D: a call the minimum segment never merges away
GAP_MEDIAN_STEPS = 3.0  # -, a step between stamps up to this many median steps is no gap
#: s, the longest hole in the time stamps the verdict's resolution may bridge: under
#: half the ISO 7401 yaw-rate response time of the Table 1 cars (0.22-0.57 s), so a hole
#: that long cannot hide a transient the measures are about; a dropout beyond it is a gap
MAX_GAP_BRIDGE_S = 0.1


@dataclass(frozen=True)
class Thresholds:
    """The values an analysis used (recorded in the summary's settings)."""

    min_lateral_acc: float  # m/s², the excitation the yaw-moment floor stands for
    min_moment: float  # N·m, |a·F_yf + b·F_yr| below it: undefined (no_moment)
    min_slip: float  # rad, |α_f + α_r| below it: undefined (no_slip)
    min_segment_s: float  # s, shorter runs join their predecessor (0: off)

    UNITS = {  # noqa: RUF012 - documentation of the fields' units
        "min_lateral_acc": "m/s^2",
        "min_moment": "N m",
        "min_slip": "rad",
        "min_segment_s": "s",
    }

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return asdict(self)


def moment_per_lateral_acc(vehicle: Vehicle) -> float:
    """a·F_yf + b·F_yr per m/s² of steady lateral acceleration: 2·m·a·b/l [N·m/(m/s²)]."""
    return 2.0 * vehicle.mass * vehicle.a * vehicle.b / vehicle.wheelbase


def resolve(
    *,
    min_lateral_acc: float | None,
    min_moment: float | None,
    min_slip: float | None,
    min_segment_s: float | None,
    derivative_window_s: float,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    signals: Signals,
) -> Thresholds:
    """The thresholds for one log: given values stand, None means the default above.

    ``signals`` are the conditioned inputs (their provenance says which
    low-pass they went through).
    """
    per_ay = moment_per_lateral_acc(vehicle)
    if min_moment is not None:  # an absolute floor given: its acceleration equivalent
        ay = min_moment / per_ay if per_ay > 0 else math.nan
        moment = min_moment
    else:
        if min_lateral_acc is not None:
            ay = min_lateral_acc
        else:
            ay = MIN_AY_NOISY if noise.noisy else MIN_AY_CLEAN
        moment = per_ay * ay
    cutoff = lowpass_cutoff(signals.provenance)
    slip = MIN_SLIP if min_slip is None else min_slip
    if min_slip is None and noise.noisy and noise.rate_hz > 0 and signals.has("u"):
        slip = max(slip, SLIP_NOISE_K * _sigma_slip(signals, vehicle, noise, cutoff,
                                                    derivative_window_s))  # fmt: skip
    seg = min_segment_s
    if seg is None:
        seg = MIN_SEGMENT_PERIODS / float(cutoff) if cutoff else 0.0
    return Thresholds(float(ay), float(moment), float(slip), float(seg))


def _sigma_slip(
    signals: Signals,
    vehicle: Vehicle,
    noise: NoiseEstimate,
    cutoff: float | None,
    derivative_window_s: float,
) -> float:
    """σ of α_f + α_r = δ_f − δ_r − (2·V + (a − b)·r)/U at the median moving speed."""
    gain = noise_gain(noise.rate_hz, cutoff, derivative_window_s).value

    def sd(name: str) -> float:
        c = noise.channels.get(name)
        return 0.0 if c is None else c.sigma * gain

    u = signals.get("u")
    size = 2 * BLOCK  # blocks for the median of a long log (over 2·16 of them, 2 M samples)
    if u.size <= 2 * SAMPLE_BLOCKS * size:  # a short one: one copy of |u| is cheaper
        au = np.abs(u)
        above = au > 1.0  # NaN is not; inf is, and is left out below
        fast = au if above.all() and np.isfinite(au).all() else au[np.isfinite(au) & above]
        speed = float(np.median(fast, overwrite_input=True)) if fast.size else math.nan
    else:

        def moving(i: int) -> F64:  # |u| > 1 m/s and finite (NaN is not > 1; inf left out)
            b = np.abs(u[i * size : (i + 1) * size])
            out: F64 = b[np.isfinite(b) & (b > 1.0)]
            return out

        # the median of the moving samples, counted block by block: no copy of u
        speed = median(moving, -(-u.size // size))
    if math.isnan(speed):  # no moving sample
        return 0.0
    lever = abs(vehicle.a - vehicle.b)
    # hypot: no overflow for absurd noise levels (a fuzzed log), inf at worst
    return math.hypot(sd("steer"), 2.0 * sd("v") / speed, lever * sd("yaw_rate") / speed)


def gap_bridge_s(min_segment_s: float, noise: NoiseEstimate, signals: Signals) -> float:
    """The longest step between stamps [s] that the verdict bridges: its time resolution,
    at most :data:`MAX_GAP_BRIDGE_S` (``docs/method.md`` § 7, item 5).

    A sample's state lasts until the next stamp, so a hole shorter than what the
    verdict resolves anyway changes nothing a reader can see. That resolution is the
    minimum segment (a run shorter than it is merged), and without one a quarter period
    (:data:`MIN_SEGMENT_PERIODS`) of the cut-off the log's dynamics call for: the
    low-pass's, else the one the noise estimate would choose, :data:`BANDWIDTH_FACTOR`
    × the steer bandwidth within [:data:`~yawq.noise.MIN_CUTOFF_HZ`, a quarter of the
    sampling rate] (what the inputs hold above it is not the manoeuvre's).
    """
    if min_segment_s > 0:
        return min(float(min_segment_s), MAX_GAP_BRIDGE_S)
    cutoff = lowpass_cutoff(signals.provenance)
    if not cutoff:
        bw = noise.bandwidth_hz
        cutoff = MIN_CUTOFF_HZ if bw is None else BANDWIDTH_FACTOR * bw
        cutoff = max(cutoff, MIN_CUTOFF_HZ)
        if noise.rate_hz > 0:
            cutoff = min(cutoff, 0.25 * noise.rate_hz)
    return min(MIN_SEGMENT_PERIODS / float(cutoff), MAX_GAP_BRIDGE_S)
