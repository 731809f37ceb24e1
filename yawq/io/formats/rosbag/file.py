"""Locating and opening a ROS bag: the path given resolved to what
``rosbags.highlevel.AnyReader`` opens (a ROS 1 ``.bag`` file, a ROS 2 bag folder or
its ``metadata.yaml``, a bare ``.db3`` or ``.mcap`` storage file, a folder without
metadata.yaml holding exactly one ``.db3``), its magic bytes checked, paths an
SQLite URI cannot carry opened through symbolic links, and the open reader with
its message types filled in (:class:`_Bag`); damage is an :class:`InputError`."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from yawq.errors import InputError, short
from yawq.io.formats.rosbag.bag_types import fill_types
from yawq.io.messages import make_typestore

_ROS1_MAGIC = b"#ROSBAG V2.0\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def _head(p: Path, n: int) -> bytes:
    try:
        with p.open("rb") as f:
            return f.read(n)
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None


def _resolve(path: str | Path, notes: list[str]) -> tuple[Path, bool]:
    """The path to hand to AnyReader and whether it is ROS 1; checks the basics."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_file() and p.name == "metadata.yaml":
        p = p.parent
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return p, False
        db3 = sorted(p.glob("*.db3"))
        if len(db3) == 1:
            notes.append(f"{p}: no metadata.yaml; reading {db3[0].name} directly")
            return _resolve(db3[0], notes)
        raise InputError("not a ROS 2 bag folder (no metadata.yaml)", p)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", p) from None
    if size == 0:
        raise InputError("empty file (0 bytes)", p)
    suffix = p.suffix.lower()
    if suffix == ".bag":
        if _head(p, len(_ROS1_MAGIC)) != _ROS1_MAGIC:
            raise InputError("not a ROS 1 bag (bad magic, expected '#ROSBAG V2.0')", p)
        return p, True
    if suffix == ".db3":
        if _head(p, len(_SQLITE_MAGIC)) != _SQLITE_MAGIC:
            raise InputError("not a ROS 2 .db3 bag (not an SQLite database)", p)
        return p, False
    if suffix == ".mcap":
        if _head(p, len(_MCAP_MAGIC)) != _MCAP_MAGIC:
            raise InputError("not an MCAP file (bad magic bytes at start)", p)
        return p, False
    raise InputError(
        "not a recognised bag (expected a .bag file, a .db3 file or a ROS 2 bag folder)", p
    )


class _Bag:
    """An open AnyReader plus what yawq needs around it."""

    def __init__(self, reader: Any, path: Path, ros1: bool, notes: list[str]) -> None:
        self.reader = reader
        self.path = path
        self.ros1 = ros1
        self.notes = notes
        self.unknown: dict[str, str] = {}  # msgtype -> why it cannot be decoded
        self._fill_types()

    def _fill_types(self) -> None:
        self.unknown.update(
            fill_types(
                self.reader.typestore, {c.msgtype for c in self.reader.connections}, self.ros1
            )
        )

    @property
    def topics(self) -> dict[str, Any]:
        topics: dict[str, Any] = self.reader.topics
        return topics

    def topic_line(self) -> str:
        names = sorted(self.topics)
        return ", ".join(names) if names else "(none)"

    def messages(self, connections: list[Any]) -> Iterator[tuple[Any, int, bytes]]:
        try:
            yield from self.reader.messages(connections=connections)
        except InputError:
            raise
        except MemoryError:
            raise
        except Exception as exc:  # damaged storage of every kind
            raise InputError(
                f"damaged bag: cannot read messages ({short(exc)})", self.path
            ) from None

    def decode(self, raw: bytes, connection: Any, index: int) -> Any:
        typ = connection.msgtype
        if typ in self.unknown:
            raise InputError(f"topic {connection.topic}: {self.unknown[typ]}", self.path)
        try:
            return self.reader.deserialize(raw, typ)
        except MemoryError:
            raise
        except Exception as exc:  # deserializer errors of every kind
            raise InputError(
                f"topic {connection.topic}: cannot decode message {index} as {typ}: {short(exc)}",
                self.path,
            ) from None


#: what an SQLite URI reads as syntax, not as part of the file name
_URI_SYNTAX = frozenset("?#%")


def _uri_safe(p: Path) -> bool:
    """Whether ``p`` survives rosbags' ``f"file:{path}?immutable=1"`` SQLite URI: UTF-8
    text (no byte of a non-UTF-8 name) without ``?``, ``#`` or ``%``."""
    text = str(p.absolute())
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return not _URI_SYNTAX & set(text)


@contextlib.contextmanager
def _uri_safe_path(p: Path, ros1: bool) -> Iterator[Path]:
    """``p``, or for a ROS 2 bag whose path rosbags cannot put into an SQLite URI
    (see :func:`_uri_safe`), a symbolic link to it under a plain name in a private
    temporary folder, removed on exit; when the storage files' own names cannot
    be in a URI, a folder of links under plain names with the metadata to match.
    ROS 1 bags are opened as files: always ``p``."""
    inner = _unsafe_storage_names(p) if not ros1 and p.is_dir() else []
    if ros1 or (_uri_safe(p) and not inner):
        yield p
        return
    with tempfile.TemporaryDirectory(prefix="yawq-bag-") as tmp:
        alias = Path(tmp) / ("bag" + (p.suffix.lower() if p.is_file() else ""))
        try:
            if inner:  # the storage files' own names: a folder of links, renamed
                _renamed_bag_folder(p, alias, inner)
            else:
                os.symlink(p.absolute(), alias, target_is_directory=p.is_dir())
        except OSError:  # no symbolic links here: rosbags reports what it can
            alias = p
        yield alias


def _unsafe_storage_names(folder: Path) -> list[str]:
    """The storage files a ROS 2 bag folder's metadata names that an SQLite URI cannot
    carry (``#``, ``?``, ``%``: rosbags opens ``folder/name`` as a URI)."""
    from ruamel.yaml import YAML

    try:
        info = YAML(typ="safe").load((folder / "metadata.yaml").read_bytes())
        names = info["rosbag2_bagfile_information"]["relative_file_paths"]
    except Exception:  # no or broken metadata: rosbags says what is wrong
        return []
    if not isinstance(names, list):
        return []
    return [n for n in names if isinstance(n, str) and _URI_SYNTAX & set(n)]


def _renamed_bag_folder(folder: Path, alias: Path, unsafe: list[str]) -> None:
    """``alias``: a folder with the bag's metadata, its unsafe storage names replaced by
    plain ones, and a symbolic link per storage file (the data is not copied)."""
    from ruamel.yaml import YAML

    yaml = YAML(typ="safe")
    info = yaml.load((folder / "metadata.yaml").read_bytes())
    bag = info["rosbag2_bagfile_information"]
    plain = {n: f"storage{i}{Path(n).suffix}" for i, n in enumerate(unsafe)}
    bag["relative_file_paths"] = [plain.get(n, n) for n in bag["relative_file_paths"]]
    for entry in bag.get("files") or []:
        if isinstance(entry, dict) and entry.get("path") in plain:
            entry["path"] = plain[entry["path"]]
    alias.mkdir()
    with (alias / "metadata.yaml").open("w", encoding="utf-8") as f:
        yaml.dump(info, f)
    for name in bag["relative_file_paths"]:
        original = next((n for n, q in plain.items() if q == name), name)
        os.symlink((folder / original).absolute(), alias / name)


@contextlib.contextmanager
def _open(path: str | Path) -> Iterator[_Bag]:
    from rosbags.highlevel import AnyReader

    notes: list[str] = []
    p, ros1 = _resolve(path, notes)
    shown = Path(path)
    with _uri_safe_path(p, ros1) as where:
        try:
            reader = AnyReader([where], default_typestore=make_typestore(1 if ros1 else 2))
            reader.open()
        except InputError:
            raise
        except MemoryError:
            raise
        except Exception as exc:  # rosbags/apsw/yaml errors of every kind
            what = "ROS 1 bag" if ros1 else "ROS 2 bag"
            why = short(exc).replace(str(where), str(p))  # the name given, not the link's
            raise InputError(f"cannot open {what}: damaged or truncated ({why})", shown) from None
        try:
            yield _Bag(reader, shown, ros1, notes)
        finally:
            with contextlib.suppress(Exception):
                reader.close()
