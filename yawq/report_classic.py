"""The classic metrics beside Mavros' in the summary: their JSON entry (``classic``,
every number with its unit in its key, the standards they follow) and the Markdown
lines of it, which are also what a summary read back from its JSON shows."""

from __future__ import annotations

from typing import Any

from .channels import G
from .metrics._common import DEG_PER_RAD, json_number
from .metrics.classic import ClassicMetrics, GradientReport
from .metrics.step import StepInfo, StepMetrics
from .metrics.understeer import GradientOptions

_STANDARDS = {
    "step": "ISO 7401:2011 step steer (t0 at 50 % steer; response time to 90 % "
    "of the steady-state yaw-rate change)",
    "understeer_gradient": "SAE J266 / ISO 4138: slope of δ − l·r/u against a_y",
}


def classic_json(c: ClassicMetrics) -> dict[str, Any]:
    """The summary's ``classic`` entry; every number carries its unit in its key."""
    return {
        "standards": dict(_STANDARDS),
        "step": None if c.step is None else _step_json(c.step.info, c.step.metrics),
        "understeer_gradient": None
        if c.understeer_gradient is None
        else _gradient_json(c.understeer_gradient),
        "vehicle_k_us_deg_per_g": c.vehicle_k_us_deg_per_g,
        "notes": c.notes,
    }


def _step_json(info: StepInfo, m: StepMetrics) -> dict[str, Any]:
    return {
        "detected": not info.declared,
        "declared": info.declared,
        "t0_s": json_number(info.t0),
        "steer_initial_rad": json_number(info.steer_initial),
        "steer_final_rad": json_number(info.steer_final),
        "steer_step_rad": json_number(info.steer_step),
        "steer_rise_time_s": json_number(info.rise_time),
        "response_time_s": json_number(m.response_time),
        "peak_response_time_s": json_number(m.peak_response_time),
        "overshoot_fraction": json_number(m.overshoot),
        "yaw_rate_gain_per_s": json_number(m.yaw_rate_gain),
        "yaw_rate_initial_rad_per_s": json_number(m.yaw_rate_initial),
        "yaw_rate_steady_rad_per_s": json_number(m.yaw_rate_steady),
        "yaw_rate_peak_rad_per_s": json_number(m.yaw_rate_peak),
        "steer_steady_rad": json_number(m.steer_steady),
        "speed_m_per_s": json_number(m.speed),
        "steady_window_s": [json_number(m.steady_window[0]), json_number(m.steady_window[1])],
        "settled": m.settled,
        "yaw_rate_noise_rad_per_s": json_number(m.yaw_rate_noise),
        "smoothing_s": json_number(m.smoothing_s),
        "notes": [*info.notes, *m.notes],
    }


def _thresholds(opts: GradientOptions) -> dict[str, float]:
    """The quasi-steady selection, units in the keys."""
    return {
        "min_speed_m_per_s": float(opts.min_speed),
        "min_ay_m_per_s2": float(opts.min_ay),
        "max_ay_m_per_s2": float(opts.max_ay),
        "max_yaw_acc_rad_per_s2": float(opts.max_yaw_acc),
        "max_ay_rate_m_per_s3": float(opts.max_ay_rate),
        "max_steer_rate_rad_per_s": float(opts.max_steer_rate),
        "deriv_window_s": float(opts.deriv_window_s),
        "min_steady_s": float(opts.min_steady_s),
    }


def _gradient_json(g: GradientReport) -> dict[str, Any]:
    ug, opts, logged_yaw_acc = g.gradient, g.options, g.logged_yaw_acc
    se = ug.k_std_err
    return {
        "k_us_deg_per_g": json_number(ug.k_deg_per_g),
        "k_us_rad_per_g": json_number(ug.k_rad_per_g),
        "k_us_rad_per_m_s2": json_number(ug.k),
        "k_us_std_err_deg_per_g": json_number(None if se is None else se * G * DEG_PER_RAD),
        "intercept_rad": json_number(ug.intercept),
        "r_squared": json_number(ug.r_squared),
        "samples": ug.samples,
        "ay_min_m_per_s2": json_number(ug.ay_min),
        "ay_max_m_per_s2": json_number(ug.ay_max),
        "ay_source": ug.ay_source,
        "thresholds": _thresholds(opts),
        "notes": [
            *ug.notes,
            "quasi-steady selection uses the logged yaw_acc"
            if logged_yaw_acc
            else "quasi-steady selection differentiates yaw_rate",
        ],
    }


def _n(x: Any, spec: str, scale: float = 1.0) -> str:
    """``x`` formatted with ``spec``, or ``n/a`` where a metric is null (not finite)."""
    return "n/a" if x is None else format(scale * x, spec)


def classic_lines(c: dict[str, Any] | None) -> list[str]:
    """Markdown lines for the ISO 7401 / understeer-gradient metrics (null values: n/a)."""
    if not c:
        return []
    out = ["", "Classic metrics:"]
    st = c.get("step")
    if st and st.get("response_time_s") is not None:
        out.append(
            f"- step steer at {_n(st['t0_s'], '.3f')} s ({_n(st['steer_step_rad'], '.4f')} rad): "
            f"yaw-rate response time {st['response_time_s']:.3f} s, "
            + (
                f"peak response time {st['peak_response_time_s']:.3f} s, "
                if st.get("peak_response_time_s") is not None
                else "no peak, "
            )
            + f"overshoot {_n(st['overshoot_fraction'], '.1f', 100.0)} %, "
            f"steady-state yaw-rate gain {_n(st['yaw_rate_gain_per_s'], '.3f')} 1/s (ISO 7401)"
        )
    elif st:
        out.append("- step steer found, but " + "; ".join(st.get("notes", [])[:2]))
    else:
        out.append("- no step steer found (declare one with --step-time)")
    ug = c.get("understeer_gradient")
    if ug:
        out.append(
            f"- understeer gradient {_n(ug['k_us_deg_per_g'], '.2f')} deg/g "
            f"(R² = {_n(ug['r_squared'], '.3f')}, {ug['samples']} quasi-steady samples, "
            f"a_y {_n(ug['ay_min_m_per_s2'], '.1f')}–{_n(ug['ay_max_m_per_s2'], '.1f')} m/s²)"
        )
    else:
        out.append("- no quasi-steady cornering for an understeer gradient")
    if c.get("vehicle_k_us_deg_per_g") is not None:
        out.append(f"- vehicle file K_us: {c['vehicle_k_us_deg_per_g']:.2f} deg/g")
    return out
