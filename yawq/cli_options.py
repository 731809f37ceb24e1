"""The analysis options of ``yawq analyse`` and ``yawq compare``, generated from
their declarations (:mod:`yawq.options`): one typer option per :class:`Options`
field, its help text saying the unit, the valid range and the default, grouped
into help panels (:class:`PanelCommand`).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Sequence
from dataclasses import MISSING, fields
from enum import Enum
from typing import Annotated, Any, TypeVar

import typer
from typer.core import TyperCommand

from .options import OPTION_FIELDS, Options, Overrides, flag, kind

F = TypeVar("F", bound=Callable[..., Any])

#: the panel of the options that declare none
DEFAULT_PANEL = "Options"


class PanelCommand(TyperCommand):
    """A command whose ``--help`` lists its options by help panel (``rich_help_panel``),
    in the order the panels first appear, in click's plain layout."""

    # Any: typer >= 0.2x vendors click, whose Context is not click's
    def format_options(self, ctx: Any, formatter: Any) -> None:
        args: list[tuple[str, str]] = []
        panels: dict[str, list[tuple[str, str]]] = {}
        for param in self.get_params(ctx):
            record = param.get_help_record(ctx)
            if record is None:
                continue
            if param.param_type_name == "argument":
                args.append(record)
            else:
                panel = getattr(param, "rich_help_panel", None) or DEFAULT_PANEL
                panels.setdefault(panel, []).append(record)
        if args:
            with formatter.section("Arguments"):
                formatter.write_dl(args)
        for panel, records in panels.items():
            with formatter.section(panel):
                formatter.write_dl(records)


def _default(name: str) -> Any:
    default = next(f.default for f in fields(Options) if f.name == name)
    assert default is not MISSING
    return default


def help_text(name: str) -> str:
    """``--help`` of option ``name``: what it is, its unit and range, its default."""
    meta, t = OPTION_FIELDS[name], kind(name)
    default = _default(name)
    if meta.default_help is not None:
        said = meta.default_help
    elif t is bool:
        said = "on" if default else "off"
    elif t is float:
        said = f"{default:g}"
    else:
        said = str(default)
    valid = f" [{meta.unit}, {meta.range.describe()}]" if meta.range is not None else ""
    return f"{meta.help}{valid} (default: {said})."


def _choice_type(name: str) -> Any:
    """An enum of the option's choices: typer lists them and rejects anything else."""
    choices = OPTION_FIELDS[name].choices
    return Enum(name.title().replace("_", ""), {c: c for c in choices}, type=str)


def parameter(name: str) -> inspect.Parameter:
    """The typer parameter of option ``name`` (None: not given)."""
    meta, t = OPTION_FIELDS[name], kind(name)
    decls = meta.flag if meta.flag and t is bool else flag(name)
    ptype: Any = _choice_type(name) if t is str else t
    opt = typer.Option(decls, help=help_text(name), rich_help_panel=meta.panel)
    return option(name, Annotated[ptype | None, opt])


def _plain(value: Any) -> Any:
    return value.value if isinstance(value, Enum) else value


def command_options(command: str) -> list[str]:
    """The options of ``command``: every one for analyse, those that change the
    states for compare."""
    return [k for k, m in OPTION_FIELDS.items() if command == "analyse" or m.states]


def option(name: str, annotation: Any, default: Any = None) -> inspect.Parameter:
    """A command-line parameter ``name`` (``Annotated[type, typer.Option(...)]``)."""
    return inspect.Parameter(
        name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default, annotation=annotation
    )


def with_group(
    name: str, params: Sequence[inspect.Parameter], build: Callable[..., Any]
) -> Callable[[F], F]:
    """Give a typer command function the parameters ``params``, in place of its
    parameter ``name``, which receives ``build(**their values)``: a group of options
    declared once, beside the type that holds them."""
    names = [p.name for p in params]

    def decorate(func: F) -> F:
        sig = inspect.signature(func, eval_str=True)
        every = list(sig.parameters.values())
        at = [p.name for p in every].index(name)
        every[at : at + 1] = params

        @functools.wraps(func)
        def run(**kwargs: Any) -> Any:
            given = {k: kwargs.pop(k) for k in names}
            return func(**kwargs, **{name: build(**given)})

        run.__signature__ = sig.replace(parameters=every)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in every}
        run.__annotations__["return"] = sig.return_annotation
        return run  # type: ignore[return-value]

    return decorate


def with_analysis_options(command: str) -> Callable[[F], F]:
    """Give a typer command function the analysis options of ``command``, in place
    of its parameter ``options: Overrides``, which receives the ones given."""
    names = command_options(command)

    def build(**given: Any) -> Overrides:
        return Overrides.of({k: _plain(v) for k, v in given.items()})

    return with_group("options", [parameter(k) for k in names], build)
