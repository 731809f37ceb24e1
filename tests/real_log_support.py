"""Support for the tests on the real-log corpus (not a test module): the measuring
script ``scripts/real_logs.py`` loaded as a module, once."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from .conftest import ROOT


def harness() -> ModuleType:
    """``scripts/real_logs.py`` as the module ``real_logs`` (loaded once per process)."""
    if "real_logs" in sys.modules:
        return sys.modules["real_logs"]
    spec = importlib.util.spec_from_file_location("real_logs", ROOT / "scripts" / "real_logs.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["real_logs"] = mod
    spec.loader.exec_module(mod)
    return mod
