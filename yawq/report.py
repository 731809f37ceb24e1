"""Summaries of a :class:`~yawq.pipeline.Result`: the JSON object and the
short Markdown text an engineer reads."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import __version__
from .errors import display_path, display_text
from .measures import STATES
from .pipeline import Result
from .segments import longest

SCHEMA_VERSION = 1


def settings(result: Result) -> dict[str, Any]:
    """Every choice that changed the result (for JSON and Parquet metadata)."""
    sig = result.signals
    return {
        "yawq_version": __version__,
        "file": sig.source,
        "vehicle": result.vehicle.to_dict(),
        "epsilon": result.options.epsilon,
        "options": result.options.to_dict(),
        "option_units": dict(result.options.UNITS),
        "forces": {"method": result.forces.method, **result.forces.details},
        "time_origin_s": sig.time_origin,
        "provenance": sig.provenance,
    }


def summary(result: Result) -> dict[str, Any]:
    """The summary JSON object (times in s)."""
    sig = result.signals
    tot = result.totals_s
    duration = result.duration_s
    defined = duration - tot["undefined"]
    best = longest(result.segments)
    n = len(sig)
    return {
        "schema": SCHEMA_VERSION,
        **settings(result),
        "samples": n,
        "duration_s": duration,
        "defined_s": defined,
        "totals_s": tot,
        "fractions_of_defined": {
            s: (tot[s] / defined if defined > 0 else None) for s in ("under", "neutral", "over")
        },
        "longest_s": {s: (None if seg is None else seg.to_dict()) for s, seg in best.items()},
        "undefined_samples": result.undefined_counts,
        "undefined_samples_total": result.n_undefined,
        "q_unreliable_samples": n - result.n_undefined - int(np.count_nonzero(result.q_reliable)),
        "classic": result.classic,
        "segments": [s.to_dict() for s in result.segments],
        "warnings": result.warnings,
    }


def _fmt_s(x: float) -> str:
    return f"{x:.3f} s"


def markdown(s: dict[str, Any]) -> str:
    """A short human summary (from the summary dict): totals per state, the
    longest segment of each, criteria results and warnings."""
    v = s["vehicle"]
    lines = [
        f"# yawq summary: {display_path(s['file'])}",
        "",
        f"- vehicle: {v.get('name') or 'unnamed'} (m = {v['mass']:g} kg, "
        f"I_zz = {v['yaw_inertia']:g} kg m², a = {v['a']:g} m, b = {v['b']:g} m)",
        f"- duration: {_fmt_s(s['duration_s'])}, {s['samples']} samples, "
        f"ε = {s['epsilon']:g}, axle forces: {s['forces']['method']}",
        "",
        "| state | total | share of defined time | longest segment | when |",
        "|---|---|---|---|---|",
    ]
    for state in STATES:
        total = s["totals_s"][state]
        frac = s["fractions_of_defined"].get(state)
        share = "" if frac is None else f"{100 * frac:.1f} %"
        seg = s["longest_s"][state]
        if seg is None:
            lines.append(f"| {state} | {_fmt_s(total)} | {share} | – | – |")
        else:
            lines.append(
                f"| {state} | {_fmt_s(total)} | {share} | {_fmt_s(seg['duration_s'])} | "
                f"{seg['start_s']:.3f}–{seg['end_s']:.3f} s |"
            )
    lines += ["", f"{len(s['segments'])} segment(s)."]
    lines += _classic_lines(s.get("classic"))
    checks = s.get("checks")
    if checks:
        lines += ["", "Criteria:"]
        lines += [
            f"- {'PASS' if c['passed'] else 'FAIL'} {display_text(c['message'])}" for c in checks
        ]
    if s["warnings"]:
        lines += ["", "Warnings:", *(f"- {display_text(w)}" for w in s["warnings"])]
    return "\n".join(lines) + "\n"


def combined_table(reports: list[Any]) -> str:
    """One Markdown row per log: duration, time and share per state, longest
    over / under segment, and the verdict."""
    head = (
        "| log | duration s | under s (%) | neutral s (%) | over s (%) | undefined s "
        "| longest over s | longest under s | result |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for rep in reports:
        s = rep.summary
        if s is None:
            lines.append(f"| {_cell(rep.path)} | | | | | | | | ERROR |")
            continue
        tot, frac, best = s["totals_s"], s["fractions_of_defined"], s["longest_s"]

        def cell(state: str, tot: dict = tot, frac: dict = frac) -> str:
            f = frac.get(state)
            return f"{tot[state]:.3f}" + ("" if f is None else f" ({100 * f:.1f})")

        def longest(state: str, best: dict = best) -> str:
            seg = best[state]
            return "–" if seg is None else f"{seg['duration_s']:.3f}"

        result = "–" if "passed" not in s else ("PASS" if s["passed"] else "FAIL")
        lines.append(
            f"| {_cell(s['file'])} | {s['duration_s']:.3f} | {cell('under')} | {cell('neutral')} "
            f"| {cell('over')} | {tot['undefined']:.3f} | {longest('over')} | {longest('under')} "
            f"| {result} |"
        )
    return "\n".join(lines) + "\n"


def _n(x: Any, spec: str, scale: float = 1.0) -> str:
    """``x`` formatted with ``spec``, or ``n/a`` where a metric is null (not finite)."""
    return "n/a" if x is None else format(scale * x, spec)


def _classic_lines(c: dict[str, Any] | None) -> list[str]:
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


def _cell(path: str) -> str:
    """A path in a Markdown table cell: one line, ``|`` escaped."""
    return display_path(path).replace("|", "\\|")
