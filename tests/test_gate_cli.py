"""The CI gate and pipeline contract, through the real CLI: exit codes, JUnit,
stdin and JSON Lines in a subprocess pipeline, --jobs, figures, folders."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import xmlschema

from .conftest import SAMPLES, invoke


@pytest.fixture
def logs(tmp_path: Path) -> Path:
    d = tmp_path / "logs"
    d.mkdir()
    for name in ("table1_under", "table1_over", "table1_neutral"):
        shutil.copy(SAMPLES / f"{name}.parquet", d)
    return d


def _longest_over(path: Path) -> float:
    res = invoke("analyse", str(path), "--json", "--no-write")
    return json.loads(res.stdout)["longest_s"]["over"]["duration_s"]


def test_criterion_at_just_below_and_just_above_the_limit(logs: Path) -> None:
    log = logs / "table1_over.parquet"
    longest = _longest_over(log)
    assert longest == pytest.approx(2.945)
    for limit, code in ((longest, 0), (longest + 1e-3, 0), (longest - 1e-3, 1)):
        res = invoke("analyse", str(log), "--no-write", "--max-over", repr(limit))
        assert res.exit_code == code, (limit, res.output)
    res = invoke("analyse", str(log), "--no-write", "--max-over", "0.3")
    assert res.stderr.startswith(
        f"yawq: FAIL {log}: longest over-steer segment 2.945 s > limit 0.300 s (at 0.055–3.000 s)"
    )


def test_exit_codes_for_many_logs(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert invoke("analyse", str(logs), "--out", str(out), "--max-over", "5").exit_code == 0
    assert invoke("analyse", str(logs), "--out", str(out), "--max-over", "0.3").exit_code == 1
    (logs / "broken.csv").write_text("time,steer\n0,0.1\n0.1,abc\n")
    res = invoke("analyse", str(logs), "--out", str(out), "--max-over", "0.3")
    assert res.exit_code == 2  # the worst seen
    # the others were still analysed
    assert (out / "table1_under.summary.json").exists()
    assert "| table1_over.parquet" not in res.stdout  # paths as given
    assert "ERROR" in res.stdout and "FAIL" in res.stdout and "PASS" in res.stdout
    assert res.stderr.count("yawq: error: ") == 1


def test_min_defined_fraction_fails_unassessable_log(tmp_path: Path) -> None:
    # a log driven straight: every sample undefined → never a pass
    log = tmp_path / "straight.csv"
    rows = ["time,steer,u,v,yaw_rate,fy_front,fy_rear"] + [
        f"{i / 100},0,10,0,0,0,0" for i in range(200)
    ]
    log.write_text("\n".join(rows) + "\n")
    car = SAMPLES / "table1_under.toml"
    res = invoke(
        "analyse",
        str(log),
        "--vehicle",
        str(car),
        "--no-write",
        "--min-defined-fraction",
        "0.5",
        "--json",
    )
    assert res.exit_code == 1
    summ = json.loads(res.stdout)
    assert summ["totals_s"]["undefined"] == pytest.approx(1.99)
    assert summ["passed"] is False and summ["checks"][0]["name"] == "min_defined_fraction"
    assert any("no sample could be assessed" in w for w in summ["warnings"])
    res = invoke("analyse", str(log), "--vehicle", str(car), "--no-write", "--max-over", "1")
    assert res.exit_code == 1  # an unassessed log does not pass a max-over gate either


def test_junit_report_parsed_back(logs: Path, tmp_path: Path) -> None:
    (logs / "broken.mcap").write_bytes(b"not an mcap")
    junit = tmp_path / "report.xml"
    res = invoke("analyse", str(logs), "--out", str(tmp_path / "o"), "--max-over", "0.3",
              "--max-over-fraction", "0.05", "--junit", str(junit))  # fmt: skip
    assert res.exit_code == 2
    schema = xmlschema.XMLSchema(Path(__file__).parent / "schemas" / "junit.xsd")
    schema.validate(str(junit))  # the file the CLI wrote, as a CI server would check it
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    assert suite is not None
    cases = suite.findall("testcase")
    assert len(cases) == 3 * 2 + 1  # 3 logs × 2 criteria + 1 read error
    failures = [c for c in cases if c.find("failure") is not None]
    errors = [c for c in cases if c.find("error") is not None]
    assert len(failures) == 2 and len(errors) == 1
    assert (
        int(suite.get("tests")) == 7
        and int(suite.get("failures")) == 2
        and int(suite.get("errors")) == 1
    )
    assert {c.get("classname") for c in failures} == {"yawq.table1_over"}
    msgs = sorted(c.find("failure").get("message") for c in failures)
    assert msgs[0].startswith(
        f"{logs / 'table1_over.parquet'}: longest over-steer segment 2.945 s > limit 0.300 s"
    )
    assert "broken.mcap" in errors[0].find("error").get("message")


def test_criteria_from_file_and_vehicle_file(logs: Path, tmp_path: Path) -> None:
    gate = tmp_path / "gate.toml"
    gate.write_text("[criteria]\nmax_over = 0.3\n")
    assert (
        invoke(
            "analyse", str(logs / "table1_over.parquet"), "--no-write", "--criteria", str(gate)
        ).exit_code
        == 1
    )
    # the command line overrides the file
    assert invoke("analyse", str(logs / "table1_over.parquet"), "--no-write", "--criteria", str(gate),
               "--max-over", "3").exit_code == 0  # fmt: skip
    car = tmp_path / "car.toml"
    car.write_text(
        (SAMPLES / "table1_over.toml").read_text() + "\n[criteria]\nmax_over_fraction = 0.5\n"
    )
    res = invoke("analyse", str(logs / "table1_over.parquet"), "--no-write", "--vehicle", str(car))
    assert res.exit_code == 1 and "over-steer 98.2 % of defined time > limit 50.0 %" in res.stderr
    gate.write_text("[criteria]\nmax_over = -1\n")
    res = invoke("analyse", str(logs), "--no-write", "--criteria", str(gate))
    assert res.exit_code == 2 and "gate.toml" in res.stderr


def test_stdin_and_json_lines_in_a_real_pipeline(logs: Path, tmp_path: Path) -> None:
    csv = SAMPLES / "table1_under.csv"
    car = SAMPLES / "table1_under.toml"
    cmd = f"cat {csv} | {sys.executable} -m yawq analyse - --format csv --vehicle {car} --json --out {tmp_path}"
    cmd += f' | {sys.executable} -c \'import json,sys; d=json.load(sys.stdin); print(d["totals_s"]["under"])\''
    proc = subprocess.run(cmd, shell=True, capture_output=True, text=True, check=True)
    assert float(proc.stdout) == pytest.approx(2.94)
    assert (tmp_path / "stdin.summary.json").exists()
    # many logs: one JSON object per line on stdout; progress and "wrote" only on stderr
    proc = subprocess.run([sys.executable, "-m", "yawq", "analyse", str(logs), "--json", "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0
    lines = proc.stdout.strip().splitlines()
    objs = [json.loads(x) for x in lines]
    assert [Path(o["file"]).name for o in objs] == [
        "table1_neutral.parquet",
        "table1_over.parquet",
        "table1_under.parquet",
    ]
    assert (
        "yawq: wrote" in proc.stderr and "\x1b[" not in proc.stderr
    )  # no colour when not a terminal


def test_stdin_needs_format(tmp_path: Path) -> None:
    res = invoke("analyse", "-", "--no-write", input=b"time,u\n0,1\n")
    assert res.exit_code == 2 and "needs --format" in res.stderr


def test_jobs_give_results_identical_to_serial(logs: Path, tmp_path: Path) -> None:
    serial, parallel = tmp_path / "s", tmp_path / "p"
    assert invoke("analyse", str(logs), "--out", str(serial)).exit_code == 0
    assert invoke("analyse", str(logs), "--out", str(parallel), "--jobs", "2").exit_code == 0
    names = sorted(p.name for p in serial.iterdir())
    assert names == sorted(p.name for p in parallel.iterdir()) and len(names) == 9
    for name in names:
        a, b = serial / name, parallel / name
        if name.endswith(".parquet"):
            assert pq.read_table(a).equals(pq.read_table(b))
            assert pq.read_schema(a).metadata == pq.read_schema(b).metadata
        else:
            assert a.read_bytes() == b.read_bytes()


def test_plot_and_html_report(tmp_path: Path) -> None:
    out = tmp_path / "r"
    res = invoke(
        "analyse",
        str(SAMPLES / "table1_under_sine.parquet"),
        "--out",
        str(out),
        "--plot",
        "--report",
        "html",
    )
    assert res.exit_code == 0, res.output
    png = (out / "table1_under_sine.png").read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    html = (out / "table1_under_sine.report.html").read_text()
    assert '<img src="data:image/png;base64,' in html
    summ = json.loads((out / "table1_under_sine.summary.json").read_text())
    for seg in summ["segments"]:
        assert f"{seg['start_s']:.3f}" in html
    res = invoke(
        "plot", str(out / "table1_under_sine.yawq.parquet"), "-o", str(tmp_path / "again.png")
    )
    assert res.exit_code == 0 and (tmp_path / "again.png").read_bytes().startswith(b"\x89PNG")


def test_folders_globs_and_name_collisions(tmp_path: Path) -> None:
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        shutil.copy(SAMPLES / "table1_under.parquet", tmp_path / sub / "run.parquet")
    shutil.copytree(SAMPLES / "table1_under_ros2", tmp_path / "a" / "bag_ros2")
    out = tmp_path / "out"
    res = invoke(
        "analyse", str(tmp_path / "a"), str(tmp_path / "b" / "*.parquet"), "--out", str(out)
    )
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir() if p.name.endswith(".summary.json"))
    assert names == ["a__run.summary.json", "b__run.summary.json", "bag_ros2.summary.json"]
    res = invoke("analyse", str(tmp_path / "nothing*.csv"), "--no-write")
    assert res.exit_code == 2 and "nothing*.csv" in res.stderr


def test_sidecar_vehicle_and_map_beside_the_log(tmp_path: Path) -> None:
    # run.csv + run.toml: no --vehicle needed; a ROS 1 bag + its .toml with [channels]
    for name in (
        "table1_under.csv",
        "table1_under.toml",
        "table1_under_ros1.bag",
        "table1_under_ros1.toml",
    ):
        shutil.copy(SAMPLES / name, tmp_path)
    res = invoke("analyse", str(tmp_path / "table1_under.csv"), "--json", "--no-write")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["vehicle"]["cr"] == 60000.0
    res = invoke("analyse", str(tmp_path / "table1_under_ros1.bag"), "--json", "--no-write")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["totals_s"]["under"] == pytest.approx(2.94)
    (tmp_path / "table1_under_ros1.toml").unlink()
    res = invoke("analyse", str(tmp_path / "table1_under_ros1.bag"), "--no-write")
    assert res.exit_code == 2 and "needs a channel map" in res.stderr


@pytest.mark.slow
def test_dask_cluster_gives_results_identical_to_serial(logs: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    serial, remote = tmp_path / "s", tmp_path / "d"
    assert invoke("analyse", str(logs), "--out", str(serial)).exit_code == 0
    # one worker process: the results still cross a process boundary (pickled)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster:  # fmt: skip
        res = invoke(
            "analyse",
            str(logs),
            "--out",
            str(remote),
            "--scheduler",
            cluster.scheduler_address,
            "--json",
        )
    assert res.exit_code == 0, res.output
    assert len(res.stdout.strip().splitlines()) == 3
    for name in sorted(p.name for p in serial.iterdir()):
        a, b = serial / name, remote / name
        if name.endswith(".parquet"):
            assert pq.read_table(a).equals(pq.read_table(b))
        else:
            assert a.read_bytes() == b.read_bytes()
    res = invoke("analyse", str(logs), "--no-write", "--scheduler", "tcp://127.0.0.1:9")
    assert res.exit_code == 2 and "cannot reach the Dask scheduler" in res.stderr


def test_strict_fails_a_log_with_any_warning(tmp_path: Path) -> None:
    """--strict (= --max-warnings 0): a multi-rate table gets a warning and fails (exit 1),
    in the JUnit report too; a clean sample passes; a criteria file may allow some."""
    import xml.etree.ElementTree as ET

    warned, clean = SAMPLES / "table1_under_joined.csv", SAMPLES / "table1_under.parquet"
    junit = tmp_path / "j.xml"
    res = invoke("analyse", str(warned), str(clean), "--no-write", "--strict", "--json",
                 "--junit", str(junit))  # fmt: skip
    assert res.exit_code == 1, res.output
    checks = [json.loads(line)["checks"][0] for line in res.stdout.splitlines()]
    assert [(c["name"], c["passed"], c["measured"]) for c in checks] == [
        ("max_warnings", False, 1.0), ("max_warnings", True, 0.0)]  # fmt: skip
    assert "1 warning(s) > limit 0 (first: multi-rate table" in checks[0]["message"]
    failures = ET.parse(junit).getroot().findall(".//failure")
    assert len(failures) == 1
    crit = tmp_path / "crit.toml"
    crit.write_text("[criteria]\nmax_warnings = 1\n")
    ok = invoke("analyse", str(warned), "--no-write", "--criteria", str(crit), "-q")
    assert ok.exit_code == 0, ok.output
