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
    assert FORMATS == ("csv", "parquet", "mcap", "bag", "ros2", "mdf", "can", "vbo")
    suffixes: list[str] = []
    for name, reader in REGISTRY.items():
        assert reader.name == name
        for attr in ("suffixes", "magic", "reads_bytes", "claims_folder", "read", "inventory"):
            assert hasattr(reader, attr), (name, attr)
        assert all(s.startswith(".") and s == s.lower() for s in reader.suffixes)
        suffixes += reader.suffixes
    assert len(suffixes) == len(set(suffixes))
    assert listed_suffixes() == (
        ".csv", ".parquet", ".mcap", ".bag", ".db3", ".mf4", ".blf", ".vbo"
    )  # fmt: skip


@pytest.mark.parametrize(
    ("head", "fmt"),
    [
        (b"PAR1\x15\x04", "parquet"),
        (b"\x89MCAP0\r\n", "mcap"),
        (b"#ROSBAG V2.0\n", "bag"),
        (b"SQLite format 3\x00", "ros2"),
        (b"MDF     4.10    ", "mdf"),
        (b"UnFinMF 4.10    ", "mdf"),
        (b"LOGG\x90\x00\x00\x00\x04\x05\x06\x07", "can"),
        (b"File created on 22/10/2025 @ 11:35:31\r\n", "vbo"),
        (b"[header]\r\nsatellites\r\n", "vbo"),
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
        "import sys, yawq.io.readers, yawq.io.formats.mcap.log, yawq.io.formats.rosbag.bag, yawq.inspect, "
        "yawq.io.formats.mdf; "
        "bad = [m for m in sys.modules if m.startswith('yawq.samples')]; "
        "assert not bad, bad"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_every_format_is_found_in_folders_and_is_a_format_choice(tmp_path: Path) -> None:
    """The registry is the one list of formats: a file with any format's folder suffix
    is found by a folder scan, a folder a format claims is one log, and every format is
    a --format choice of analyse and compare."""
    from typer.main import get_command

    from yawq.app.inputs import expand_inputs
    from yawq.cli import app
    from yawq.io.readers import claimed_folder, folder_suffixes

    made = []
    for name, reader in REGISTRY.items():
        assert reader.folder_suffixes, name  # else its files would be skipped silently
        assert set(reader.folder_suffixes) <= set(reader.suffixes), name
        for suffix in reader.folder_suffixes:
            path = tmp_path / "logs" / name / f"run{suffix}"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"")
            made.append(str(path))
    (tmp_path / "logs" / "notes.txt").write_text("not a log")  # CSV's .txt only when named
    bag = tmp_path / "logs" / "ros2_bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("")
    (bag / "bag_0.db3").write_bytes(b"")
    assert claimed_folder(bag) == "ros2"
    assert expand_inputs([str(tmp_path / "logs")]) == sorted([*made, str(bag)])
    assert set(folder_suffixes()) == {s for r in REGISTRY.values() for s in r.folder_suffixes}
    commands = get_command(app).commands  # type: ignore[attr-defined]
    for command in ("analyse", "compare"):
        fmt = next(p for p in commands[command].params if "--format" in p.opts)
        assert tuple(fmt.type.choices) == tuple(REGISTRY), command
