"""Small helpers shared by the classic-metrics modules."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import F64

DEG_PER_RAD = 180.0 / math.pi


def as_f64(x: ArrayLike) -> F64:
    """``x`` as a float64 array (no copy if it is one)."""
    return np.asarray(x, dtype=np.float64)


def json_number(x: float | None) -> float | None:
    """A float for JSON: None for None, NaN and ±inf."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None
