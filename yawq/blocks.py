"""Elementwise formulas evaluated block by block (one helper for every module).

A per-sample formula written with numpy operators allocates one full-length
temporary per operation: at 10 M samples each is 80 MB that the kernel has to
map and zero before it is written, and that leaves the CPU cache as soon as it
is. :func:`blockwise` applies the same formula to :data:`BLOCK` samples at a
time and copies each block's result into a preallocated output, so that the
temporaries are a few hundred kB, stay in cache and are recycled by the
allocator. Elementwise arithmetic does not depend on how an array is cut, so
the results are bit for bit those of the full-length formula.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

#: samples per block: 256 kB per float64 temporary, several of them fit in L2
BLOCK = 1 << 15


def blockwise(
    fn: Callable[..., Any],
    *args: Any,
    dtypes: tuple[DTypeLike, ...] = (np.float64,),
    block: int = BLOCK,
) -> Any:
    """``fn(*args)`` computed on slices of ``block`` samples.

    Every 1-D array among ``args`` is sliced (they must have one length n);
    anything else (a float, a 0-d array) is passed to each call as is. ``fn``
    returns one array per entry of ``dtypes`` (a tuple when there are several)
    for the slice it was given; the result is that many arrays of length n, in
    those dtypes (a single array when ``dtypes`` has one entry).
    """
    arrays = [a for a in args if isinstance(a, np.ndarray) and a.ndim == 1]
    if not arrays:
        raise ValueError("blockwise needs at least one 1-D array argument")
    n = arrays[0].shape[0]
    if any(a.shape[0] != n for a in arrays):
        raise ValueError("blockwise: the 1-D arrays must have one length")
    sliced = [isinstance(a, np.ndarray) and a.ndim == 1 for a in args]
    outs: list[NDArray[Any]] = [np.empty(n, dtype=dt) for dt in dtypes]
    for lo in range(0, n, block):
        sl = slice(lo, min(lo + block, n))
        res = fn(*(a[sl] if s else a for a, s in zip(args, sliced, strict=True)))
        if len(outs) == 1:
            res = (res,)
        for o, r in zip(outs, res, strict=True):
            o[sl] = r
    return outs[0] if len(outs) == 1 else tuple(outs)
