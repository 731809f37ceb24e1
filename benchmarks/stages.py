"""Where the time of one ``yawq analyse`` goes: wall time per stage, in process.

    python benchmarks/stages.py LOG [--repeat 3] [--vehicle CAR.toml]
    python benchmarks/stages.py --noisy 1000000          # the bench.py floor log
    python benchmarks/stages.py --noisy 10000000 --progress --repeat 2   # stage reports' cost

Each stage below is timed by wrapping the function where the pipeline looks
it up (inclusive times: a stage's time contains that of the stages it calls,
which are indented under it). The first run is also timed, separately, because
lazy imports (pandas, scipy) land in it; the table is the minimum of
``--repeat`` further runs. No targets here: ``bench.py`` holds the ratios.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: (module, attribute, depth): each function timed where the caller looks it up
STAGES: list[tuple[str, str, int]] = [
    ("yawq.io.readers", "read_log", 0),
    ("yawq.pipeline", "_analyse", 0),
    ("yawq.pipeline", "derive", 1),
    ("yawq.pipeline", "with_lateral_velocity", 1),
    ("yawq.pipeline", "condition", 1),
    ("yawq.noise", "estimate", 2),
    ("yawq.derive", "lowpass_inputs", 2),
    ("yawq.pipeline", "axle_forces", 1),
    ("yawq.thresholds", "resolve", 1),
    ("yawq.measures", "evaluate", 1),
    ("yawq.pipeline", "time_gaps", 1),
    ("yawq.pipeline", "verdict_sigma", 1),
    ("yawq.pipeline", "confidence", 1),  # before verdict_calls replaced it
    ("yawq.pipeline", "verdict_calls", 1),
    ("yawq.pipeline", "verdict", 1),  # σ_D and the calls in one pass
    ("yawq.pipeline", "reason_bits", 1),
    ("yawq.pipeline", "debounce", 1),
    ("yawq.pipeline", "find_segments", 1),
    ("yawq.plausibility", "check", 1),
    ("yawq.metrics", "assess_classic", 1),
    ("yawq.pipeline", "find_events", 1),
    ("yawq.pipeline", "segment_ids", 1),
    ("yawq.summary", "summarise", 0),
    ("yawq.outputs.files", "write_results", 0),
    ("yawq.outputs.files", "summary_json", 1),
    ("yawq.outputs.files", "annotated_table", 1),
    ("yawq.outputs.files", "markdown", 1),
    ("yawq.outputs.files", "write_parquet", 1),
]


def _wrap(times: dict[str, float], key: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            times[key] += time.perf_counter() - t0

    return timed


def install(times: dict[str, float]) -> None:
    """Wrap every stage of :data:`STAGES` (once) so that it adds its time to ``times``;
    a stage the imported yawq does not have (an older or newer tree) is left out."""
    for mod_name, attr, _ in STAGES:
        mod = importlib.import_module(mod_name)
        if hasattr(mod, attr):
            setattr(mod, attr, _wrap(times, f"{mod_name}.{attr}", getattr(mod, attr)))


def run_once(
    log: str, out: Path, vehicle_file: str | None, progress: Callable[[str], None] | None = None
) -> float:
    """One read → analyse → summarise → write, as ``yawq analyse`` does it (``progress``
    told each stage, as ``yawq analyse`` tells its status line)."""
    from yawq import analyse, read_log, summarise
    from yawq.app.settings import Prepared, RunConfig, resolve_vehicle
    from yawq.criteria import Criteria
    from yawq.outputs.files import write_results

    say = progress or (lambda stage: None)
    t0 = time.perf_counter()
    say("reading")
    loaded = read_log(log)
    vehicle = resolve_vehicle(Prepared(RunConfig(), None, None, Criteria()), loaded, log,
                              Path(vehicle_file) if vehicle_file else None)  # fmt: skip
    result = analyse(loaded.signals, vehicle, progress=progress)
    say("summary")
    write_results(result, summarise(result), out, [log], progress=progress)
    return time.perf_counter() - t0


def with_and_without_progress(log: str, out: Path, vehicle_file: str | None, repeat: int) -> None:
    """The run with the stage reports drawn on a status line (to /dev/null: every
    draw written) against the run without, in turn (without, with, with, without,
    ...: neither always runs first); prints the best of each and the ratio."""
    from yawq.status_line import StatusLine

    with open(os.devnull, "w") as sink:
        line = StatusLine(sink)
        times: dict[bool, float] = {False: float("inf"), True: float("inf")}
        inside = [0.0, 0]  # time in the callback [s], calls

        def say(stage: str) -> None:
            t0 = time.perf_counter()
            line.stage(0, log, stage)
            inside[0] += time.perf_counter() - t0
            inside[1] += 1

        for i in range(repeat):
            for shown in (False, True) if i % 2 == 0 else (True, False):
                took = run_once(log, out, vehicle_file, say if shown else None)
                times[shown] = min(times[shown], took)
        line.close()
    without, with_line = times[False], times[True]
    print(f"the callback itself: {inside[1]} calls in {repeat} runs, {1e3 * inside[0]:.3f} ms "
          f"in all")  # fmt: skip
    print(f"{log}: best of {repeat}: without progress {without:.3f} s, with the status line "
          f"{with_line:.3f} s: {with_line / without:.3f}x")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("log", nargs="?")
    ap.add_argument("--vehicle")
    ap.add_argument("--noisy", type=int, help="make (and cache) the bench.py floor log of N rows")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workdir", default=tempfile.gettempdir())
    ap.add_argument("--progress", action="store_true",
                    help="time the run with and without the stage reports, in turn")  # fmt: skip
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).parent))
    from yawq.entry import single_threaded_blas

    single_threaded_blas()  # as yawq analyse does (numpy is not imported yet)
    from yawq.app.parallel import tune_allocators

    tune_allocators()  # as yawq analyse does
    log = args.log
    if args.noisy:
        import bench

        log = str(bench._make_noisy_parquet(args.noisy, Path(args.workdir)))
    if not log:
        ap.error("give a LOG or --noisy N")
    if args.progress:
        with tempfile.TemporaryDirectory(prefix="yawq-stages-") as tmp:
            run_once(log, Path(tmp), args.vehicle)  # the lazy imports
            with_and_without_progress(log, Path(tmp), args.vehicle, args.repeat)
        return 0
    times: dict[str, float] = defaultdict(float)
    install(times)
    best: dict[str, float] = {}
    total = float("inf")
    # the outputs (~0.7 GB at 10 M rows) go away with the run
    with tempfile.TemporaryDirectory(prefix="yawq-stages-") as tmp:
        out = Path(tmp)
        first = run_once(log, out, args.vehicle)
        for _ in range(args.repeat):
            times.clear()
            total = min(total, run_once(log, out, args.vehicle))
            for k, v in times.items():
                best[k] = min(best.get(k, float("inf")), v)
    print(f"{log}: first run {first:.3f} s (lazy imports included), best of {args.repeat} "
          f"{total:.3f} s")  # fmt: skip
    for mod_name, attr, depth in STAGES:
        key = f"{mod_name}.{attr}"
        if key in best:
            print(f"{'  ' * depth}{attr:<{28 - 2 * depth}} {best[key]:8.3f} s "
                  f"{100 * best[key] / total:5.1f} %")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
