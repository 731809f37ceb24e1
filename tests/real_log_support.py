"""Support for the tests on the real-log corpus (not a test module): the measuring
script ``scripts/real_logs.py`` and the excerpts' recipe ``scripts/cut_real_logs.py``
loaded as modules, once."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from .conftest import ROOT


def _script(name: str) -> ModuleType:
    """``scripts/<name>.py`` as the module ``name`` (loaded once per process)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def harness() -> ModuleType:
    """``scripts/real_logs.py`` as the module ``real_logs`` (loaded once per process)."""
    return _script("real_logs")


def recipe() -> ModuleType:
    """``scripts/cut_real_logs.py``, the recipe of the excerpts, as ``cut_real_logs``."""
    return _script("cut_real_logs")
