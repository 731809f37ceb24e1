"""The code style the README's development section promises, enforced in CI:
``ruff check`` and ``ruff format --check`` over the whole repository."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from .conftest import ROOT


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]])
def test_ruff_is_clean(args: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", *args], cwd=ROOT, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow
@pytest.mark.skipif(
    int(np.__version__.split(".")[0]) < 2,
    reason="the annotations are written against numpy 2's type stubs (numpy 1's differ)",
)
def test_mypy_is_clean() -> None:
    """The whole package type-checks, the core and the readers with every check that
    ``--strict`` enables (the module list and the flags are in pyproject.toml)."""
    proc = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_ships_its_type_information() -> None:
    assert (ROOT / "yawq" / "py.typed").is_file()
