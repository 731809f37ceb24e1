"""An MDF file for ``yawq inspect``: its channel groups (samples, rate, span, channels
with units and comments; :func:`inventory_mdf`), the report with a suggested channel
map (:func:`inspect_report`) and its text listing (:func:`render_lines`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from yawq.channels import REGISTRY as CHANNELS
from yawq.errors import InputError, display_path
from yawq.io.file_units import yawq_unit
from yawq.io.formats.mdf.file import _damage_is_input_error, _File
from yawq.io.raw import LogInventory, TopicInfo


@dataclass
class MdfChannelInfo:
    """One channel of a group, as ``yawq inspect`` lists it."""

    name: str
    unit: str
    comment: str


@dataclass
class MdfGroupInfo:
    """One channel group: its samples, span and channels."""

    index: int
    name: str  # acquisition name
    comment: str
    samples: int
    start_s: float | None
    end_s: float | None
    channels: list[MdfChannelInfo]

    @property
    def rate_hz(self) -> float | None:
        if self.start_s is None or self.end_s is None or self.samples < 2:
            return None
        span = self.end_s - self.start_s
        return (self.samples - 1) / span if span > 0 else None


@dataclass
class MdfInventory(LogInventory):
    """An MDF file for ``yawq inspect``: its channel groups (``topics`` lists them too,
    one per group, for code that knows only message logs)."""

    version: str = ""
    groups: list[MdfGroupInfo] = field(default_factory=list)


def inventory_mdf(path: str) -> MdfInventory:
    """The channel groups of an MDF file: samples, rate, span, channel names, units and
    comments (two master records per group are read, no data)."""
    groups: list[MdfGroupInfo] = []
    warn: list[str] = []
    with _damage_is_input_error(path), _File(path) as f:
        for g in range(f.groups()):
            m = f.master(g)
            chans = [
                MdfChannelInfo(c.name, f.unit(g, i), f.comment(g, i))
                for i, c in enumerate(f.mdf.groups[g].channels)
                if i != m
            ]
            span: tuple[float, float] | None = None
            try:
                span = f.span_s(g)
            except InputError as exc:
                if "not a readable MDF file" in exc.problem:
                    raise
                warn.append(exc.problem)
            cg = f.mdf.groups[g].channel_group
            groups.append(
                MdfGroupInfo(
                    g,
                    str(getattr(cg, "acq_name", "") or "").strip(),
                    f.group_comment(g),
                    f.samples(g),
                    None if span is None else span[0],
                    None if span is None else span[1],
                    chans,
                )
            )
        version = f.version
        start = f.start_ns()
    topics = [
        TopicInfo(
            f"group {gi.index}" + (f" ({gi.name})" if gi.name else ""),
            gi.comment,
            f"mdf {version}",
            gi.samples,
            None if gi.start_s is None else start + round(gi.start_s * 1e9),
            None if gi.end_s is None else start + round(gi.end_s * 1e9),
            [c.name for c in gi.channels],
        )
        for gi in groups
    ]
    return MdfInventory(path, "mdf", topics, warnings=warn, version=version, groups=groups)


def inspect_report(inv: MdfInventory, suggest: Any) -> dict[str, Any]:
    """The ``yawq inspect`` report of an MDF file; ``suggest(name)`` gives the canonical
    channel a channel name probably is (or None). A suggested channel whose file unit
    yawq does not know for it is left out (the map would fail)."""
    count: dict[str, int] = {}
    for gi in inv.groups:
        for c in gi.channels:
            count[c.name] = count.get(c.name, 0) + 1
    suggested: dict[str, dict[str, Any]] = {}
    groups = []
    for gi in inv.groups:
        chans = []
        for c in gi.channels:
            ch = suggest(c.name)
            ok = ch is not None and ch != "time" and yawq_unit(c.unit, CHANNELS[ch].dimension)
            if ok and ch not in suggested:
                spec: dict[str, Any] = {"field": c.name}
                if count[c.name] > 1:
                    spec["group"] = gi.index
                suggested[ch] = spec
            chans.append({
                "name": c.name, "unit": c.unit, "comment": c.comment,
                "suggested": ch if ok else None,
            })  # fmt: skip
        groups.append({
            "group": gi.index, "name": gi.name, "comment": gi.comment, "samples": gi.samples,
            "rate_hz": gi.rate_hz, "start_s": gi.start_s,
            "span_s": None if gi.start_s is None or gi.end_s is None else gi.end_s - gi.start_s,
            "channels": chans,
        })  # fmt: skip
    return {
        "file": inv.path,
        "format": "mdf",
        "version": inv.version,
        "groups": groups,
        "suggested_map": {"channels": suggested},
        "warnings": list(inv.warnings),
    }


def render_lines(info: dict[str, Any]) -> list[str]:
    """The group and channel listing of an MDF inspect report (without the map)."""
    lines = [f"{display_path(info['file'])}: mdf {info['version']}"]
    lines.append(f"{'group':28} {'samples':>8} {'rate Hz':>8} {'span s':>8}  comment")
    for gr in info["groups"]:
        label = f"{gr['group']}" + (f" {gr['name']}" if gr["name"] else "")
        rate = "" if gr["rate_hz"] is None else f"{gr['rate_hz']:.1f}"
        span = "" if gr["span_s"] is None else f"{gr['span_s']:.3f}"
        lines.append(f"{label:28} {gr['samples']:>8} {rate:>8} {span:>8}  {gr['comment']}")
        for c in gr["channels"]:
            unit = f"[{c['unit']}]"
            sug = f"→ {c['suggested']}" if c["suggested"] else ""
            lines.append(f"    {c['name']:24} {unit:9} {sug:12} {c['comment']}".rstrip())
    return lines
