"""``analyse()``: Signals + Vehicle + Options → Result (pure, no files).

Per sample it computes ε_d, ε_n, Q and Q_s, marks where they are undefined
and why, and cuts the log into segments of equal state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from . import measures, plausibility, thresholds
from .arrays import F64, Mask
from .blocks import BLOCK, blockwise
from .derive import condition, derive
from .errors import InputError
from .events import Events, find_events
from .forces import AxleForces, axle_forces
from .lateral import with_lateral_velocity
from .measures import NEUTRAL, OVER, UNDEFINED, UNDER
from .noise import NoiseEstimate, median_step
from .options import Options
from .progress import Progress, quiet
from .segments import Segment, debounce, find_segments, segment_ids, totals
from .signals import Signals, rounded
from .thresholds import Thresholds
from .uncertainty import verdict
from .vehicle import Vehicle

if TYPE_CHECKING:
    from .metrics import ClassicMetrics


@dataclass
class Result:
    """Per-sample measures, states and segments of one log."""

    signals: Signals
    vehicle: Vehicle
    options: Options
    forces: AxleForces
    eps_d: F64
    eps_n: F64
    q: F64  # NaN where undefined
    q_s: F64  # -1, 0, +1; NaN where undefined
    q_reliable: NDArray[np.bool_]
    confidence: F64  # Φ(|D|/σ_D): the chance the noise did not flip the call; NaN undefined
    state: NDArray[np.int8]  # UNDER, NEUTRAL, OVER, UNDEFINED
    segment: NDArray[np.int64]
    segments: list[Segment]
    #: undefined samples by their primary reason (:data:`PRIMARY_REASONS`): each undefined
    #: sample is counted once, so the counts add up to :attr:`n_undefined`
    undefined_counts: dict[str, int]
    #: bit i set where reason :data:`UNDEFINED_REASONS`\ [i] holds (several may); zero on
    #: every sample with a state (a bridged sample's reasons are cleared)
    reason_bits: NDArray[np.uint8] = field(default_factory=lambda: np.zeros(0, np.uint8))
    #: the state comes from the minimum-segment rule: the sample itself was undefined
    #: (within the noise, or at a zero crossing of the yaw moment or slip sum) and takes
    #: the state around it; its eps_d, eps_n, q and confidence are its own (often NaN)
    bridged: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # checks that could not run, and why
    classic: ClassicMetrics | None = None  # yawq.metrics.assess_classic
    gap_threshold_s: float = math.inf  # s, steps between stamps beyond it are gaps
    thresholds: Thresholds | None = None  # the floors and minimum segment used
    events: Events | None = None  # the manoeuvres found (yawq.events)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        t = self.signals.time
        return float(t[-1] - t[0]) if t.size else 0.0

    @property
    def n_undefined(self) -> int:
        """Number of undefined samples."""
        return int(np.count_nonzero(self.state == UNDEFINED))

    @property
    def n_bridged(self) -> int:
        """Number of samples whose state the minimum-segment rule bridged."""
        return int(np.count_nonzero(self.bridged))

    @property
    def totals_s(self) -> dict[str, float]:
        """Seconds per state."""
        return totals(self.segments)


#: every reason a sample can be undefined for, in the order of the bits of Result.reason_bits
UNDEFINED_REASONS = (*measures.REASONS, "gap", "uncertain")


def reason_bits(reasons: dict[str, NDArray[np.bool_]]) -> NDArray[np.uint8]:
    """The reason masks packed into one byte per sample (bit i: UNDEFINED_REASONS[i])."""
    masks = [reasons[name] for name in UNDEFINED_REASONS]

    def kernel(*ms: NDArray[np.bool_]) -> NDArray[np.uint8]:
        bits = np.zeros(ms[0].shape, dtype=np.uint8)
        for i, m in enumerate(ms):
            bits |= m.astype(np.uint8) << np.uint8(i)
        return bits

    if masks[0].size == 0:
        return kernel(*masks)
    out: NDArray[np.uint8] = blockwise(kernel, *masks, dtypes=(np.uint8,))
    return out


#: the order in which an undefined sample with several reasons is counted under one: the
#: hole in the stamps first (the sample's time is the hole's), then its inputs (missing),
#: the operating point (low_speed: no slip angles), straight running (no_slip: ε_n is
#: 0/0, before no_moment: ε_d is 0/0), overflow (only where no other holds) and last
#: uncertain (only where a verdict was made)
PRIMARY_REASONS = ("gap", "missing", "low_speed", "no_slip", "no_moment", "overflow", "uncertain")


def _primary_table() -> NDArray[np.intp]:
    """Reason byte (:func:`reason_bits`) → index in :data:`PRIMARY_REASONS` of its
    primary reason; :data:`NO_REASON` for 0."""
    table = np.full(256, len(PRIMARY_REASONS), dtype=np.intp)
    for byte in range(1, 256):
        for i, name in enumerate(PRIMARY_REASONS):
            if byte >> UNDEFINED_REASONS.index(name) & 1:
                table[byte] = i
                break
    return table


_PRIMARY = _primary_table()
NO_REASON = len(PRIMARY_REASONS)


def primary_counts(bits: NDArray[np.uint8]) -> dict[str, int]:
    """Undefined samples by primary reason (:data:`PRIMARY_REASONS`): each counted once.

    ``bits`` (:func:`reason_bits`) are zero exactly where a sample has a state (the
    reasons of a bridged one cleared), so a histogram of the bytes, block by block,
    folded through :data:`_PRIMARY` (256 entries) counts the undefined samples: no
    per-sample table of reasons, no mask.
    """
    hist = np.zeros(256, dtype=np.int64)
    for lo in range(0, bits.size, BLOCK):
        hist += np.bincount(bits[lo : lo + BLOCK], minlength=256)
    per = np.bincount(_PRIMARY, weights=hist, minlength=NO_REASON + 1)
    return {name: int(per[i]) for i, name in enumerate(PRIMARY_REASONS)}


#: reasons that only say a verdict is within the noise or at a zero crossing of the
#: yaw moment or the slip sum: a short run of them may be bridged by the state around it
TRANSIENT_BITS = sum(1 << UNDEFINED_REASONS.index(k) for k in ("no_slip", "no_moment", "uncertain"))


def state_codes(q_s: F64) -> NDArray[np.int8]:
    """Q_s (with NaN for undefined) → state codes."""

    def kernel(q: F64) -> NDArray[np.int8]:
        codes = np.full(q.shape, UNDEFINED, dtype=np.int8)
        codes[q == -1] = UNDER
        codes[q == 0] = NEUTRAL
        codes[q == 1] = OVER
        return codes

    if q_s.ndim != 1 or q_s.size == 0:
        return kernel(q_s)
    out: NDArray[np.int8] = blockwise(kernel, q_s, dtypes=(np.int8,))
    return out


def time_gaps(
    time: F64, max_gap_s: float | None, bridge_s: float = 0.0
) -> tuple[NDArray[np.bool_], float, list[str]]:
    """Samples followed by a hole in the time stamps, the threshold used and a warning.

    A step to the next stamp longer than ``max_gap_s`` is a gap — a logger
    pause, a clock jump, a dropped stretch. By default the threshold is the
    larger of :data:`~yawq.thresholds.GAP_MEDIAN_STEPS` median steps and
    ``bridge_s``, the hole the verdict bridges
    (:func:`yawq.thresholds.gap_bridge_s`: its time resolution, at most
    0.1 s), so that samples dropped here and there on an irregular log are no
    gaps while a real dropout is. Since a sample's state lasts until the next
    sample, the sample before a gap would be credited with the whole hole: it
    is ``undefined`` (reason ``gap``) instead, so the hole counts as undefined
    time.
    """
    n = time.size
    if n < 2:
        return np.zeros(n, dtype=bool), math.inf, []
    if max_gap_s is not None:
        limit, how = float(max_gap_s), "--max-gap"
    else:
        steps = thresholds.GAP_MEDIAN_STEPS * median_step(time)
        limit = max(steps, float(bridge_s))
        how = (
            f"{thresholds.GAP_MEDIAN_STEPS:g} median steps"
            if steps >= bridge_s
            else "the verdict's time resolution"
        )
    gap = np.zeros(n, dtype=bool)  # the last sample is never before a gap
    # time[i + 1] − time[i] > limit, block by block: no full-length array of steps
    blockwise(lambda t1, t0: t1 - t0 > limit, time[1:], time[:-1], out=(gap[:-1],))
    if not gap.any():
        return gap, limit, []
    where = np.flatnonzero(gap)
    steps_at = time[where + 1] - time[where]  # the gaps' own steps
    worst = int(where[np.argmax(steps_at)])
    warning = (
        f"{where.size} gap(s) in the time stamps longer than {limit:.4g} s ({how}), "
        f"{float(steps_at.sum()):.3f} s in all, the longest "
        f"{float(time[worst + 1] - time[worst]):.3f} s after {float(time[worst]):.3f} s: "
        "counted as undefined (reason 'gap')"
    )
    return gap, limit, [warning]


def _starts_at_step(sig: Signals) -> bool:
    """True for a log that begins at a step: constant non-zero steer, yaw rate from ~0."""
    d, r = sig.get("steer"), sig.get("yaw_rate")
    if len(sig) < 10 or not (np.isfinite(d).all() and np.isfinite(r).all()):
        return False
    span = float(np.ptp(d))
    return bool(
        abs(d[0]) > 1e-3 and span <= 0.01 * abs(d[0]) and abs(r[0]) < 0.05 * np.max(np.abs(r))
    )


def _qs_bridged(codes: NDArray[np.int8], bits: NDArray[np.uint8]) -> tuple[F64, NDArray[np.bool_]]:
    """Q_s of the debounced codes, and where a state now covers a sample with a reason."""
    qs: F64 = np.where(codes == UNDEFINED, np.nan, codes.astype(np.float64))
    return qs, (codes != UNDEFINED) & (bits != 0)


def analyse(
    signals: Signals,
    vehicle: Vehicle,
    options: Options | None = None,
    progress: Progress | None = None,
) -> Result:
    """Compute the Mavros measures of one log (see ``docs/method.md``).

    Any finite or non-finite input is accepted: NaN / inf / overflowing
    samples become ``undefined`` (floating-point warnings are silenced, the
    masks say where values are unusable). A log needs at least two samples,
    else it has no duration to assess. ``progress`` is called with the name of
    each stage as it starts: ``conditioning``, ``measures``, ``segments``,
    ``events`` (:mod:`yawq.progress`).
    """
    opt = options or Options()
    if len(signals) < 2:
        n = len(signals)
        raise InputError(
            f"{'no samples' if n == 0 else 'only 1 sample'}: a log needs at least 2 samples "
            "to have a duration",
            signals.source,
        )
    with np.errstate(all="ignore"):
        return _analyse(signals, vehicle, opt, progress or quiet)


#: the low-pass's settling time, about 1 / cut-off (the order-2 Butterworth step
#: response is within 2 % after 0.96 / f_c), may be at most this share of the log
MAX_SETTLING_SHARE = 0.25


def check_lowpass(signals: Signals, lowpass_hz: float | None) -> None:
    """Refuse a given low-pass cut-off too low for the log: a filter that has not
    settled within a quarter of the log smooths the manoeuvre away (``--lowpass-hz
    0.01`` on a 3 s log made a strongly over-steering car 100 % neutral). The
    automatic cut-off (None) and 0 (no filter) are not checked here."""
    if not lowpass_hz:
        return
    t = signals.time
    duration = float(t[-1] - t[0])
    settle = 1.0 / lowpass_hz
    if settle > MAX_SETTLING_SHARE * duration:
        least = (
            rounded(1.0 / (MAX_SETTLING_SHARE * duration), up=True) if duration > 0 else math.inf
        )
        raise InputError(
            f"--lowpass-hz (analysis.lowpass_hz) {lowpass_hz:g} Hz is too low for this "
            f"{duration:.3f} s log: the filter needs about 1/f = {settle:.3g} s to settle, more "
            f"than a quarter of the log, and would smooth the manoeuvre away (use at least "
            f"{least:g} Hz, or 0 for no filter)",
            signals.source,
        )


def _conditioned(signals: Signals, vehicle: Vehicle, opt: Options) -> tuple[Signals, NoiseEstimate]:
    """The signals the measures take: conventions and derived channels, V estimated
    when it is not logged (or ``--estimate-v``, ``docs/method.md`` § 15), the noise
    estimated and the low-pass it calls for applied."""
    derived = derive(signals, vehicle, opt.convention)
    try:
        signals = with_lateral_velocity(
            derived, vehicle, force=opt.estimate_v, forces=opt.forces,
            derivative_window_s=opt.derivative_window_s, max_gap_s=opt.max_gap_s,
        )  # fmt: skip
    except InputError as e:  # a mapping mistake (a flipped a_y, a unit) often is why
        hints = plausibility.check(derived, vehicle, calibrate=False) if opt.plausibility else []
        if not hints:
            raise
        raise InputError(f"{hints[0]}; so {e.problem}", e.path) from e
    signals, noise = condition(signals, opt.lowpass_hz)
    signals.require(("steer", "u", "v", "yaw_rate"))
    return signals, noise


def _warnings(
    signals: Signals, forces: AxleForces, reasons: dict[str, Mask], undefined: Mask,
    gap_warning: list[str], review: plausibility.Review | None,
) -> list[str]:  # fmt: skip
    """What the analysis assumed or found wrong: the reader's and the gaps' warnings, a
    lone axle force, the plausibility review's, missing and overflowing samples."""
    warnings = list(signals.warnings) + gap_warning
    half = [c for c in ("fy_front", "fy_rear") if signals.has(c)]
    if len(half) == 1 and forces.method != "logged":
        other = "fy_rear" if half == ["fy_front"] else "fy_front"
        warnings.append(
            f"only {half[0]} is logged (no {other}): it is ignored and the axle forces come "
            f"from '{forces.method}'"
        )
    warnings += review.warnings if review is not None else []
    n_missing, n_overflow = int(reasons["missing"].sum()), int(reasons["overflow"].sum())
    if n_missing:
        warnings.append(f"{n_missing} sample(s) with missing or non-finite inputs are undefined")
    if n_overflow:
        warnings.append(
            f"{n_overflow} sample(s) are undefined because ε_d or ε_n overflowed "
            "(finite but absurdly large inputs: check units and scales)"
        )
    if undefined.all():
        warnings.append("no sample could be assessed: every sample is undefined")
    return warnings


def _classic(signals: Signals, vehicle: Vehicle, opt: Options) -> ClassicMetrics:
    """The classic metrics beside Mavros' (``docs/method.md`` § 8); a step at the log's
    start (a simulated step) is found when nothing else is declared."""
    from .metrics import assess_classic

    classic = assess_classic(signals, vehicle, opt.step_time)
    if classic.step is None and opt.step_time is None and _starts_at_step(signals):
        classic = assess_classic(signals, vehicle, float(signals.time[0]))
        classic.notes.append(
            "step steer at the log start: the steer is constant and the yaw rate starts "
            "from zero, as in a simulated step (declare another with --step-time)"
        )
    return classic


def _analyse(signals: Signals, vehicle: Vehicle, opt: Options, progress: Progress) -> Result:
    check_lowpass(signals, opt.lowpass_hz)
    progress("conditioning")
    signals, noise = _conditioned(signals, vehicle, opt)
    progress("measures")
    forces = axle_forces(signals, vehicle, opt.forces, opt.derivative_window_s)
    a, b = vehicle.a, vehicle.b
    steer, u, v, r = (signals.get(c) for c in ("steer", "u", "v", "yaw_rate"))
    th = thresholds.resolve(
        min_lateral_acc=opt.min_lateral_acc, min_moment=opt.min_moment, min_slip=opt.min_slip,
        min_segment_s=opt.min_segment_s, derivative_window_s=opt.derivative_window_s,
        vehicle=vehicle, noise=noise, signals=signals,
    )  # fmt: skip

    core = measures.evaluate(
        steer, u, v, r, forces.front, forces.rear, a, b,
        steer_rear=signals.channels.get("steer_rear"), epsilon=opt.epsilon,
        floor=opt.compare_floor, min_speed=opt.min_speed, min_slip=th.min_slip,
        min_moment=th.min_moment, q_min_eps_n=opt.q_min_eps_n, exact=opt.exact_kinematics,
    )  # fmt: skip
    bridge = thresholds.gap_bridge_s(th.min_segment_s, noise, signals)
    gap, gap_s, gap_warning = time_gaps(signals.time, opt.max_gap_s, bridge)
    ed, en, q, qs, reliable = core.eps_d, core.eps_n, core.q, core.q_s, core.q_reliable
    if gap.any():  # the sample before a hole would be credited with its length
        for arr in (ed, en, q, qs):
            arr[gap] = np.nan
        reliable[gap] = False
        core.undefined[gap] = True
    reasons = dict(core.reasons)
    reasons["gap"] = gap
    if opt.hysteresis > 0:
        qs = measures.q_s_hysteresis(ed, en, opt.epsilon, opt.hysteresis, opt.compare_floor)
    # the map's review first: the offsets it measures widen the tolerances they exceed
    review = plausibility.review(signals, vehicle) if opt.plausibility else None
    judged, widened_notes = vehicle, list[str]()
    if review is not None:
        judged, widened_notes = plausibility.widened(vehicle, review.offsets)
    # σ_D of the noise and what it does to the calls, in one pass (uncertainty.verdict)
    calls = verdict(signals, forces, judged, noise, opt.derivative_window_s, ed, en, qs,
                    opt.epsilon, thresholds.FIRM_K, opt.uncertain_k)  # fmt: skip
    uncertain = np.zeros(len(signals), dtype=bool)
    firm = None  # where a call stands beyond the noise, however short its run
    if calls is None:  # no noisy channel: every verdict stands
        conf = np.where(np.isnan(ed), np.nan, 1.0)  # ε_d, ε_n are NaN where undefined
    else:
        conf, firm, uncertain = calls
        if opt.uncertain_k > 0:
            np.copyto(qs, np.nan, where=uncertain)  # qs and reliable are this run's own
            reliable &= ~uncertain
    reasons["uncertain"] = uncertain
    progress("segments")
    bits = reason_bits(reasons)
    codes = state_codes(qs)
    bridged = np.zeros(codes.size, dtype=bool)
    if th.min_segment_s > 0:
        transient = bits & ~np.uint8(TRANSIENT_BITS) == 0  # within noise / a zero crossing
        called = codes != UNDEFINED
        codes = debounce(signals.time, codes, th.min_segment_s, transient, firm)
        # a brief call inside a stretch within the noise is not resolved: uncertain too
        uncalled = called & (codes == UNDEFINED)
        if uncalled.any():  # the masks, bits and reliable are ours
            uncertain |= uncalled
            reliable &= ~uncalled
            bits |= uncalled.astype(np.uint8) << np.uint8(UNDEFINED_REASONS.index("uncertain"))
        # qs is rewritten in place: it is ours
        blockwise(_qs_bridged, codes, bits, out=(qs, bridged))
        if bridged.any():  # a short transient hole taken by the state around it
            np.copyto(bits, np.uint8(0), where=bridged)  # bits and the masks are ours
            kept = ~bridged
            for m in reasons.values():
                m &= kept
    segs = find_segments(signals.time, codes)
    counts = primary_counts(bits)
    warnings = _warnings(signals, forces, reasons, core.undefined, gap_warning, review)
    classic = _classic(signals, vehicle, opt) if opt.classic else None
    progress("events")
    step_t = None
    if classic is not None and classic.step is not None:
        step_t = classic.step.info.t0
    with np.errstate(invalid="ignore"):
        ay = blockwise(lambda f, r: (f + r) / vehicle.mass, forces.front, forces.rear)
    evs = find_events(signals.time, ay, codes, q, reliable, opt.event_ay, step_t,
                      overwrite_ay=True)  # fmt: skip
    del ay  # its 8 bytes a sample free for what follows (segment ids)
    return Result(
        events=evs,
        classic=classic,
        signals=signals,
        vehicle=vehicle,
        options=opt,
        forces=forces,
        eps_d=ed,
        eps_n=en,
        q=q,
        q_s=qs,
        q_reliable=reliable,
        confidence=conf,
        state=codes,
        segment=segment_ids(codes),
        segments=segs,
        undefined_counts=counts,
        reason_bits=bits,
        bridged=bridged,
        thresholds=th,
        warnings=warnings,
        notes=(review.notes if review is not None else []) + widened_notes,
        gap_threshold_s=gap_s,
    )
