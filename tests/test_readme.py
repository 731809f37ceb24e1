"""The README shows real commands with their real output: run them on the
bundled sample logs and compare. Lines the README elides with ``...`` end the
comparison; a ``$ echo $?`` line gives the exit code. Where the README pipes
into ``jq`` (not on a fresh machine), the same selection is made in Python.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from .conftest import ROOT
from .readme_run import expand, same_lines, shown, yawq


def _jq_compact_totals(out: str) -> str:  # jq -c .totals_s
    return json.dumps(json.loads(out)["totals_s"], separators=(",", ":")) + "\n"


def _jq_over(out: str) -> str:  # jq '.totals_s.over'
    return json.dumps(json.loads(out)["totals_s"]["over"]) + "\n"


def _jq_file_over_tsv_head3(out: str) -> str:  # jq -r '[.file, .totals_s.over] | @tsv' | head -3
    rows = [json.loads(line) for line in out.splitlines()[:3]]
    return "".join(f"{r['file']}\t{r['totals_s']['over']:g}\n" for r in rows)


Post = Callable[[str], str] | None

# (the command as the README shows it, the yawq part, stdin file, jq emulation)
EXAMPLES: list[tuple[str, str, str | None, Post]] = [
    ("yawq analyse sample_logs/table1_over.parquet --out results/", "", None, None),
    ("yawq inspect sample_logs/table1_over.mcap", "", None, None),
    (
        "yawq analyse sample_logs/table1_*.parquet --max-over 0.3 --max-over-fraction 0.05 "
        "--junit report.xml --out results -q",
        "", None, None,
    ),
    (
        "yawq analyse sample_logs/table1_under_sine.csv --vehicle "
        "sample_logs/table1_under_sine.toml --json --no-write | jq -c .totals_s",
        "yawq analyse sample_logs/table1_under_sine.csv --vehicle "
        "sample_logs/table1_under_sine.toml --json --no-write",
        None, _jq_compact_totals,
    ),
    (
        "cat sample_logs/table1_under_sine.csv | yawq analyse - --format csv --vehicle "
        "sample_logs/table1_under_sine.toml --json --no-write | jq '.totals_s.over'",
        "yawq analyse - --format csv --vehicle sample_logs/table1_under_sine.toml --json "
        "--no-write",
        "sample_logs/table1_under_sine.csv", _jq_over,
    ),
    (
        "yawq analyse sample_logs/ --json --no-write -q | jq -r '[.file, .totals_s.over] "
        "| @tsv' | head -3",
        "yawq analyse sample_logs/ --json --no-write -q",
        None, _jq_file_over_tsv_head3,
    ),
    ("yawq inspect sample_logs/table1_under_mdf.mf4", "", None, None),
    (
        "yawq analyse sample_logs/table1_under_joined.csv sample_logs/table1_under_sensors/ "
        "sample_logs/table1_under.csv --no-write -q",
        "", None, None,
    ),
]  # fmt: skip


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "sample_logs", d / "sample_logs")
    return d


@pytest.mark.parametrize(
    ("command", "run", "stdin", "post"),
    EXAMPLES,
    ids=["analyse", "inspect", "gate", "json", "stdin", "json-lines", "mdf-inspect", "multirate"],
)
def test_readme_example_prints_what_the_readme_shows(
    workdir: Path, command: str, run: str, stdin: str | None, post: Post
) -> None:
    stdout, stderr, exit_code = yawq(
        expand(run or command, workdir), workdir, (workdir / stdin).read_bytes() if stdin else None
    )
    want, code = shown(command)
    # the README shows stdout, then stderr (a pipe shows only stdout)
    got = (post(stdout) if post else stdout + stderr).splitlines()
    while got and not got[-1].strip():  # shown() drops the block's trailing blank lines too
        got.pop()
    if "..." in want:
        want = want[: want.index("...")]
        got = got[: len(want)]
    assert same_lines(got, want), "\n".join(got)
    assert exit_code == (code if code is not None else 0), stderr


def test_output_lines_agree_to_one_unit_in_the_last_printed_digit() -> None:
    """The comparison above tolerates a last digit that another numpy or pyarrow release
    rounds the other way, and nothing more."""
    from .readme_run import same_line

    assert same_line("| over | 0.54 s | 12.3 % |", "| over | 0.55 s | 12.3 % |")
    assert same_line("q = 1.25e-03", "q = 1.26e-03")
    assert not same_line("| over | 0.54 s |", "| over | 0.56 s |")
    assert not same_line("| over | 0.54 s |", "| under | 0.54 s |")
    assert not same_line("601 samples", "602 samples")  # counts are exact
    assert not same_line("0.5 s", "0.50 s")  # the printed precision is part of the output
    assert not same_line("q = 1.25e-03", "q = 1.25e-02")
