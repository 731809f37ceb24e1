"""The analysis options, each declared once: a field of :class:`Options` whose
metadata (:class:`OptionMeta`) gives its unit, valid range or choices, help text,
command-line flag and help panel.

Everything else is derived from that declaration: the range and type checks of
a vehicle file's ``[analysis]`` and of the command line (:meth:`Options.updated`),
the units recorded in the summary (:data:`Options.UNITS`), the options ``yawq
compare`` ignores (:func:`neutral_options`) and the command-line options of
``yawq analyse`` and ``yawq compare`` (``yawq.cli_options``). Adding an option is
one field here, and its use in the core.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import Field, asdict, dataclass, field, fields, replace
from typing import Any, ClassVar, get_type_hints

from .errors import InputError, check_keys

#: the lateral sign conventions a log may use (``--convention``; yawq.derive flips to ISO)
CONVENTIONS = ("iso", "sae")
#: where the axle forces come from (``--forces``; yawq.forces computes them)
FORCE_METHODS = ("auto", "logged", "wheels", "accel")

#: the help panels of ``yawq analyse --help``, in the order shown
PANEL_THRESHOLDS = "Analysis: thresholds"
PANEL_SIGNALS = "Analysis: signals and filters"
PANEL_STATES = "Analysis: states, segments and events"
PANEL_EXTRAS = "Analysis: plausibility and classic metrics"


@dataclass(frozen=True)
class Range:
    """The valid values of a numeric option: ``low``..``high``, each bound included or not."""

    low: float
    low_in: bool
    high: float
    high_in: bool

    def __contains__(self, x: float) -> bool:
        above = x >= self.low if self.low_in else x > self.low
        below = x <= self.high if self.high_in else x < self.high
        return math.isfinite(x) and above and below

    def describe(self) -> str:
        """``in (0, 1)``, ``>= 0``, ``a finite number``: as error messages and --help say."""
        if not math.isfinite(self.low):
            return "a finite number"
        if not math.isfinite(self.high):
            return f"{'>=' if self.low_in else '>'} {self.low:g}"
        left, right = "[" if self.low_in else "(", "]" if self.high_in else ")"
        return f"in {left}{self.low:g}, {self.high:g}{right}"


def positive() -> Range:
    """> 0."""
    return Range(0.0, False, math.inf, False)


def non_negative() -> Range:
    """>= 0."""
    return Range(0.0, True, math.inf, False)


@dataclass(frozen=True)
class OptionMeta:
    """What is declared about one analysis option, beside its type and default."""

    help: str  # what it is, for --help (the unit, range and default are added)
    unit: str = "-"  # its unit, recorded in the summary (numbers only)
    range: Range | None = None  # the valid values of a number
    choices: tuple[str, ...] = ()  # the valid values of a string
    flag: str | None = None  # the command-line flag (default: --name-with-dashes);
    # a boolean's may name its negation too: "--classic/--no-classic"
    panel: str = PANEL_THRESHOLDS  # the --help panel
    default_help: str | None = None  # the default as --help says it (default: the value)
    #: whether the option changes the states: yawq compare takes only those, and
    #: compares summaries whose other options differ without a warning
    states: bool = True
    #: another option this one must be smaller than (where both are > 0), and why
    below: tuple[str, str] | None = None

    @property
    def flags(self) -> tuple[str, ...]:
        """The flag and its negation, if any (``--classic``, ``--no-classic``)."""
        assert self.flag is not None
        return tuple(self.flag.split("/"))


def _option(default: Any, meta: OptionMeta) -> Any:
    """A field of :class:`Options` with its metadata."""
    return field(default=default, metadata={"yawq": meta})


@dataclass(frozen=True)
class Options:
    """Everything that changes a result; all recorded in the outputs.

    Thresholds are physical quantities; a sample failing any of them is
    ``undefined``, never ``neutral``.
    """

    epsilon: float = _option(
        0.05,
        OptionMeta("Neutral margin ε on |Q − 1| (eqs. 18-19)", range=Range(0.0, False, 1.0, False)),
    )
    min_speed: float = _option(
        1.0,
        OptionMeta(
            "Minimum forward speed; below it slip angles are not defined", "m/s", non_negative()
        ),
    )
    min_slip: float | None = _option(
        None,
        OptionMeta(
            "Minimum |α_f + α_r|; below it ε_n is 0/0",
            "rad",
            Range(0.0, False, 0.5, True),
            default_help="5e-4, at least 2 σ on a noisy log",
        ),
    )
    min_moment: float | None = _option(
        None,
        OptionMeta(
            "Minimum |a·F_yf + b·F_yr|; below it ε_d is 0/0",
            "N m",
            positive(),
            default_help="from --min-lateral-acc",
        ),
    )
    min_lateral_acc: float | None = _option(
        None,
        OptionMeta(
            "Assess where a·F_yf + b·F_yr is at least that of a steady turn at this a_y",
            "m/s^2",
            positive(),
            default_help="0.03, 0.2 on a noisy log",
        ),
    )
    q_min_eps_n: float = _option(
        0.05, OptionMeta("|ε_n| below it: Q is kept but flagged unreliable", range=non_negative())
    )
    compare_floor: float = _option(
        1e-9,
        OptionMeta(
            "|ε_d − ε_n| below it counts as equal (rounding)", range=Range(0.0, True, 0.01, True)
        ),
    )
    exact_kinematics: bool = _option(
        False,
        OptionMeta(
            "Slip angles with atan",
            flag="--exact-kinematics/--small-angle",
            panel=PANEL_SIGNALS,
            default_help="small-angle, as the paper",
        ),
    )
    forces: str = _option(
        "auto", OptionMeta("Axle force source", choices=FORCE_METHODS, panel=PANEL_SIGNALS)
    )
    derivative_window_s: float = _option(
        0.05,
        OptionMeta(
            "Savitzky-Golay window for yaw acceleration (and V̇) when not logged",
            "s",
            Range(0.0, False, 10.0, True),
            flag="--derivative-window",
            panel=PANEL_SIGNALS,
        ),
    )
    convention: str = _option(
        "iso",
        OptionMeta(
            "The log's lateral sign convention (flipped to ISO)",
            choices=CONVENTIONS,
            panel=PANEL_SIGNALS,
        ),
    )
    lowpass_hz: float | None = _option(
        None,
        OptionMeta(
            "Zero-phase low-pass of the inputs; 0 off",
            "Hz",
            non_negative(),
            panel=PANEL_SIGNALS,
            default_help="chosen from the log's noise",
        ),
    )
    min_segment_s: float | None = _option(
        None,
        OptionMeta(
            "Merge shorter state runs into the previous one; 0 off",
            "s",
            non_negative(),
            flag="--min-segment",
            panel=PANEL_STATES,
            default_help="a quarter period of the low-pass cut-off on a filtered log, else off",
        ),
    )
    hysteresis: float = _option(
        0.0,
        OptionMeta(
            "Hysteresis on the neutral margin: Q_s leaves a state only beyond ε ± it; 0 off",
            range=Range(0.0, True, 1.0, False),
            panel=PANEL_STATES,
            below=("epsilon", "the neutral band ε − h would be empty"),
        ),
    )
    plausibility: bool = _option(
        True,
        OptionMeta(
            "Warn about suspected sign flips and unit mistakes",
            flag="--plausibility/--no-plausibility",
            panel=PANEL_EXTRAS,
            states=False,
        ),
    )
    classic: bool = _option(
        True,
        OptionMeta(
            "ISO 7401 step metrics and the understeer gradient beside Mavros'",
            flag="--classic/--no-classic",
            panel=PANEL_EXTRAS,
            states=False,
        ),
    )
    step_time: float | None = _option(
        None,
        OptionMeta(
            "Declared step-steer time for the ISO 7401 metrics",
            "s",
            Range(-math.inf, False, math.inf, False),
            panel=PANEL_EXTRAS,
            default_help="detect",
            states=False,
        ),
    )
    max_gap_s: float | None = _option(
        None,
        OptionMeta(
            "Steps between time stamps longer than this are gaps, undefined",
            "s",
            positive(),
            flag="--max-gap",
            panel=PANEL_SIGNALS,
            default_help="3 median steps or the verdict's resolution, at most 0.1 s, the longer",
        ),
    )
    uncertain_k: float = _option(
        1.0,
        OptionMeta(
            "Verdicts within k σ_D of the neutral margin are undefined (uncertain); "
            "0 calls every one",
            range=Range(0.0, True, 10.0, True),
        ),
    )
    event_ay: float = _option(
        1.0,
        OptionMeta(
            "|a_y| a corner must reach to be an event", "m/s^2", positive(), panel=PANEL_STATES
        ),
    )
    estimate_v: bool = _option(False, OptionMeta(
        "Estimate the lateral velocity from a_y, u, r even when v is logged (the logged v "
        "is kept as column v_logged); a log without v always gets it",
        flag="--estimate-v", panel=PANEL_SIGNALS))  # fmt: skip

    #: the unit of each numeric option (recorded in the summary)
    UNITS: ClassVar[dict[str, str]]

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return asdict(self)

    def updated(self, values: Mapping[str, Any], source: str) -> Options:
        """A copy with ``values`` (e.g. a vehicle file's ``[analysis]``) validated and
        applied; ``None`` values are not given.

        Every value is checked against its declared type, range or choices; an
        unknown name, a wrong type or an out-of-range value is an
        :class:`InputError` naming ``source``, the option and the valid values.
        """
        given = {k: v for k, v in values.items() if v is not None}
        check_keys(given, list(OPTION_FIELDS), "option", source)
        out = replace(self, **{k: _checked(k, v, source) for k, v in given.items()})
        for name, meta in OPTION_FIELDS.items():
            if meta.below is None:
                continue
            other, why = meta.below
            x, limit = getattr(out, name), getattr(out, other)
            if x >= limit and x > 0:
                raise InputError(
                    f"{name} must be smaller than {other} ({x:g} >= {limit:g}): {why}", source
                )
        return out

    def overridden(self, overrides: Overrides, source: str) -> Options:
        """A copy with the options ``overrides`` gives, validated as :meth:`updated`."""
        return self.updated(overrides.values(), source)


def option_meta(f: Field[Any]) -> OptionMeta:
    """The declaration of the option of field ``f``."""
    meta: OptionMeta = f.metadata["yawq"]
    return meta


#: every option's declaration, by field name, in field order
OPTION_FIELDS: dict[str, OptionMeta] = {f.name: option_meta(f) for f in fields(Options)}
#: every option's Python type (``float``, ``float | None``, ``bool``, ``str``)
OPTION_TYPES: dict[str, Any] = {
    k: v for k, v in get_type_hints(Options).items() if k in OPTION_FIELDS
}
Options.UNITS = {k: m.unit for k, m in OPTION_FIELDS.items() if m.range is not None}


def kind(name: str) -> type:
    """``bool``, ``str`` or ``float``: what the option ``name`` holds (None aside)."""
    hint = OPTION_TYPES[name]
    for t in (bool, str, float):
        if hint is t or t in getattr(hint, "__args__", ()):
            return t
    raise TypeError(f"option {name}: unsupported type {hint}")


def flag(name: str) -> str:
    """The command-line flag of option ``name`` (``--min-segment``)."""
    meta = OPTION_FIELDS[name]
    return meta.flags[0] if meta.flag else "--" + name.replace("_", "-")


def neutral_options() -> frozenset[str]:
    """The options that do not change the states."""
    return frozenset(k for k, m in OPTION_FIELDS.items() if not m.states)


@dataclass(frozen=True)
class Overrides:
    """Options a source gives over the ones below it (the command line over the
    vehicle file's ``[analysis]`` over the defaults): ``options`` holds the given
    values, ``given`` names them. Checked when applied (:meth:`Options.overridden`)."""

    options: Options = field(default_factory=Options)
    given: frozenset[str] = frozenset()

    @classmethod
    def of(cls, values: Mapping[str, Any]) -> Overrides:
        """The options in ``values`` that are not None (unknown names are kept for
        :meth:`Options.updated` to report)."""
        given = {k: v for k, v in values.items() if v is not None}
        known = {k: v for k, v in given.items() if k in OPTION_FIELDS}
        unknown = {k: v for k, v in given.items() if k not in OPTION_FIELDS}
        if unknown:
            check_keys(unknown, list(OPTION_FIELDS), "option", "command line")
        return cls(replace(Options(), **known), frozenset(known))

    def values(self) -> dict[str, Any]:
        """The given options by name, in field order."""
        return {k: getattr(self.options, k) for k in OPTION_FIELDS if k in self.given}

    def with_values(self, values: Mapping[str, Any]) -> Overrides:
        """These overrides and ``values`` (which win)."""
        return Overrides.of({**self.values(), **values})


def _alternatives(choices: tuple[str, ...]) -> str:
    return " or ".join(choices) if len(choices) == 2 else f"one of {', '.join(choices)}"


def _label(key: str, source: str) -> str:
    """``--min-segment`` for the command line, ``analysis.min_segment_s`` for a file."""
    return flag(key) if source == "command line" else f"analysis.{key}"


def _checked(key: str, value: Any, source: str) -> Any:
    """One option value, checked against its declared type, choices or range."""
    name, meta, t = _label(key, source), OPTION_FIELDS[key], kind(key)
    if t is bool:
        if not isinstance(value, bool):
            raise InputError(f"{name} must be true or false, got {value!r}", source)
        return value
    if t is str:
        if value not in meta.choices:
            raise InputError(f"{name} must be {_alternatives(meta.choices)}, got {value!r}", source)
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{name} must be a number, got {value!r}", source)
    x = float(value)
    assert meta.range is not None, key
    if x not in meta.range:
        raise InputError(
            f"{name} must be {meta.range.describe()} ({meta.unit}), got {value!r}", source
        )
    return x
