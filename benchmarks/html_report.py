"""What the HTML report costs beside the analysis it reports on, in one run.

    python benchmarks/html_report.py                   # a simulated 550 s corner drive
    python benchmarks/html_report.py --duration 1800 --repeat 3
    python benchmarks/html_report.py --real LOG --vehicle CAR.toml

Times, each the best of ``--repeat``: the analysis (``yawq.pipeline.analyse``: the
baseline), the ``--plot`` figure (overview and three zooms), and the page of
``--report html`` (:func:`yawq.outputs.html.report_page`: its overview, one zoom image per
event of :func:`~yawq.outputs.html.zoom_choice`, at most
:data:`~yawq.outputs.html.ZOOM_IMAGES`). Each is also given as a ratio to the
analysis of the same run, with the page's size and how many zooms it drew. There is no
target to fail on; the script reports.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from benchmarks.bench import best  # noqa: E402
from benchmarks.drives import CARS  # noqa: E402
from yawq.outputs.figures import figure, png_bytes  # noqa: E402
from yawq.outputs.html import report_page  # noqa: E402
from yawq.pipeline import analyse  # noqa: E402
from yawq.summary import summarise  # noqa: E402
from yawq.testing import random_drive  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=550.0, help="simulated drive [s]")
    ap.add_argument("--real", help="a log to read instead of the simulated drive")
    ap.add_argument("--vehicle", help="its vehicle file (with --real)")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    if args.real:
        from yawq.io.mapping import parse_channel_map
        from yawq.io.readers import read_log
        from yawq.vehicle import load_vehicle_file

        if not args.vehicle:
            raise SystemExit("--real needs --vehicle CAR.toml")
        vf = load_vehicle_file(args.vehicle)
        assert vf.vehicle is not None, f"{args.vehicle}: no [vehicle]"
        cmap = (
            parse_channel_map(vf.channels, vf.align, vf.path) if vf.channels or vf.align else None
        )
        signals, vehicle = read_log(args.real, channel_map=cmap).signals, vf.vehicle
        name = args.real
    else:
        vehicle, _ = next(iter(CARS.values()))
        signals = random_drive(vehicle, duration=args.duration, steer="corners", ay_max=7.0).logged
        name = f"simulated corners, {args.duration:g} s"
    t_an, result = best(lambda: analyse(signals, vehicle), args.repeat)
    summ = summarise(result)
    t_fig, _ = best(lambda: png_bytes(figure(result)), args.repeat)
    t_page, page = best(lambda: report_page(result, summ, annotated="run.yawq.parquet"),
                        args.repeat)  # fmt: skip
    zooms = page.count('<details class="zoom"') - page.count("Not drawn here")
    print(f"{name}: {signals.time.size:,} samples, {len(summ.events)} events, "
          f"{len(summ.segments)} segments")  # fmt: skip
    print("| step | s | ratio to the analysis |\n|---|---|---|")
    for label, t in (("analysis (baseline)", t_an), ("--plot figure", t_fig),
                     ("--report html page", t_page)):  # fmt: skip
        print(f"| {label} | {t:.2f} | {t / t_an:.1f} |")
    print(f"page: {len(page.encode()) / 1e6:.2f} MB, {zooms} zoom image(s)")


if __name__ == "__main__":
    main()
