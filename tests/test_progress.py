"""Progress by stage: the pipeline, the reader and the writers report each stage to a
callback (no terminal code in the core); ``yawq analyse`` on a terminal shows the
stage of each log (in process and from ``--jobs`` workers) on one status line that is
erased before any line is printed; on anything but a terminal it prints nothing."""

from __future__ import annotations

import io
import os
import pty
import re
import select
import subprocess
from pathlib import Path

import pytest

from yawq.app import parallel
from yawq.app.run import process
from yawq.app.settings import RunConfig, prepare
from yawq.outputs.logs import write_log
from yawq.pipeline import analyse
from yawq.progress import STAGES
from yawq.status_line import ERASE, StatusLine, status_line

from .conftest import child_env, sim, vehicle_toml, yawq_command


@pytest.fixture
def logs(tmp_path: Path) -> tuple[list[Path], Path]:
    v, s = sim("under", steer="sine", rate=200.0, duration=4.0)
    paths = []
    for name in ("a", "b"):
        p = tmp_path / f"{name}.csv"
        write_log(s, p)
        paths.append(p)
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(v))
    return paths, car


def test_analyse_reports_its_stages_in_order() -> None:
    v, s = sim("under", steer="sine", rate=200.0, duration=4.0)
    heard: list[str] = []
    analyse(s, v, progress=heard.append)
    assert heard == ["conditioning", "measures", "segments", "events"]


def test_a_log_reports_every_stage_and_each_file_it_writes(logs, tmp_path: Path) -> None:
    (log, _), car = logs
    out = tmp_path / "out"
    prep = prepare(RunConfig(vehicle_file=str(car), out_dir=str(out), plot=True))
    heard: list[str] = []
    rep = process(str(log), prep, "a", None, heard.append)
    assert rep.error is None
    writing = [h.removeprefix("writing ") for h in heard if h.startswith("writing ")]
    assert sorted(writing) == sorted(Path(p).name for p in rep.outputs.values())
    firsts = [h.split(" ")[0] for h in heard]
    assert list(dict.fromkeys(firsts)) == list(STAGES)  # every stage, in order


def test_a_worker_sends_a_few_stages_a_second(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter([0.0, 0.05, 0.1, 0.25, 0.3])
    monkeypatch.setattr(parallel.time, "monotonic", lambda: next(clock))
    monkeypatch.setattr(parallel._Sender, "last", -1e9)
    sent: list[tuple[int, str | None, str | None]] = []
    queue = type("Q", (), {"put": staticmethod(sent.append)})()
    say = parallel._Sender(queue, "x.csv")
    for stage in ("reading", "conditioning", "measures", "segments", "events"):
        say(stage)  # at 0, 0.05, 0.1, 0.25, 0.3 s: the first and the one 0.25 s on
    say.idle()
    pid = os.getpid()
    assert sent == [(pid, "x.csv", "reading"), (pid, "x.csv", "segments"), (pid, None, None)]
    quiet = parallel._Sender(queue, "y.csv")
    quiet.idle()  # it sent nothing: nothing to take back
    assert len(sent) == 3


def test_no_status_line_off_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    assert status_line(io.StringIO()) is None
    with open(os.devnull, "w") as f:
        assert status_line(f) is None
    _, slave = pty.openpty()
    with os.fdopen(slave, "w") as tty:
        assert status_line(tty, quiet=True) is None
        monkeypatch.setenv("TERM", "dumb")
        assert status_line(tty) is None
        monkeypatch.setenv("TERM", "xterm")
        line = status_line(tty)
        assert isinstance(line, StatusLine)
        line.close()


def screen(raw: str) -> list[str]:
    """The lines a terminal shows after ``raw`` (carriage return + erase-line clears
    the line being written, newline ends it)."""
    lines, current = [], ""
    i = 0
    while i < len(raw):
        if raw.startswith(ERASE, i):
            current, i = "", i + len(ERASE)
        elif raw.startswith("\r\n", i):
            lines.append(current)
            current, i = "", i + 2
        else:
            current, i = current + raw[i], i + 1
    return [*lines, current] if current else lines


def on_a_terminal(args: list[str | Path]) -> tuple[int, str, str]:
    """``yawq ARGS`` with stderr on a pseudo-terminal: exit code, stdout, what the
    terminal received on stderr."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        yawq_command(*args), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=slave, env={**child_env(), "TERM": "xterm"},
    )  # fmt: skip
    os.close(slave)
    got = b""
    while select.select([master], [], [], 120)[0]:
        try:
            block = os.read(master, 1 << 16)
        except OSError:  # the child closed the terminal
            break
        if not block:
            break
        got += block
    out = proc.stdout.read() if proc.stdout else b""
    proc.wait(60)
    os.close(master)
    return proc.returncode, out.decode(), got.decode()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_the_stages_show_on_a_terminal_and_are_erased_before_the_lines(
    logs, tmp_path: Path, jobs: str
) -> None:
    (a, b), car = logs
    inputs = [a] if jobs == "1" else [a, b]
    out = tmp_path / "out"
    code, _, err = on_a_terminal(["analyse", *inputs, "-V", car, "-o", out, "--jobs", jobs])
    assert code == 0, err
    if jobs == "1":  # the first stage is drawn at once
        assert ERASE + "yawq: a.csv: reading (0 s)" in err
    else:  # a worker's first stage is sent at once; which comes first is the workers' race
        stage = "|".join(STAGES)
        assert re.search(rf"\r\x1b\[Kyawq: 0/2 logs; [ab]\.csv: ({stage})\b", err), err
    shown = screen(err)
    assert shown and all(line.startswith("yawq: wrote ") for line in shown), shown
    assert len(shown) == 3 * len(inputs)
    assert "yawq: a.csv" not in "\n".join(shown)


def test_nothing_but_the_lines_off_a_terminal(logs, tmp_path: Path) -> None:
    (a, b), car = logs
    out = tmp_path / "out"
    proc = subprocess.run(
        yawq_command("analyse", a, b, "-V", car, "-o", out, "--jobs", "2", "--json"),
        capture_output=True, text=True, env=child_env(), check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 6 and all(line.startswith("yawq: wrote ") for line in lines)
    assert "\r" not in proc.stderr and "\x1b" not in proc.stderr
