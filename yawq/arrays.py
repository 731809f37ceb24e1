"""Array type aliases shared by every module (one home for each)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: a float64 array: time in s, a channel in SI units, a measure
F64 = NDArray[np.float64]
#: a boolean mask over samples
Mask = NDArray[np.bool_]
