"""An open MDF file (:class:`_File`, through asammdf, imported when a file is read): the
checks before asammdf sees it (magic, an MDF4 block structure cut short), asammdf kept
quiet, its failures turned into one-line input errors, and the per-group queries the
reader and ``yawq inspect`` ask (masters, names, units, record counts, time stamps)."""

from __future__ import annotations

import contextlib
import gc
import logging
import struct
import sys
import warnings
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from yawq.channels import UNITS
from yawq.errors import InputError, YawqError
from yawq.io.file_units import yawq_unit

#: what to install when asammdf is missing
INSTALL = "pip install 'yawq[mdf]'"
#: an MDF file starts with its identification block: finalised, or not (still recording)
MAGIC = (b"MDF     ", b"UnFinMF ")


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
