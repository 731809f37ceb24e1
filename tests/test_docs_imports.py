"""Every import shown to users works: in the Python blocks of the README and docs/ and in the
docstrings of yawq's modules (a reader copying an example must not meet an
ImportError). Also: no module or test points at a file outside the repository."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

from .conftest import ROOT
from .readme_run import USER_DOCS

IMPORT = re.compile(r"^\s*(from\s+yawq[\w.]*\s+import\s+[\w, ()]+|import\s+yawq[\w.]*)\s*$", re.M)


def _docstring_imports() -> list[tuple[str, str]]:
    found = []
    for path in sorted((ROOT / "yawq").rglob("*.py")):
        tree = ast.parse(path.read_text("utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef):
                doc = ast.get_docstring(node) or ""
                found += [(str(path.relative_to(ROOT)), m.strip()) for m in IMPORT.findall(doc)]
    return found


def _readme_imports() -> list[tuple[str, str]]:
    found = []
    for path in USER_DOCS:
        blocks = re.findall(r"```python\n(.*?)```", path.read_text("utf-8"), re.S)
        name = str(path.relative_to(ROOT))
        found += [(name, m.strip()) for b in blocks for m in IMPORT.findall(b)]
    return found


CASES = _docstring_imports() + _readme_imports()


def test_the_docs_show_imports() -> None:
    where = {w for w, _ in CASES}
    assert "README.md" in where and "yawq/__init__.py" in where


@pytest.mark.parametrize(("where", "statement"), CASES)
def test_shown_import_works(where: str, statement: str) -> None:
    tree = ast.parse(statement.replace("(", "").replace(")", ""))
    node = tree.body[0]
    if isinstance(node, ast.ImportFrom):
        module = importlib.import_module(node.module or "")
        for alias in node.names:
            assert hasattr(module, alias.name), f"{where}: {statement}: no {alias.name}"
    else:
        for alias in node.names:  # type: ignore[attr-defined]
            importlib.import_module(alias.name)


def test_nothing_points_outside_the_repository() -> None:
    bad = []
    for path in [*ROOT.glob("yawq/**/*.py"), *ROOT.glob("tests/**/*.py"), *USER_DOCS]:
        if path == Path(__file__):
            continue
        text = path.read_text("utf-8")
        for needle in ("METHOD.md", "DESIGN.md", "../shared", "/work/"):
            if needle in text:
                bad.append(f"{path.relative_to(ROOT)}: {needle}")
    assert bad == []
