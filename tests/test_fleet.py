"""Fleets: the per-task grouping of logs (order kept, large logs alone, enough tasks
per worker) and the fleet benchmark in its quick mode (correctness only, no timing
asserts)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from yawq.app import parallel
from yawq.app.parallel import CHUNK_BYTES, CHUNK_LOGS, CHUNKS_PER_WORKER, task_chunks
from yawq.app.settings import RunConfig, prepare

from .conftest import ROOT

FLEET = ROOT / "benchmarks" / "fleet.py"


def _work(tmp_path: Path, sizes: list[int]) -> list[parallel.Work]:
    prep = prepare(RunConfig())
    items = []
    for i, size in enumerate(sizes):
        p = tmp_path / f"log{i}.parquet"
        p.write_bytes(b"x" * size)
        items.append((str(p), prep, f"log{i}"))
    return items


def test_small_logs_are_grouped_in_order(tmp_path: Path) -> None:
    work = _work(tmp_path, [1000] * 200)
    chunks = task_chunks(work, 2)
    assert [item for c in chunks for item in c] == work  # every log once, in order
    assert max(len(c) for c in chunks) == CHUNK_LOGS
    assert len(chunks) >= CHUNKS_PER_WORKER * 2


def test_few_or_large_logs_are_tasks_of_their_own(tmp_path: Path) -> None:
    assert [len(c) for c in task_chunks(_work(tmp_path, [1000] * 6), 2)] == [1] * 6
    big = CHUNK_BYTES // 2 + 1
    work = _work(tmp_path, [big, big, 10, 10, CHUNK_BYTES + 1, 10] * 20)
    chunks = task_chunks(work, 1)
    assert [item for c in chunks for item in c] == work
    for c in chunks:
        sizes = [Path(item[0]).stat().st_size for item in c]
        assert sum(sizes) <= CHUNK_BYTES or len(c) == 1
    missing = [("/no/such/log.csv", work[0][1], "x"), *work[:3]]
    assert [item for c in task_chunks(missing, 1) for item in c] == missing


@pytest.mark.parametrize("jobs", [2, 3])
def test_grouped_runs_give_the_serial_reports(tmp_path: Path, jobs: int) -> None:
    """Many small logs through --jobs: the reports of a serial run, in input order."""
    from yawq.outputs.logs import write_log
    from yawq.samples import table1_vehicle
    from yawq.sim import Manoeuvre, simulate

    v = table1_vehicle("under")
    paths = []
    for i in range(40):
        s = simulate(v, Manoeuvre(steer="sine", duration=0.5 + 0.01 * i, rate=200.0))
        paths.append(tmp_path / f"run{i:02d}.parquet")
        write_log(s, paths[-1], v.to_dict())
    (tmp_path / "bad.csv").write_text("time,steer\n0,1\n")  # an error among them
    logs = sorted(str(p) for p in tmp_path.iterdir())
    prep = prepare(RunConfig(write=False))
    serial = list(parallel.run_many(logs, prep, 1))
    grouped = list(parallel.run_many(logs, prep, jobs))
    assert [r.path for r in grouped] == logs
    assert [r.error for r in grouped] == [r.error for r in serial]
    assert [r.summary and r.summary.totals_s for r in grouped] == [
        r.summary and r.summary.totals_s for r in serial
    ]


@pytest.mark.slow
def test_fleet_benchmark_quick_mode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = importlib.util.spec_from_file_location("fleet", FLEET)
    assert spec is not None and spec.loader is not None
    fleet = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fleet)
    out = tmp_path / "r.json"
    assert fleet.main(["--quick", "--workdir", str(tmp_path / "w"), "--json", str(out)]) == 0
    results = json.loads(out.read_text())
    assert [r["batch"] for r in results] == ["small", "large"]
    for r in results:
        assert r["speedup"] > 0 and r["dask_vs_jobs"] > 0
    assert "speed-up" in capsys.readouterr().out
