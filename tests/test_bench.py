"""The benchmark script runs in its quick mode (correctness only, no timing asserts)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from .conftest import ROOT

BENCH = ROOT / "benchmarks" / "bench.py"


@pytest.mark.slow
def test_benchmark_quick_mode(tmp_path: Path, capsys) -> None:
    spec = importlib.util.spec_from_file_location("bench", BENCH)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = tmp_path / "r.json"
    assert bench.main(["--quick", "--workdir", str(tmp_path / "w"), "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    assert [r["case"] for r in results] == [
        "core", "parquet", "parquet", "floor", "floor", "mcap", "ros1bag", "db3"
    ]  # fmt: skip
    for r in results:
        assert r["ratio"] > 0 and "baseline" in r
    assert "ratio" in capsys.readouterr().out


def test_the_floor_reads_parquet_as_yawq_does() -> None:
    """The floor's pyarrow read (no yawq import: its start-up is timed) uses the reader
    options of yawq.io.tabular.PARQUET_READ, so the ratio compares the same read."""
    from yawq.io.tabular import PARQUET_READ

    text = BENCH.read_text()
    options = ", ".join(f"{k}={v!r}" for k, v in PARQUET_READ.items())
    assert options == "pre_buffer=False, buffer_size=1048576"
    assert "pq.ParquetFile(log, pre_buffer=False, buffer_size=1 << 20).read()" in text
