"""Concurrent and interrupted runs of ``python -m yawq analyse`` (real processes).

Outputs are staged as hidden temporary files ``.<name>.<host>-<pid>.<random>.tmp``
in the output folder and renamed over their targets (``os.replace``, atomic) once all
of a run's outputs are written. So:

* two runs writing the same folder at once leave only complete files (each
  target is one run's whole file; no temporary file remains);
* a run killed with SIGKILL never leaves a partial *target*: a target is either
  absent, the previous complete file, or the new complete one. SIGKILL cannot
  run clean-up code, so the hidden temporary files of the killed run may
  remain until a later run writing the same target on the same host finds
  that their process is gone and they are over a minute old, and removes
  them. Until then they are hidden, never match an output name, and folder
  inputs skip hidden files, so they are never mistaken for a log or a result.

The log is large (400 000 rows, an 8 MB annotated output) so that the write
takes long enough to be interrupted: the test kills the run as soon as its
first temporary file appears, after a short random delay.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from yawq.app.inputs import expand_inputs
from yawq.outputs.annotated import summary_matches

from .conftest import big_sine_log, child_env, yawq_command

OUTPUTS = (".yawq.parquet", ".summary.json", ".summary.md")
TEMP = re.compile(r"^\.(?P<target>.+)\.[A-Za-z0-9_]+-\d+\.[a-z0-9_]+\.tmp$")

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


@pytest.fixture(scope="module")
def big(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 400 s, 1 kHz sine-steer log and its vehicle file."""
    return big_sine_log(tmp_path_factory.mktemp("big"), 400)


def start(log: Path, car: Path, out: Path, *extra: str) -> subprocess.Popen[bytes]:
    cmd = yawq_command("analyse", log, "--vehicle", car, "--out", out, "--quiet", *extra)
    return subprocess.Popen(cmd, env=child_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def check_complete(path: Path) -> dict:
    """Parse one output fully; returns what identifies its run (epsilon)."""
    name = path.name
    if name.endswith(".yawq.parquet"):
        table = pq.read_table(path)  # reads every page: a partial file fails here
        assert table.num_rows == 400_000 and "yawq_state" in table.column_names
        return {"epsilon": float(table.schema.metadata[b"yawq.epsilon"])}
    if name.endswith(".summary.json"):
        summ = json.loads(path.read_text())
        assert summ["samples"] == 400_000 and summ["segments"]
        return {"epsilon": summ["epsilon"]}
    assert name.endswith(".summary.md")
    text = path.read_text()
    assert text.startswith("# yawq summary") and "event(s)." in text
    return {}


def visible_and_hidden(out: Path) -> tuple[list[Path], list[Path]]:
    files = sorted(out.iterdir()) if out.exists() else []
    return [p for p in files if not p.name.startswith(".")], [
        p for p in files if p.name.startswith(".")
    ]


@pytest.mark.slow
def test_two_runs_into_one_folder_leave_only_complete_files(
    big: tuple[Path, Path], tmp_path: Path
) -> None:
    log, car = big
    out = tmp_path / "out"
    for _ in range(2):
        procs = [start(log, car, out, "--epsilon", eps) for eps in ("0.05", "0.2")]
        for p in procs:
            _, err = p.communicate(timeout=120)
            assert p.returncode == 0, err.decode()
        visible, hidden = visible_and_hidden(out)
        assert hidden == []  # no temporary file left
        assert [p.name for p in visible] == sorted(f"big{e}" for e in OUTPUTS)
        for p in visible:
            eps = check_complete(p).get("epsilon")
            assert eps in (None, 0.05, 0.2)


@pytest.mark.slow
def test_sigkill_mid_write_leaves_no_partial_target(big: tuple[Path, Path], tmp_path: Path) -> None:
    log, car = big
    rng = random.Random(7)
    out = tmp_path / "out"
    interrupted = 0
    for attempt in range(4):
        previous = None
        if attempt % 2:  # a complete earlier result that the killed run was replacing
            p = start(log, car, out, "--epsilon", "0.3")
            assert p.wait(timeout=120) == 0
            previous = {q.name: q.read_bytes() for q in visible_and_hidden(out)[0]}
        proc = start(log, car, out, "--epsilon", "0.1")
        deadline = time.monotonic() + 120
        while not visible_and_hidden(out)[1] and proc.poll() is None:
            assert time.monotonic() < deadline, "no temporary output appeared"
            time.sleep(0.001)
        time.sleep(rng.uniform(0.0, 0.05))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        visible, hidden = visible_and_hidden(out)
        targets = {f"big{e}" for e in OUTPUTS}
        if proc.returncode == -signal.SIGKILL and hidden:
            interrupted += 1
        for p in visible:
            assert p.name in targets, p.name  # nothing else, and never a partial target
            eps = check_complete(p).get("epsilon")
            if previous is not None and p.read_bytes() == previous.get(p.name):
                assert eps in (None, 0.3)  # untouched earlier result
            else:
                assert eps in (None, 0.1)  # the killed run's complete file (renamed in time)
        pqt, js = out / "big.yawq.parquet", out / "big.summary.json"
        if pqt.exists() and js.exists():  # a mixed pair is detectable, a matching one is one run
            same_run = check_complete(pqt)["epsilon"] == check_complete(js)["epsilon"]
            assert summary_matches(pqt, js) == same_run
        for p in hidden:  # accepted: the killed run's temporary files, hidden
            m = TEMP.match(p.name)
            assert m is not None and m["target"] in targets, p.name
        assert not any(Path(x).name.startswith(".") for x in expand_inputs([str(out)]))
        # a later run writes complete outputs beside the leftovers
        again = start(log, car, out, "--epsilon", "0.2")
        assert again.wait(timeout=120) == 0
        visible, _ = visible_and_hidden(out)
        assert {p.name for p in visible} == targets
        for p in visible:
            assert check_complete(p).get("epsilon") in (None, 0.2)
        assert summary_matches(out / "big.yawq.parquet", out / "big.summary.json")
        for p in out.iterdir():
            p.unlink()
    assert interrupted >= 2, "the kills did not land inside the write"


def _dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporaries_of_dead_runs_are_swept(tmp_path: Path) -> None:
    """A run removes its targets' temporary files left by dead runs on this host,
    and nothing else: not a live run's, not another host's, not a fresh one,
    not another target's."""
    from yawq.outputs import atomic as writers

    out = tmp_path / "out"
    out.mkdir()
    target = out / "run.summary.json"
    host, dead, live = writers._HOST, _dead_pid(), os.getppid()
    old = time.time() - 2 * writers.STALE_AFTER_S

    def leftover(name: str, age: float | None = old) -> Path:
        f = out / name
        f.write_bytes(b"partial")
        if age is not None:
            os.utime(f, (age, age))
        return f

    swept = leftover(f".run.summary.json.{host}-{dead}.abc_12.tmp")
    kept = [
        leftover(f".run.summary.json.{host}-{live}.abc_12.tmp"),  # its process is alive
        leftover(f".run.summary.json.otherhost-{dead}.abc_12.tmp"),  # shared folder, other host
        leftover(f".run.summary.json.{host}-{dead}.abc_12.tmp".replace("abc", "new"), None),
        leftover(f".run.summary.md.{host}-{dead}.abc_12.tmp"),  # another target
        leftover(".run.summary.json.notours.tmp"),  # not a yawq temporary name
    ]
    with writers.atomic_outputs([]) as add:
        add(target, lambda p: p.write_text("{}"))
    assert target.read_text() == "{}"
    assert not swept.exists()
    assert all(f.exists() for f in kept)
    # and the new run's own temporary file is gone after the rename
    assert sorted(p.name for p in out.iterdir()) == sorted([target.name, *(f.name for f in kept)])


def test_interrupted_renames_leave_a_detectable_mixed_set(tmp_path: Path) -> None:
    """The summary JSON is renamed last and the annotated Parquet records its
    SHA-256: a run stopped after renaming its Parquet but before its summary
    leaves a pair that summary_matches() reports as from different runs."""
    from tests.conftest import sim
    from yawq.outputs import files as writers
    from yawq.pipeline import Options, analyse
    from yawq.summary import summarise

    v, s = sim("under", "sine", duration=2.0)
    out = tmp_path / "out"

    def run(eps: float) -> dict[str, Path]:
        res = analyse(s, v, Options(epsilon=eps))
        return writers.write_results(res, summarise(res), out, [], stem="run")

    first = run(0.05)
    assert summary_matches(first["parquet"], first["json"])
    real_replace, renamed = os.replace, []

    def replace_then_die(src: str, dst: str) -> None:
        if renamed:  # the second rename never happens: the process "dies"
            raise KeyboardInterrupt
        real_replace(src, dst)
        renamed.append(Path(dst).name)

    mp = pytest.MonkeyPatch()
    mp.setattr(os, "replace", replace_then_die)
    try:
        with pytest.raises(KeyboardInterrupt):
            run(0.2)
    finally:
        mp.undo()
    assert renamed == ["run.yawq.parquet"]  # the Parquet first, the summary JSON last
    assert json.loads(first["json"].read_text())["epsilon"] == 0.05  # the old summary
    assert not summary_matches(first["parquet"], first["json"])
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["run.yawq.parquet", "run.summary.json", "run.summary.md"]
    )  # no temporary file left by the interrupted run
    again = run(0.2)
    assert summary_matches(again["parquet"], again["json"])
