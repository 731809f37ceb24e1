"""The ``yawq`` command line: parsing and printing only; the work is in the library.

Exit codes: 0 success (all criteria passed), 1 a criterion failed,
2 a usage or input error (one line on stderr, no traceback, no output).
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from . import __version__
from .errors import UsageError, YawqError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Mavros' transient-handling measures (under / neutral / over-steer at every instant) "
    "from vehicle logs.",
)

_debug = False


def _err(text: str) -> None:
    typer.echo(text, err=True)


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
    except Exception as exc:  # a bug: still one line, and exit 2, unless --debug
        if _debug:
            traceback.print_exc()
        where = f"{current()}: " if current else ""
        first = str(exc).splitlines()[0] if str(exc) else ""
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


@app.command()
def analyse(
    logs: Annotated[
        list[str], typer.Argument(help="Log files (CSV, Parquet, MCAP, bags), or - for stdin.")
    ],
    vehicle: Annotated[
        str | None,
        typer.Option("--vehicle", "-V", help="Vehicle TOML (else the log's embedded vehicle)."),
    ] = None,
    map_file: Annotated[str | None, typer.Option("--map", help="Channel map TOML.")] = None,
    out: Annotated[str, typer.Option("--out", "-o", help="Output folder.")] = ".",
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the summary JSON to stdout, only that.")
    ] = False,
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format", help="csv | parquet | mcap | bag | ros2 (default: from the name)."
        ),
    ] = None,
    epsilon: Annotated[
        float | None, typer.Option(help="Neutral margin ε on |Q − 1| [-] (default 0.05).")
    ] = None,
    min_speed: Annotated[
        float | None, typer.Option(help="Minimum forward speed [m/s] (default 1.0).")
    ] = None,
    min_slip: Annotated[
        float | None, typer.Option(help="Minimum |α_f + α_r| [rad] (default 5e-4).")
    ] = None,
    min_moment: Annotated[
        float | None, typer.Option(help="Minimum |a·F_yf + b·F_yr| [N m] (default 50).")
    ] = None,
    exact_kinematics: Annotated[
        bool | None,
        typer.Option(
            "--exact-kinematics/--small-angle",
            help="Slip angles with atan (default: small-angle, as the paper).",
        ),
    ] = None,
    forces: Annotated[
        str | None, typer.Option(help="Axle force source: auto | logged | wheels | accel.")
    ] = None,
    convention: Annotated[
        str | None, typer.Option(help="The log's sign convention: iso | sae (flipped to ISO).")
    ] = None,
    lowpass_hz: Annotated[
        float | None,
        typer.Option("--lowpass-hz", help="Zero-phase low-pass of the inputs [Hz] (default off)."),
    ] = None,
    min_segment: Annotated[
        float | None,
        typer.Option(
            "--min-segment",
            help="Merge shorter state runs into the previous one [s] (default off).",
        ),
    ] = None,
    hysteresis: Annotated[
        float | None, typer.Option(help="Hysteresis on the neutral margin [-] (default off).")
    ] = None,
    derivative_window: Annotated[
        float | None,
        typer.Option(
            "--derivative-window",
            help="Savitzky-Golay window for yaw acceleration [s] (default 0.05).",
        ),
    ] = None,
    plausibility: Annotated[
        bool | None,
        typer.Option(
            "--plausibility/--no-plausibility",
            help="Warn about suspected flips and unit mistakes (default on).",
        ),
    ] = None,
    sort_time: Annotated[
        bool,
        typer.Option(
            "--sort-time",
            help="Sort time stamps that are not increasing (drop repeats) instead of rejecting the log.",
        ),
    ] = False,
    no_write: Annotated[bool, typer.Option("--no-write", help="Write no output files.")] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Nothing on stderr but errors.")
    ] = False,
) -> None:
    """Analyse logs: ε_d, ε_n, Q, Q_s per sample, segments, totals; write the annotated
    Parquet, summary JSON and Markdown into --out."""
    from .batch import RunConfig, prepare, run_one
    from .io.writers import json_text
    from .report import markdown

    current = ""
    with _errors(lambda: current):
        config = RunConfig(
            vehicle_file=vehicle,
            map_file=map_file,
            options={
                "epsilon": epsilon,
                "min_speed": min_speed,
                "min_slip": min_slip,
                "min_moment": min_moment,
                "exact_kinematics": exact_kinematics,
                "forces": forces,
                "convention": convention,
                "lowpass_hz": lowpass_hz,
                "min_segment_s": min_segment,
                "hysteresis": hysteresis,
                "derivative_window_s": derivative_window,
                "plausibility": plausibility,
            },
            out_dir=out,
            fmt=fmt,
            sort_time=sort_time,
            write=not no_write,
        )
        prep = prepare(config)
        for path in logs:
            current = path
            if path == "-" and fmt is None:
                raise UsageError("reading a log from stdin (-) needs --format csv or parquet")
            data = sys.stdin.buffer.read() if path == "-" else None
            outcome = run_one(path, prep, data)
            if json_out:
                typer.echo(json_text(outcome.summary))
            else:
                typer.echo(markdown(outcome.result, outcome.summary))
            if not quiet:
                for w in outcome.result.warnings:
                    _err(f"yawq: warning: {path}: {w}")
                for p in outcome.outputs.values():
                    _err(f"yawq: wrote {p}")


# -- inspect -----------------------------------------------------------------------------


@app.command()
def inspect(
    log: Annotated[str, typer.Argument(help="A log file or ROS 2 bag folder.")],
    json_out: Annotated[bool, typer.Option("--json", help="JSON on stdout, for scripts.")] = False,
) -> None:
    """Show topics / columns, types, counts, rates and spans, and suggest a channel map."""
    from .inspect import inspect_log, render_text
    from .io.writers import json_text

    with _errors(lambda: log):
        info = inspect_log(log)
        typer.echo(json_text(info) if json_out else render_text(info), nl=json_out)


# -- simulate ---------------------------------------------------------------------------


@app.command()
def simulate(
    vehicle: Annotated[str, typer.Option("--vehicle", "-V", help="Vehicle TOML (needs cf, cr).")],
    out: Annotated[
        str, typer.Option("--out", "-o", help="Output log, .parquet (vehicle embedded) or .csv.")
    ],
    speed: Annotated[float, typer.Option(help="Forward speed U [m/s].")] = 10.0,
    steer: Annotated[str, typer.Option(help="step | ramp | sine | trace")] = "step",
    amplitude: Annotated[float, typer.Option(help="Steer amplitude [rad].")] = 0.02,
    duration: Annotated[float, typer.Option(help="Duration [s].")] = 3.0,
    rate: Annotated[float, typer.Option(help="Sample rate [Hz].")] = 1000.0,
    frequency: Annotated[float, typer.Option(help="Sine frequency [Hz].")] = 0.5,
    ramp_time: Annotated[float, typer.Option(help="Ramp: time to reach the amplitude [s].")] = 0.5,
    rear_ratio: Annotated[float, typer.Option(help="Rear steer δ_r = ratio·δ.")] = 0.0,
    trace: Annotated[
        str | None, typer.Option(help="CSV with columns time [s], steer [rad], for --steer trace.")
    ] = None,
) -> None:
    """Simulate the linear bicycle model (eqs. 2-5) and write a canonical log."""
    from .batch import simulate_to_file
    from .sim import Manoeuvre

    with _errors(lambda: out):
        man = Manoeuvre(speed, steer, amplitude, duration, rate, frequency, ramp_time, rear_ratio)
        simulate_to_file(vehicle, man, Path(out), trace)
        _err(f"yawq: wrote {out}")


# -- samples ----------------------------------------------------------------------------


@app.command()
def samples(
    out: Annotated[str, typer.Argument(help="Folder for the sample logs.")] = "sample_logs",
) -> None:
    """Regenerate the bundled sample logs (Table 1-3 cases) and their vehicle files."""
    from .samples import make_samples

    with _errors(lambda: out):
        for p in make_samples(Path(out)):
            _err(f"yawq: wrote {p}")


def run() -> Any:  # pragma: no cover - console entry for python -m yawq
    """Entry point for ``python -m yawq``."""
    return app()
