"""The CLI through typer's runner: outputs agree with the library; errors are
one line, exit 2, and leave nothing behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from yawq.io.readers import read_log
from yawq.pipeline import analyse
from yawq.vehicle import load_vehicle

from .conftest import SAMPLES, child_env, invoke, sim, vehicle_toml, yawq_command


def test_analyse_writes_outputs_that_agree_with_the_library(under_run, tmp_path: Path) -> None:
    log, car, _ = under_run
    out = tmp_path / "results"
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(out))
    assert res.exit_code == 0, res.output
    assert "| under |" in res.stdout
    table = pq.read_table(out / "run.yawq.parquet")
    summ = json.loads((out / "run.summary.json").read_text())
    md = (out / "run.summary.md").read_text()
    lib = analyse(read_log(str(log)).signals, load_vehicle(car))
    np.testing.assert_array_equal(table.column("yawq_eps_d").to_numpy(), lib.eps_d)
    np.testing.assert_array_equal(table.column("yawq_eps_n").to_numpy(), lib.eps_n)
    qs = table.column("yawq_q_s")
    assert qs.null_count == int(np.isnan(lib.q_s).sum())  # undefined: null, not NaN
    np.testing.assert_array_equal(qs.to_numpy(zero_copy_only=False), lib.q_s)
    states = table.column("yawq_state").to_pylist()
    assert states[0] == "neutral" and states[-1] == "under"
    assert table.column("yawq_segment").to_pylist()[-1] == len(lib.segments) - 1
    canonical = ("time", "steer", "u", "v", "yaw_rate", "fy_front", "fy_rear", "ay", "yaw_acc")
    logged = pacsv.read_csv(log)
    for col in canonical:  # a canonical log: its columns as logged, and as yawq used them
        assert table.column(col).equals(logged.column(col)), col
        assert f"yawq_{col}" in table.column_names
    meta = table.schema.metadata
    settings = json.loads(meta[b"yawq.settings"])
    assert settings["epsilon"] == 0.05 and settings["vehicle"]["mass"] == 1300.0
    assert settings["options"]["min_speed"] == 1.0
    assert meta[b"yawq.version"] == b"0.1.0" and meta[b"yawq.source"] == str(log).encode()
    assert summ["file"] == str(log)
    assert summ["totals_s"] == pytest.approx(lib.totals_s)
    assert sum(summ["totals_s"].values()) == pytest.approx(summ["duration_s"])
    assert [s["state"] for s in summ["segments"]] == ["neutral", "under"]
    assert {"start_s", "end_s", "duration_s"} <= set(summ["segments"][0])
    assert "longest segment" in md and "under" in md


def test_json_prints_only_the_summary(under_run, tmp_path: Path) -> None:
    log, car, _ = under_run
    res = invoke(
        "analyse",
        str(log),
        "--vehicle",
        str(car),
        "--out",
        str(tmp_path),
        "--json",
        "--epsilon",
        "0.1",
    )
    assert res.exit_code == 0
    summ = json.loads(res.stdout)  # nothing else on stdout
    assert summ["epsilon"] == 0.1
    assert set(summ["totals_s"]) == {"under", "neutral", "over", "undefined"}


def test_sample_with_embedded_vehicle_needs_no_vehicle_file(tmp_path: Path) -> None:
    res = invoke("analyse", str(SAMPLES / "table1_under.parquet"), "--out", str(tmp_path), "--json")
    assert res.exit_code == 0, res.output
    summ = json.loads(res.stdout)
    assert summ["vehicle"]["cr"] == 60000.0
    assert summ["totals_s"]["under"] > 2.5


def test_out_defaults_to_current_directory(under_run, tmp_path: Path, monkeypatch) -> None:
    log, car, _ = under_run
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    assert invoke("analyse", str(log), "--vehicle", str(car)).exit_code == 0
    assert sorted(p.name for p in work.iterdir()) == [
        "run.summary.json",
        "run.summary.md",
        "run.yawq.parquet",
    ]


def test_vehicle_file_analysis_section_and_cli_override(under_run, tmp_path: Path) -> None:
    log, car, _ = under_run
    car.write_text(car.read_text() + "\n[analysis]\nepsilon = 0.2\nmin_speed = 2.0\n")
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(tmp_path), "--json")
    summ = json.loads(res.stdout)
    assert summ["epsilon"] == 0.2 and summ["options"]["min_speed"] == 2.0
    res = invoke(
        "analyse",
        str(log),
        "--vehicle",
        str(car),
        "--out",
        str(tmp_path),
        "--json",
        "--epsilon",
        "0.01",
    )
    assert json.loads(res.stdout)["epsilon"] == 0.01


def test_simulate_then_analyse_without_vehicle(tmp_path: Path) -> None:
    v, _ = sim("over")
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    out = tmp_path / "run.parquet"
    res = invoke("simulate", "--vehicle", str(car), "--speed", "10", "--steer", "step",
              "--amplitude", "0.02", "--duration", "3", "--rate", "1000", "--out", str(out))  # fmt: skip
    assert res.exit_code == 0, res.output
    assert pq.read_table(out).num_rows == 3001
    res = invoke("analyse", str(out), "--out", str(tmp_path), "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["totals_s"]["over"] > 2.9


def test_simulate_trace_matches_builtin(tmp_path: Path) -> None:
    v, ref = sim("under", "ramp", ramp_time=0.5, rate=200.0)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    trace = tmp_path / "steer.csv"
    trace.write_text("time,steer\n0,0\n0.5,0.02\n3.0,0.02\n")
    out = tmp_path / "t.parquet"
    res = invoke("simulate", "--vehicle", str(car), "--steer", "trace", "--trace", str(trace),
              "--rate", "200", "--out", str(out))  # fmt: skip
    assert res.exit_code == 0, res.output
    got = read_log(str(out)).signals
    np.testing.assert_allclose(got.get("yaw_rate"), ref.get("yaw_rate"), rtol=1e-12, atol=1e-15)


# -- errors: exit 2, one line naming the file and the problem, no output -------------


def _assert_clean_error(res, out: Path, *fragments: str) -> None:
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert "\n" not in err and err.startswith("yawq: error: "), err
    assert "Traceback" not in res.output
    for f in fragments:
        assert f in err, err
    assert not out.exists() or not any(out.iterdir())


BAD_VEHICLES = [
    (
        "[vehicle]\nmass = -1300.0\nyaw_inertia = 2000.0\na = 1.2\nb = 1.4\n",
        "vehicle.mass must be positive",
    ),
    (
        "[vehicle]\nmass = 1300.0\nyaw_inertia = 2000.0\na = 0.0\nb = 1.4\n",
        "vehicle.a must be positive",
    ),
    (
        "[vehicle]\nmass = 'heavy'\nyaw_inertia = 2000.0\na = 1.2\nb = 1.4\n",
        "vehicle.mass must be a number",
    ),
    ("[vehicle]\nmass = 1300.0\na = 1.2\nb = 1.4\n", "missing yaw_inertia"),
    ("[vehicle\nmass = 1", "not valid TOML"),
    ("[car]\nmass = 1\n", "unknown section"),
]


@pytest.mark.parametrize(("text", "msg"), BAD_VEHICLES)
def test_bad_vehicle_file(under_run, tmp_path: Path, text: str, msg: str) -> None:
    log, car, _ = under_run
    car.write_text(text)
    out = tmp_path / "out"
    _assert_clean_error(
        invoke("analyse", str(log), "--vehicle", str(car), "--out", str(out)), out, str(car), msg
    )


def _csv_case(tmp_path: Path, log: Path, kind: str) -> tuple[Path, str]:
    lines = log.read_text().splitlines()
    bad = tmp_path / f"{kind}.csv"
    if kind == "missing_column":
        header = lines[0].split(",")
        i = header.index("yaw_rate")
        bad.write_text(
            "\n".join(",".join(c for j, c in enumerate(r.split(",")) if j != i) for r in lines)
        )
        return bad, "column 'yaw_rate' missing (have: time, steer, u, v, fy_front"
    if kind == "empty":
        bad.write_text("")
        return bad, "file is empty"
    if kind == "header_only":
        bad.write_text(lines[0] + "\n")
        return bad, "no data rows"
    if kind == "non_numeric":
        rows = [r.split(",") for r in lines]
        rows[5][rows[0].index("u")] = "fast"
        bad.write_text("\n".join(",".join(r) for r in rows))
        return bad, "column 'u' (u) is not numeric: 'fast' at row 5 (line 6)"
    if kind == "backwards_time":
        rows = lines[:1] + lines[1:10] + [lines[5]] + lines[10:]
        bad.write_text("\n".join(rows))
        return bad, "time stamps are not strictly increasing: 1 backward step(s) and 0 repeated"
    if kind == "binary":
        bad.write_bytes(bytes(range(256)) * 4)
        return bad, "not a CSV file"
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind", ["missing_column", "empty", "header_only", "non_numeric", "backwards_time", "binary"]
)
def test_bad_log(under_run, tmp_path: Path, kind: str) -> None:
    log, car, _ = under_run
    bad, msg = _csv_case(tmp_path, log, kind)
    before = bad.read_bytes()
    out = tmp_path / "out"
    _assert_clean_error(
        invoke("analyse", str(bad), "--vehicle", str(car), "--out", str(out)), out, str(bad), msg
    )
    assert bad.read_bytes() == before  # input untouched


def test_missing_file_and_no_vehicle(tmp_path: Path, under_run) -> None:
    log, _, _ = under_run
    out = tmp_path / "out"
    _assert_clean_error(
        invoke("analyse", str(tmp_path / "nope.csv"), "--out", str(out)),
        out,
        "nope.csv",
        "file not found",
    )
    _assert_clean_error(invoke("analyse", str(log), "--out", str(out)), out, "no vehicle data")


def test_sort_time_sorts_and_reports(under_run, tmp_path: Path) -> None:
    log, car, _ = under_run
    bad, _ = _csv_case(tmp_path, log, "backwards_time")
    res = invoke(
        "analyse", str(bad), "--vehicle", str(car), "--out", str(tmp_path), "--json", "--sort-time"
    )
    assert res.exit_code == 0
    summ = json.loads(res.stdout)
    assert any("sorted" in w and "1 repeated stamp(s) dropped" in w for w in summ["warnings"])
    assert summ["samples"] == 601


def test_never_overwrites_input(tmp_path: Path) -> None:
    # the input is a link whose target sits where an output would go
    v, s = sim("under", rate=100.0)
    from yawq.outputs.logs import write_log

    out = tmp_path / "out"
    out.mkdir()
    target = out / "x.summary.json"
    write_log(s, tmp_path / "x.csv", v.to_dict())
    (tmp_path / "x.csv").rename(target)
    log = tmp_path / "x.csv"
    log.symlink_to(target)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    before = target.read_bytes()
    res = invoke("analyse", str(log), "--vehicle", str(car), "--out", str(out))
    assert res.exit_code == 2 and "refusing to overwrite the input" in res.stderr
    assert target.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["x.summary.json"]


def test_prefer_jemalloc_unless_the_environment_chooses(monkeypatch: pytest.MonkeyPatch) -> None:
    import pyarrow as pa

    from yawq.app.parallel import prefer_jemalloc

    before = pa.default_memory_pool()
    try:
        pa.set_memory_pool(pa.system_memory_pool())
        monkeypatch.setenv("ARROW_DEFAULT_MEMORY_POOL", "system")
        prefer_jemalloc()
        assert pa.default_memory_pool().backend_name == "system"  # the user's choice stands
        monkeypatch.delenv("ARROW_DEFAULT_MEMORY_POOL")
        prefer_jemalloc()
        try:
            pa.jemalloc_memory_pool()
        except NotImplementedError:  # a pyarrow build without jemalloc keeps its pool
            assert pa.default_memory_pool().backend_name == "system"
        else:
            assert pa.default_memory_pool().backend_name == "jemalloc"
    finally:
        pa.set_memory_pool(before)


def test_keep_freed_memory_unless_the_environment_chooses() -> None:
    """glibc takes the thresholds (Linux); an explicit malloc tunable in the
    environment stands. In fresh processes: the setting is process-wide."""
    import platform

    code = "from yawq.app.parallel import keep_freed_memory; print(keep_freed_memory())"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MALLOC_", "GLIBC_TUNABLES"))}
    took = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    glibc = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"
    assert took.stdout.strip() == str(glibc)
    env["MALLOC_MMAP_THRESHOLD_"] = "65536"
    mine = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert mine.stdout.strip() == "False"


def test_one_blas_thread_unless_the_environment_chooses() -> None:
    """The command sets one BLAS thread before numpy loads; a user's setting stands."""
    code = (
        "import os, sys; from yawq.entry import single_threaded_blas; single_threaded_blas(); "
        "print(os.environ['OPENBLAS_NUM_THREADS'], 'numpy' in sys.modules)"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.split() == ["1", "False"]
    env["OPENBLAS_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.split() == ["2", "False"]


def test_choice_enums_are_the_library_choices() -> None:
    """Every fixed choice of the CLI is exactly the library's list, in its order."""
    from yawq import cli_args
    from yawq.cli_options import parameter
    from yawq.io.readers import FORMATS
    from yawq.options import CONVENTIONS, FORCE_METHODS
    from yawq.sim import STEER_KINDS

    pairs = [(cli_args.LogFormat, FORMATS), (cli_args.SteerInput, STEER_KINDS)]
    for enum, library in pairs:
        assert tuple(e.value for e in enum) == tuple(library), enum
    for name, library in (("forces", FORCE_METHODS), ("convention", CONVENTIONS)):
        enum = parameter(name).annotation.__origin__.__args__[0]  # Annotated[Enum | None, ...]
        assert tuple(e.value for e in enum) == tuple(library), name


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["analyse", "x.csv", "--forces", "bogus"], ("--forces", "'bogus'", "'auto'", "'logged'")),
        (["analyse", "x.csv", "--convention", "ned"], ("--convention", "'ned'", "'iso'", "'sae'")),
        (["analyse", "x.csv", "--report", "pdf"], ("--report", "'pdf'", "'html'")),
        (["analyse", "x.csv", "--jobs", "two"], ("Invalid value for '--jobs'",)),
        (["analyse", "x.csv", "--no-such-flag"], ("No such option", "--no-such-flag")),
        (["simulate", "-V", "car.toml", "-o", "x.parquet", "--steer", "zigzag"], ("'zigzag'",)),
    ],
)
def test_command_line_mistakes_are_one_line(args: list[str], needles: tuple[str, ...]) -> None:
    """One line naming the option, the value and the choices (click words them differently
    from release to release)."""
    res = invoke(*args)
    assert res.exit_code == 2
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("yawq: error: command line: "), res.stderr
    assert all(n in lines[0] for n in needles), lines[0]


def test_start_up_loads_neither_numpy_nor_pyarrow() -> None:
    """``yawq --version`` and ``--help`` stay fast: the CLI's module, its options and the
    --format choices import no numerical library (the readers are loaded when used)."""
    code = (
        "import sys, yawq.cli; "
        "bad = [m for m in ('numpy', 'pyarrow', 'pandas', 'yawq.io.readers') if m in sys.modules]; "
        "assert not bad, bad"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_a_log_without_a_map_is_pointed_to_inspect(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    log.write_text("t,steer,u\n0,0,1\n0.1,0,1\n")
    res = invoke("analyse", str(log), "--no-write")
    assert res.exit_code == 2
    assert res.stderr.strip().endswith(f"; `yawq inspect {log}` proposes a channel map")


def test_debug_is_taken_anywhere_before_a_double_dash(tmp_path: Path) -> None:
    """--debug after the subcommand (click refused it there) is moved before it."""
    import subprocess

    from yawq.entry import debug_first

    assert debug_first(["analyse", "x.csv", "--debug"]) == ["--debug", "analyse", "x.csv"]
    assert debug_first(["analyse", "--", "--debug"]) == ["analyse", "--", "--debug"]
    assert debug_first(["inspect", "x"]) == ["inspect", "x"]
    log = tmp_path / "run.csv"
    log.write_text("time,u\n0,1\n")
    proc = subprocess.run(yawq_command("analyse", log, "--no-write", "--debug"),
                          capture_output=True, text=True, env=child_env(), timeout=120)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"yawq: error: {log}: no vehicle data"), proc.stderr


def test_shell_completion_is_offered() -> None:
    res = invoke("--help")
    assert "--install-completion" in res.stdout and "--show-completion" in res.stdout
