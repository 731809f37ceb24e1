"""The analysis options are declared once (yawq.options): the command line of
analyse and compare, the checks and the recorded units all come from that one
declaration, so a new option needs nothing but its field."""

from __future__ import annotations

import re
from dataclasses import fields
from typing import Any

import pytest
import typer

from tests.conftest import invoke, one_error_line
from yawq.errors import InputError
from yawq.options import (
    CONVENTIONS,
    FORCE_METHODS,
    OPTION_FIELDS,
    Options,
    Overrides,
    flag,
    kind,
    neutral_options,
)


def _command(name: str) -> Any:
    from yawq.cli import app

    group = typer.main.get_command(app)
    return group.commands[name]  # type: ignore[attr-defined]


def _flags(name: str) -> dict[str, Any]:
    """Every option flag of a command (both names of a boolean pair) → its click option."""
    return {o: p for p in _command(name).params for o in (*p.opts, *p.secondary_opts)}


def _help_line_flags(text: str) -> list[str]:
    """The flags that start an entry of ``--help`` (not those named in help texts)."""
    return re.findall(r"^\s+(?:-\w, )?(--[a-z][a-z0-9-]*)", text, flags=re.M)


@pytest.mark.parametrize("command", ["analyse", "compare"])
def test_every_option_has_one_flag_with_its_unit_and_range(command: str) -> None:
    """Every Options field is exactly one entry of analyse --help; of compare --help
    every field that changes the states (the others have no flag there)."""
    res = invoke(command, "--help")
    assert res.exit_code == 0, res.output
    listed = _help_line_flags(res.stdout)
    options = _flags(command)
    cmd = _command(command)
    ctx = cmd.context_class(cmd, info_name=command)
    for f in fields(Options):
        meta = OPTION_FIELDS[f.name]
        expected = 1 if command == "analyse" or meta.states else 0
        assert listed.count(flag(f.name)) == expected, (f.name, listed)
        if not expected:
            assert flag(f.name) not in options
            continue
        opt = options[flag(f.name)]
        assert opt.name == f.name  # the value reaches the field of that name
        record = opt.get_help_record(ctx)
        assert record is not None and meta.help in record[1]
        if meta.range is not None:  # a number: its unit and range are in its help
            assert f"[{meta.unit}, {meta.range.describe()}]" in record[1], record
            assert meta.range.describe() in " ".join(res.stdout.split())
        assert "(default: " in record[1]
    assert set(neutral_options()) == {"classic", "plausibility", "step_time"}


def test_the_analysis_options_are_grouped_in_panels() -> None:
    """--help lists the analysis options under their panels, after the general ones."""
    text = invoke("analyse", "--help").stdout
    panels = [m for m in re.findall(r"^(\S[^\n]*):$", text, flags=re.M) if m != "Usage"]
    declared = list(dict.fromkeys(m.panel for m in OPTION_FIELDS.values()))
    assert panels[0] == "Arguments" and panels[1] == "Options"
    assert [p for p in panels if p.startswith("Analysis")] == declared
    assert "Pass/fail criteria" in panels and "Outputs" in panels


def test_every_option_is_declared_completely() -> None:
    """A number has a unit and a range, a string its choices, a boolean neither; the
    choices are the library's."""
    for name, meta in OPTION_FIELDS.items():
        t = kind(name)
        assert (meta.range is not None) == (t is float), name
        assert bool(meta.choices) == (t is str), name
        assert meta.help and not meta.help.endswith("."), name
    assert OPTION_FIELDS["forces"].choices == FORCE_METHODS
    assert OPTION_FIELDS["convention"].choices == CONVENTIONS
    assert {k: m.unit for k, m in OPTION_FIELDS.items() if m.range} == Options.UNITS


@pytest.mark.parametrize("name", [k for k in OPTION_FIELDS if kind(k) is float])
def test_every_number_is_range_checked_from_its_declaration(name: str) -> None:
    """A value just outside the declared range is refused, naming the option, the
    range and the unit, on the command line and in a vehicle file alike."""
    rng = OPTION_FIELDS[name].range
    assert rng is not None
    bad = rng.high if not rng.high_in and rng.high < 1e300 else rng.low - 1.0
    if rng.low == -float("inf"):
        bad = float("nan")
    for source, label in (("command line", flag(name)), ("car.toml", f"analysis.{name}")):
        with pytest.raises(InputError) as err:
            Options().updated({name: bad}, source)
        assert f"{label} must be {rng.describe()} ({OPTION_FIELDS[name].unit})" in str(err.value)


def test_a_choice_and_a_boolean_are_checked_from_their_declaration() -> None:
    with pytest.raises(InputError, match=r"analysis\.forces must be one of auto, logged"):
        Options().updated({"forces": "magic"}, "car.toml")
    with pytest.raises(InputError, match=r"analysis\.convention must be iso or sae"):
        Options().updated({"convention": "ned"}, "car.toml")
    with pytest.raises(InputError, match=r"analysis\.classic must be true or false"):
        Options().updated({"classic": 1}, "car.toml")


def test_overrides_are_typed_and_applied_over_the_file() -> None:
    """The command line's options travel as Overrides: the given ones win over a
    vehicle file's, the others are left alone; they are checked when applied."""
    over = Overrides.of({"epsilon": 0.1, "min_slip": None, "forces": "accel"})
    assert over.given == {"epsilon", "forces"} and over.options.epsilon == 0.1
    filed = Options().updated({"epsilon": 0.2, "min_speed": 2.0}, "car.toml")
    merged = filed.overridden(over, "command line")
    assert (merged.epsilon, merged.min_speed, merged.forces) == (0.1, 2.0, "accel")
    assert over.with_values({"classic": False}).values() == {
        "epsilon": 0.1, "forces": "accel", "classic": False,
    }  # fmt: skip
    with pytest.raises(InputError, match="--epsilon must be in"):
        Options().overridden(Overrides.of({"epsilon": 3.0}), "command line")


def test_a_new_flag_reaches_the_analysis(tmp_path: Any) -> None:
    """A flag that was only in vehicle files before is an option of both commands."""
    res = invoke("analyse", "x.csv", "--compare-floor", "0.5")
    assert res.exit_code == 2
    assert one_error_line(res) == (
        "yawq: error: command line: --compare-floor must be in [0, 0.01] (-), got 0.5"
    )


@pytest.mark.parametrize("command", ["analyse", "inspect", "compare", "plot", "simulate"])
def test_file_and_folder_options_say_so_in_help(command: str) -> None:
    """A path option shows FILE or DIR as its value, never the type's ``<str>``."""
    text = invoke(command, "--help").stdout
    assert "<str>" not in text
    expect = {"analyse": ["--vehicle FILE", "--out DIR", "--junit FILE", "--criteria FILE"],
              "inspect": ["--dbc FILE"], "compare": ["--vs-vehicle FILE"],
              "plot": ["--output FILE"], "simulate": ["--trace FILE"]}[command]  # fmt: skip
    flat = " ".join(text.split())
    for entry in expect:
        assert entry in flat, entry
