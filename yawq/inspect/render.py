"""The human form of an inspect report (``yawq inspect`` without ``--json``): the
format's own lines or the topics / columns, warnings, notes and suggestions, and the
suggested map as TOML."""

from __future__ import annotations

import json
from typing import Any

from ..errors import display_path, display_text
from ..io.readers import REGISTRY

MAX_FIELDS_LISTED = 40  # numeric fields of a custom type shown per topic


def render_text(info: dict[str, Any]) -> str:
    """The human form of an inspect report, ending with a TOML map suggestion."""
    lines = [f"{display_path(info['file'])}: {info['format']}"]
    reader = REGISTRY.get(info["format"])
    own = None if reader is None else reader.render(info)
    if own is not None:
        lines = own
    elif "topics" in info:
        lines.append(f"{'topic':32} {'type':44} {'count':>7} {'rate Hz':>8} {'span s':>8}")
        for t in info["topics"]:
            rate = "" if t["rate_hz"] is None else f"{t['rate_hz']:.1f}"
            span = "" if t["span_s"] is None else f"{t['span_s']:.3f}"
            lines.append(f"{t['topic']:32} {t['type']:44} {t['count']:>7} {rate:>8} {span:>8}")
            listed = list(t["suggested"])
            if t.get("custom_type") and not t.get("yawq_output"):  # its fields but the header's
                listed = [f for f in t["numeric_fields"] if not f.startswith("header.")]
            for f in listed[:MAX_FIELDS_LISTED]:
                ch = t["suggested"].get(f)
                lines.append(f"    {f}  → {ch}" if ch else f"    {f}")
            if len(listed) > MAX_FIELDS_LISTED:
                lines.append(f"    ... {len(listed) - MAX_FIELDS_LISTED} more numeric fields")
    else:
        hz = info.get("rate_hz")
        lines.append(
            f"{info['rows']} rows"
            + (f", {info['span_s']:.3f} s" if info.get("span_s") is not None else "")
            + (f", {hz:.1f} Hz" if hz else "")
        )
        for key, value in (info.get("logger") or {}).items():
            shown = ", ".join(map(str, value)) if isinstance(value, list) else value
            lines.append(f"  {key}: {shown}")
        for c in info["columns"]:
            sug = f"  → {c['suggested']}" if c["suggested"] else ""
            note = f" ({c['note']})" if c.get("note") else ""
            unit = f" [{c['unit']}]" if c.get("unit") else ""
            lines.append(f"  {c['column']:28} {c['type']:12}{unit}{sug}{note}")
    for w in info.get("warnings", []):
        lines.append(f"warning: {display_text(w)}")
    for n in info.get("notes", []):
        lines.append(f"note: {display_text(n)}")
    for s in info.get("suggestions", []):
        lines.append(f"suggestion: {s}")
    chans = info["suggested_map"]["channels"]
    if chans:
        lines += ["", "# suggested channel map (check units and signs):", "[channels]"]
        notes = info.get("unit_notes", {})
        for ch, spec in chans.items():
            body = ", ".join(f"{k} = {json.dumps(v)}" for k, v in spec.items())
            why = f"  # {notes[ch]}" if ch in notes else ""
            lines.append(f"{ch} = {{ {body} }}{why}")
    return "\n".join(lines) + "\n"
