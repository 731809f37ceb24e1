"""Running a README shell example of yawq the way a shell would (for the README
sections whose examples are checked by their own test files): globs, ``> file``
and ``> /dev/null``, and a final ``| jq -r .KEY``; then the output the README
shows for it (``...`` elides lines: what precedes it is a prefix, what follows
it appears later in order)."""

from __future__ import annotations

import glob
import json
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text("utf-8")


def shown(command: str) -> tuple[list[str], int | None]:
    """The lines the README shows after ``$ command`` (up to the next ``$`` line or the
    end of the block, dedented like the command), and the exit code of a following
    ``$ echo $?``."""
    marker = f"$ {command}\n"
    assert marker in README, f"the README no longer shows: {command}"
    before, after = README.split(marker, 1)
    indent = len(before) - len(before.rstrip(" "))
    lines = [ln[indent:] for ln in after.split("```", 1)[0].splitlines()]
    out: list[str] = []
    code = None
    for i, line in enumerate(lines):
        if line == "$ echo $?":
            code = int(lines[i + 1])
            break
        if line.startswith("$ "):
            break
        out.append(line)
    while out and not out[-1].strip():
        out.pop()
    return out, code


def run(command: str, cwd: Path) -> tuple[str, int]:
    """What the terminal shows for ``command`` (stdout, then stderr) and the exit code."""
    jq = None
    if " | jq -r ." in command:
        command, key = command.split(" | jq -r .", 1)
        jq = key
    target = None
    if " > " in command:
        command, target = command.rsplit(" > ", 1)
    args: list[str] = []
    for a in shlex.split(command)[1:]:
        args.extend(sorted(glob.glob(a, root_dir=cwd)) if "*" in a else [a])
    proc = subprocess.run(
        [sys.executable, "-m", "yawq", *args],
        cwd=cwd,
        capture_output=True,
        env={"PATH": "", "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)},
    )
    stdout, stderr = proc.stdout.decode(), proc.stderr.decode()
    if target is not None:
        if target != "/dev/null":
            (cwd / target).write_text(stdout)
        stdout = ""
    if jq is not None:
        stdout = str(json.loads(stdout)[jq]) + "\n"
    return stdout + stderr, proc.returncode


def matches(got: list[str], want: list[str]) -> bool:
    """``got`` is what the README shows: all of it, or around ``...``."""
    if "..." not in want:
        return got == want
    cut = want.index("...")
    head, tail = want[:cut], want[cut + 1 :]
    if got[: len(head)] != head:
        return False
    rest = iter(got[len(head) :])
    return all(any(line == g for g in rest) for line in tail)
