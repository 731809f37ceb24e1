"""The command line's own parameters beside the analysis options (those are
:mod:`yawq.cli_options`'s): the fixed choices, ``yawq analyse``'s pass/fail limits and
output options (each group declared once here, given to the command by
:func:`~yawq.cli_options.with_group`), and ``yawq compare``'s A/B inputs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from inspect import Parameter
from typing import TYPE_CHECKING, Annotated, Any

import typer

from .cli_options import option
from .criteria import CRITERIA as ALL_CRITERIA
from .criteria import Criteria
from .errors import UsageError
from .io.catalog import FORMATS
from .outputs.catalog import ANNOTATED, REPORTS

# -- fixed choices: typer lists them in --help and rejects anything else -------------------
# (the library's tuples are the reference: yawq.sim.STEER_KINDS, which tests/test_cli.py
# checks agrees; the log formats are the registry's, the analysis options': yawq.cli_options)


if TYPE_CHECKING:  # an enum made from the format registry's names
    LogFormat = StrEnum
else:
    #: a log format (default: from the file name or its first bytes): the registry's
    LogFormat = StrEnum("LogFormat", {name: name for name in FORMATS})


if TYPE_CHECKING:  # enums made from the output catalog's names
    FormatOut = StrEnum
    Report = StrEnum
else:
    #: an annotated output format (``--format-out``)
    FormatOut = StrEnum("FormatOut", {name: name for name in ANNOTATED})
    #: a report page (``--report``)
    Report = StrEnum("Report", {name: name for name in REPORTS})


class SteerInput(StrEnum):
    """The simulated steer input."""

    step = "step"
    ramp = "ramp"
    sine = "sine"
    trace = "trace"


#: the help panels of analyse's own options (the analysis options': yawq.options)
CRITERIA = "Pass/fail criteria"
OUTPUTS = "Outputs"


def value_of(choice: StrEnum | None) -> str | None:
    return None if choice is None else choice.value


def _limit(name: str, help: str) -> Parameter:
    """A pass/fail limit: ``--max-over`` etc., the field of :class:`Criteria` of its name."""
    return option(name, Annotated[float | None, typer.Option(rich_help_panel=CRITERIA, help=help)])


#: analyse's pass/fail limits, in the order --help lists them
LIMITS = [
    *(_limit(c.name, c.help) for c in ALL_CRITERIA.values()),
    option(
        "strict",
        Annotated[
            bool,
            typer.Option(
                "--strict",
                rich_help_panel=CRITERIA,
                help="Any warning fails the log (exit 1): --max-warnings 0, for CI.",
            ),
        ],
        False,
    ),
]


def criteria_of(strict: bool = False, **limits: float | None) -> Criteria:
    """The limits given on the command line (checked by :func:`yawq.app.settings.prepare`);
    ``--strict`` is ``--max-warnings 0``."""
    if strict and limits.get("max_warnings") is None:
        limits["max_warnings"] = 0.0
    return Criteria(**limits)


@dataclass(frozen=True)
class OutputRequest:
    """analyse's output options: what to write besides the summary."""

    junit: str | None = None
    plot: bool = False
    report: str | None = None
    formats_out: tuple[str, ...] = ("parquet",)
    mcap_copy_input: bool = False
    write: bool = True


def outputs_of(
    junit: str | None,
    plot: bool,
    report: Report | None,
    format_out: list[FormatOut] | None,
    mcap_copy_input: bool,
    no_write: bool,
) -> OutputRequest:
    """The output options given (``--format-out`` once per format, parquet by default)."""
    formats = tuple(dict.fromkeys(f.value for f in format_out or [])) or ("parquet",)
    return OutputRequest(junit, plot, value_of(report), formats, mcap_copy_input, not no_write)


def _output(
    name: str, annotation: Any, flag: str, help: str, default: Any = False,
    metavar: str | None = None,
) -> Parameter:  # fmt: skip
    opt = typer.Option(flag, rich_help_panel=OUTPUTS, help=help, metavar=metavar)
    return option(name, Annotated[annotation, opt], default)


#: analyse's output options, in the order --help lists them
OUTPUT_OPTIONS = [
    _output(
        "junit",
        str | None,
        "--junit",
        "Write a JUnit XML report (one test case per log and criterion).",
        None,
        "FILE",
    ),
    _output("plot", bool, "--plot", "Also write <stem>.png with the paper's panels."),
    _output(
        "report",
        Report | None,
        "--report",
        "html: also write a self-contained <stem>.report.html.",
        None,
    ),
    _output(
        "format_out",
        list[FormatOut] | None,
        "--format-out",
        "Annotated output, repeatable: parquet (<stem>.yawq.parquet, default) and/or "
        "mcap (<stem>.yawq.mcap: the verdict as ROS 2 CDR topics for Foxglove / PlotJuggler).",
        None,
    ),
    _output(
        "mcap_copy_input",
        bool,
        "--mcap-copy-input",
        "With --format-out mcap: copy an MCAP input's own channels and messages "
        "into <stem>.yawq.mcap, beside the verdict.",
    ),
    _output("no_write", bool, "--no-write", "Write no output files."),
]


# -- compare's inputs --------------------------------------------------------------------


def split_sides(tokens: Sequence[str]) -> tuple[list[str], list[str]]:
    """``A B`` or ``A... --vs B...`` (``--vs=B`` too) → (A's inputs, B's inputs)."""
    a: list[str] = []
    b: list[str] = []
    target = a
    seen_vs = False
    for tok in tokens:
        if tok == "--vs" or tok.startswith("--vs="):
            if seen_vs:
                raise UsageError("--vs may be given once (B's logs follow it)")
            seen_vs, target = True, b
            if tok.startswith("--vs="):
                b.append(tok[5:])
            continue
        if tok.startswith("--"):
            raise UsageError(f"unknown option {tok} (yawq compare --help lists them)")
        if tok == "-":
            raise UsageError("yawq compare reads files, not standard input (-)")
        target.append(tok)
    if not seen_vs:
        if len(a) != 2:
            raise UsageError(
                f"give two logs (A B) or two sets (A... --vs B...), got {len(a)} input(s)"
            )
        a, b = a[:1], a[1:]
    if not a or not b:
        raise UsageError(f"{'A' if not a else 'B'}: no logs given")
    return a, b
