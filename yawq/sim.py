"""The linear bicycle model, eqs. (2)-(5), at constant forward speed U.

States V (lateral velocity) and r (yaw rate)::

    m·(V̇ + U·r) = F_yf + F_yr,       I_zz·ṙ = a·F_yf − b·F_yr
    F_yf = C_f·(δ − (V + a·r)/U),    F_yr = C_r·(δ_r − (V − b·r)/U)

integrated by exact discretisation of the linear system (matrix exponential):
exact for a step (zero-order hold) and for piecewise-linear steer between
samples (first-order hold: ramps, user traces; sines to O(dt²)). The
recursion runs per eigen-mode through ``scipy.signal.lfilter``, so it is
vectorised like the rest of the data path.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np

from .arrays import F64
from .channels import G
from .errors import InputError, UsageError
from .signals import Signals
from .vehicle import Tolerances, Vehicle

STEER_KINDS = ("step", "ramp", "sine", "trace")


@dataclass(frozen=True)
class Manoeuvre:
    """A constant-speed steer manoeuvre."""

    speed: float = 10.0  # m/s
    steer: str = "step"  # step | ramp | sine | trace
    amplitude: float = 0.02  # rad
    duration: float = 3.0  # s
    rate: float = 1000.0  # Hz, output sample rate
    frequency: float = 0.5  # Hz (sine)
    ramp_time: float = 0.5  # s (ramp: time to reach the amplitude)
    rear_ratio: float = 0.0  # δ_r = rear_ratio·δ (0: front steer only, as in the paper)

    def to_dict(self) -> dict[str, float | str]:
        """JSON form."""
        return asdict(self)


def state_matrices(vehicle: Vehicle, speed: float) -> tuple[F64, F64]:
    """Continuous A (2×2) and B (2×2: columns δ, δ_r) of ẋ = A·x + B·[δ, δ_r], x = [V, r]."""
    if vehicle.cf is None or vehicle.cr is None:
        raise UsageError("simulation needs the vehicle's cf and cr (cornering stiffnesses)")
    m, izz, a, b = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b
    cf, cr, u = vehicle.cf, vehicle.cr, speed
    A = np.array(
        [
            [-(cf + cr) / (m * u), -(a * cf - b * cr) / (m * u) - u],
            [-(a * cf - b * cr) / (izz * u), -(a * a * cf + b * b * cr) / (izz * u)],
        ]
    )
    B = np.array([[cf / m, cr / m], [a * cf / izz, -b * cr / izz]])
    return A, B


def steer_trace(man: Manoeuvre, t: F64) -> F64:
    """δ(t) [rad] for the built-in manoeuvres."""
    if man.steer == "step":
        return np.full_like(t, man.amplitude)
    if man.steer == "ramp":
        return man.amplitude * np.clip(t / man.ramp_time, 0.0, 1.0)
    if man.steer == "sine":
        return man.amplitude * np.sin(2 * np.pi * man.frequency * t)
    raise UsageError(f"unknown steer input '{man.steer}' (use {', '.join(STEER_KINDS)})")


def _lfilter() -> Any:
    from scipy.signal import lfilter  # lazy: scipy.signal costs ~0.9 s to import

    return lfilter


def _propagate(phi: F64, w: F64) -> F64:
    """x[k+1] = Φ·x[k] + w[k], x[0] = 0, for all k at once (modal lfilter)."""
    lam, P = np.linalg.eig(phi)
    n = w.shape[0] + 1
    if np.linalg.cond(P) > 1e8:  # (nearly) defective Φ: no stable modal form
        x = np.zeros((n, 2))
        for k in range(n - 1):  # pragma: no cover - a measure-zero set of vehicles
            x[k + 1] = phi @ x[k] + w[k]
        return x
    wz = np.linalg.solve(P, w.T.astype(complex))  # modal inputs, shape (2, n-1)
    z = np.zeros((2, n), dtype=complex)
    for i in range(2):  # two modes, each a first-order recursion in C
        z[i, 1:] = _lfilter()([1.0], [1.0, -lam[i]], wz[i])
    states: F64 = (P @ z).real.T
    return states


def simulate(
    vehicle: Vehicle, man: Manoeuvre, steer: F64 | None = None, source: str = "<simulated>"
) -> Signals:
    """Simulate ``man`` and return canonical channels (plus ay, yaw_acc).

    ``steer`` (rad, one value per output sample) replaces the built-in
    manoeuvre when given (``man.steer == "trace"``).
    """
    for name in ("speed", "duration", "rate"):
        if not getattr(man, name) > 0:
            raise UsageError(f"--{name} must be positive")
    n = round(man.duration * man.rate) + 1
    if n > 200_000_000:
        raise UsageError("duration × rate is too large (more than 2e8 samples)")
    dt = 1.0 / man.rate
    t = np.arange(n, dtype=np.float64) * dt
    if steer is None:
        delta = steer_trace(man, t)
    else:
        if steer.shape != t.shape:
            raise InputError("steer trace does not match the simulation time base")
        delta = np.asarray(steer, dtype=np.float64)
    delta_r = man.rear_ratio * delta
    inputs = np.stack([delta, delta_r], axis=1)  # (n, 2)

    A, B = state_matrices(vehicle, man.speed)
    M = np.zeros((6, 6))
    M[:2, :2], M[:2, 2:4], M[2:4, 4:6] = A * dt, B * dt, np.eye(2)
    from scipy.linalg import expm

    E = expm(M)
    phi, g0, g1 = E[:2, :2], E[:2, 2:4], E[:2, 4:6]
    if man.steer == "step":  # zero-order hold: exact for a step at t = 0
        w = inputs[:-1] @ g0.T
    else:  # first-order hold: exact for piecewise-linear input
        w = inputs[:-1] @ (g0 - g1).T + inputs[1:] @ g1.T
    x = _propagate(phi, w)
    V, r = x[:, 0], x[:, 1]

    u = man.speed
    cf, cr, a, b = vehicle.cf, vehicle.cr, vehicle.a, vehicle.b
    assert cf is not None and cr is not None
    fyf = cf * (delta - (V + a * r) / u)
    fyr = cr * (delta_r - (V - b * r) / u)
    ay = (fyf + fyr) / vehicle.mass  # = V̇ + U·r
    yaw_acc = (a * fyf - b * fyr) / vehicle.yaw_inertia
    channels = {
        "steer": delta,
        "u": np.full(n, u),
        "v": V,
        "yaw_rate": r,
        "fy_front": fyf,
        "fy_rear": fyr,
        "ay": ay,
        "yaw_acc": yaw_acc,
    }
    if man.rear_ratio:
        channels["steer_rear"] = delta_r
    return Signals(
        time=t,
        channels=channels,
        source=source,
        provenance={"simulated": man.to_dict()},
    )


# ---------------------------------------------------------------------------
# Random test-car drives: variable speed, random cornering, logged with noise


def simulate_varying_speed(
    vehicle: Vehicle,
    time: F64,
    speed: F64,
    steer: F64,
    steer_rear: F64 | None = None,
    source: str = "<simulated>",
) -> Signals:
    """The bicycle model of :func:`simulate` driven at a prescribed speed U(t).

    The lateral equations are those of the module docstring with U = U(t)
    (the longitudinal motion is prescribed, not modelled), so the model is
    linear time-varying in x = [V, r]. Each step k → k+1 is discretised
    exactly (matrix exponential, first-order hold on the steer) with U
    frozen at the step's mid value (U_k + U_{k+1})/2: the error is of order
    dt·U̇ relative per step, negligible for a speed varying over seconds. A
    constant speed gives :func:`simulate`'s result to rounding.

    The recursion x[k+1] = Φ_k·x[k] + w_k has a different Φ_k at every step,
    so the modal ``lfilter`` of :func:`simulate` does not apply; it is solved
    by a parallel prefix scan over the affine maps (Φ_k, w_k), log2(n)
    vectorised passes, no per-sample Python loop. x[0] = 0 (start from
    straight running). Returns the channels of :func:`simulate` (``u`` is
    U(t); ``ay`` = V̇ + U·r = (F_yf + F_yr)/m; ``yaw_acc`` = ṙ).
    """
    if vehicle.cf is None or vehicle.cr is None:
        raise UsageError("simulation needs the vehicle's cf and cr (cornering stiffnesses)")
    t = np.asarray(time, dtype=np.float64)
    u = np.asarray(speed, dtype=np.float64)
    delta = np.asarray(steer, dtype=np.float64)
    delta_r = np.zeros_like(delta) if steer_rear is None else np.asarray(steer_rear, np.float64)
    n = t.size
    if n < 2 or u.shape != t.shape or delta.shape != t.shape or delta_r.shape != t.shape:
        raise InputError("time, speed and steer must be arrays of one length (>= 2)")
    dt = np.diff(t)
    if not (np.all(dt > 0) and np.all(u > 0)):
        raise UsageError("time must increase strictly and the speed must be positive")
    m, izz, a, b = vehicle.mass, vehicle.yaw_inertia, vehicle.a, vehicle.b
    cf, cr = vehicle.cf, vehicle.cr
    um = 0.5 * (u[1:] + u[:-1])  # U frozen at the mid value of each step
    M = np.zeros((n - 1, 6, 6))
    M[:, 0, 0] = -(cf + cr) / (m * um)
    M[:, 0, 1] = -(a * cf - b * cr) / (m * um) - um
    M[:, 1, 0] = -(a * cf - b * cr) / (izz * um)
    M[:, 1, 1] = -(a * a * cf + b * b * cr) / (izz * um)
    M[:, :2, 2:4] = np.array([[cf / m, cr / m], [a * cf / izz, -b * cr / izz]])
    M[:, 2, 4] = M[:, 3, 5] = 1.0
    M[:, :4, :] *= dt[:, None, None]  # [[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]
    M[:, 2:4, 4:6] /= dt[:, None, None]
    from scipy.linalg import expm

    E = expm(M)  # batched over the steps
    phi, g0, g1 = E[:, :2, :2], E[:, :2, 2:4], E[:, :2, 4:6]
    inputs = np.stack([delta, delta_r], axis=1)
    w = np.einsum("kij,kj->ki", g0 - g1, inputs[:-1]) + np.einsum("kij,kj->ki", g1, inputs[1:])
    x = np.zeros((n, 2))
    x[1:] = _scan_affine(phi, w)
    V, r = x[:, 0], x[:, 1]
    fyf = cf * (delta - (V + a * r) / u)
    fyr = cr * (delta_r - (V - b * r) / u)
    channels = {
        "steer": delta,
        "u": u,
        "v": V,
        "yaw_rate": r,
        "fy_front": fyf,
        "fy_rear": fyr,
        "ay": (fyf + fyr) / m,
        "yaw_acc": (a * fyf - b * fyr) / izz,
    }
    if steer_rear is not None:
        channels["steer_rear"] = delta_r
    return Signals(time=t, channels=channels, source=source)


def _scan_affine(phi: F64, w: F64) -> F64:
    """x[k+1] = Φ_k·x[k] + w_k from x[0] = 0, all k (Hillis-Steele prefix scan).

    After the pass with offset d, (Φ[k], w[k]) is the composition of the maps
    k−2d+1 … k; the state after step k is w[k] once d ≥ k+1. Products of a
    stable Φ over long spans underflow; they are flushed to 0 (no subnormal
    arithmetic), which changes nothing at double precision.
    """
    p, c = phi.copy(), w.copy()
    d = 1
    while d < c.shape[0]:
        c[d:] = np.einsum("kij,kj->ki", p[d:], c[:-d]) + c[d:]
        p[d:] = p[d:] @ p[:-d]
        p[np.abs(p) < 1e-200] = 0.0
        d *= 2
    return c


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
        steer's zero, 0.03° (5e-4 rad) of side-slip for an INS without a bias, and
        I_zz to 5 % (the simulation knows it)."""
        return Tolerances(
            steer_offset=self.steer_quantum, yaw_rate_bias=2.0 * self.yaw_rate_bias,
            sideslip=5e-4 if self.v else 0.0, ay_bias=2.0 * self.ay_bias,
            yaw_inertia=0.05 if any(asdict(self).values()) else 0.0,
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
