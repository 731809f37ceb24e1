"""Byte-level fuzzing of the log readers: small valid seed logs of every format,
mutations (bit flips, byte and integer overwrites, truncation, insertion,
deletion, splices, duplicated ranges) and the oracle that runs a mutated log
through everything a user's log goes through.

The oracle's only acceptable outcomes are a result or a
:class:`yawq.errors.YawqError`; anything else (another exception, a
``MemoryError``, a run longer than :data:`TIME_LIMIT_S`) is a finding.
Used by ``tests/test_fuzz_readers.py`` (hypothesis draws the mutations) and by
the standalone ``tests/fuzz/run_fuzz.py`` (``random`` draws them, for N seconds).
"""

from __future__ import annotations

import contextlib
import json
import shutil
import signal
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from yawq.app.run import run_one
from yawq.app.settings import RunConfig, prepare
from yawq.criteria import Criteria
from yawq.errors import YawqError
from yawq.inspect import inspect_log
from yawq.outputs.annotated import annotated_table
from yawq.outputs.logs import write_log
from yawq.report import markdown, summary_json
from yawq.samples import MESSAGE_MAP, map_toml, message_topics, table1_vehicle, vehicle_toml
from yawq.samples.msgwrite import write_message_log
from yawq.samples.vbowrite import write_vbo
from yawq.sim import Manoeuvre, simulate

#: one execution taking longer than this is a finding (a hang or a blow-up)
TIME_LIMIT_S = 20.0

VEHICLE = table1_vehicle("under")
#: the logger of the seeds: four topics (fewer decoders, faster executions)
FUZZ_MAP = {
    "channels": {k: v for k, v in MESSAGE_MAP["channels"].items() if k != "ay"},
    "align": dict(MESSAGE_MAP["align"]),
}

#: seed name → (writer format, file or folder name)
SEEDS = {
    "csv": ("csv", "run.csv"),
    "parquet": ("parquet", "run.parquet"),
    "mcap-ros2": ("mcap-ros2", "run.mcap"),
    "mcap-json": ("mcap-json", "run.mcap"),
    "mcap-ros1": ("mcap-ros1", "run.mcap"),
    "ros1bag": ("ros1bag", "run.bag"),
    "ros2-db3": ("ros2bag-sqlite3", "run_ros2"),
    "ros2-metadata": ("ros2bag-sqlite3", "run_ros2"),
    "vbo": ("vbo", "run.vbo"),
}

#: text that number parsers, YAML and JSON treat specially
TOKENS = (b"nan", b"inf", b"-inf", b"1e309", b"-0", b"", b" ", b",", b"\n", b'"', b"0x1F",
          b"1_000", b"\xef\xbb\xbf", b"null", b"{", b"[", b"~", b"\x00")  # fmt: skip
#: integers that break length and count fields
INTERESTING = (0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0xFFFF, 0x7FFFFFFF, 0xFFFFFFFF, 2**63 - 1, 2**64 - 1)


def _map_toml() -> str:
    return map_toml(FUZZ_MAP)


@dataclass
class Seed:
    """A valid log: ``data`` is the part that is mutated (the file, or in a ROS 2 bag
    folder its .db3 or metadata.yaml); ``place`` writes mutated bytes as a log."""

    name: str
    data: bytes
    folder: Path | None  # a ROS 2 bag folder to copy, with ``member`` replaced
    member: str | None
    filename: str

    def place(self, data: bytes, where: Path) -> Path:
        where.mkdir(parents=True, exist_ok=True)
        target = where / self.filename
        if self.folder is None:
            target.write_bytes(data)
            return target
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(self.folder, target)
        assert self.member is not None
        (target / self.member).write_bytes(data)
        return target


def build_seeds(base: Path, duration: float = 0.25) -> dict[str, Seed]:
    """Write the small valid logs into ``base`` (plus ``car.toml``, vehicle and map, and ``map.toml``)."""
    base.mkdir(parents=True, exist_ok=True)
    signals = simulate(VEHICLE, Manoeuvre(steer="step", duration=duration, rate=1000.0))
    (base / "car.toml").write_text(vehicle_toml(VEHICLE) + "\n" + _map_toml())
    (base / "map.toml").write_text(_map_toml())
    (base / "car_plain.toml").write_text(vehicle_toml(VEHICLE))  # for tables: no topics
    meta = {"yawq": {"vehicle": json.dumps(VEHICLE.to_dict()), "channels": json.dumps(FUZZ_MAP)}}
    topics = message_topics(signals, FUZZ_MAP)
    topics = [t for t in topics if t.topic != "/imu"]
    seeds: dict[str, Seed] = {}
    for name, (fmt, filename) in SEEDS.items():
        src = base / "seeds" / name / filename
        src.parent.mkdir(parents=True, exist_ok=True)
        if fmt == "vbo":
            write_vbo(signals, src)
        elif fmt in ("csv", "parquet"):
            table = signals.take(np.arange(0, len(signals), 10))  # 100 Hz rows
            write_log(table, src, VEHICLE.to_dict() if fmt == "parquet" else None)
        else:
            write_message_log(src, fmt, topics, None if fmt == "ros1bag" else meta,
                              chunk_size=2048)  # fmt: skip
        if src.is_dir():
            member = "metadata.yaml" if name == "ros2-metadata" else next(src.glob("*.db3")).name
            seeds[name] = Seed(name, (src / member).read_bytes(), src, member, filename)
        else:
            seeds[name] = Seed(name, src.read_bytes(), None, None, filename)
    return seeds


# ------------------------------------------------------------------ mutations

Op = tuple[Any, ...]


def _at(pos: float, n: int) -> int:
    return min(int(pos * n), max(n - 1, 0))


def mutate(data: bytes, ops: list[Op]) -> bytes:
    """Apply mutation ops; positions are fractions of the current length in [0, 1)."""
    buf = bytearray(data)
    for op in ops:
        kind, n = op[0], len(buf)
        if kind == "flip" and n:
            buf[_at(op[1], n)] ^= 1 << op[2]
        elif kind == "byte" and n:
            buf[_at(op[1], n)] = op[2]
        elif kind == "int" and n:  # a little-endian integer over a length / count field
            i, width, value = _at(op[1], n), op[2], op[3] % (1 << (8 * op[2]))
            buf[i : i + width] = value.to_bytes(width, "little")
        elif kind == "truncate":
            del buf[_at(op[1], n + 1) if n else 0 :]
        elif kind == "insert":
            i = _at(op[1], n + 1) if n else 0
            buf[i:i] = op[2]
        elif kind == "delete" and n:
            i = _at(op[1], n)
            del buf[i : i + op[2]]
        elif kind == "splice" and n:  # copy a range over another place (records look valid)
            src, dst = _at(op[1], n), _at(op[2], n)
            chunk = bytes(buf[src : src + op[3]])
            buf[dst : dst + len(chunk)] = chunk
        elif kind == "token":  # a special word in a text field
            i = _at(op[1], n + 1) if n else 0
            buf[i : i + op[3]] = op[2]
        elif kind == "dup" and n:  # repeat a range (duplicated records)
            i = _at(op[1], n)
            buf[i:i] = buf[i : i + op[2]]
    return bytes(buf)


def random_ops(rng: Any, max_ops: int = 4) -> list[Op]:
    """The standalone fuzzer's draw of what the hypothesis strategy draws."""
    ops: list[Op] = []
    for _ in range(rng.randint(1, max_ops)):
        kind = rng.choice(["flip", "flip", "byte", "int", "truncate", "insert", "delete",
                           "splice", "dup", "token"])  # fmt: skip
        p = rng.random()
        if kind == "flip":
            ops.append((kind, p, rng.randrange(8)))
        elif kind == "byte":
            ops.append((kind, p, rng.randrange(256)))
        elif kind == "int":
            ops.append((kind, p, rng.choice([1, 2, 4, 8]), rng.choice(INTERESTING)))
        elif kind == "truncate":
            ops.append((kind, p))
        elif kind == "insert":
            ops.append((kind, p, rng.randbytes(rng.randint(1, 64))))
        elif kind == "delete":
            ops.append((kind, p, rng.randint(1, 256)))
        elif kind == "token":
            ops.append((kind, p, rng.choice(TOKENS), rng.randint(0, 4)))
        elif kind == "splice":
            ops.append((kind, p, rng.random(), rng.randint(1, 512)))
        else:
            ops.append((kind, p, rng.randint(1, 512)))
    return ops


# --------------------------------------------------------------------- oracle


class FindingError(Exception):
    """The oracle saw something other than a result or a YawqError."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def expire(signum: int, frame: Any) -> None:
        raise TimeoutError(f"took longer than {seconds:g} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def oracle(path: Path, car: Path | None, map_file: Path | None) -> str:
    """Analyse ``path`` as ``yawq analyse`` would (without writing) and inspect it.

    ``car``: the vehicle file (with the channel map), else the log's embedded
    vehicle and map; ``map_file``: a ``--map`` file (wins over embedded maps). Returns ``"result"`` or ``"error"`` (a YawqError from analyse);
    raises :class:`FindingError` for anything else.
    """
    outcome = "result"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # reader warnings are reported in the summary instead
        try:
            with time_limit(TIME_LIMIT_S):
                try:
                    config = RunConfig(
                        vehicle_file=str(car) if car else None,
                        map_file=None if map_file is None else str(map_file),
                        criteria=Criteria(min_defined_fraction=0.5),
                        write=False,
                    )
                    out = run_one(str(path), prepare(config))
                    markdown(out.summary)
                    json.dumps(summary_json(out.summary), allow_nan=True)
                    annotated_table(out.result)
                except YawqError:
                    outcome = "error"
                with contextlib.suppress(YawqError):
                    inspect_log(str(path))
        except Exception as exc:  # MemoryError, TimeoutError, any bug
            raise FindingError(f"{type(exc).__name__}: {exc}") from exc
    return outcome


def inputs_for(
    seed: str, base: Path, embedded: bool, explicit_map: bool
) -> tuple[Path | None, Path | None]:
    """(vehicle file, map file) for a run: the log's embedded vehicle and map if
    ``embedded`` and it has them (CSV and ROS 1 bags carry none), else files."""
    table = seed in ("csv", "parquet", "vbo")
    car = None
    if seed in ("csv", "ros1bag", "vbo") or not embedded:
        car = base / ("car_plain.toml" if table else "car.toml")
    return car, (base / "map.toml" if explicit_map and not table else None)
