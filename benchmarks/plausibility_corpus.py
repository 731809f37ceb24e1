"""Do the plausibility checks catch each single mapping mistake, and stay quiet otherwise?

    python benchmarks/plausibility_corpus.py                       # simulated drives only
    python benchmarks/plausibility_corpus.py --real stanford_track_20140222.parquet

Logs: simulated noisy test-car drives (:func:`yawq.testing.random_drive` with
:class:`yawq.testing.SensorNoise`, plus a yaw acceleration, axle forces and a
longitudinal acceleration a test car might also log) and, with ``--real``,
the Stanford track log of the README's worked example (its correct map, and
axle forces from the accelerations so that their signs can be mistaken too).

Each log is analysed as ``yawq analyse`` does (``yawq.pipeline.analyse``)
with its correct map, then with each mistake introduced one at a time (a
flipped sign on each lateral channel, deg/s read as rad/s, g read as m/s²,
degrees read as radians, a steering-wheel angle taken for the road-wheel
angle, a_x taken for a_y, ...). A cell of the table reads:

- ``quiet``: no plausibility warning (right for the correct map; ``MISSED`` otherwise);
- ``ok``: exactly one warning, naming the mistaken channel and the fix;
- ``FALSE ALARM`` / ``WRONG`` / ``n warnings``: the checks said something else;
- ``n/a``: the log does not have that channel.

``--verbose`` prints every warning text.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from yawq.arrays import F64  # noqa: E402
from yawq.pipeline import Options, analyse  # noqa: E402
from yawq.samples import table1_vehicle  # noqa: E402
from yawq.signals import Signals  # noqa: E402
from yawq.testing import SensorNoise, random_drive  # noqa: E402
from yawq.vehicle import Vehicle  # noqa: E402

DEG = np.pi / 180.0
G = 9.80665
Channels = dict[str, F64]


@dataclass(frozen=True)
class Mistake:
    """One mapping mistake: what it does to the channels, and the warning it should give."""

    name: str
    needs: tuple[str, ...]
    apply: Callable[[Channels], Channels]
    channel: str | None  # the channel the warning must name (None: the correct map)
    fix: str | None  # a text the warning must hold
    #: more channels it changes when the log has them (named after ``channel``, with "and")
    also: tuple[str, ...] = ()

    def named(self, ch: Channels) -> str:
        """The channel(s) the warning must begin with, for a log with these channels."""
        return " and ".join([str(self.channel), *(c for c in self.also if c in ch)])


def _edit(name: str, fn: Callable[[F64], F64]) -> Callable[[Channels], Channels]:
    return lambda ch: {**ch, name: fn(ch[name])}


def _flip(name: str) -> Mistake:
    return Mistake(f"{name} flipped", (name,), _edit(name, np.negative), name, "sign = -1")


MISTAKES: list[Mistake] = [
    Mistake("correct map", (), lambda ch: ch, None, None),
    *(_flip(c) for c in ("steer", "v", "yaw_rate", "ay", "yaw_acc", "fy_front", "fy_rear")),
    Mistake("yaw_rate in deg/s read as rad/s", ("yaw_rate",),
            _edit("yaw_rate", lambda x: x / DEG), "yaw_rate", 'unit = "deg/s"'),
    Mistake("yaw_acc in deg/s² read as rad/s²", ("yaw_acc",),
            _edit("yaw_acc", lambda x: x / DEG), "yaw_acc", 'unit = "deg/s^2"'),
    Mistake("ay in g read as m/s²", ("ay",), _edit("ay", lambda x: x / G), "ay", 'unit = "g"'),
    Mistake("steer in degrees read as radians", ("steer",),
            _edit("steer", lambda x: x / DEG), "steer", 'unit = "deg"'),
    Mistake("steering-wheel angle (ratio 16) as steer", ("steer",),
            _edit("steer", lambda x: 16.0 * x), "steer", "steering_ratio"),
    Mistake("a_x taken as a_y", ("ay", "ax"), lambda ch: {**ch, "ay": ch["ax"]},
            "ay", "lateral (y) axis"),
    Mistake("u in km/h read as m/s", ("u",), _edit("u", lambda x: 3.6 * x), "u", 'unit = "km/h"'),
    Mistake("fy_front in kN read as N", ("fy_front",),
            _edit("fy_front", lambda x: x / 1000.0), "fy_front", 'unit = "kN"'),
    Mistake("IMU upside down (ay, yaw_rate, yaw_acc flipped)", ("ay", "yaw_rate"),
            lambda ch: {**ch, **{c: -ch[c] for c in ("ay", "yaw_rate", "yaw_acc") if c in ch}},
            "ay", "sign = -1", ("yaw_rate", "yaw_acc")),
]  # fmt: skip


@dataclass(frozen=True)
class Log:
    """A log with its correct map applied, and its vehicle."""

    label: str
    signals: Signals
    vehicle: Vehicle


SMALL_CAR = Vehicle(
    mass=1000.0, yaw_inertia=1300.0, a=1.0, b=1.5, cf=50000.0, cr=55000.0,
    name="small car, a = 1.0 m, b = 1.5 m, under-steer",
)  # fmt: skip


def simulated(
    label: str,
    vehicle: Vehicle,
    *,
    noise: SensorNoise | None = None,
    seed: int = 0,
    duration: float = 120.0,
    extra: bool = True,
    **drive: object,
) -> Log:
    """A random drive as a test car logs it; ``extra``: also a yaw acceleration
    (σ 0.05 rad/s²), axle forces (σ 2 % of the peak) and a_x (σ 0.3 m/s²)."""
    d = random_drive(vehicle, duration=duration, noise=noise, seed=seed, **drive)  # type: ignore[arg-type]
    ch = dict(d.logged.channels)
    if extra:
        rng = np.random.default_rng(seed + 1000)
        t, tr = d.truth.time, d.truth.channels
        quiet = noise is not None and noise == SensorNoise.none()
        k = 0.0 if quiet else 1.0
        ch["yaw_acc"] = tr["yaw_acc"] + k * 0.05 * rng.standard_normal(t.size)
        for f in ("fy_front", "fy_rear"):
            ch[f] = tr[f] + k * 0.02 * np.max(np.abs(tr[f])) * rng.standard_normal(t.size)
        ax = np.gradient(tr["u"], t) - tr["v"] * tr["yaw_rate"]
        ch["ax"] = ax + k * (0.3 * rng.standard_normal(t.size) + 0.05)
    return Log(label, replace(d.logged, channels=ch), vehicle)


def stanford(path: str) -> Log:
    """The track log with the README's map; axle forces from the accelerations."""
    import pyarrow.parquet as pq

    car = Vehicle(mass=982.0, yaw_inertia=1605.0, a=1.33, b=1.07, name="Stanford test car")
    t = pq.read_table(path)
    col = {n: t.column(n).to_numpy().astype(np.float64) for n in t.column_names}
    ch = {
        "steer": col["delta"], "u": col["vx"], "v": col["vy"], "yaw_rate": col["yawRate"],
        "ay": col["ayCGFilt"], "yaw_acc": col["yawAngAccFilt"], "ax": col["axCGFilt"],
    }  # fmt: skip
    m, izz, a, b, wb = car.mass, car.yaw_inertia, car.a, car.b, car.wheelbase
    ch["fy_front"] = (b * m * ch["ay"] + izz * ch["yaw_acc"]) / wb
    ch["fy_rear"] = (a * m * ch["ay"] - izz * ch["yaw_acc"]) / wb
    sig = Signals(time=col["t"] - col["t"][0], channels=ch, source=path)
    return Log("Stanford track (real)", sig, car)


#: simulated drives: label → (vehicle, random_drive options, also log yaw_acc, forces, a_x)
KINDS: dict[str, tuple[Vehicle, dict[str, object], bool]] = {
    "T1 under, noisy": (table1_vehicle("under"), {}, True),
    "small car, corners, noisy": (SMALL_CAR, {"steer": "corners"}, True),
    "T1 over, noisy": (table1_vehicle("over"), {}, True),
    "low speed 2-6 m/s, noisy": (SMALL_CAR, {"speed_range": (2.0, 6.0), "ay_max": 2.0}, True),
    "T1 under, IMU only": (table1_vehicle("under"), {}, False),
}


def logs(
    real: str | None, seeds: int, duration: float, kinds: list[str] | None = None
) -> list[Log]:
    """The corpus: the real log (if given), ``seeds`` drives of each kind, a noise-free drive."""
    out = [stanford(real)] if real else []
    for s in range(seeds):
        for label, (car, kw, extra) in KINDS.items():
            if kinds is None or label in kinds:
                out.append(simulated(f"{label} #{s}", car, noise=SensorNoise(), seed=s,
                                     duration=duration, extra=extra, **kw))  # fmt: skip
    if kinds is None:
        out.append(simulated("T1 under, no noise", table1_vehicle("under"),
                             noise=SensorNoise.none(), duration=duration))  # fmt: skip
    return out


def warnings_for(log: Log, mistake: Mistake) -> list[str] | None:
    """The plausibility warnings of the log with the mistake; None if it cannot be made."""
    if not all(c in log.signals.channels for c in mistake.needs):
        return None
    ch = mistake.apply(dict(log.signals.channels))
    ch.pop("ax", None)  # not a yawq channel: only the mistake of taking it for a_y uses it
    sig = replace(log.signals, channels=ch)
    res = analyse(sig, log.vehicle, Options(classic=False))
    return [w for w in res.warnings if w.startswith("plausibility:")]


def verdict(mistake: Mistake, warns: list[str] | None, channels: Channels) -> str:
    """The table cell: ok, quiet, MISSED, FALSE ALARM, WRONG, n/a."""
    if warns is None:
        return "n/a"
    if mistake.channel is None:
        return "quiet" if not warns else "FALSE ALARM"
    if not warns:
        return "MISSED"
    if len(warns) > 1:
        return f"{len(warns)} warnings"
    w = warns[0]
    named = w.startswith(f"plausibility: {mistake.named(channels)} ")
    return "ok" if named and mistake.fix is not None and mistake.fix in w else "WRONG"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--real", default=None, help="the Stanford track log (Parquet)")
    ap.add_argument("--seeds", type=int, default=1, help="simulated drives per kind")
    ap.add_argument("--duration", type=float, default=120.0, help="simulated drive length, s")
    ap.add_argument("--kinds", default=None, help="only these simulated kinds (comma-separated)")
    ap.add_argument("--verbose", action="store_true", help="print every warning")
    args = ap.parse_args(argv)
    kinds = None if args.kinds is None else [k.strip() for k in args.kinds.split(",")]
    corpus = logs(args.real, args.seeds, args.duration, kinds)
    texts: dict[tuple[str, str], list[str] | None] = {}
    for lg in corpus:
        for m in MISTAKES:
            texts[lg.label, m.name] = warnings_for(lg, m)
    width = max(len(m.name) for m in MISTAKES)
    print(f"| {'mistake':{width}} | " + " | ".join(lg.label for lg in corpus) + " |")
    print(f"|{'-' * (width + 2)}|" + "|".join("-" * (len(lg.label) + 2) for lg in corpus) + "|")
    bad = 0
    for m in MISTAKES:
        cells = [verdict(m, texts[lg.label, m.name], lg.signals.channels) for lg in corpus]
        bad += sum(c not in ("ok", "quiet", "n/a") for c in cells)
        row = " | ".join(f"{c:{len(lg.label)}}" for c, lg in zip(cells, corpus, strict=True))
        print(f"| {m.name:{width}} | {row} |")
    print(f"\n{bad} cell(s) not ok")
    show = corpus if args.verbose else corpus[:1]
    for lg in show:
        print(f"\n## {lg.label}: the warnings\n")
        for m in MISTAKES:
            warns = texts[lg.label, m.name]
            if warns is None:
                continue
            body = "; ".join(warns) if warns else "(quiet)"
            print(f"- {m.name} → {body}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
