"""Hostile input, round 3: gates that passed on bad input, options that made
nonsense silently, and what shells and file names did to the command line.

Each class has its exact reproduction and one variant:

* ``yawq compare`` of a summary with impossible values (``NaN``, ``Infinity``,
  negative times, shares above 1) or keys of the wrong JSON type: a one-line
  error naming the file and the key, exit 2, never a pass or an internal error;
* runs with no defined time diluting a side's per-run means: left out with a
  warning naming them; a side with none assessable fails every limit;
* ``--lowpass-hz`` far too low for the log, ``[align] rate_hz`` giving a handful
  of samples, far faster than any channel, or not a sane number: a one-line
  error naming the option, exit 2;
* a MemoryError anywhere in a run: ``out of memory``, exit 2;
* ``| head -1`` (a quiet exit 141) and ``> /dev/full`` (one line, exit 2);
* a Latin-1 byte in a file name: printed escaped, the JSON still UTF-8;
* a 240-character log name: written, its temporary names shortened;
* the annotated MCAP's verdict schema says what ``event`` is outside events.
"""

from __future__ import annotations

import json
import math
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from yawq.outputs import atomic
from yawq.outputs.logs import write_log
from yawq.pipeline import analyse
from yawq.report import summary_json
from yawq.samples import MESSAGE_MAP, map_toml, message_topics
from yawq.samples.msgwrite import write_message_log
from yawq.summary import summarise

from .conftest import (
    SAMPLES,
    child_env,
    invoke_clean,
    sim,
    vehicle_toml,
    yawq_command,
)

POSIX = pytest.mark.skipif(sys.platform == "win32", reason="POSIX only")
LINUX = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux only")

V_OVER, S_OVER = sim("over", rate=100.0, duration=3.0)


def one_error(res: Any, *needles: str) -> str:
    """Exit 2, no result on stdout (``--json`` prints the error record), one
    ``yawq: error: ...`` line holding every needle."""
    assert res.exit_code == 2, res.output
    assert all("error" in json.loads(x) for x in res.stdout.splitlines()), res.stdout
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("yawq: error: "), res.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def sine_log(d: Path, kind: str, name: str, **kw: float) -> Path:
    """A Parquet log of a Table 1 vehicle on a 0.5 Hz sine (its vehicle embedded)."""
    v, s = sim(kind, steer="sine", rate=200.0, **{"duration": 4.0, **kw})
    p = d / name
    write_log(s, p, v.to_dict())
    return p


def over_log(d: Path, name: str = "run.csv") -> tuple[Path, Path]:
    """The Table 1 over-steer step at 100 Hz (3 s) as CSV, and its vehicle file."""
    log = d / name
    write_log(S_OVER, log)
    car = d / "car.toml"
    car.write_text(vehicle_toml(V_OVER))
    return log, car


# ------------------------------------------------------------------ compare: bad summaries


@pytest.fixture
def summaries(tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    """A's summary file (an under-steering sine) and B's summary object (over-steering)."""
    a, b = (
        summary_json(summarise(analyse(s, v)))
        for v, s in (sim(k, steer="sine", rate=200.0, duration=4.0) for k in ("under", "over"))
    )
    pa = tmp_path / "A.summary.json"
    pa.write_text(json.dumps(a))
    return pa, b


def _b_file(d: Path, b: dict[str, Any], name: str = "B.json") -> Path:
    p = d / name
    p.write_text(json.dumps(b))  # NaN and Infinity as Python's json writes (and reads) them
    return p


@pytest.mark.parametrize(("value", "shown"), [(math.nan, "NaN"), (math.inf, "Infinity"),
                                              (-100.0, "-100")])  # fmt: skip
def test_impossible_over_time_in_a_summary_is_an_input_error(tmp_path, summaries, value, shown):
    """Exact reproduction: B's totals_s.over NaN / Infinity / -100 passed
    --max-over-increase 0.1 (NaN read as 0 s)."""
    a, b = summaries
    b["totals_s"]["over"] = value
    pb = _b_file(tmp_path, b)
    res = invoke_clean("compare", a, pb, "--max-over-increase", "0.1")
    one_error(res, f"yawq: error: {pb}: invalid summary: totals_s.over is {shown}")


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (lambda b: b["fractions_of_defined"].update(over=1.5),
         "fractions_of_defined.over is 1.5: it cannot exceed 1"),
        (lambda b: b.update(duration_s=-4.0), "duration_s is -4.0: it cannot be below 0 s"),
        (lambda b: b["totals_s"].update(over=400.0),
         "totals_s.over is 400.0: it cannot exceed the log's duration_s (4 s)"),
        (lambda b: b.update(defined_s=math.nan), "defined_s is NaN"),
        (lambda b: b["longest_s"]["over"].update(duration_s=-1.0), "longest_s.over.duration_s"),
        (lambda b: b["segments"][0].update(end_s=math.inf), "segments[0].end_s is Infinity"),
        (lambda b: b.update(samples=-3), "samples must be a whole number >= 0, got -3"),
    ],
)  # fmt: skip
def test_other_impossible_values_name_their_key(tmp_path, summaries, change, needle) -> None:
    """Variant: a share above 1, a negative or non-finite time elsewhere in the summary."""
    a, b = summaries
    change(b)
    pb = _b_file(tmp_path, b)
    one_error(
        invoke_clean("compare", a, pb, "--max-over-increase", "0.1"),
        f"{pb}: invalid summary: ",
        needle,
    )


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("schema", "x", 'schema must be an integer, got "x"'),
        ("options", "x", 'options must be an object, got "x"'),
        ("vehicle", [1, 2], "vehicle must be an object, got [1, 2]"),
        ("warnings", "careful", 'warnings must be a list, got "careful"'),
        ("events", [1], "events[0] must be an object, got 1"),
        ("yawq_version", 1, "yawq_version must be a string, got 1"),
    ],
)
def test_wrong_types_in_a_summary_are_input_errors(tmp_path, summaries, key, value, needle):
    """Exact reproduction (schema, options as a string gave internal error) and variants."""
    a, b = summaries
    b[key] = value
    pb = _b_file(tmp_path, b)
    one_error(invoke_clean("compare", a, pb), f"yawq: error: {pb}: invalid summary: {needle}")


def test_a_line_of_a_jsonl_file_is_named(tmp_path, summaries) -> None:
    a, b = summaries
    bad = {**b, "totals_s": {**b["totals_s"], "under": math.nan}}
    pb = tmp_path / "cand.jsonl"
    pb.write_text(json.dumps(b) + "\n" + json.dumps(bad) + "\n")
    one_error(
        invoke_clean("compare", a, "--vs", pb),
        f"{pb}: invalid summary (line 2): totals_s.under is NaN",
    )


def test_a_valid_summary_still_compares(tmp_path, summaries) -> None:
    a, b = summaries
    res = invoke_clean("compare", a, _b_file(tmp_path, b), "--max-over-increase", "0.1", "--json")
    assert res.exit_code == 1, res.output  # B over-steers far more than A
    assert json.loads(res.stdout)["passed"] is False


# ------------------------------------------------------------------ compare: dilution


def test_runs_without_defined_time_do_not_dilute_the_mean(tmp_path: Path) -> None:
    """Exact reproduction: compare A --vs B straight0..3 — the four straight runs
    (no defined time) counted in B's per-run mean (0.583 s against A's 0.54 s)
    and the gate passed without a word."""
    a = sine_log(tmp_path, "under", "A.parquet")
    b = sine_log(tmp_path, "over", "B.parquet")
    straight = [sine_log(tmp_path, "over", f"straight{i}.parquet", amplitude=0.0) for i in range(4)]
    res = invoke_clean("compare", a, "--vs", b, *straight, "--max-over-increase", "0.1", "--json")
    assert res.exit_code == 1, res.output
    got = json.loads(res.stdout)
    assert got["b"]["files"] == [str(b)] and got["b"]["runs"] == 1
    assert got["b"]["excluded"] == [str(p) for p in straight]
    assert got["a"]["excluded"] == []
    assert got["b"]["per_run_s"]["over"] > 2.5  # the one assessed run's, not a fifth of it
    assert got["b"]["per_run_s"]["over"] - got["a"]["per_run_s"]["over"] > 2.0
    (w,) = [w for w in got["warnings"] if "no defined time" in w]
    assert w.startswith("B: 4 run(s) with no defined time left out of the comparison")
    assert all(str(p) in w for p in straight)
    assert f"yawq: warning: {w}" in res.stderr
    md = invoke_clean("compare", a, "--vs", b, *straight, "-q")
    assert "(left out, no defined time: " in md.stdout


def test_a_side_with_no_assessable_run_fails_every_limit(tmp_path: Path) -> None:
    """Variant: A has one straight run among its runs (left out, named), B only
    straight runs: nothing to compare, both limits fail, exit 1."""
    a = [sine_log(tmp_path, "under", "A.parquet"),
         sine_log(tmp_path, "under", "A_straight.parquet", amplitude=0.0)]  # fmt: skip
    b = [sine_log(tmp_path, "over", f"s{i}.parquet", amplitude=0.0) for i in range(2)]
    res = invoke_clean("compare", *a, "--vs", *b, "--max-over-increase", "10",
              "--max-over-share-increase", "1", "--json")  # fmt: skip
    assert res.exit_code == 1, res.output
    got = json.loads(res.stdout)
    assert got["a"]["excluded"] == [str(a[1])] and got["a"]["runs"] == 1
    assert got["b"]["excluded"] == [] and got["b"]["runs"] == 2  # all kept: none assessable
    assert got["verdict"].startswith("cannot compare: B has no defined time")
    assert [c["passed"] for c in got["checks"]] == [False, False]
    assert any(w.startswith("A: 1 run(s) with no defined time") for w in got["warnings"])


# ------------------------------------------------------------------ options that make nonsense


def test_lowpass_far_below_the_log_is_an_error(tmp_path: Path) -> None:
    """Exact reproduction: --lowpass-hz 0.01 on a 3 s log made a 98 % over-steering
    car 100 % neutral and --max-over-fraction 0.5 passed."""
    log, car = over_log(tmp_path)
    res = invoke_clean("analyse", log, "-V", car, "--lowpass-hz", "0.01", "--max-over-fraction", "0.5",
              "--json", "--no-write")  # fmt: skip
    line = one_error(
        res, f"yawq: error: {log}: --lowpass-hz", "0.01 Hz is too low for this 3.000 s log"
    )
    assert "use at least 1.34 Hz, or 0 for no filter" in line
    ok = invoke_clean("analyse", log, "-V", car, "--lowpass-hz", "1.34", "--max-over-fraction", "0.5",
             "--json", "--no-write", "-q")  # fmt: skip
    assert ok.exit_code == 1  # the bound quoted is accepted, and the car over-steers
    assert json.loads(ok.stdout)["fractions_of_defined"]["over"] > 0.9


def test_lowpass_from_the_vehicle_file_is_checked_too(tmp_path: Path) -> None:
    """Variant: analysis.lowpass_hz = 0.2 in the vehicle file (5 s to settle, 3 s log)."""
    log, car = over_log(tmp_path)
    car.write_text(car.read_text() + "\n[analysis]\nlowpass_hz = 0.2\n")
    res = invoke_clean(
        "analyse", log, "-V", car, "--max-over-fraction", "0.5", "--json", "--no-write"
    )
    one_error(res, f"{log}: ", "analysis.lowpass_hz", "0.2 Hz", "1/f = 5 s to settle")


def _message_log(d: Path, rate_hz: float) -> tuple[Path, Path, Path]:
    """The over-steer step (3 s) as an MCAP message log, its map with ``[align]
    rate_hz`` and its vehicle file."""
    _, s = sim("over", rate=1000.0, duration=3.0)
    log = write_message_log(d / "run.mcap", "mcap-ros2", message_topics(s))
    m = d / "map.toml"
    m.write_text(map_toml({**MESSAGE_MAP, "align": {"rate_hz": rate_hz}}))
    car = d / "car.toml"
    car.write_text(vehicle_toml(V_OVER))
    return log, m, car


def test_align_rate_giving_two_samples_is_an_error(tmp_path: Path) -> None:
    """Exact reproduction: [align] rate_hz = 0.5 gave 2 samples, 100 % neutral, and
    the gate passed; variant: 3 Hz (10 samples)."""
    for rate, n in ((0.5, 2), (3.0, 10)):
        log, m, car = _message_log(tmp_path, rate)
        res = invoke_clean("analyse", log, "--map", m, "-V", car, "--max-over-fraction", "0.5",
                  "--json", "--no-write")  # fmt: skip
        line = one_error(res, f"yawq: error: {log}: align.rate_hz {rate:g} Hz gives {n} sample(s)",
                         "at least 20 are needed", "(use at least ")  # fmt: skip
    least = line.split("(use at least ")[1].split(" Hz)")[0]
    log, m, car = _message_log(tmp_path, float(least))  # the rate the message suggests works
    ok = invoke_clean("analyse", log, "--map", m, "-V", car, "--json", "--no-write", "-q")
    assert ok.exit_code == 0 and json.loads(ok.stdout)["samples"] == 20


def _limited(bytes_: int) -> Any:
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (bytes_, bytes_))

    return limit


@LINUX
def test_align_rate_of_1e9_is_refused_before_any_allocation(tmp_path: Path) -> None:
    """Exact reproduction: rate_hz = 1e9 grew to 24 GB (killed), under a memory
    limit 'internal error (MemoryError)'. Run under a 1.5 GB limit, so a
    regression fails here instead of exhausting the machine."""
    log, m, car = _message_log(tmp_path, 1e9)
    p = subprocess.run(yawq_command("analyse", log, "--map", m, "-V", car, "--no-write"), env=child_env(),
                       capture_output=True, text=True, timeout=120,
                       preexec_fn=_limited(1_500_000_000))  # fmt: skip
    assert p.returncode == 2, p.stderr
    assert p.stderr.splitlines() == [
        f"yawq: error: {log}: align.rate_hz 1e+09 Hz is more than 10 times the fastest "
        "channel's rate ('fy_front', 200 Hz): resampling faster adds no information "
        "(use at most 2000 Hz)"
    ]


def test_align_rate_of_1e_300_is_one_line(tmp_path: Path) -> None:
    """Variant: rate_hz = 1e-300 printed five lines with a numpy RuntimeWarning (a real
    process, so that warnings reach stderr)."""
    log, m, car = _message_log(tmp_path, 1e-300)
    p = subprocess.run(yawq_command("analyse", log, "--map", m, "-V", car, "--no-write"), env=child_env(),
                       capture_output=True, text=True, timeout=120)  # fmt: skip
    assert p.returncode == 2
    (line,) = p.stderr.splitlines()
    assert line.startswith(f"yawq: error: {log}: align.rate_hz 1e-300 Hz gives 1 sample(s)")


@LINUX
def test_memory_error_is_out_of_memory_not_a_bug(tmp_path: Path) -> None:
    """A MemoryError anywhere in a run is 'out of memory', exit 2: here a real one,
    a simulation too large for a 1.5 GB address-space limit."""
    car = tmp_path / "car.toml"
    car.write_text(vehicle_toml(V_OVER))
    out = tmp_path / "big.parquet"
    p = subprocess.run(yawq_command("simulate", "-V", car, "-o", out, "--duration", "19000",
                                "--rate", "10000"), env=child_env(), capture_output=True, text=True,
                       timeout=120, preexec_fn=_limited(1_500_000_000))  # fmt: skip
    assert p.returncode == 2
    assert p.stderr.splitlines() == [
        f"yawq: error: {out}: out of memory (the machine, or this process's memory limit, "
        "gave too little)"
    ]
    assert list(tmp_path.iterdir()) == [car]  # no output, no temporary file


def test_memory_error_in_one_log_of_a_batch(tmp_path: Path, monkeypatch) -> None:
    """Variant: a MemoryError while one log of two is analysed: that log is 'out of
    memory', the other is analysed, exit 2."""
    import yawq.app.run

    log, car = over_log(tmp_path)
    other = tmp_path / "other.csv"
    shutil.copy(log, other)
    real = yawq.app.run.analyse

    def analyse_or_fail(signals, vehicle, options=None, progress=None):  # type: ignore[no-untyped-def]
        if signals.source == str(log):
            raise MemoryError
        return real(signals, vehicle, options, progress)

    monkeypatch.setattr(yawq.app.run, "analyse", analyse_or_fail)
    res = invoke_clean("analyse", log, other, "-V", car, "--no-write", "--json", "-q")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"yawq: error: {log}: out of memory (the machine, or this process's memory limit, "
        "gave too little)"
    ]
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert "error" in lines[0] and lines[1]["file"] == str(other)


# ------------------------------------------------------------------ shells and names


@POSIX
def test_a_latin_1_byte_in_a_file_name(tmp_path: Path) -> None:
    """Exact reproduction: b'caf\\xe9.csv' gave internal error (UnicodeEncodeError).
    Printed escaped (caf\\xe9.csv) like control characters; the summary JSON keeps
    the real name (its JSON escape), so os.fsencode gives the file's bytes back."""
    log, car = over_log(tmp_path)
    name = os.fsdecode(b"caf\xe9.csv")
    os.rename(log, tmp_path / name)
    out = tmp_path / "out"
    res = invoke_clean(
        "analyse", tmp_path / name, "-V", car, "-o", out, "--plot", "--report", "html"
    )
    assert res.exit_code == 0, res.output
    shown = f"{tmp_path}/caf\\xe9"
    assert f"yawq: wrote {out}/caf\\xe9.summary.json" in res.stderr
    assert f"# yawq summary: {shown}.csv" in res.stdout
    stem = os.fsdecode(b"caf\xe9")
    text = (out / f"{stem}.summary.json").read_bytes().decode("utf-8")  # valid UTF-8
    assert '\\udce9.csv"' in text
    assert os.fsencode(json.loads(text)["file"]) == os.fsencode(str(tmp_path / name))
    assert shown in (out / f"{stem}.summary.md").read_text("utf-8")
    assert shown in (out / f"{stem}.report.html").read_text("utf-8")
    assert (out / f"{stem}.yawq.parquet").stat().st_size > 0


@POSIX
def test_a_latin_1_byte_in_a_name_on_stdout_and_in_compare(tmp_path: Path) -> None:
    """Variant: the JSON lines of --json and of compare --json stay valid UTF-8."""
    log, car = over_log(tmp_path)
    latin = tmp_path / os.fsdecode(b"r\xe9f.csv")
    shutil.copy(log, latin)
    p = subprocess.run(yawq_command("analyse", latin, "-V", car, "--json", "--no-write", "-q"),
                       env=child_env(), capture_output=True, timeout=120)  # fmt: skip
    assert p.returncode == 0 and p.stderr == b""
    assert os.fsencode(json.loads(p.stdout.decode("utf-8"))["file"]) == os.fsencode(str(latin))
    p = subprocess.run(yawq_command("compare", latin, log, "-V", car, "--json", "-q"), env=child_env(),
                       capture_output=True, timeout=120)  # fmt: skip
    assert p.returncode == 0 and p.stderr == b""
    assert json.loads(p.stdout.decode("utf-8"))["a"]["files"] == [str(latin)]


def _shell(command: str, cwd: Path) -> tuple[int, str]:
    """Run ``command`` (a pipeline) in bash; yawq's exit code (first in the pipe) and
    its stderr, written to ``err.txt``."""
    script = f"set -o pipefail; {command} 2> err.txt; echo ${{PIPESTATUS[0]}} > code.txt"
    subprocess.run(["bash", "-c", script], cwd=cwd, env=child_env(), timeout=300, check=False)
    return int((cwd / "code.txt").read_text()), (cwd / "err.txt").read_text()


@POSIX
def test_head_1_is_a_quiet_exit(tmp_path: Path) -> None:
    """Exact reproduction: yawq analyse sample_logs/ --json | head -1 printed
    'internal error (BrokenPipeError); please report it'. Now: exit 141 (as
    `yes | head -1`), nothing on stderr but the warnings of the logs analysed."""
    py = f"{sys.executable} -m yawq"
    code, err = _shell(f"{py} analyse {SAMPLES}/ --json --no-write | head -1 > first.txt", tmp_path)
    assert code == 141, err
    assert all(line.startswith("yawq: warning: ") for line in err.splitlines()), err
    assert json.loads((tmp_path / "first.txt").read_text())["schema"] == 1


@POSIX
def test_head_1_with_jobs_and_outputs_leaves_no_temporary_file(tmp_path: Path) -> None:
    """Variant: --jobs 2, outputs written, -q: nothing at all on stderr, the
    workers stopped, no temporary file left, every output that is there complete."""
    py = f"{sys.executable} -m yawq"
    out = tmp_path / "out"
    code, err = _shell(f"{py} analyse {SAMPLES}/ --json -q -j 2 -o {out} | head -1 > /dev/null",
                       tmp_path)  # fmt: skip
    assert code == 141 and err == ""
    names = [p.name for p in out.iterdir()]
    assert names and not [n for n in names if n.endswith(".tmp")]
    for p in out.glob("*.summary.json"):
        json.loads(p.read_text())


@LINUX
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize(
    "args",
    [
        ("analyse", SAMPLES / "table1_under.parquet", "--json", "--no-write"),  # exact
        ("analyse", SAMPLES / "table1_under.parquet", "--no-write", "-q"),  # Markdown
        ("compare", SAMPLES / "table1_under.parquet", SAMPLES / "table1_over.parquet", "--json"),
    ],
)
def test_a_full_standard_output_is_one_line(tmp_path: Path, args: tuple) -> None:
    """Exact reproduction: --json > /dev/full printed internal error (OSError ENOSPC);
    variants: the Markdown summary and yawq compare."""
    with open("/dev/full", "w") as full:
        p = subprocess.run(yawq_command(*args), env=child_env(), stdout=full, stderr=subprocess.PIPE,
                           text=True, timeout=120, cwd=tmp_path)  # fmt: skip
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("yawq: warning: ")]
    assert lines == ["yawq: error: cannot write standard output: No space left on device"]


def test_a_240_character_log_name_is_written(tmp_path: Path) -> None:
    """Exact reproduction: a 240-character log name failed with 'File name too long'
    though its outputs are at most 253 bytes: the hidden temporary name added
    host and pid. Now its name part is shortened (with a hash) when needed."""
    log, car = over_log(tmp_path, "a" * 240 + ".csv")
    out = tmp_path / "out"
    res = invoke_clean("analyse", log, "-V", car, "-o", out, "-q", "--no-classic")
    assert res.exit_code == 0, res.output
    stem = "a" * 240
    assert sorted(p.name for p in out.iterdir()) == sorted(
        stem + s for s in (".summary.json", ".summary.md", ".yawq.parquet")
    )
    for name in (f"{stem}.yawq.parquet", "é" * 126 + ".csv", os.fsdecode(b"\xe9" * 250)):
        prefix = atomic._temp_prefix(Path(name)).replace(str(os.getpid()), "9" * 7)
        assert len(os.fsencode(prefix)) + 8 + len(".tmp") <= atomic.NAME_MAX, name
    assert atomic._temp_prefix(Path("run.csv")) == f".run.csv.{atomic._HOST}-{os.getpid()}."


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_shortened_temporary_names_are_still_cleaned_up(tmp_path: Path) -> None:
    """Variant: a dead run's shortened temporary name is swept as stale, a live
    run's is kept, and this process's own are found by remove_own_temporaries."""
    out = tmp_path / "out"
    out.mkdir()
    target = out / ("b" * 240 + ".summary.json")
    head = atomic._temp_head(target.name)
    assert head != f".{target.name}" and "~" in head
    old = time.time() - 2 * atomic.STALE_AFTER_S
    dead = out / f"{head}.{atomic._HOST}-{_dead_pid()}.abc_1234.tmp"
    live = out / f"{head}.{atomic._HOST}-{os.getppid()}.abc_1234.tmp"
    for f in (dead, live):
        f.write_bytes(b"partial")
        os.utime(f, (old, old))
    with atomic.atomic_outputs([]) as add:
        add(target, lambda p: p.write_text("{}"))
    assert target.read_text() == "{}" and not dead.exists() and live.exists()
    own = out / f"{head}.{atomic._HOST}-{os.getpid()}.xyz_9876.tmp"
    own.write_bytes(b"")
    atomic._OWN_FOLDERS.add(out)
    assert own in atomic.remove_own_temporaries()
    assert sorted(p.name for p in out.iterdir()) == sorted([target.name, live.name])


# ------------------------------------------------------------------ docs


def test_the_verdict_schema_says_event_is_minus_1_outside_events() -> None:
    """The verdict messages carry −1 outside events; the schema once said null."""
    from yawq.outputs.mcap_out import VERDICT_FIELDS

    (event,) = [f for f in VERDICT_FIELDS if f.key == "event"]
    assert "-1 outside events" in event.description and "null" not in event.description
    from .readme_run import DOCS

    mcap = DOCS[DOCS.index("## Annotated MCAP") :]
    assert "null outside events" not in mcap and "−1 outside\n  events" in mcap
