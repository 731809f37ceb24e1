"""Running a shell example of yawq shown in the README or a page of ``docs/`` the way
a shell would (for the sections whose examples are checked by their own test files): globs, ``> file``
and ``> /dev/null``, and a final ``| jq -r .KEY``; then the output the README
shows for it (``...`` elides lines: what precedes it is a prefix, what follows
it appears later in order)."""

from __future__ import annotations

import glob
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

from .conftest import ROOT

#: the pages a user reads: the README, then every page of docs/
USER_DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: their text, one page after the other (a shown command is looked up in all of them)
DOCS = "\n".join(p.read_text("utf-8") for p in USER_DOCS)


def shown(command: str) -> tuple[list[str], int | None]:
    """The lines the docs show after ``$ command`` (up to the next ``$`` line or the
    end of the block, dedented like the command), and the exit code of a following
    ``$ echo $?``."""
    marker = f"$ {command}\n"
    assert marker in DOCS, f"neither the README nor docs/ shows: {command}"
    before, after = DOCS.split(marker, 1)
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


def yawq(args: list[str], cwd: Path, stdin: bytes | None = None) -> tuple[str, str, int]:
    """``python -m yawq ARGS`` in ``cwd`` with nothing else on the path: stdout, stderr
    and the exit code."""
    proc = subprocess.run(
        [sys.executable, "-m", "yawq", *args],
        cwd=cwd,
        input=stdin,
        capture_output=True,
        env={"PATH": "", "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)},
    )
    return proc.stdout.decode(), proc.stderr.decode(), proc.returncode


def expand(command: str, cwd: Path) -> list[str]:
    """The arguments of a README command line, globs expanded as a shell would."""
    args: list[str] = []
    for a in shlex.split(command)[1:]:
        args.extend(sorted(glob.glob(a, root_dir=cwd)) if "*" in a else [a])
    return args


def run(command: str, cwd: Path) -> tuple[str, int]:
    """What the terminal shows for ``command`` (stdout, then stderr) and the exit code."""
    jq = None
    if " | jq -r ." in command:
        command, key = command.split(" | jq -r .", 1)
        jq = key
    target = None
    if " > " in command:
        command, target = command.rsplit(" > ", 1)
    stdout, stderr, code = yawq(expand(command, cwd), cwd)
    if target is not None:
        if target != "/dev/null":
            (cwd / target).write_text(stdout)
        stdout = ""
    if jq is not None:
        stdout = str(json.loads(stdout)[jq]) + "\n"
    return stdout + stderr, code


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def same_line(got: str, want: str) -> bool:
    """The same text, each number printed with the same digits, but for one unit in its
    last printed place (numpy, pandas and pyarrow releases may round a last digit the
    other way)."""
    if got == want:
        return True
    g, w = _NUMBER.split(got), _NUMBER.split(want)
    if g != w:  # the text around the numbers
        return False
    for a, b in zip(_NUMBER.findall(got), _NUMBER.findall(want), strict=True):
        if a == b:
            continue
        mant = b.lower().split("e")[0]
        if len(a) != len(b) or "." not in mant:
            return False  # an integer or a count is exact
        unit = 10.0 ** -len(mant.split(".")[1])
        exp = float("1e" + b.lower().split("e")[1]) if "e" in b.lower() else 1.0
        if abs(float(a) - float(b)) > 1.01 * unit * exp:
            return False
    return True


def same_lines(got: list[str], want: list[str]) -> bool:
    return len(got) == len(want) and all(map(same_line, got, want))


def matches(got: list[str], want: list[str]) -> bool:
    """``got`` is what the README shows: all of it, or around ``...`` (lines compared by
    `same_line`)."""
    if "..." not in want:
        return same_lines(got, want)
    cut = want.index("...")
    head, tail = want[:cut], want[cut + 1 :]
    if not same_lines(got[: len(head)], head):
        return False
    rest = iter(got[len(head) :])
    return all(any(same_line(g, line) for g in rest) for line in tail)
