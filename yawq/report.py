"""Summaries of a :class:`~yawq.pipeline.Result`: the JSON object and the
short Markdown text an engineer reads."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import __version__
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
        "segments": [s.to_dict() for s in result.segments],
        "warnings": result.warnings,
    }


def _fmt_s(x: float) -> str:
    return f"{x:.3f} s"


def markdown(result: Result, summ: dict[str, Any] | None = None) -> str:
    """A short human summary: totals per state, the longest segment of each."""
    s = summ or summary(result)
    v = result.vehicle
    lines = [
        f"# yawq summary: {s['file']}",
        "",
        f"- vehicle: {v.name or 'unnamed'} (m = {v.mass:g} kg, I_zz = {v.yaw_inertia:g} kg m², "
        f"a = {v.a:g} m, b = {v.b:g} m)",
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
    if s["warnings"]:
        lines += ["", "Warnings:", *(f"- {w}" for w in s["warnings"])]
    return "\n".join(lines) + "\n"
