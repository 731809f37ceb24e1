"""SAE J266 / ISO 4138 under-steer gradient from quasi-steady cornering.

SAE J266 and ISO 4138 (steady-state circular driving behaviour): the
under-steer gradient is the slope of ``δ − l·r/u`` (steer angle in excess of
the kinematic, Ackermann, steer) against lateral acceleration, over
quasi-steady samples (``docs/method.md`` § 8). For the linear bicycle model
(``yawq.sim``) the steady state obeys exactly

    δ − l·r/u = K_us·a_y/g,

with ``K_us = (m·g/l)·(b/C_f − a/C_r)`` in rad per g (``docs/method.md``
§ 4, the paper's eq. 13, :attr:`yawq.vehicle.Vehicle.k_us`).

:func:`fit_understeer_gradient` takes the settings as one
:class:`GradientOptions`; :func:`understeer_gradient` is the
keyword-argument form.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import F64
from ..channels import G
from ..filters import derivative, uniform_step
from ._common import DEG_PER_RAD, as_f64
from .step import STEP_RTOL

#: below this a_y span [m/s²] the intercept is not identifiable
MIN_AY_SPAN = 0.5


@dataclass(frozen=True)
class GradientOptions:
    """Settings of the under-steer gradient's quasi-steady selection and fit.

    Attributes
    ----------
    min_speed : float
        Slowest forward speed used [m/s] (below it l·r/u is dominated by
        speed and yaw-rate sensor errors).
    min_ay, max_ay : float
        Range of |a_y| used [m/s²] (below, sensor offsets dominate
        δ − l·r/u; above, passenger-car tyres leave their linear range,
        where the gradient is a constant).
    max_yaw_acc : float
        Largest |ṙ| [rad/s²] (0.05 rad/s² ≈ 2.9 °/s²).
    max_ay_rate : float
        Largest |ȧ_y| [m/s³].
    max_steer_rate : float
        Largest |δ̇| [rad/s].
    deriv_window_s : float
        Window of the quadratic Savitzky-Golay derivatives [s].
    min_samples : int
        Fewest quasi-steady samples for a fit.
    min_steady_s : float
        Quasi-steady runs shorter than this [s] are transients passing
        through a stationary point (e.g. the peaks of a sine), not steady
        cornering, and are left out.
    intercept : bool or None
        Fit with (True) or without (False) an intercept; None automatic.
    yaw_acc_term : bool
        Add ṙ as a regressor (transient correction, see
        :func:`fit_understeer_gradient`).
    """

    min_speed: float = 5.0
    min_ay: float = 0.5
    max_ay: float = 4.0
    max_yaw_acc: float = 0.05
    max_ay_rate: float = 0.5
    max_steer_rate: float = 0.02
    deriv_window_s: float = 0.25
    min_samples: int = 20
    min_steady_s: float = 0.5
    intercept: bool | None = None
    yaw_acc_term: bool = False


@dataclass(frozen=True)
class UndersteerGradient:
    """Least-squares under-steer gradient over quasi-steady samples.

    Fit: ``δ − l·r/u = k·a_y + c``.

    Attributes
    ----------
    k : float
        Under-steer gradient [rad per (m/s²)]; > 0 under-steer.
    intercept : float or None
        c [rad] (steer / yaw-rate offsets and ramp lag); None when the fit was
        made through the origin.
    k_std_err : float or None
        Standard error of k [rad per (m/s²)]; None with fewer than 3 samples
        or a degenerate fit.
    r_squared : float or None
        Coefficient of determination; None when δ − l·r/u does not vary
        (e.g. a neutral vehicle: the fit is then a constant, R² is 0/0).
    samples : int
        Number of samples used.
    ay_min, ay_max : float
        Range of a_y used [m/s²] (signed).
    ay_source : str
        ``"ay"`` (logged lateral acceleration) or ``"u*yaw_rate"``.
    notes : list of str
        Assumptions made.
    """

    k: float
    intercept: float | None
    k_std_err: float | None
    r_squared: float | None
    samples: int
    ay_min: float
    ay_max: float
    ay_source: str
    notes: list[str] = field(default_factory=list)

    @property
    def k_rad_per_g(self) -> float:
        """K_us [rad per g]."""
        return self.k * G

    @property
    def k_deg_per_g(self) -> float:
        """K_us [deg per g]."""
        return self.k * G * DEG_PER_RAD


@dataclass(frozen=True)
class GradientFit:
    """The outcome of :func:`fit_understeer_gradient`: the gradient, or why there is none.

    Attributes
    ----------
    gradient : UndersteerGradient or None
        None when too few samples are quasi-steady.
    reason : str or None
        Why ``gradient`` is None; None otherwise.
    """

    gradient: UndersteerGradient | None
    reason: str | None = None


def _held(t: F64, sel: NDArray[np.bool_], min_s: float) -> NDArray[np.bool_]:
    """``sel`` without its runs of True shorter than ``min_s`` seconds (vectorised)."""
    if not sel.any():
        return sel
    edges = np.diff(np.concatenate(([0], sel.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    keep = t[ends] - t[starts] >= min_s
    marks = np.zeros(sel.size + 1, dtype=np.int64)
    np.add.at(marks, starts[keep], 1)
    np.add.at(marks, ends[keep] + 1, -1)
    held: NDArray[np.bool_] = np.cumsum(marks[:-1]) > 0
    return held


def _rate(t: F64, y: F64, window_s: float, dt: float | None) -> F64:
    """dy/dt for the quasi-steady selection: a quadratic Savitzky-Golay
    derivative over ``window_s`` where the step ``dt`` is uniform (None: not),
    else central differences (:func:`yawq.filters.derivative`, ``fallback="gradient"``)."""
    return derivative(t, y, window_s, 2, fallback="gradient", rtol=STEP_RTOL, dt=dt or False)


def fit_understeer_gradient(
    steer: ArrayLike,
    yaw_rate: ArrayLike,
    speed: ArrayLike,
    ay: ArrayLike | None,
    wheelbase: float,
    options: GradientOptions | None = None,
    *,
    time: ArrayLike | None = None,
    yaw_acc: ArrayLike | None = None,
) -> GradientFit:
    """Under-steer gradient K_us from quasi-steady cornering samples.

    In steady cornering (small angles) δ = l·r/u + K_us·a_y/g: the steer in
    excess of the kinematic (Ackermann) steer l·r/u grows with lateral
    acceleration at the under-steer gradient (SAE J266, ISO 4138). For the
    linear bicycle model the relation is exact in steady state. This
    function fits ``δ − l·r/u = k·a_y + c`` by least squares over the samples
    that are quasi-steady (the thresholds are :class:`GradientOptions`):

    - u ≥ ``min_speed`` = 5 m/s;
    - ``min_ay`` = 0.5 m/s² ≤ |a_y| ≤ ``max_ay`` = 4 m/s²;
    - |ṙ| ≤ ``max_yaw_acc`` = 0.05 rad/s², |ȧ_y| ≤ ``max_ay_rate`` =
      0.5 m/s³ and |δ̇| ≤ ``max_steer_rate`` = 0.02 rad/s: the derivatives
      (quadratic Savitzky-Golay over ``deriv_window_s`` = 0.25 s on a
      uniform grid, central differences otherwise) are small, so transient
      terms are small. A slow ramp steer (ISO 4138's quasi-steady method)
      passes;
    - held for at least ``min_steady_s`` = 0.5 s.

    With ``intercept=None`` (automatic) the fit has an intercept c, which
    absorbs steer and yaw-rate sensor offsets and, on a slow ramp, the lag of
    the response (δ − l·r/u and a_y both lag the ramp; with an intercept the
    slope is still exact for a linear vehicle); when the selected a_y span
    is narrower than 0.5 m/s² (e.g. one steady state of a step log) the
    intercept is not identifiable and the fit goes through the origin.

    Transient correction (``yaw_acc_term=True``, not part of SAE J266): with
    the axle forces from a_y and ṙ (``docs/method.md`` § 3) and linear tyres,
    δ − l·r/u = α_f − α_r = K_us·a_y/g + (I_zz/l)·(1/C_f + 1/C_r)·ṙ exactly,
    at every instant. Adding ṙ as a regressor therefore removes the lag bias
    of quasi-steady samples (e.g. a slow ramp followed by a hold); its
    coefficient is not reported. It needs a_y (not u·r) and ṙ that varies
    over the selection (otherwise it is collinear with the intercept).

    Parameters
    ----------
    steer : array_like
        Road-wheel steer angle δ [rad].
    yaw_rate : array_like
        r [rad/s].
    speed : array_like
        Forward speed u [m/s].
    ay : array_like or None
        Lateral acceleration a_y [m/s²]; None: u·r is used (equal to a_y in
        steady state, and the quasi-steady selection keeps v̇ small).
    wheelbase : float
        l [m].
    options : GradientOptions, optional
        The selection thresholds and fit settings.
    time : array_like, optional
        Time [s]; needed unless ``yaw_acc`` is given (then the steer-rate and
        a_y-rate checks and the hold are skipped without ``time``).
    yaw_acc : array_like, optional
        Logged yaw acceleration [rad/s²] to use instead of differentiating r.

    Returns
    -------
    GradientFit
        ``gradient`` None, with the ``reason``, when fewer than ``min_samples`` samples
        qualify. ``k`` is in rad per (m/s²); ``k_rad_per_g`` and ``k_deg_per_g`` convert.
    """
    opts = options or GradientOptions()
    d, r, u = as_f64(steer), as_f64(yaw_rate), as_f64(speed)
    notes: list[str] = []
    if ay is None:
        a, source = u * r, "u*yaw_rate"
        notes.append("no lateral acceleration channel: a_y = u·r (exact in steady state only)")
    else:
        a, source = as_f64(ay), "ay"
    if time is None and yaw_acc is None:
        raise ValueError("understeer_gradient needs time or yaw_acc to select quasi-steady samples")
    t = None if time is None else as_f64(time)
    dt = None if t is None else uniform_step(t, STEP_RTOL)  # once for the three derivatives
    rdot = None if yaw_acc is None else as_f64(yaw_acc)
    if rdot is None and t is None:  # pragma: no cover - checked above
        raise ValueError("understeer_gradient needs time or yaw_acc")
    sel, rdot = _quasi_steady(t, dt, d, r, u, a, rdot, opts)
    n = int(sel.sum())
    if n < opts.min_samples:
        return GradientFit(
            None,
            f"under-steer gradient: {n} quasi-steady sample(s) (|a_y| {opts.min_ay:g}-"
            f"{opts.max_ay:g} m/s², |ṙ| ≤ {opts.max_yaw_acc:g} rad/s², u ≥ {opts.min_speed:g} "
            f"m/s, held ≥ {opts.min_steady_s:g} s), fewer than {opts.min_samples}",
        )
    assert rdot is not None  # computed: some samples passed every test
    x = a[sel]
    yv = d[sel] - wheelbase * r[sel] / u[sel]
    return GradientFit(_least_squares(x, yv, rdot[sel], opts, source, notes))


def _quasi_steady(
    t: F64 | None,
    dt: float | None,
    d: F64,
    r: F64,
    u: F64,
    a: F64,
    rdot: F64 | None,
    opts: GradientOptions,
) -> tuple[NDArray[np.bool_], F64 | None]:
    """The quasi-steady samples (see :func:`fit_understeer_gradient`) and ṙ
    (``rdot``, or the derivative of r when it is None and was needed); ``dt``
    the uniform step of ``t`` (None: not uniform); without ``t`` the steer-rate
    and a_y-rate checks and the hold are skipped.

    The cheap tests come first and each derivative is computed only while some
    run of the samples still passing could last ``min_steady_s``: a run of the
    final selection lies within a run of every earlier one, so once no run is
    long enough none will be (on a uniform time base, where run durations grow
    with the runs). A log without quasi-steady cornering costs a few
    comparisons, not three Savitzky-Golay derivatives."""
    hold = t is not None and opts.min_steady_s > 0
    # a run's duration only bounds those of the runs within it on an increasing time base
    prune = hold and dt is not None

    def hopeless(sel: NDArray[np.bool_]) -> bool:
        if not sel.any():
            return True
        return prune and t is not None and not _held(t, sel, opts.min_steady_s).any()

    with np.errstate(invalid="ignore"):
        sel: NDArray[np.bool_] = (
            (u >= opts.min_speed)
            & (np.abs(a) >= opts.min_ay)
            & (np.abs(a) <= opts.max_ay)
            & np.isfinite(d)
            & np.isfinite(r)
        )
        steps: list[Callable[[], NDArray[np.bool_]]] = []
        if t is not None:
            steps += [
                lambda: np.abs(_rate(t, d, opts.deriv_window_s, dt)) <= opts.max_steer_rate,
                lambda: np.abs(_rate(t, a, opts.deriv_window_s, dt)) <= opts.max_ay_rate,
            ]
        if rdot is None:
            assert t is not None
            if not hopeless(sel):
                rdot = _rate(t, r, opts.deriv_window_s, dt)
        if rdot is not None:
            sel &= np.abs(rdot) <= opts.max_yaw_acc
        for test in steps:
            if hopeless(sel):
                return np.zeros(sel.shape, dtype=bool), rdot
            sel &= test()
        if hold:
            assert t is not None
            sel = _held(t, sel, opts.min_steady_s)
    return sel, rdot


def _least_squares(
    x: F64, yv: F64, rdot: F64, opts: GradientOptions, source: str, notes: list[str]
) -> UndersteerGradient:
    """Fit ``yv = k·x (+ c) (+ e·rdot)`` by least squares; ``notes`` so far
    are carried into the result, with what the fit adds."""
    n = x.size
    notes = list(notes)
    span = float(x.max() - x.min())
    use_icpt = opts.intercept if opts.intercept is not None else span >= MIN_AY_SPAN
    if opts.intercept is None and not use_icpt:
        notes.append(
            f"a_y range {span:.3g} m/s² is narrower than {MIN_AY_SPAN:g} m/s²: fitted through "
            "the origin (assumes no steer or yaw-rate offsets)"
        )
    cols = [x, np.ones_like(x)] if use_icpt else [x]
    if opts.yaw_acc_term:
        cols.append(rdot)
        notes.append("fit includes a yaw-acceleration term (transient correction)")
    X = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(X, yv, rcond=None)
    fit = X @ coef
    ss_res = float(np.sum((yv - fit) ** 2))
    centre = yv.mean() if use_icpt else 0.0
    ss_tot = float(np.sum((yv - centre) ** 2))
    # R² is 0/0 when δ − l·r/u does not vary (neutral vehicle); 1e-7 rad (6e-6°) is
    # far below any steer sensor's resolution
    r2 = 1.0 - ss_res / ss_tot if ss_tot > n * 1e-14 else None
    if r2 is None:
        notes.append("δ − l·r/u is constant (a neutral vehicle): R² undefined")
    dof = n - X.shape[1]
    try:
        cov = np.linalg.inv(X.T @ X) * (ss_res / dof) if dof > 0 else None
    except np.linalg.LinAlgError:
        cov = None
    std_err = math.sqrt(cov[0, 0]) if cov is not None and cov[0, 0] >= 0 else None
    return UndersteerGradient(
        k=float(coef[0]),
        intercept=float(coef[1]) if use_icpt else None,
        k_std_err=std_err,
        r_squared=r2,
        samples=n,
        ay_min=float(x.min()),
        ay_max=float(x.max()),
        ay_source=source,
        notes=notes,
    )
