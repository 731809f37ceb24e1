"""The ``yawq`` command line: parsing and printing only; the work is in the library.

Exit codes: 0 success (all criteria passed), 1 a criterion failed,
2 a usage or input error (one line on stderr, no traceback, no output).
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from . import __version__
from .cli_args import (
    CRITERIA,
    LIMITS,
    OUTPUT_OPTIONS,
    LogFormat,
    OutputRequest,
    SteerInput,
    criteria_of,
    outputs_of,
    split_sides,
    value_of,
)
from .cli_options import PanelCommand, with_analysis_options, with_group
from .criteria import Criteria
from .entry import EXIT_BROKEN_PIPE, clean_up, discard_stream
from .errors import (
    OUT_OF_MEMORY,
    YawqError,
    display_path,
    display_text,
    raise_if_interrupted,
)
from .options import Overrides

if TYPE_CHECKING:
    from .app.run import LogReport
    from .status_line import StatusLine

#: --dbc's help (analyse and inspect)
DBC_HELP = "Raw CAN logs: the CAN database (DBC, KCD, ARXML); else <log>.dbc beside the log."

app = typer.Typer(
    add_completion=True,  # --install-completion, --show-completion (bash, zsh, fish, PowerShell)
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Mavros' transient-handling measures (under / neutral / over-steer at every instant) "
    "from vehicle logs.",
)

_debug = False


def _usage_error_line(self: Any, file: Any = None) -> None:
    """A command-line mistake is one line, like every other yawq error (exit 2)."""
    typer.echo(f"yawq: error: command line: {self.format_message()}", err=True)


# click's UsageError (typer >= 0.2x vendors click; BadParameter derives from it either way)
_CLICK_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
setattr(_CLICK_USAGE_ERROR, "show", _usage_error_line)  # noqa: B010 - a class from the MRO


def _err(text: str) -> None:
    try:
        typer.echo(text, err=True)
    except BrokenPipeError:
        raise  # the reader of a shared pipe (2>&1 | head) has gone: a quiet exit
    except OSError:  # standard error itself cannot be written: nowhere left to say so
        discard_stream(sys.stderr)


def _out(text: str, nl: bool = True) -> None:
    """Print to standard output; a write that fails (a full disk, ``> /dev/full``) is
    the one-line error ``cannot write standard output: <why>``, exit 2."""
    try:
        typer.echo(text, nl=nl)
    except BrokenPipeError:
        raise  # handled by _errors: a quiet exit
    except OSError as exc:
        discard_stream(sys.stdout)
        raise YawqError(f"cannot write standard output: {exc.strerror or exc}") from None


@contextmanager
def _errors(current: Callable[[], str] | None = None) -> Iterator[None]:
    """Turn a YawqError into ``yawq: error: ...`` and exit 2; never a traceback."""
    try:
        yield
    except YawqError as exc:
        if _debug:
            traceback.print_exc()
        _err(f"yawq: error: {exc}")
        raise typer.Exit(2) from None
    except (typer.Exit, typer.Abort, KeyboardInterrupt):
        raise
    except BrokenPipeError:  # the reader went away (| head -1): stop quietly, as other tools do
        raise_if_interrupted()
        clean_up()  # the workers of --jobs, temporary outputs: as after a signal
        discard_stream(sys.stdout)
        discard_stream(sys.stderr)
        raise typer.Exit(EXIT_BROKEN_PIPE) from None
    except MemoryError:  # not a bug: the input may be fine and the machine too small
        raise_if_interrupted()
        where = f"{display_path(current())}: " if current else ""
        _err(f"yawq: error: {where}{OUT_OF_MEMORY}")
        raise typer.Exit(2) from None
    except Exception as exc:  # a bug: still one line, and exit 2, unless --debug
        raise_if_interrupted()  # or a signal whose exception a library swallowed
        if _debug:
            traceback.print_exc()
        where = f"{display_path(current())}: " if current else ""
        first = display_text(str(exc).splitlines()[0]) if str(exc) else ""
        _err(
            f"yawq: error: {where}internal error ({type(exc).__name__}: {first}); "
            "please report it, --debug shows the traceback"
        )
        raise typer.Exit(2) from None


def _version(value: bool) -> None:
    if value:
        typer.echo(f"yawq {__version__}")
        raise typer.Exit(0)


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
) -> None:
    """yawq: objective under-/over-steer assessment of transient manoeuvres."""
    global _debug
    _debug = debug


# -- analyse ----------------------------------------------------------------------------


@app.command(cls=PanelCommand)
@with_analysis_options("analyse")
@with_group("limits", LIMITS, criteria_of)
@with_group("outputs", OUTPUT_OPTIONS, outputs_of)
def analyse(
    logs: Annotated[
        list[str],
        typer.Argument(
            help="Log files, folders or globs (CSV, Parquet, MCAP, bags), or - for stdin."
        ),
    ],
    vehicle: Annotated[
        str | None,
        typer.Option(
            "--vehicle",
            "-V",
            metavar="FILE",
            help="Vehicle TOML (else the log's embedded vehicle).",
        ),
    ] = None,
    map_file: Annotated[
        str | None, typer.Option("--map", metavar="FILE", help="Channel map TOML.")
    ] = None,
    dbc: Annotated[str | None, typer.Option("--dbc", metavar="FILE", help=DBC_HELP)] = None,
    out: Annotated[str, typer.Option("--out", "-o", metavar="DIR", help="Output folder.")] = ".",
    json_out: Annotated[
        bool,
        typer.Option(
            "--json",
            help="Print one summary JSON object per log to stdout (JSON Lines), only that.",
        ),
    ] = False,
    fmt: Annotated[
        LogFormat | None,
        typer.Option("--format", help="Log format (default: from the name; needed for stdin)."),
    ] = None,
    options: Overrides = Overrides(),
    criteria: Annotated[
        str | None,
        typer.Option(
            "--criteria",
            metavar="FILE",
            rich_help_panel=CRITERIA,
            help="TOML with a [criteria] table.",
        ),
    ] = None,
    limits: Criteria = Criteria(),
    outputs: OutputRequest = OutputRequest(),
    jobs: Annotated[
        int, typer.Option("--jobs", "-j", help="Parallel processes for many logs.")
    ] = 1,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            help="Dask scheduler address (tcp://host:8786): run the logs on a cluster "
            "(needs yawq[dask]).",
        ),
    ] = None,
    sort_time: Annotated[
        bool,
        typer.Option(
            "--sort-time",
            help="Sort time stamps that are not increasing (drop repeats) instead of rejecting the log.",
        ),
    ] = False,
    salvage: Annotated[
        bool,
        typer.Option(
            "--salvage",
            help="MCAP: skip chunks that fail their CRC check (their samples are undefined) "
            "and ignore a damaged summary, with a warning, instead of rejecting the log.",
        ),
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Nothing on stderr but errors.")
    ] = False,
) -> None:
    """Analyse logs: ε_d, ε_n, Q, Q_s per sample, segments and totals, pass/fail criteria.

    Writes <stem>.yawq.parquet, <stem>.summary.json and <stem>.summary.md into --out.
    Exit code 0: all passed, 1: a criterion failed, 2: a usage or input error.
    """
    from .app.analyse import analyse_logs
    from .app.parallel import Runner
    from .app.settings import RunConfig
    from .status_line import status_line

    with _errors():
        runner = Runner(jobs, scheduler)  # --jobs checked first
        config = RunConfig(
            vehicle_file=vehicle, map_file=map_file, dbc=dbc, criteria_file=criteria, options=options,
            criteria=limits, out_dir=out, fmt=value_of(fmt), sort_time=sort_time,
            salvage=salvage, write=outputs.write, plot=outputs.plot, report=outputs.report,
            debug=_debug, formats_out=outputs.formats_out, mcap_copy_input=outputs.mcap_copy_input,
        )  # fmt: skip
        status = status_line(sys.stderr, quiet)  # None: not a terminal, or -q

        def warn(w: str) -> None:
            with _paused(status):
                _err(f"yawq: warning: {w}")

        try:
            n, reports = analyse_logs(
                config, logs, runner, outputs.junit, None if quiet else warn,
                None if status is None else status.stage,
            )  # fmt: skip
            code = _print_reports(reports, n, json_out, quiet, outputs.junit, status)
        finally:
            if status is not None:
                status.close()  # before an error is printed
    raise typer.Exit(code)


def _paused(status: StatusLine | None) -> AbstractContextManager[None]:
    """The status line erased (if there is one) while lines are printed."""
    return nullcontext() if status is None else status.paused()


def _print_reports(
    reports: Iterator[LogReport],
    n: int,
    json_out: bool,
    quiet: bool,
    junit: str | None,
    status: StatusLine | None = None,
) -> int:
    """Every log's lines as its report comes (the status line, on a terminal, erased
    while they are printed and for good after the last), the table of many logs, the
    JUnit file; the exit code."""
    from .criteria import exit_code
    from .outputs.junit import junit_xml, write_junit

    if status is not None:
        status.total = n
    collected = []
    for rep in reports:
        if status is not None:
            status.finished()
        with _paused(status):
            collected.append(_print_report(rep, json_out, n == 1, quiet))
    if status is not None:
        status.close()
    if n > 1 and not json_out:
        from .report import combined_table

        _out(
            combined_table(
                [(r.path, r.summary, None if r.gate is None else r.gate.passed) for r in collected]
            )
        )
    verdicts = [r.verdict for r in collected]
    if junit:
        write_junit(junit, junit_xml(verdicts), inputs=[r.path for r in collected])
        if not quiet:
            _err(f"yawq: wrote {display_path(junit)}")
    return exit_code(verdicts)


def _print_report(rep: LogReport, json_out: bool, single: bool, quiet: bool) -> LogReport:
    """One log's lines: its summary (JSON or Markdown) on stdout; the error, warnings,
    written files and failed criteria on stderr."""
    from .outputs.files import json_text
    from .report import markdown, summary_json

    if rep.error is not None:
        _err(f"yawq: error: {rep.error}")
        if json_out:
            _out(json_text({"file": rep.path, "error": rep.error}))
        return rep
    assert rep.summary is not None
    if json_out:
        _out(json_text(summary_json(rep.summary, rep.gate)))
    elif single:
        _out(markdown(rep.summary, rep.gate))
    if not quiet:
        for w in rep.warnings:
            _err(f"yawq: warning: {display_path(rep.path)}: {display_text(w)}")
        for p in rep.outputs.values():
            _err(f"yawq: wrote {display_path(p)}")
    for c in rep.checks:
        if not c.passed:
            _err(f"yawq: FAIL {display_text(c.message)}")
    return rep


# -- compare -----------------------------------------------------------------------------


@app.command(cls=PanelCommand, context_settings={"ignore_unknown_options": True})
@with_analysis_options("compare")
def compare(
    inputs: Annotated[
        list[str],
        typer.Argument(
            help="A B (two logs or .summary.json files), or A... --vs B... (two sets of runs; "
            "folders and globs too).",
            metavar="A B | A... --vs B...",
        ),
    ],
    vehicle: Annotated[
        str | None,
        typer.Option(
            "--vehicle", "-V", metavar="FILE", help="Vehicle TOML for the logs (else embedded)."
        ),
    ] = None,
    map_file: Annotated[
        str | None, typer.Option("--map", metavar="FILE", help="Channel map TOML.")
    ] = None,
    vs_vehicle: Annotated[
        str | None,
        typer.Option(
            "--vs-vehicle", metavar="FILE", help="Vehicle TOML for B's logs (default: --vehicle)."
        ),
    ] = None,
    vs_map: Annotated[
        str | None,
        typer.Option("--vs-map", metavar="FILE", help="Channel map for B's logs (default: --map)."),
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the comparison as JSON.")] = False,
    max_over_increase: Annotated[
        float | None,
        typer.Option(help="Limit on B − A over-steer time [s] (per run for sets): exit 1 beyond."),
    ] = None,
    max_over_share_increase: Annotated[
        float | None,
        typer.Option(
            help="Limit on B − A over-steer share of defined time [-1..1]: exit 1 beyond."
        ),
    ] = None,
    fmt: Annotated[LogFormat | None, typer.Option("--format", help="Log format.")] = None,
    options: Overrides = Overrides(),
    sort_time: Annotated[bool, typer.Option("--sort-time", help="Sort unordered stamps.")] = False,
    salvage: Annotated[bool, typer.Option("--salvage", help="MCAP: skip damaged chunks.")] = False,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Parallel processes for the logs.")] = 1,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No warnings on stderr.")] = False,
) -> None:
    """Compare two logs (or sets of runs) of one manoeuvre: time and share per state,
    the difference, the longest over-steer episode, a verdict line.

    Logs are analysed with the options of yawq analyse; .summary.json files (and
    yawq analyse --json lines) are used as they are. Exit code 0: B within the limits,
    1: B worse than A beyond a limit, 2: a usage or input error.
    """
    from .app.compare import compare_inputs
    from .app.parallel import Runner
    from .app.settings import RunConfig
    from .compare import CompareLimits
    from .compare_report import comparison_json, comparison_markdown

    with _errors():
        config = RunConfig(
            vehicle_file=vehicle, map_file=map_file,
            options=options.with_values({"classic": False}),
            fmt=value_of(fmt), sort_time=sort_time, salvage=salvage, write=False, debug=_debug,
        )  # fmt: skip
        limits = CompareLimits(max_over_increase, max_over_share_increase)
        warn = None if quiet else lambda w: _err(f"yawq: warning: {w}")
        runner = Runner(jobs)  # --jobs checked before the inputs
        a_args, b_args = split_sides(inputs)
        comp, errors = compare_inputs(
            a_args, b_args, config, limits, runner, vs_vehicle, vs_map, warn
        )
        for e in errors:
            _err(f"yawq: error: {e}")
        if comp is None:
            raise typer.Exit(2)
        if not quiet:
            for w in comp.warnings:
                _err(f"yawq: warning: {display_text(w)}")
        if json_out:
            import json

            from .outputs.files import json_safe

            _out(json_safe(json.dumps(comparison_json(comp), ensure_ascii=False, allow_nan=False)))
        else:
            _out(comparison_markdown(comp), nl=False)
        for c in comp.checks:
            if not c.passed:
                _err(f"yawq: FAIL {display_text(c.message)}")
    raise typer.Exit(1 if comp.passed is False else 0)


# -- inspect -----------------------------------------------------------------------------


@app.command()
def inspect(
    log: Annotated[str, typer.Argument(help="A log file or ROS 2 bag folder.")],
    json_out: Annotated[bool, typer.Option("--json", help="JSON on stdout, for scripts.")] = False,
    dbc: Annotated[str | None, typer.Option("--dbc", metavar="FILE", help=DBC_HELP)] = None,
) -> None:
    """Show topics / columns, types, counts, rates and spans, and suggest a channel map."""
    from .inspect import inspect_log, render_text
    from .outputs.files import json_text

    with _errors(lambda: log):
        info = inspect_log(log, dbc)
        _out(json_text(info) if json_out else render_text(info), nl=json_out)


# -- plot --------------------------------------------------------------------------------


@app.command()
def plot(
    annotated: Annotated[
        str, typer.Argument(help="An annotated <stem>.yawq.parquet from yawq analyse.")
    ],
    output: Annotated[
        str, typer.Option("--output", "-o", metavar="FILE", help="PNG file to write.")
    ],
    start: Annotated[float | None, typer.Option(help="Only from this time [s].")] = None,
    end: Annotated[float | None, typer.Option(help="Only up to this time [s].")] = None,
) -> None:
    """Draw the paper's panels (steer and yaw rate, ε_d and ε_n, Q, state) from an annotated file."""
    from .outputs.figures import load_annotated_figure, save_png

    with _errors(lambda: annotated):
        fig = load_annotated_figure(annotated, start, end)
        save_png(fig, output, inputs=[annotated])
        _err(f"yawq: wrote {display_path(output)}")


# -- simulate ---------------------------------------------------------------------------


@app.command()
def simulate(
    vehicle: Annotated[
        str, typer.Option("--vehicle", "-V", metavar="FILE", help="Vehicle TOML (needs cf, cr).")
    ],
    out: Annotated[
        str,
        typer.Option(
            "--out", "-o", metavar="FILE", help="Output log, .parquet (vehicle embedded) or .csv."
        ),
    ],
    speed: Annotated[float, typer.Option(help="Forward speed U [m/s].")] = 10.0,
    steer: Annotated[SteerInput, typer.Option(help="The steer input.")] = SteerInput.step,
    amplitude: Annotated[float, typer.Option(help="Steer amplitude [rad].")] = 0.02,
    duration: Annotated[float, typer.Option(help="Duration [s].")] = 3.0,
    rate: Annotated[float, typer.Option(help="Sample rate [Hz].")] = 1000.0,
    frequency: Annotated[float, typer.Option(help="Sine frequency [Hz].")] = 0.5,
    ramp_time: Annotated[float, typer.Option(help="Ramp: time to reach the amplitude [s].")] = 0.5,
    rear_ratio: Annotated[float, typer.Option(help="Rear steer δ_r = ratio·δ.")] = 0.0,
    trace: Annotated[
        str | None,
        typer.Option(
            metavar="FILE", help="CSV with columns time [s], steer [rad], for --steer trace."
        ),
    ] = None,
) -> None:
    """Simulate the linear bicycle model (eqs. 2-5) and write a canonical log."""
    from .app.simulate import simulate_to_file
    from .sim import Manoeuvre

    with _errors(lambda: out):
        man = Manoeuvre(
            speed, steer.value, amplitude, duration, rate, frequency, ramp_time, rear_ratio
        )
        simulate_to_file(vehicle, man, Path(out), trace)
        _err(f"yawq: wrote {display_path(out)}")


# -- samples ----------------------------------------------------------------------------


@app.command()
def samples(
    out: Annotated[str, typer.Argument(help="Folder for the sample logs.")] = "sample_logs",
) -> None:
    """Regenerate the bundled sample logs (Table 1-3 cases) and their vehicle files."""
    from .samples import make_samples

    with _errors(lambda: out):
        for p in make_samples(Path(out)):
            _err(f"yawq: wrote {display_path(p)}")
