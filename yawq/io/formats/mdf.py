"""ASAM MDF logs (MDF4 ``.mf4``, MDF3 ``.mdf``) through asammdf, the optional extra
``yawq[mdf]`` (imported when a file is read).

An MDF file holds channel groups, each with its own master (time) channel and rate;
every channel stores its physical unit. A channel map names channels
(``steer = "RoadWheelAngle"``); a name found in several groups is picked with
``group = N`` (asammdf's 0-based group index, as ``yawq inspect`` lists it). Without
``unit`` in the map the file's unit is used, translated to yawq's unit names
(:func:`yawq_unit`); a unit yawq does not know is an error naming the channel. Only
the mapped channels are read (their groups' records), never the whole file; the
groups are then aligned on one time base like message topics
(:func:`yawq.signals.align`), stamps in integer nanoseconds from the file's start
time.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import struct
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from yawq.channels import REGISTRY as CHANNELS
from yawq.channels import UNITS
from yawq.errors import InputError, YawqError, display_path
from yawq.io.file_units import unit_in_force, yawq_unit
from yawq.io.mapping import ChannelMap, ChannelSpec
from yawq.io.protocol import Inventory, LoadedLog, Suggest
from yawq.io.raw import LogInventory, TopicInfo
from yawq.signals import Series, align, logged_on_grid

#: what to install when asammdf is missing
INSTALL = "pip install 'yawq[mdf]'"
#: an MDF file starts with its identification block: finalised, or not (still recording)
MAGIC = (b"MDF     ", b"UnFinMF ")
#: channel names listed in an error message, at most
LISTED = 30
#: the largest |stamp| in ns since the epoch: 2**62 (146 years), so differences fit int64
MAX_NS = 2**62

# ------------------------------------------------------------------ asammdf access


def _asammdf(path: str) -> Any:
    try:
        import asammdf
    except ImportError:
        raise InputError(f"reading {_suffix(path)} needs asammdf: {INSTALL}", path) from None
    return asammdf


def _suffix(path: str) -> str:
    return Path(path).suffix.lower() or ".mf4"


def _ignore(_: Any) -> None:
    return None


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Keep asammdf off yawq's stderr: it logs its errors besides raising them, warns,
    and the destructor of a file it could not open raises into ``sys.unraisablehook``."""
    log = logging.getLogger("asammdf")
    level, hook = log.level, sys.unraisablehook
    log.setLevel(logging.CRITICAL + 1)
    sys.unraisablehook = _ignore
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        log.setLevel(level)
        sys.unraisablehook = hook


def _problem(exc: BaseException) -> str:
    text = str(exc).splitlines()[0].strip() if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _damaged(path: str, what: str, exc: BaseException) -> InputError:
    where = f": {what}" if what else ""
    return InputError(
        f"not a readable MDF file{where} ({_problem(exc)}); damaged or truncated?", path
    )


@contextlib.contextmanager
def _damage_is_input_error(path: str) -> Iterator[None]:
    """asammdf raises anything (ValueError, IndexError, struct.error, ...) where a damaged
    file's blocks make no sense, also from its properties: each is an input error."""
    try:
        yield
    except YawqError:
        raise
    except MemoryError:
        raise
    except Exception as exc:
        raise _damaged(path, "", exc) from None


#: MDF4 block links followed to check the file holds its structure: in a data group (DG)
#: the next group and its first channel group; in a channel group (CG) the next one and
#: its first channel; in a channel (CN) the next one, its name and its conversion
_MDF4_FOLLOW = {b"##DG": (0, 1), b"##CG": (0, 1), b"##CN": (0, 2, 4)}


def _mdf4_block_beyond_the_end(p: Path) -> str | None:
    """The first block of an MDF4 file's group / channel structure that its links point
    to beyond the end of the file or that is cut short (a truncated file), or None. MDF3
    files and files whose header is not MDF4's are left to asammdf."""
    size = p.stat().st_size
    with p.open("rb") as fh:
        ident = fh.read(64)
        if len(ident) < 64 or not ident[8:12].startswith(b"4"):
            return None

        def block(at: int) -> tuple[bytes, list[int]] | str:
            if at + 24 > size:
                return f"a block at byte {at} lies beyond the end of the file ({size} bytes)"
            fh.seek(at)
            head = fh.read(24)
            kind, length, links = head[:4], *struct.unpack("<QQ", head[8:24])
            if at + length > size:
                return f"the {kind.decode('latin-1')} block at byte {at} is cut short"
            if links > (length - 24) // 8:
                return f"the block at byte {at} is damaged"
            return kind, list(struct.unpack(f"<{links}Q", fh.read(8 * links)))

        hd = block(64)
        if isinstance(hd, str):
            return hd
        if hd[0] != b"##HD" or not hd[1]:
            return None  # asammdf judges a file with no proper header block
        todo, seen = [hd[1][0]], set()
        while todo:
            at = todo.pop()
            if at == 0 or at in seen:
                continue
            seen.add(at)
            got = block(at)
            if isinstance(got, str):
                return got
            kind, links = got
            todo.extend(links[i] for i in _MDF4_FOLLOW.get(kind, ()) if i < len(links))
    return None


class _File:
    """An open MDF file (asammdf), closed on exit; asammdf's failures are input errors."""

    def __init__(self, path: str) -> None:
        self.path = path
        p = Path(path)
        if p.is_dir():
            raise InputError("is a directory, not an MDF file", path)
        if not p.exists():
            raise InputError("file not found", path)
        try:
            with p.open("rb") as fh:
                head = fh.read(8)
        except OSError as exc:
            raise InputError(f"cannot read ({exc.strerror})", path) from None
        if not head:
            raise InputError("file is empty", path)
        if not head.startswith(MAGIC):
            raise InputError(f"not an MDF file (it starts with {head!r}, not 'MDF     ')", path)
        asammdf = _asammdf(path)
        failure: str | None = None
        with _quiet():
            try:
                self.mdf = asammdf.MDF(path)
            except MemoryError:
                raise
            except Exception as exc:  # asammdf raises anything on a damaged file
                failure = _problem(exc)
            if failure is not None:
                gc.collect()  # the half-opened file's destructor, while its noise is off
        if failure is not None:
            raise InputError(f"not a readable MDF file ({failure}); damaged or truncated?", path)
        cut = _mdf4_block_beyond_the_end(p)
        if cut is not None:  # some asammdf releases (8.0) drop such a group without a word
            self.__exit__()
            raise InputError(f"not a readable MDF file ({cut}); damaged or truncated?", path)

    def __enter__(self) -> _File:
        return self

    def __exit__(self, *exc: object) -> None:
        with _quiet(), contextlib.suppress(Exception):
            self.mdf.close()

    @property
    def version(self) -> str:
        return str(self.mdf.version)

    def start_ns(self) -> int:
        """The file's start time in ns since the epoch (UTC when the file gives no zone)."""
        start = self.mdf.header.start_time
        if not isinstance(start, datetime):
            return 0
        if start.tzinfo is None:
            start = start.replace(tzinfo=UTC)
        d = start - datetime(1970, 1, 1, tzinfo=UTC)
        return (d.days * 86_400 + d.seconds) * 1_000_000_000 + d.microseconds * 1000

    def groups(self) -> int:
        return len(self.mdf.groups)

    def master(self, g: int) -> int | None:
        """The index of group ``g``'s master channel (None: the group has none)."""
        idx = self.mdf.masters_db.get(g)
        return None if idx is None else int(idx)

    def names(self, g: int) -> list[str]:
        """The non-master channel names of group ``g``, in file order."""
        m = self.master(g)
        return [c.name for i, c in enumerate(self.mdf.groups[g].channels) if i != m]

    def label(self, g: int) -> str:
        """``0 (Chassis)``: a group as messages name it."""
        cg = self.mdf.groups[g].channel_group
        name = str(getattr(cg, "acq_name", "") or "").strip()
        return f"{g} ({name})" if name else str(g)

    def samples(self, g: int) -> int:
        return int(self.mdf.groups[g].channel_group.cycles_nr)

    def unit(self, g: int, i: int) -> str:
        """The physical unit of channel ``i`` of group ``g``. MDF4: the channel's own
        unit (cn_md_unit), which overrides its conversion's (cc_md_unit, used when the
        channel has none; asammdf gives the conversion's precedence); MDF3 stores units
        in the conversion only."""
        ch = self.mdf.groups[g].channels[i]
        own = str(getattr(ch, "unit", "") or "") if hasattr(ch, "byte_offset") else ""
        if own.strip():
            return own
        with _quiet():
            return str(self.mdf.get_channel_unit(group=g, index=i) or "")

    def stored_records(self, g: int) -> int | None:
        """How many records of group ``g`` its data blocks hold (None where that is not
        known from the blocks: a data group shared by several channel groups)."""
        grp = self.mdf.groups[g]
        shared = int(getattr(grp.data_group, "record_id_len", 0) or 0) > 0
        if shared or not getattr(grp, "sorted", True):
            return None
        cg = grp.channel_group
        size = int(cg.samples_byte_nr)
        if not getattr(grp, "uses_ld", False):
            size += int(getattr(cg, "invalidation_bytes_nr", 0) or 0)
        if size <= 0:
            return None
        with _quiet():
            total = sum(int(b.original_size) for b in grp.get_data_blocks())
        return total // size

    def check_records(self, g: int) -> int:
        """The record count group ``g`` declares; an error when its data blocks hold fewer
        (asammdf would pad the rest with zeros)."""
        n = self.samples(g)
        stored = self.stored_records(g)
        if stored is not None and stored < n:
            raise InputError(
                f"not a readable MDF file: channel group {self.label(g)} declares {n} records "
                f"but its data blocks hold {stored}; damaged or truncated?",
                self.path,
            )
        return n

    def comment(self, g: int, i: int) -> str:
        with _quiet():
            return " ".join(str(self.mdf.get_channel_comment(group=g, index=i) or "").split())

    def group_comment(self, g: int) -> str:
        return " ".join(str(self.mdf.groups[g].channel_group.comment or "").split())

    def time_factor(self, g: int) -> float:
        """s per master unit of group ``g``; a master that is not time is an error."""
        m = self.master(g)
        if m is None:
            raise InputError(
                f"channel group {self.label(g)} has no master (time) channel", self.path
            )
        ch = self.mdf.groups[g].channels[m]
        sync = getattr(ch, "sync_type", 1)  # MDF3 masters are time
        if sync != 1:
            kind = {2: "angle", 3: "distance", 4: "index"}.get(int(sync), f"sync type {sync}")
            raise InputError(
                f"channel group {self.label(g)} is sampled over {kind}, not time", self.path
            )
        unit = yawq_unit(self.unit(g, m), "time")
        if unit is None:
            raise InputError(
                f"channel group {self.label(g)}: master channel '{ch.name}' has unit "
                f"'{self.unit(g, m)}', not a unit of time (s | ms | us | ns)",
                self.path,
            )
        return UNITS["time"][unit]

    def check_layout(self, g: int, i: int) -> None:
        """Refuse a channel whose bits lie outside its group's records: asammdf's C code
        would read past its buffers (a damaged byte offset crashes the process)."""
        grp = self.mdf.groups[g]
        ch = grp.channels[i]
        size = int(grp.channel_group.samples_byte_nr)
        if hasattr(ch, "byte_offset"):  # MDF4; virtual channels (3, 6) store no bytes
            if int(ch.channel_type) in (3, 6):
                return
            first = int(ch.byte_offset) * 8 + int(ch.bit_offset)
        else:  # MDF3
            first = int(ch.start_offset) + 8 * int(getattr(ch, "additional_byte_offset", 0))
        bits = int(ch.bit_count)
        if bits <= 0 or first < 0 or first + bits > 8 * size:
            raise InputError(
                f"not a readable MDF file: channel '{ch.name}' of group {self.label(g)} lies "
                f"outside its records (bits {first}–{first + bits} of {8 * size}); "
                "damaged or truncated?",
                self.path,
            )

    def span_s(self, g: int) -> tuple[float, float] | None:
        """(first, last) master value of group ``g`` in s, reading two records only."""
        n = self.check_records(g)
        if n == 0 or self.master(g) is None:
            return None
        factor = self.time_factor(g)
        self.check_layout(g, self.master(g) or 0)
        try:
            with _quiet():
                first = self.mdf.get_master(g, record_offset=0, record_count=1)
                last = self.mdf.get_master(g, record_offset=n - 1, record_count=1)
        except MemoryError:
            raise
        except Exception as exc:
            raise _damaged(self.path, f"channel group {self.label(g)}", exc) from None
        if len(first) == 0 or len(last) == 0:
            raise InputError(
                f"not a readable MDF file: channel group {self.label(g)} holds {n} records "
                "that are not in the file; damaged or truncated?",
                self.path,
            )
        return float(first[0]) * factor, float(last[-1]) * factor


# ------------------------------------------------------------------ channels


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


# ------------------------------------------------------------------ the reader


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


# ------------------------------------------------------------------ inspect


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


class MdfReader:
    """ASAM MDF4 (``.mf4``) and MDF3 (``.mdf``) files, read with asammdf (``yawq[mdf]``)."""

    name = "mdf"
    suffixes = (".mf4", ".mdf")
    magic = MAGIC
    reads_bytes = False
    #: ``--dbc`` is for this format too: an MF4 of raw CAN frames (bus logging)
    takes_database = True

    @property
    def folder_suffixes(self) -> tuple[str, ...]:
        return self.suffixes

    def claims_folder(self, path: Path) -> bool:
        return False

    def read(
        self,
        path: str,
        channel_map: ChannelMap | None,
        *,
        fallback_map: ChannelMap | None = None,
        sort_time: bool = False,
        data: bytes | None = None,
        salvage: bool = False,
    ) -> LoadedLog:
        maps = [m for m in (channel_map, fallback_map) if m is not None]
        cmap = next((m for m in maps if m.channels), None)  # --dbc comes as a map of only that
        if _reads_frames(path, cmap, any(m.dbc for m in maps)):
            from .mdf_bus import MDF_CAN

            return MDF_CAN.read(path, channel_map, fallback_map=fallback_map, sort_time=sort_time)
        return read_mdf(path, cmap or channel_map or fallback_map, sort_time)

    def inventory(self, path: str, dbc: str | None = None) -> LogInventory:
        """The channel groups; a bus-logging file's messages and signals instead when
        its database is given or beside it (without one: an error saying so, or for a
        file with named channels too, its groups with a warning)."""
        from .can import find_database
        from .mdf_bus import MDF_CAN, WHAT, bus_groups, named_channels

        with _damage_is_input_error(path), _File(path) as f:
            bus, named = bool(bus_groups(f)), named_channels(f)
        if not bus:
            return inventory_mdf(path)
        try:
            find_database(path, ChannelMap(dbc=dbc), WHAT)
        except InputError:
            if not named:
                raise
            inv = inventory_mdf(path)
            inv.warnings.append(
                "the file holds CAN frames (CAN_DataFrame) too: give their database with "
                "--dbc car.dbc to list their messages and signals"
            )
            return inv
        return MDF_CAN.inventory(path, dbc)

    def report(self, inv: Inventory, suggest: Suggest) -> dict[str, Any] | None:
        if not isinstance(inv, MdfInventory):
            return None  # bus logging: messages and signals, as a BLF's
        return inspect_report(inv, suggest)  # channel groups, not topics

    def render(self, info: dict[str, Any]) -> list[str] | None:
        return render_lines(info) if "groups" in info else None


def _reads_frames(path: str, cmap: ChannelMap | None, database: bool) -> bool:
    """Whether the file is read as CAN frames with a database: it holds CAN_DataFrame
    groups and the map names messages and signals, or no map names channels and the
    file holds frames only (or a database is given)."""
    from .mdf_bus import bus_groups, named_channels

    with _damage_is_input_error(path), _File(path) as f:
        if not bus_groups(f):
            return False
        named = named_channels(f)
    if cmap is not None:
        return cmap.is_message_map
    return database or not named


MDF = MdfReader()

__all__ = [
    "MDF",
    "MdfInventory",
    "inspect_report",
    "inventory_mdf",
    "read_mdf",
    "render_lines",
]
