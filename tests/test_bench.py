"""The benchmark script runs in its quick mode (correctness only, no timing asserts)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench.py"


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
