"""Support for yawq's tests and benchmarks, not used by the ``yawq`` command:
simulated test-car drives with sensor noise (:func:`random_drive`: the truth and
the log) and how far the analysis of a noisy log is from the truth
(:func:`score_results`).

**Random drives.** :func:`random_drive` drives the linear bicycle model
(:func:`yawq.sim.simulate_varying_speed`) through random corners at a varying
speed; :class:`SensorNoise` is what a test car's sensors add to the truth.

**The verdict score.** How far an analysed log's states are from the truth's, on one time base.

The truth is the state per sample of a noise-free run (true axle forces and
kinematics), the analysed states those yawq computed from a logged, noisy
version of the same drive. Durations follow ``docs/method.md`` § 6: a
sample's state lasts from its stamp to the next one (the last sample lasts
0 s), so the shares below are of the log's duration on any sampling.

- ``wrong_share``: among the samples that both call decisive (under or
  over), the share where they disagree (one under, the other over). A
  count of samples, not of time.
- ``decisive_recall``: the share of the truth's decisive time (under or
  over) that the analysis calls the same;
- ``cornering_recall``: the same where the truth's |a_y| ≥ 0.5 m/s²
  (:data:`CORNERING_AY`), the time a verdict should be called; straight
  running, where the truth's call hangs on nothing, may be ``uncertain``.
- ``over_share_*``: over-steer time over defined (not ``undefined``) time.
- ``undefined_share_*``: undefined time over the log's duration.
- ``segments_*``: maximal runs of equal state (all four states, as in
  :func:`yawq.segments.find_segments`), and their ratio analysed / truth.

A share whose denominator is empty is NaN.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .arrays import F64
from .channels import G
from .errors import InputError, UsageError
from .measures import OVER, UNDEFINED, UNDER
from .signals import Signals
from .sim import simulate_varying_speed
from .vehicle import Tolerances, Vehicle

if TYPE_CHECKING:
    from .pipeline import Result


# -- random drives ------------------------------------------------------------------------


@dataclass(frozen=True)
class SensorNoise:
    """What a test car's sensors add to the truth, per logged sample.

    Defaults: IMU a_y and yaw rate, INS u and v, a steer encoder at 100 Hz.
    Noise is white and Gaussian (σ per sample, independent between samples
    and channels); the steer is then quantised to ``steer_quantum`` (round
    to the nearest step; 0 = off), which adds a uniform error of σ =
    quantum/√12. Biases are constant offsets.
    """

    ay: float = 0.5  # m/s², σ of the lateral acceleration
    yaw_rate: float = 0.006  # rad/s, σ
    u: float = 0.02  # m/s, σ
    v: float = 0.02  # m/s, σ
    steer: float = 0.001  # rad, σ
    steer_quantum: float = 0.0005  # rad, quantisation step of the encoder; 0 = off
    ay_bias: float = 0.05  # m/s²
    yaw_rate_bias: float = 0.002  # rad/s

    @classmethod
    def none(cls) -> SensorNoise:
        """Perfect sensors: the logged channels equal the truth."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def to_dict(self) -> dict[str, float]:
        """JSON form."""
        return asdict(self)

    def tolerances(self) -> Tolerances:
        """What a team would state in the vehicle file for a car with these sensors,
        calibrated: twice each bias (a_y, yaw rate), the encoder's step as the
        steer's zero, 0.03° (5e-4 rad) of side-slip for an INS without a bias,
        I_zz to 5 % and the c.g. to 0.5 % of the wheelbase (the simulation knows
        them)."""
        return Tolerances(
            steer_offset=self.steer_quantum, yaw_rate_bias=2.0 * self.yaw_rate_bias,
            sideslip=5e-4 if self.v else 0.0, ay_bias=2.0 * self.ay_bias,
            yaw_inertia=0.05 if any(asdict(self).values()) else 0.0,
            cg_position=0.005 if any(asdict(self).values()) else 0.0,
        )  # fmt: skip


#: the channels a test car without force transducers logs
LOGGED = ("steer", "u", "v", "yaw_rate", "ay")
DRIVE_STEERS = ("corners", "bandlimited")


class Drive(NamedTuple):
    """A simulated drive: the noise-free truth and what the test car logged."""

    #: steer, u, v, yaw_rate, true axle forces fy_front / fy_rear, ay, yaw_acc
    truth: Signals
    #: the canonical channels ``steer, u, v, yaw_rate, ay`` with sensor noise
    logged: Signals


def _smoothstep_profile(t: F64, knots_t: F64, knots_v: F64) -> F64:
    """Through (knots_t, knots_v) with a smoothstep 3f² − 2f³ between knots (C¹)."""
    i = np.clip(np.searchsorted(knots_t, t, side="right") - 1, 0, knots_t.size - 2)
    f = np.clip((t - knots_t[i]) / (knots_t[i + 1] - knots_t[i]), 0.0, 1.0)
    s = f * f * (3.0 - 2.0 * f)
    return knots_v[i] + (knots_v[i + 1] - knots_v[i]) * s


def _corner_knots(rng: np.random.Generator, duration: float) -> tuple[F64, F64]:
    """Random corners as knots of a target a_y shape (peak ±1): per corner a
    straight of 0.5-3 s, a ramp in of 0.5-2 s, a hold of 0.5-4 s, a ramp out
    of 0.5-2 s; the level |a_y|/a_y,max uniform in [0.25, 1], random side."""
    k = int(duration / 2.0) + 2  # a corner takes at least 2 s: enough of them
    straight = rng.uniform(0.5, 3.0, k)
    ramp_in = rng.uniform(0.5, 2.0, k)
    hold = rng.uniform(0.5, 4.0, k)
    ramp_out = rng.uniform(0.5, 2.0, k)
    level = rng.uniform(0.25, 1.0, k) * rng.choice([-1.0, 1.0], k)
    steps = np.stack([straight, ramp_in, hold, ramp_out], axis=1).ravel()
    knots_t = np.concatenate(([0.0], np.cumsum(steps)))
    values = np.stack([np.zeros(k), level, level, np.zeros(k)], axis=1).ravel()
    knots_v = np.concatenate(([0.0], values))  # knot j+1 is the end of step j
    return knots_t, knots_v


def _bandlimited(rng: np.random.Generator, n: int, rate: float, cutoff_hz: float) -> F64:
    """Gaussian noise with a flat spectrum below ``cutoff_hz`` (raised-cosine
    edge over the last 20 %), zero above, unit peak; starts from 0 smoothly."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / rate)
    edge = np.clip((cutoff_hz - f) / (0.2 * cutoff_hz), 0.0, 1.0)
    spec *= 0.5 - 0.5 * np.cos(np.pi * edge)
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    fade = np.clip(np.arange(n) / (2.0 * rate), 0.0, 1.0)  # 2 s fade in from straight
    x = x * fade * fade * (3.0 - 2.0 * fade)
    peak = float(np.max(np.abs(x)))
    return x / peak if peak > 0 else x


def random_drive(
    vehicle: Vehicle,
    *,
    duration: float = 120.0,
    rate: float = 100.0,
    speed_range: tuple[float, float] = (10.0, 18.0),
    ay_max: float = 4.0,
    steer: str = "bandlimited",
    noise: SensorNoise | None = None,
    seed: int | np.random.Generator = 0,
) -> Drive:
    """A random test-car drive of ``vehicle`` (linear bicycle model), truth and log.

    - **Speed**: U(t) through random knots uniform in ``speed_range`` every
      8-15 s, smoothstep between them (|U̇| ≲ 1.5 m/s² for the defaults);
      simulated by :func:`simulate_varying_speed` at ``rate``.
    - **Steer**: ``bandlimited`` (default) — random cornering: Gaussian
      noise with a flat spectrum below 0.4 Hz (faded in over the first 2 s)
      as the shape of a target lateral acceleration a, turned into the
      steady-state steer δ = a·(l/U² + K_us/g) at the current speed;
      ``corners`` — a sequence of corners (straight 0.5-3 s, ramp in, hold,
      ramp out; smoothstep ramps) of the same kind, with straight running
      between them. The model is linear in δ, so the whole response is then
      scaled so that max |a_y| = ``ay_max`` exactly.
    - **Log**: ``time, steer, u, v, yaw_rate, ay`` (no forces, no yaw_acc)
      with ``noise`` (:class:`SensorNoise`, default: the test car's levels;
      :meth:`SensorNoise.none` for a perfect log).

    Deterministic per ``seed`` (an int, or a ``numpy.random.Generator`` that
    is advanced). The drive is drawn before the noise and the noise draws
    do not depend on its levels, so one seed gives the same truth whatever
    ``noise`` is.
    """
    noise = SensorNoise() if noise is None else noise
    lo, hi = speed_range
    if not (duration > 0 and rate > 0 and ay_max > 0 and 0 < lo <= hi):
        raise UsageError("duration, rate, ay_max and the speed range must be positive")
    if steer not in DRIVE_STEERS:
        raise UsageError(f"unknown drive steer '{steer}' (use {', '.join(DRIVE_STEERS)})")
    k_us = vehicle.k_us
    if k_us is None:
        raise UsageError("simulation needs the vehicle's cf and cr (cornering stiffnesses)")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    n = round(duration * rate) + 1
    t = np.arange(n, dtype=np.float64) / rate

    n_knots = int(duration / 8.0) + 2
    knots_t = np.concatenate(([0.0], np.cumsum(rng.uniform(8.0, 15.0, n_knots))))
    speed = _smoothstep_profile(t, knots_t, rng.uniform(lo, hi, n_knots + 1))
    if steer == "corners":
        shape = _smoothstep_profile(t, *_corner_knots(rng, duration))
    else:
        shape = _bandlimited(rng, n, rate, 0.4)
    delta = shape * (vehicle.wheelbase / speed**2 + k_us / G)
    sim = simulate_varying_speed(vehicle, t, speed, delta)
    peak = float(np.max(np.abs(sim.get("ay"))))
    scale = ay_max / peak if peak > 0 else 1.0
    truth_ch = {k: (x if k == "u" else x * scale) for k, x in sim.channels.items()}
    spec = {
        "duration": duration, "rate": rate, "speed_range": [lo, hi], "ay_max": ay_max,
        "steer": steer, "seed": seed if isinstance(seed, int) else "generator",
    }  # fmt: skip
    truth = Signals(
        time=t,
        channels=truth_ch,
        source="<random drive: truth>",
        provenance={"simulated": {"random_drive": spec}},
    )

    z = rng.standard_normal((len(LOGGED), n))  # always drawn: same truth for any noise
    sigma = {"steer": noise.steer, "u": noise.u, "v": noise.v,
             "yaw_rate": noise.yaw_rate, "ay": noise.ay}  # fmt: skip
    bias = {"yaw_rate": noise.yaw_rate_bias, "ay": noise.ay_bias}
    logged_ch = {c: truth_ch[c] + sigma[c] * z[i] + bias.get(c, 0.0) for i, c in enumerate(LOGGED)}
    if noise.steer_quantum > 0:
        q = noise.steer_quantum
        logged_ch["steer"] = np.round(logged_ch["steer"] / q) * q
    logged = Signals(
        time=t.copy(),
        channels=logged_ch,
        source="<random drive: logged>",
        provenance={"simulated": {"random_drive": spec, "noise": noise.to_dict()}},
    )
    return Drive(truth, logged)


# -- the verdict score ---------------------------------------------------------------------


@dataclass(frozen=True)
class VerdictScore:
    """The figures of one analysed log against its truth (see the module docstring)."""

    n_samples: int
    duration_s: float
    n_both_decisive: int  # samples that both call under or over
    wrong_share: float  # -, of n_both_decisive, one under and the other over
    decisive_recall: float  # -, of the truth's under/over time, called the same
    cornering_recall: float  # -, the same where the truth's |a_y| ≥ CORNERING_AY
    over_share_truth: float  # -, of the truth's defined time
    over_share_analysed: float  # -, of the analysis' defined time
    undefined_share_truth: float  # -, of the duration
    undefined_share_analysed: float  # -, of the duration
    segments_truth: int
    segments_analysed: int
    segment_ratio: float  # segments_analysed / segments_truth

    def to_dict(self) -> dict[str, float | int]:
        """JSON form."""
        return asdict(self)


#: m/s², the lateral acceleration from which a sample counts as cornering
CORNERING_AY = 0.5


def sample_durations(time: F64) -> F64:
    """Seconds each sample's state lasts: to the next stamp, 0 for the last."""
    t = np.asarray(time, dtype=np.float64)
    return np.concatenate((np.diff(t), [0.0])) if t.size else np.zeros(0)


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0 else math.nan


def count_segments(codes: NDArray[np.integer]) -> int:
    """Number of maximal runs of equal state code."""
    c = np.asarray(codes)
    return int(c.size and 1 + np.count_nonzero(c[1:] != c[:-1]))


def score_states(
    time: F64,
    truth: NDArray[np.integer],
    analysed: NDArray[np.integer],
    ay: F64 | None = None,
) -> VerdictScore:
    """Score ``analysed`` state codes against ``truth`` (codes of
    :class:`yawq.measures.State`: UNDER, NEUTRAL, OVER, UNDEFINED), sample by sample;
    ``ay`` is the truth's lateral acceleration (without it ``cornering_recall`` is NaN)."""
    t = np.asarray(time, dtype=np.float64)
    s_t, s_a = np.asarray(truth), np.asarray(analysed)
    if not (t.ndim == s_t.ndim == s_a.ndim == 1 and t.size == s_t.size == s_a.size):
        raise InputError("time, truth and analysed states must be 1-d arrays of one length")
    dur = sample_durations(t)
    dec_t = (s_t == UNDER) | (s_t == OVER)
    dec_a = (s_a == UNDER) | (s_a == OVER)
    both = dec_t & dec_a
    n_both = int(np.count_nonzero(both))
    n_wrong = int(np.count_nonzero(both & (s_t != s_a)))
    total = float(dur.sum())
    def_t, def_a = s_t != UNDEFINED, s_a != UNDEFINED
    seg_t, seg_a = count_segments(s_t), count_segments(s_a)
    corner_recall = math.nan
    if ay is not None:
        corner = dec_t & (np.abs(np.asarray(ay)) >= CORNERING_AY)
        corner_recall = _ratio(float(dur[corner & (s_a == s_t)].sum()), float(dur[corner].sum()))
    return VerdictScore(
        n_samples=int(t.size),
        duration_s=total,
        n_both_decisive=n_both,
        wrong_share=_ratio(n_wrong, n_both),
        decisive_recall=_ratio(float(dur[dec_t & (s_a == s_t)].sum()), float(dur[dec_t].sum())),
        cornering_recall=corner_recall,
        over_share_truth=_ratio(float(dur[s_t == OVER].sum()), float(dur[def_t].sum())),
        over_share_analysed=_ratio(float(dur[s_a == OVER].sum()), float(dur[def_a].sum())),
        undefined_share_truth=_ratio(float(dur[~def_t].sum()), total),
        undefined_share_analysed=_ratio(float(dur[~def_a].sum()), total),
        segments_truth=seg_t,
        segments_analysed=seg_a,
        segment_ratio=_ratio(seg_a, seg_t),
    )


def score_results(truth: Result, analysed: Result) -> VerdictScore:
    """:func:`score_states` of two :func:`yawq.pipeline.analyse` results of one drive."""
    t_t, t_a = truth.signals.time, analysed.signals.time
    if t_t.shape != t_a.shape or not np.allclose(t_t, t_a, rtol=0.0, atol=1e-9):
        raise InputError("the truth and the analysed log are not on the same time base")
    ay = truth.signals.channels.get("ay")
    return score_states(t_t, truth.state, analysed.state, ay)
