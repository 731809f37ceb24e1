"""Hostile batches through the real CLI: what one odd log (or signal) does to a run.

The promise is the one of ``tests/test_bad_inputs.py``: a clear one-line
``yawq: error: <file>: <problem>`` with exit 2, or a result with a warning;
never an internal error, a traceback, a hang, or a whole batch lost to one log.
Here: logs sharing a stem in one call, FIFOs and sockets, closed or empty
standard input, a ``--junit`` path that cannot be written, SIGINT and SIGTERM
at any moment (also with ``--jobs``), and file names with control characters.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import pytest
import xmlschema

from yawq.app.inputs import expand_inputs, output_stems
from yawq.errors import InputError, display_path

from .conftest import SAMPLES, big_sine_log, child_env, invoke, yawq_command

OUTPUTS = (".yawq.parquet", ".summary.json", ".summary.md")
JUNIT_XSD = Path(__file__).parent / "schemas" / "junit.xsd"
BROKEN = "time,steer\n0,0.1\n0.1,abc\n"
POSIX = pytest.mark.skipif(sys.platform == "win32", reason="POSIX only")


def run_yawq(*args: str | Path, timeout: float = 60, **kw: object) -> subprocess.CompletedProcess:
    cmd = yawq_command(*args)
    return subprocess.run(cmd, env=child_env(), capture_output=True, timeout=timeout, **kw)


@pytest.fixture
def car(tmp_path: Path) -> Path:
    p = tmp_path / "car.toml"
    shutil.copy(SAMPLES / "table1_under.toml", p)
    return p


def good(p: Path) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix == ".parquet":
        shutil.copy(SAMPLES / "table1_under.parquet", p)
    else:
        shutil.copy(SAMPLES / "table1_under.csv", p)
    return p


def summaries(out: Path) -> dict[str, str]:
    """Output stem → the log its summary is of; and every output set is complete."""
    files = sorted(p.name for p in out.iterdir())
    stems = sorted(n[: -len(".summary.json")] for n in files if n.endswith(".summary.json"))
    assert files == sorted(s + e for s in stems for e in OUTPUTS), files
    return {s: json.loads((out / f"{s}.summary.json").read_text())["file"] for s in stems}


def assert_clean_stderr(text: str) -> None:
    assert "Traceback" not in text and "internal error" not in text, text
    assert all(line.startswith("yawq: ") for line in text.splitlines()), text


# -- 1. logs with the same stem in one batch --------------------------------------------


def test_same_stem_in_folders_and_a_flattened_name(
    tmp_path: Path, car: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The reproduction: ``yawq analyse a b a__run.csv`` aborted the batch."""
    monkeypatch.chdir(tmp_path)
    for p in ("a/run.csv", "b/run.csv", "a__run.csv"):
        good(Path(p))
    got = []
    for out in ("out1", "out2"):
        res = invoke("analyse", "a", "b", "a__run.csv", "-V", car, "-o", out)
        assert res.exit_code == 0, res.output
        assert_clean_stderr(res.stderr)
        got.append(summaries(Path(out)))
    assert got[0] == got[1]  # deterministic
    assert got[0] == {"a__run": "a__run.csv", "a__run~2": "a/run.csv", "b__run": "b/run.csv"}
    # the same logs as one folder argument
    root = Path("root")
    for p in ("a/run.csv", "b/run.csv", "a__run.csv"):
        shutil.copytree(p, root / p) if Path(p).is_dir() else good(root / p)
    res = invoke("analyse", root, "-V", car, "-o", "out3")
    assert res.exit_code == 0, res.output
    assert summaries(Path("out3")) == {
        "a__run": "root/a__run.csv",
        "a__run~2": "root/a/run.csv",
        "b__run": "root/b/run.csv",
    }


def test_same_stem_different_suffix_and_subfolder(
    tmp_path: Path, car: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    for p in ("logs/run.csv", "logs/run.parquet", "logs/sub/run.csv", "logs/Run.csv"):
        good(Path(p))
    res = invoke("analyse", "logs", "-V", car, "-o", "out")
    assert res.exit_code == 0, res.output
    assert summaries(Path("out")) == {
        "Run.csv": "logs/Run.csv",  # names are compared ignoring case (macOS, Windows)
        "run.csv~2": "logs/run.csv",
        "run.parquet": "logs/run.parquet",
        "sub__run": "logs/sub/run.csv",
    }


def test_output_stems_are_distinct_for_any_order() -> None:
    paths = ["a/run.csv", "b/run.csv", "a__run.csv", "a__run~2.csv", "run.csv", "x/a/run.csv"]
    for shift in range(len(paths)):
        order = paths[shift:] + paths[:shift]
        stems = output_stems(order)
        assert set(stems) == set(order)
        assert len({s.casefold() for s in stems.values()}) == len(order), stems
        assert output_stems(order) == stems
    assert output_stems(["x/run.csv"]) == {"x/run.csv": "run"}


# -- 2. FIFOs, sockets and devices ---------------------------------------------------------


@POSIX
def test_fifo_in_a_folder_is_skipped_with_a_warning(tmp_path: Path, car: Path) -> None:
    logs = tmp_path / "logs"
    good(logs / "run.csv")
    os.mkfifo(logs / "pipe.csv")
    res = run_yawq("analyse", logs, "-V", car, "-o", tmp_path / "out")
    assert res.returncode == 0, res.stderr
    err = res.stderr.decode()
    assert f"yawq: warning: {logs / 'pipe.csv'}: not a regular file, skipped\n" in err
    assert_clean_stderr(err)
    assert summaries(tmp_path / "out") == {"run": str(logs / "run.csv")}


@POSIX
def test_socket_and_fifo_by_glob_are_skipped(tmp_path: Path, car: Path) -> None:
    logs = tmp_path / "logs"
    good(logs / "run.csv")
    os.mkfifo(logs / "a.csv")
    sock = socket.socket(socket.AF_UNIX)
    try:
        sock.bind(str(logs / "s.csv"))
        warned: list[str] = []
        assert expand_inputs([str(logs)], warned.append) == [str(logs / "run.csv")]
        assert warned == [f"{logs / n}: not a regular file, skipped" for n in ("a.csv", "s.csv")]
        res = run_yawq("analyse", f"{logs}/*.csv", "-V", car, "--no-write")
    finally:
        sock.close()
    assert res.returncode == 0, res.stderr
    assert res.stderr.decode().count("not a regular file, skipped") == 2


@POSIX
def test_fifo_named_directly_is_an_error_not_a_hang(tmp_path: Path, car: Path) -> None:
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    res = run_yawq("analyse", fifo, "-V", car, "-o", tmp_path / "out")
    assert res.returncode == 2
    err = res.stderr.decode()
    assert (
        err
        == f"yawq: error: {fifo}: not a regular file (a FIFO, socket or device); use - for a pipe\n"
    )
    # with a good log beside it: that one is analysed, the exit code is still 2
    res = run_yawq("analyse", good(tmp_path / "run.csv"), fifo, "-V", car, "-o", tmp_path / "out")
    assert res.returncode == 2
    assert_clean_stderr(res.stderr.decode())
    assert summaries(tmp_path / "out") == {"run": str(tmp_path / "run.csv")}


# -- 3. standard input and --junit ---------------------------------------------------------


@POSIX
def test_closed_standard_input(tmp_path: Path, car: Path) -> None:
    cmd = f'exec "{sys.executable}" -m yawq analyse - --format csv -V "{car}" --no-write <&-'
    res = subprocess.run(["sh", "-c", cmd], env=child_env(), capture_output=True, timeout=60)
    assert res.returncode == 2
    assert res.stderr.decode() == "yawq: error: -: standard input is closed\n"


def test_empty_standard_input(tmp_path: Path, car: Path) -> None:
    res = run_yawq("analyse", "-", "--format", "csv", "-V", car, "--no-write", input=b"")
    assert res.returncode == 2
    assert res.stderr.decode() == "yawq: error: -: file is empty\n"
    res = invoke("analyse", "-", "--format", "csv", "-V", car, "--no-write")  # in-process too
    assert res.exit_code == 2 and res.stderr == "yawq: error: -: file is empty\n"


def test_junit_at_a_folder_fails_before_analysing(tmp_path: Path, car: Path) -> None:
    log = good(tmp_path / "run.csv")
    (tmp_path / "reports").mkdir()
    out = tmp_path / "out"
    res = invoke("analyse", log, "-V", car, "-o", out, "--junit", tmp_path / "reports")
    assert res.exit_code == 2
    assert res.stderr == (
        f"yawq: error: {tmp_path / 'reports'}: cannot write output (it is a folder, not a file)\n"
    )
    assert not out.exists()  # failed fast: nothing analysed, nothing written
    assert list((tmp_path / "reports").iterdir()) == []


@pytest.mark.parametrize("where", ["below_a_file", "the_input"])
def test_junit_that_cannot_be_written(tmp_path: Path, car: Path, where: str) -> None:
    log = good(tmp_path / "run.csv")
    (tmp_path / "afile").write_text("x")
    junit = tmp_path / "afile" / "deeper" / "r.xml" if where == "below_a_file" else log
    res = invoke("analyse", log, "-V", car, "-o", tmp_path / "out", "--junit", junit)
    assert res.exit_code == 2
    assert len(res.stderr.splitlines()) == 1 and res.stderr.startswith("yawq: error: ")
    assert ("it is a file, not a folder" if where == "below_a_file" else "refusing") in res.stderr
    assert not (tmp_path / "out").exists()
    assert (tmp_path / "afile").read_text() == "x"


# -- 4. SIGINT and SIGTERM ------------------------------------------------------------------


@pytest.fixture(scope="module")
def big(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 2000 s, 1 kHz sine-steer log (a run takes 2-3 s) and its vehicle."""
    return big_sine_log(tmp_path_factory.mktemp("big"), 2000)


def start(*args: str | Path) -> subprocess.Popen[bytes]:
    cmd = yawq_command("analyse", *args, "--quiet")
    return subprocess.Popen(cmd, env=child_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def children(pid: int) -> list[int]:
    """Child processes of ``pid`` (Linux /proc)."""
    kids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == pid:
                kids.append(int(d))
    return kids


def wait_for_temporary(out: Path, proc: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        if out.exists() and any(p.name.endswith(".tmp") for p in out.iterdir()):
            return
        time.sleep(0.002)
    raise AssertionError("no temporary output appeared")


def assert_interrupted(proc: subprocess.Popen[bytes], code: int, out: Path) -> None:
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err.decode()
    assert err.decode() == "yawq: interrupted\n"  # one line, no traceback, no "Aborted!"
    if out.exists():
        names = [p.name for p in out.iterdir()]
        assert not [n for n in names if n.startswith(".") or n.endswith(".tmp")], names
        summaries(out)  # only complete sets of outputs (logs that finished before)


@POSIX
@pytest.mark.parametrize(("sig", "delay"), [(signal.SIGINT, 0.2), (signal.SIGTERM, 0.1)])
def test_signal_during_start_up(
    big: tuple[Path, Path], tmp_path: Path, sig: signal.Signals, delay: float
) -> None:
    """During the imports (~0.3-0.5 s): no swallowed Ctrl-C, no click "Aborted!".

    On a loaded machine the interpreter may not have reached yawq's first line
    (where the handlers are installed) after ``delay``: the signal's default
    action then ends it before anything of yawq ran, which is tried again later."""
    log, car = big
    out = tmp_path / "out"
    for attempt in range(4):
        proc = start(log, "-V", car, "-o", out)
        time.sleep(delay * (attempt + 1))
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        # killed by the default action (SIGTERM) or Python's own KeyboardInterrupt (SIGINT)
        # before yawq's handlers were installed: nothing of yawq to check yet
        if proc.returncode == -sig and (not err or err.rstrip().endswith(b"KeyboardInterrupt")):
            continue
        assert proc.returncode == 128 + sig, err.decode()
        assert err.decode() == "yawq: interrupted\n"  # one line, no traceback, no "Aborted!"
        break
    else:
        pytest.fail("the interpreter never reached yawq before the signal")
    assert not out.exists() or list(out.iterdir()) == []


@pytest.mark.slow
@POSIX
def test_sigint_mid_run_and_sigterm_mid_write(big: tuple[Path, Path], tmp_path: Path) -> None:
    log, car = big
    out = tmp_path / "out"
    proc = start(log, "-V", car, "-o", out)
    time.sleep(0.9)  # after the imports, while reading and analysing
    proc.send_signal(signal.SIGINT)
    assert_interrupted(proc, 130, out)
    assert not out.exists() or list(out.iterdir()) == []
    for sig in (signal.SIGTERM, signal.SIGINT):
        proc = start(log, "-V", car, "-o", out)
        wait_for_temporary(out, proc)
        proc.send_signal(sig)
        assert_interrupted(proc, 128 + sig, out)


@pytest.mark.slow
@POSIX
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_with_jobs_stops_the_workers(
    big: tuple[Path, Path], tmp_path: Path, sig: signal.Signals
) -> None:
    log, car = big
    logs = tmp_path / "logs"
    logs.mkdir()
    for i in range(3):
        os.link(log, logs / f"b{i}.parquet")
    out = tmp_path / "out"
    proc = start(logs, "-V", car, "-o", out, "--jobs", "2")
    wait_for_temporary(out, proc)
    workers = children(proc.pid)
    assert workers, "no worker processes"
    proc.send_signal(sig)
    assert_interrupted(proc, 128 + sig, out)
    assert [w for w in workers if Path(f"/proc/{w}").exists()] == []  # stopped and reaped


# -- 5. control characters in file names ----------------------------------------------------


def test_display_path() -> None:
    assert display_path("bad\nname.csv") == "bad\\nname.csv"
    assert display_path("x\x1b[31m.csv") == "x\\x1b[31m.csv"
    assert display_path("a\tb\r\x7f\u202e\u2028") == "a\\tb\\r\\x7f\\u202e\\u2028"
    assert display_path(os.fsdecode(b"caf\xe9.csv")) == "caf\\xe9.csv"
    assert display_path("dir/ok é.csv") == "dir/ok é.csv"
    assert str(InputError("column missing", "a\nb.csv")) == "a\\nb.csv: column missing"


@pytest.fixture
def nasty(tmp_path: Path) -> Iterator[tuple[Path, Path]]:
    d = tmp_path / "logs"
    d.mkdir()
    (d / "bad\nname.csv").write_text(BROKEN)
    good(d / "red\x1b[31m.csv")
    yield d / "bad\nname.csv", d / "red\x1b[31m.csv"


def test_control_characters_in_error_and_wrote_lines_and_junit(
    tmp_path: Path, car: Path, nasty: tuple[Path, Path]
) -> None:
    bad, _red = nasty
    junit = tmp_path / "report.xml"
    out = tmp_path / "out"
    res = invoke("analyse", bad.parent, "-V", car, "-o", out, "--junit", junit, "--max-over", "1")
    assert res.exit_code == 2, res.output
    assert "\x1b" not in res.output
    errors = [line for line in res.stderr.splitlines() if line.startswith("yawq: error:")]
    assert len(errors) == 1 and errors[0].startswith(f"yawq: error: {bad.parent}/bad\\nname.csv: ")
    assert_clean_stderr(res.stderr)
    assert f"yawq: wrote {out}/red\\x1b[31m.summary.json" in res.stderr.splitlines()
    assert "| " + f"{bad.parent}/red\\x1b[31m.csv" in res.stdout  # the combined table
    text = junit.read_text("utf-8")
    xmlschema.XMLSchema(JUNIT_XSD).validate(text)
    root = ET.fromstring(text.encode("utf-8"))
    cases = root.findall("testsuite/testcase")
    assert [c.get("classname") for c in cases] == ["yawq.bad\\nname", "yawq.red\\x1b[31m"]
    assert cases[0].find("error").get("message").startswith(f"{bad.parent}/bad\\nname.csv: ")
    # the Markdown summary of the one log names it on one line
    md = (out / "red\x1b[31m.summary.md").read_text()
    assert md.splitlines()[0] == f"# yawq summary: {bad.parent}/red\\x1b[31m.csv"


def test_control_characters_in_warnings_and_fail_lines(tmp_path: Path, car: Path) -> None:
    text = (SAMPLES / "table1_under.csv").read_text().splitlines()
    cells = text[5].split(",")
    cells[3] = "nan"  # one NaN sample: a result with a warning
    text[5] = ",".join(cells)
    log = tmp_path / "w\nx\x1b.csv"
    log.write_text("\n".join(text) + "\n")
    res = invoke("analyse", log, "-V", car, "--no-write", "--max-under", "0.1")
    assert res.exit_code == 1, res.output
    lines = res.stderr.splitlines()
    shown = display_path(log)
    assert any(ln.startswith(f"yawq: warning: {shown}: ") for ln in lines), lines
    assert any(ln.startswith(f"yawq: FAIL {shown}: longest under-steer") for ln in lines), lines
    assert "\x1b" not in res.output
    assert res.stdout.splitlines()[0] == f"# yawq summary: {shown}"
    res = invoke("analyse", log, "-V", car, "--json", "--no-write")
    assert json.loads(res.stdout)["file"] == str(log)  # JSON keeps the real name, escaped
