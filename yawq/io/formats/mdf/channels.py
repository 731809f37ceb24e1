"""Reading the mapped channels of an MDF file (:func:`read_mdf`): each canonical channel
located by name (and group), its unit (the map's, else the file's), each group's records
read once and its master stamps in integer ns, the groups aligned on one time base."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from yawq.channels import REGISTRY as CHANNELS
from yawq.channels import UNITS
from yawq.errors import InputError
from yawq.io.file_units import unit_in_force
from yawq.io.formats.mdf.file import _damage_is_input_error, _damaged, _File, _quiet
from yawq.io.mapping import ChannelMap, ChannelSpec
from yawq.io.protocol import LoadedLog
from yawq.signals import Series, align, logged_on_grid

#: channel names listed in an error message, at most
LISTED = 30
#: the largest |stamp| in ns since the epoch: 2**62 (146 years), so differences fit int64
MAX_NS = 2**62


@dataclass(frozen=True)
class Located:
    """Where one canonical channel is in the file."""

    channel: str  # canonical name
    name: str  # the MDF channel name
    group: int
    index: int


def locate(f: _File, spec: ChannelSpec, mapped: bool) -> Located | None:
    """The (group, index) of ``spec.field``; None when an unmapped canonical name is
    absent. Missing, ambiguous or wrongly grouped names are errors saying what the file has."""
    name, path = spec.field, f.path
    found = [(int(g), int(i)) for g, i in f.mdf.channels_db.get(name, ()) if i != f.master(int(g))]
    if spec.group is not None:
        if spec.group >= f.groups():
            raise InputError(
                f"channel '{name}' ({spec.name}): group {spec.group} does not exist "
                f"(the file has groups 0–{f.groups() - 1})",
                path,
            )
        inside = [o for o in found if o[0] == spec.group]
        if not inside:
            elsewhere = sorted({g for g, _ in found})
            hint = (
                f"; '{name}' is in group {', '.join(f.label(g) for g in elsewhere)}"
                if elsewhere
                else ""
            )
            raise InputError(
                f"channel group {f.label(spec.group)} has no channel '{name}' ({spec.name}); "
                f"its channels: {_listing(f.names(spec.group))}{hint}",
                path,
            )
        found = inside
    if not found:
        if not mapped:
            return None
        groups = "; ".join(f"group {f.label(g)}: {_listing(f.names(g))}" for g in range(f.groups()))
        raise InputError(f"channel '{name}' ({spec.name}) not found; channels: {groups}", path)
    if len(found) > 1:
        listed = ", ".join(f"{f.label(g)} [{f.samples(g)} samples]" for g, _ in found)
        pick = f"pick one with group = N in [channels.{spec.name}]"
        same = len({g for g, _ in found}) == 1
        raise InputError(
            f"channel '{name}' ({spec.name}) is "
            + (f"{len(found)} times in group {listed}" if same else f"in groups {listed}")
            + (": the file is ambiguous" if same else f"; {pick}"),
            path,
        )
    g, i = found[0]
    return Located(spec.name, name, g, i)


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:LISTED])
    return shown + (f", ... ({len(names)} in all)" if len(names) > LISTED else "") or "none"


def factor_of(f: _File, spec: ChannelSpec, loc: Located, warn: list[str]) -> tuple[float, str]:
    """SI factor of a located channel and the unit it was read in: the map's unit,
    else the file's (an unknown unit is an error naming channel and unit)."""
    dim = CHANNELS[spec.name].dimension
    file_unit = f.unit(loc.group, loc.index)
    unit = unit_in_force(
        spec.name, spec.unit, file_unit, f.path, warn,
        what=f"channel '{loc.name}'", where="the file", whose="file",
    )  # fmt: skip
    if spec.unit is not None:
        return spec.factor, spec.unit
    if not file_unit.strip():
        warn.append(
            f"channel '{loc.name}' ({spec.name}) has no unit in the file: read as {unit} "
            f'(set unit = "..." in [channels.{spec.name}] to say so)'
        )
    return UNITS[dim][unit] * spec.scale * spec.sign, unit


def _values(sig: Any, loc: Located, path: str) -> np.ndarray:
    samples = np.asarray(sig.samples)
    what = f"channel '{loc.name}' ({loc.channel}) in group {loc.group}"
    if samples.ndim != 1 or samples.dtype.names is not None:
        raise InputError(f"{what} is not a scalar channel (shape {samples.shape})", path)
    if samples.dtype.kind == "b":
        raise InputError(f"{what} holds true/false, not numbers", path)
    if samples.dtype.kind not in "iuf":
        raise InputError(f"{what} is not numeric (values like {samples[:1].tolist()})", path)
    values = samples.astype(np.float64)
    invalid = getattr(sig, "invalidation_bits", None)
    if invalid is not None:
        mask = np.asarray(invalid, dtype=bool)
        if mask.shape == values.shape and mask.any():
            values[mask] = np.nan
    return values


def read_channels(
    f: _File, located: list[Located], sort_time: bool = False
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{channel: (t_ns, values as logged)}``, reading each group's records once. A
    master that steps back is an error (as backward stamps in a table), unless
    ``sort_time``: then alignment sorts the group's samples, with a warning."""
    start = f.start_ns()
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    by_group: dict[int, list[Located]] = {}
    for loc in located:
        by_group.setdefault(loc.group, []).append(loc)
    for g, locs in by_group.items():
        factor = f.time_factor(g)
        for i in [f.master(g) or 0, *(loc.index for loc in locs)]:
            f.check_layout(g, i)
        n = f.check_records(g)
        try:
            with _quiet():
                sigs = f.mdf.select([(loc.name, g, loc.index) for loc in locs])
        except MemoryError:
            raise
        except Exception as exc:
            raise _damaged(f.path, f"channel group {f.label(g)}", exc) from None
        for loc, sig in zip(locs, sigs, strict=True):
            ts = np.asarray(sig.timestamps, dtype=np.float64)
            values = _values(sig, loc, f.path)
            if ts.size != n or values.size != n:
                raise InputError(
                    f"not a readable MDF file: channel group {f.label(g)} holds {n} records "
                    f"but {min(ts.size, values.size)} could be read; damaged or truncated?",
                    f.path,
                )
            t_ns = stamps_ns(f, g, ts, factor, start)
            if not sort_time:
                _check_forward(f, g, t_ns, factor)
            out[loc.channel] = (start + t_ns, values)
    return out


def stamps_ns(f: _File, g: int, ts: np.ndarray, factor: float, start: int) -> np.ndarray:
    """Group ``g``'s master values ``ts`` (``factor`` s each) as int64 ns since the file's
    start (``start``: ns since the epoch, so that the sum fits); NaN, inf or out of range
    is an error."""
    with np.errstate(over="ignore", invalid="ignore"):
        ns = ts * (factor * 1e9)
        bad = ~(np.abs(ns) <= MAX_NS - abs(start))  # NaN, inf, or beyond int64 ns
    if bad.any():
        raise InputError(
            f"channel group {f.label(g)}: {int(bad.sum())} time stamp(s) are not "
            f"finite or out of range (first: {ts[bad][0]:.6g} s); damaged?",
            f.path,
        )
    out: np.ndarray = np.round(ns).astype(np.int64)
    return out


def _check_forward(f: _File, g: int, t_ns: np.ndarray, factor: float) -> None:
    """Group ``g``'s master stamps (ns since the file's start) do not step back."""
    back = np.diff(t_ns) < 0
    if back.any():
        k = int(np.argmax(back)) + 1
        raise InputError(
            f"channel group {f.label(g)}: time stamps go backward: {int(back.sum())} backward "
            f"step(s), first at record {k + 1} (t = {t_ns[k] * 1e-9:.9g} s, after "
            f"{t_ns[k - 1] * 1e-9:.9g} s); rejected (use --sort-time to sort them)",
            f.path,
        )


def read_mdf(path: str, cmap: ChannelMap | None, sort_time: bool = False) -> LoadedLog:
    """Read the channels a map names (else those with canonical names) from an MDF file;
    ``sort_time`` sorts a group whose master steps back instead of refusing the file."""
    cmap = cmap or ChannelMap()
    if cmap.is_message_map or cmap.files:
        which = "topics" if cmap.is_message_map else "files"
        raise InputError(
            f"channel map names {which}, but an MDF file holds channels: give them as "
            'field = "ChannelName" (and group = N where a name is in several groups)',
            cmap.source or path,
        )
    warn: list[str] = []
    if "time" in cmap.channels:
        warn.append("[channels.time] is not used: MDF time comes from each group's master channel")
    with _damage_is_input_error(path), _File(path) as f:
        located: list[Located] = []
        for name in CHANNELS:
            if name == "time":
                continue
            loc = locate(f, cmap.spec(name), name in cmap.channels)
            if loc is not None:
                located.append(loc)
        if not located:
            groups = "; ".join(
                f"group {f.label(g)}: {_listing(f.names(g))}" for g in range(f.groups())
            )
            raise InputError(
                f"no channel to read: give a channel map (--map, or [channels] in <log>.toml "
                f"beside it; `yawq inspect` suggests one); channels: {groups or 'none'}",
                path,
            )
        units: dict[str, str] = {}
        factors: dict[str, float] = {}
        for loc in located:
            factors[loc.channel], units[loc.channel] = factor_of(
                f, cmap.spec(loc.channel), loc, warn
            )
        raw = read_channels(f, located, sort_time)
        version = f.version
        columns = [f"{f.label(g)}: {n}" for g in range(f.groups()) for n in f.names(g)]
    series = {
        k: Series(cmap.spec(k).shift_ns(t), v * factors[k] + cmap.spec(k).offset)
        for k, (t, v) in raw.items()
    }
    a = cmap.align
    signals = align(series, path, a.rate_hz, a.base, a.max_gap_s)
    names = {loc.channel: loc.name for loc in located}
    twice = {n for n in names.values() if list(names.values()).count(n) > 1}
    signals.logged = logged_on_grid(signals.channels, {
        loc.channel: (f"{loc.name} (group {loc.group})" if loc.name in twice else loc.name,
                      units[loc.channel], factors[loc.channel], cmap.spec(loc.channel).offset)
        for loc in located
    })  # fmt: skip
    signals.warnings[:0] = warn
    signals.provenance.update({
        "reader": "mdf",
        "mdf_version": version,
        "map": cmap.to_dict(),
        "channels": {
            loc.channel: {"name": loc.name, "group": loc.group, "unit": units[loc.channel]}
            for loc in located
        },
        "columns": columns[:200],
    })  # fmt: skip
    return LoadedLog(signals, "mdf", None, None, {"mdf_version": version})
