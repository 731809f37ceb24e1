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
from typing import Any

import numpy as np

from .arrays import F64
from .errors import InputError, UsageError
from .signals import Signals
from .vehicle import Vehicle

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
