"""JUnit XML for CI (Jenkins, GitLab, GitHub test reporters).

One ``<testsuite name="yawq">`` inside ``<testsuites>``; per log one
``<testcase classname="yawq.<output stem>" name="<criterion>">`` per criterion
(a ``<failure type="criterion">`` when it failed), or a single passing
testcase ``analysed`` when no criteria were given, or a testcase ``read``
with an ``<error type="input">`` when the log could not be read.

The class name is the log's output name (:func:`yawq.app.inputs.output_stems`, the rule
that names its ``<stem>.summary.json``), so logs sharing a stem in different
folders (``a/run.csv``, ``b/run.csv``) are distinct cases (``yawq.a__run``,
``yawq.b__run``), dots written ``_``. What each criterion measured, passed or
failed, is in the suite's ``<properties>``: ``<classname>.<criterion>.measured``
(the value in the unit of the limit; ``none`` where it could not be assessed),
``.limit``, ``.unit`` (``s`` or ``-``, a fraction 0..1) and ``.passed``
(``true``/``false``) — the schemas allow a test case no properties of its own.

The document is valid against both schemas CI servers check JUnit reports
against, the Apache Ant JUnit format (aggregated form) and the Jenkins xUnit
plugin's JUnit schema: ``<testsuites>`` without attributes, the counts, time,
``timestamp`` (no time zone), ``hostname``, ``package`` and ``id`` on the
suite, ``properties``, ``system-out`` and ``system-err`` always present, and
testcases holding at most one failure or error. The messages of passed checks
go to the suite's ``system-out``, each line after its case (``yawq.a__run
max_over: ...``). ``tests/schemas/junit.xsd`` states these
rules and the tests validate every document shape against it.

Paths (in class names and error messages) are shown with
:func:`~yawq.errors.display_path`: a control character in a file name is
written as text (``\\n``, ``\\x1b``), since XML 1.0 cannot carry it.
"""

from __future__ import annotations

import datetime as _dt
import re
import socket
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from ..criteria import LogVerdict
from ..errors import display_path, display_text
from .atomic import atomic_outputs
from .files import output_stem

SUITE = "yawq"

# characters XML 1.0 cannot carry at all (ElementTree would write them as-is)
_BAD_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _clean(text: str) -> str:
    """Text safe for XML 1.0: forbidden control characters become U+FFFD."""
    return _BAD_XML.sub("\ufffd", text)


def _classname(path: str, stem: str | None = None) -> str:
    """``yawq.<stem>`` (``stem``: the log's output name, by default its file stem);
    dots in the stem become ``_`` so CI shows one level."""
    stem = display_text(output_stem(path) if stem is None else stem) or "log"
    return f"{SUITE}." + re.sub(r"[.\s]+", "_", stem)


def _classnames(paths: Sequence[str]) -> list[str]:
    """The class name of each log: its output name among all the logs of the call, so
    two logs never share one (``~2`` where even the output names would)."""
    from ..app.inputs import output_stems  # the rule that names the output files

    stems = output_stems(list(dict.fromkeys(paths)))
    names: list[str] = []
    taken: dict[str, int] = {}
    seen: dict[str, str] = {}
    for p in paths:
        if p in seen:  # the same log twice: the same case name
            names.append(seen[p])
            continue
        name = _classname(p, stems[p])
        n = taken.get(name.casefold(), 0) + 1
        taken[name.casefold()] = n
        seen[p] = name if n == 1 else f"{name}~{n}"  # "a.b" and "a_b" both give "a_b"
        names.append(seen[p])
    return names


def _number(x: float | None) -> str:
    """A measured value or limit as text: the shortest that reads back as the value."""
    if x is None:
        return "none"
    return repr(float(x))


def _seconds(x: float) -> str:
    return f"{max(float(x), 0.0):.3f}"


def junit_xml(
    verdicts: Sequence[LogVerdict],
    *,
    timestamp: _dt.datetime | None = None,
    hostname: str | None = None,
) -> str:
    """The JUnit XML document (UTF-8 text with an XML declaration)."""
    stamp = (timestamp or _dt.datetime.now(_dt.UTC)).replace(tzinfo=None, microsecond=0)
    host = hostname or socket.gethostname() or "localhost"
    cases: list[ET.Element] = []
    passed: list[str] = []  # pass messages go to the suite's system-out
    measured: list[tuple[str, str]] = []  # (name, value) properties of every check
    n_fail = n_err = 0
    total_time = 0.0
    for v, cls in zip(verdicts, _classnames([v.path for v in verdicts]), strict=True):
        if v.error is not None:
            names: list[str] = ["read"]
        elif v.checks:
            names = [c.name for c in v.checks]
        else:
            names = ["analysed"]
        share = max(float(v.elapsed_s), 0.0) / len(names)
        total_time += share * len(names)
        if v.error is not None:
            case = ET.Element("testcase", classname=cls, name="read", time=_seconds(share))
            shown, error = display_path(v.path), display_text(v.error)
            msg = _clean(error if error.startswith(shown) else f"{shown}: {error}")
            err = ET.SubElement(case, "error", message=msg, type="input")
            err.text = msg
            n_err += 1
            cases.append(case)
            continue
        if not v.checks:
            cases.append(
                ET.Element("testcase", classname=cls, name="analysed", time=_seconds(share))
            )
            continue
        for c in v.checks:
            case = ET.Element("testcase", classname=cls, name=c.name, time=_seconds(share))
            key = f"{cls}.{c.name}"
            measured += [
                (f"{key}.measured", _number(c.measured)),
                (f"{key}.limit", _number(c.limit)),
                (f"{key}.unit", c.unit),
                (f"{key}.passed", "true" if c.passed else "false"),
            ]
            if not c.passed:
                msg = _clean(c.message)
                fail = ET.SubElement(case, "failure", message=msg, type="criterion")
                fail.text = msg
                n_fail += 1
            else:
                passed.append(f"{cls} {c.name}: {c.message}")
            cases.append(case)

    counts = {
        "tests": str(len(cases)),
        "failures": str(n_fail),
        "errors": str(n_err),
        "time": _seconds(total_time),
    }
    root = ET.Element("testsuites")  # no attributes: the Ant schema allows none here
    suite = ET.SubElement(
        root,
        "testsuite",
        {
            "name": SUITE,
            "package": SUITE,
            "id": "0",
            "hostname": _clean(host),
            "timestamp": stamp.isoformat(),
            **counts,
        },
    )
    props = ET.SubElement(suite, "properties")
    ET.SubElement(props, "property", name="yawq.version", value=__version__)
    for name, value in measured:
        ET.SubElement(props, "property", name=_clean(name), value=_clean(value))
    suite.extend(cases)
    out = ET.SubElement(suite, "system-out")
    if passed:
        out.text = _clean("\n".join(passed))
    ET.SubElement(suite, "system-err")
    ET.indent(root)
    body = ET.tostring(root, encoding="unicode")
    return f'<?xml version="1.0" encoding="UTF-8"?>\n{body}\n'


def write_junit(path: str | Path, text: str, inputs: Sequence[str] = ()) -> Path:
    """Write the XML atomically (temporary file in the same folder, then rename).

    ``inputs`` are files that must not be overwritten.
    """
    target = Path(path)
    data = text.encode("utf-8")
    with atomic_outputs(list(inputs)) as add:
        add(target, lambda p: p.write_bytes(data))
    return target
