"""The code style the README's development section promises, enforced in CI:
``ruff check`` and ``ruff format --check`` over the whole repository."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]])
def test_ruff_is_clean(args: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", *args], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


#: held to ``mypy --strict``: the analysis core and the readers
STRICT = [
    "yawq/arrays.py", "yawq/channels.py", "yawq/criteria.py", "yawq/derive.py",
    "yawq/errors.py", "yawq/filters.py", "yawq/forces.py", "yawq/measures.py", "yawq/metrics",
    "yawq/pipeline.py", "yawq/plausibility.py", "yawq/report.py", "yawq/segments.py",
    "yawq/signals.py", "yawq/sim.py", "yawq/summary.py", "yawq/vehicle.py", "yawq/io",
    "yawq/noise.py", "yawq/verdict_score.py", "yawq/uncertainty.py", "yawq/lateral.py",
    "yawq/naming.py", "yawq/inspect.py", "yawq/arrowconv.py", "yawq/blocks.py",
]  # fmt: skip


@pytest.mark.parametrize("strict", [False, True], ids=["package", "strict-core-and-readers"])
def test_mypy_is_clean(strict: bool) -> None:
    """The whole package type-checks; the core and the readers under --strict."""
    args = ["--strict", *STRICT] if strict else ["yawq"]
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--ignore-missing-imports", *args],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_ships_its_type_information() -> None:
    assert (ROOT / "yawq" / "py.typed").is_file()
