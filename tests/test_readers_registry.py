"""The format registry: every format is a LogReader, detection goes through it, and
the readers do not depend on the sample/fixture writers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from yawq.io.readers import FORMATS, REGISTRY, detect_format, listed_suffixes

from .conftest import ROOT


def test_registry_entries_are_log_readers() -> None:
    assert FORMATS == ("csv", "parquet", "mcap", "bag", "ros2", "mdf")
    suffixes: list[str] = []
    for name, reader in REGISTRY.items():
        assert reader.name == name
        for attr in ("suffixes", "magic", "reads_bytes", "claims_folder", "read", "inventory"):
            assert hasattr(reader, attr), (name, attr)
        assert all(s.startswith(".") and s == s.lower() for s in reader.suffixes)
        suffixes += reader.suffixes
    assert len(suffixes) == len(set(suffixes))
    assert listed_suffixes() == (".csv", ".parquet", ".mcap", ".bag", ".db3", ".mf4")


@pytest.mark.parametrize(
    ("head", "fmt"),
    [
        (b"PAR1\x15\x04", "parquet"),
        (b"\x89MCAP0\r\n", "mcap"),
        (b"#ROSBAG V2.0\n", "bag"),
        (b"SQLite format 3\x00", "ros2"),
        (b"MDF     4.10    ", "mdf"),
        (b"UnFinMF 4.10    ", "mdf"),
        (b"t,u,v\n0,1,2\n", "csv"),
    ],
)
def test_detect_by_magic(tmp_path: Path, head: bytes, fmt: str) -> None:
    path = tmp_path / "log"  # no suffix: the first bytes decide
    path.write_bytes(head)
    assert detect_format(str(path)) == fmt
    assert detect_format("-", head) == fmt


def test_detect_by_suffix_and_folder(tmp_path: Path) -> None:
    for name, reader in REGISTRY.items():
        for suffix in reader.suffixes:
            path = tmp_path / f"x{suffix.upper()}"
            path.write_bytes(b"")
            assert detect_format(str(path)) == name
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("")
    assert detect_format(str(bag)) == "ros2"


def test_readers_do_not_import_the_writers() -> None:
    code = (
        "import sys, yawq.io.readers, yawq.io.mcap_log, yawq.io.ros_bag, yawq.inspect, "
        "yawq.io.formats.mdf; "
        "bad = [m for m in sys.modules if m.startswith('yawq.samples')]; "
        "assert not bad, bad"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
