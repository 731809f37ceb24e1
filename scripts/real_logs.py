"""Measure yawq on the real-log corpus (``tests/real_logs/``): every log with its
correct channel map, and with each of the deliberate map mistakes of
``tests/real_logs/manifest.toml``.

``python scripts/real_logs.py`` prints the Markdown tables that
``tests/real_logs/RESULTS.md`` holds. The functions are imported by
``tests/test_real_logs.py``; everything runs in process (``yawq.app.run.run_one``,
as ``yawq analyse --vehicle FILE --no-write`` does), nothing is written but a
temporary vehicle file per mistake.

What is measured per run: the exit code ``yawq analyse`` would give (0, or 2 when
the log is refused), the seconds and shares of defined time per state, the time
with |a_y| above 0.5 and 2 m/s² (the excitation, from the a_y yawq read), the
warnings, and for a mistake whether a warning names the mistaken channel.
"""

from __future__ import annotations

import math
import re
import sys
import tempfile
import tomllib
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "tests" / "real_logs"
MANIFEST = CORPUS / "manifest.toml"

#: the excitation thresholds reported, m/s²
AY_LEVELS = (0.5, 2.0)
#: a verdict class needs this share of the defined time in one state
CLASS_SHARE = 0.5
#: words in a warning that say the log cannot support a verdict (the core has no
#: such flag yet; these are the phrases an assessability check would use)
NOT_ASSESSABLE_WORDS = ("not assessable", "cannot be assessed", "cannot support")


@dataclass
class Run:
    """One ``yawq analyse`` of one log with one map."""

    log: str
    mistake: str | None  # None: the correct map
    exit_code: int
    error: str | None = None
    duration_s: float = math.nan
    totals_s: dict[str, float] = field(default_factory=dict)
    fractions: dict[str, float | None] = field(default_factory=dict)
    segments: int = 0
    excitation_s: dict[float, float] = field(default_factory=dict)  # |a_y| level -> s
    warnings: list[str] = field(default_factory=list)
    flags: dict[str, Any] = field(default_factory=dict)  # summary keys beyond today's

    @property
    def assessable(self) -> bool:
        """False when yawq refused the log, called nothing, or said it cannot be assessed."""
        if self.exit_code != 0 or not self.totals_s:
            return False
        if self.flags.get("assessable") is False:
            return False
        if any(w in text.lower() for text in self.warnings for w in NOT_ASSESSABLE_WORDS):
            return False
        return sum(self.totals_s.get(k, 0.0) for k in ("under", "neutral", "over")) > 0

    @property
    def verdict(self) -> str:
        """under / neutral / over (the state holding at least half the defined time), mixed,
        or none when the log is not assessable."""
        if not self.assessable:
            return "none"
        for state in ("under", "neutral", "over"):
            share = self.fractions.get(state)
            if share is not None and share >= CLASS_SHARE:
                return state
        return "mixed"

    def names_channel(self, channels: list[str]) -> bool:
        """A warning names one of the channels (as a word: 'ay', not the 'ay' in 'day')."""
        pats = [re.compile(rf"(?<![A-Za-z_]){re.escape(c)}(?![A-Za-z_])") for c in channels]
        return any(p.search(w) for w in self.warnings for p in pats)


def load_manifest(path: Path = MANIFEST) -> list[dict[str, Any]]:
    with path.open("rb") as f:
        logs: list[dict[str, Any]] = tomllib.load(f)["log"]
    return logs


def vehicle_text(log: dict[str, Any], mistake: dict[str, Any] | None = None) -> str:
    """The log's vehicle file, with a mistake's channel entries put in (and its
    ``drop`` entries taken out). Written as TOML again, so only plain values."""
    with (CORPUS / log["name"] / log["vehicle"]).open("rb") as f:
        doc = tomllib.load(f)
    if mistake is not None:
        chans = doc.setdefault("channels", {})
        for name in mistake.get("drop", []):
            chans.pop(name, None)
        chans.update(mistake.get("channels", {}))
        doc.setdefault("vehicle", {}).update(mistake.get("vehicle", {}))
    return dump_toml(doc)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def dump_toml(doc: dict[str, Any]) -> str:
    lines = []
    for section, table in doc.items():
        lines.append(f"[{section}]")
        lines += [f'"{k}" = {_value(v)}' for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)


def excitation(time: np.ndarray, ay: np.ndarray) -> dict[float, float]:
    """Seconds with |a_y| above each level (each sample holds until the next one)."""
    if len(time) < 2:
        return dict.fromkeys(AY_LEVELS, 0.0)
    dt = np.diff(time, append=time[-1])
    a = np.abs(np.nan_to_num(ay, nan=0.0))
    return {lvl: float(dt[a > lvl].sum()) for lvl in AY_LEVELS}


def run(log: dict[str, Any], mistake: dict[str, Any] | None = None) -> Run:
    """``yawq analyse LOG --vehicle <the map, with the mistake> --no-write``, in process."""
    from yawq.app.run import run_one
    from yawq.app.settings import RunConfig, prepare
    from yawq.errors import YawqError

    name = mistake["id"] if mistake else None
    with tempfile.TemporaryDirectory() as tmp:
        vfile = Path(tmp) / "vehicle.toml"
        vfile.write_text(vehicle_text(log, mistake))
        path = str(CORPUS / log["name"] / log["log"])
        try:
            prep = prepare(RunConfig(vehicle_file=str(vfile), write=False))
            out = run_one(path, prep)
        except YawqError as exc:
            return Run(log["name"], name, 2, error=str(exc))
        except Exception as exc:
            return Run(log["name"], name, 2, error=f"internal error ({type(exc).__name__}: {exc})")
    summ, sig = out.summary, out.result.signals
    ay = sig.channels.get("ay")
    exc_s = excitation(sig.time, ay) if ay is not None else dict.fromkeys(AY_LEVELS, math.nan)
    flags = {"assessable": summ.assessment.assessable}
    return Run(
        log["name"],
        name,
        0,
        duration_s=summ.duration_s,
        totals_s=dict(summ.totals_s),
        fractions=dict(summ.fractions_of_defined),
        segments=len(summ.segments),
        excitation_s=exc_s,
        warnings=list(summ.warnings),
        flags=flags,
    )


def mistake_caught(r: Run, mistake: dict[str, Any]) -> bool:
    """What the manifest asks of a mistake: a warning naming the channel, or (where
    ``accept_not_assessable``) the log declared not assessable."""
    if r.names_channel(mistake["warn_channels"]) and any("plausibility" in w for w in r.warnings):
        return True
    return bool(mistake.get("accept_not_assessable")) and not r.assessable


def measure(
    logs: list[dict[str, Any]] | None = None,
) -> list[tuple[dict[str, Any], Run, list[Run]]]:
    logs = load_manifest() if logs is None else logs
    return [(log, run(log), [run(log, m) for m in log["mistake"]]) for log in logs]


def _s(x: float) -> str:
    return "–" if math.isnan(x) else f"{x:.1f}"


def _share(r: Run, state: str) -> str:
    f = r.fractions.get(state)
    return "–" if f is None else f"{100 * f:.0f} %"


def _short(text: str, n: int = 110) -> str:
    text = text.replace("|", "\\|").replace("\n", " ")
    return text if len(text) <= n else text[: n - 1] + "…"


def markdown(results: list[tuple[dict[str, Any], Run, list[Run]]]) -> str:
    out = ["## The logs with their correct maps", ""]
    out.append(
        "| log | s | under s (%) | neutral s (%) | over s (%) | undefined s | segments "
        "| \\|a_y\\|>0.5 s | \\|a_y\\|>2 s | exit | verdict | expected | warnings |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for log, r, _ in results:
        t = r.totals_s
        exp = log["verdict"] if log["assessable"] else "not assessable"
        got = r.verdict if r.assessable else "not assessable"
        if r.error:
            cells = ["–"] * 7
        else:
            cells = [
                f"{r.duration_s:.1f}",
                f"{t['under']:.1f} ({_share(r, 'under')})",
                f"{t['neutral']:.1f} ({_share(r, 'neutral')})",
                f"{t['over']:.1f} ({_share(r, 'over')})",
                f"{t['undefined']:.1f}",
                str(r.segments),
                _s(r.excitation_s[0.5]),
            ]
            cells.append(_s(r.excitation_s[2.0]))
        if r.error:
            cells.append("–")
        warn = "; ".join(_short(w, 70) for w in r.warnings) or (_short(r.error or "") or "none")
        out.append(
            f"| {log['name']} | "
            + " | ".join(cells)
            + f" | {r.exit_code} | {got} | {exp} | {warn} |"
        )
    out += ["", "## Map mistakes", ""]
    out.append(
        "| log | mistake | exit | under / neutral / over / undefined s | verdict "
        "| warned (channel named) | caught as required | warnings |"
    )
    out.append("|---|---|---|---|---|---|---|---|")
    for log, _, runs in results:
        for m, r in zip(log["mistake"], runs, strict=True):
            t = r.totals_s
            states = (
                "–"
                if r.error
                else " / ".join(f"{t[k]:.1f}" for k in ("under", "neutral", "over", "undefined"))
            )
            named = r.names_channel(m["warn_channels"]) and any(
                "plausibility" in w for w in r.warnings
            )
            plaus = [w for w in r.warnings if "plausibility" in w]
            shown = "; ".join(_short(w) for w in plaus) or (
                _short(r.error or "") or "no plausibility warning"
            )
            out.append(
                f"| {log['name']} | {m['id']} | {r.exit_code} | {states} "
                f"| {r.verdict if r.assessable else 'not assessable'} "
                f"| {'yes' if named else 'no'} ({', '.join(m['warn_channels'])}) "
                f"| {'yes' if mistake_caught(r, m) else 'no'} | {shown} |"
            )
    return "\n".join(out) + "\n"


def main() -> None:
    results = measure()
    print(f"# yawq on the real-log corpus ({date.today().isoformat()})\n")
    print("Command: `python scripts/real_logs.py > tests/real_logs/RESULTS.md`\n")
    print(markdown(results), end="")


if __name__ == "__main__":
    sys.exit(main())
