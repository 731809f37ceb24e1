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

import math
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
    out: tuple[NDArray[Any], ...] | None = None,
) -> Any:
    """``fn(*args)`` computed on slices of ``block`` samples.

    Every 1-D array among ``args`` is sliced (they must have one length n);
    anything else (a float, a 0-d array) is passed to each call as is. ``fn``
    returns one array per entry of ``dtypes`` (a tuple when there are several)
    for the slice it was given; the result is that many arrays of length n, in
    those dtypes (a single array when ``dtypes`` has one entry), or written
    into ``out`` (arrays of length n, e.g. views into larger ones) and returned.
    """
    arrays = [a for a in args if isinstance(a, np.ndarray) and a.ndim == 1]
    if not arrays:
        raise ValueError("blockwise needs at least one 1-D array argument")
    n = arrays[0].shape[0]
    if any(a.shape[0] != n for a in arrays):
        raise ValueError("blockwise: the 1-D arrays must have one length")
    sliced = [isinstance(a, np.ndarray) and a.ndim == 1 for a in args]
    if out is not None and any(o.shape != (n,) for o in out):
        raise ValueError("blockwise: out must be arrays of the inputs' length")
    outs: list[NDArray[Any]] = (
        list(out) if out is not None else [np.empty(n, dtype=dt) for dt in dtypes]
    )
    for lo in range(0, n, block):
        sl = slice(lo, min(lo + block, n))
        res = fn(*(a[sl] if s else a for a, s in zip(args, sliced, strict=True)))
        if len(outs) == 1:
            res = (res,)
        for o, r in zip(outs, res, strict=True):
            o[sl] = r
    return outs[0] if len(outs) == 1 else tuple(outs)


def all_finite(x: NDArray[np.float64]) -> bool:
    """``bool(np.isfinite(x).all())`` without the full-length mask: a NaN or an
    infinity makes the sum non-finite, so a finite sum answers at once (only a
    sum that overflowed, or a non-finite value, takes the mask, block by block)."""
    with np.errstate(over="ignore", invalid="ignore"):
        if math.isfinite(float(np.sum(x))):
            return True
        return all(bool(np.isfinite(x[i : i + BLOCK]).all()) for i in range(0, x.size, BLOCK))


def median_of(x: NDArray[np.float64]) -> float:
    """``float(np.median(x))`` of a 1-D array, without its copy (:func:`median`) when it
    is long (up to :data:`SAMPLE_BLOCKS` · 2 blocks a copy is cheaper)."""
    n_blocks = -(-x.size // BLOCK)
    if n_blocks <= 2 * SAMPLE_BLOCKS:
        return float(np.median(x)) if x.size else math.nan
    return median(lambda i: x[i * BLOCK : (i + 1) * BLOCK], n_blocks)


#: :func:`median` brackets the median between these many blocks' sample ranks ± margin
SAMPLE_BLOCKS = 16


def median(part: Callable[[int], NDArray[np.float64]], n_blocks: int) -> float:
    """``float(np.median(x))`` of x = the concatenation of ``part(0) … part(n_blocks − 1)``,
    without x: each part is computed twice, counted and let go.

    The same number as np.median (the middle order statistic, or the mean of
    the two middle ones, NaN if any value is NaN; a zero median may differ in
    sign, as np.median's own depends on how its partition ends): from
    :data:`SAMPLE_BLOCKS` evenly spaced parts, two values bracket the median;
    one pass counts the values below and at each and keeps those between, a
    small set (~1 %) whose partition gives the median. Should the bracket miss (a
    sample unlike the rest), x is built and np.median has it.
    """
    if n_blocks <= 2 * SAMPLE_BLOCKS:
        return _plain_median(part, n_blocks)
    picks = np.linspace(0, n_blocks - 1, SAMPLE_BLOCKS).round().astype(np.intp)
    sample = np.concatenate([part(int(i)) for i in picks])
    sample = sample[~np.isnan(sample)]
    if sample.size == 0:
        return _plain_median(part, n_blocks)
    mid, margin = (sample.size - 1) / 2.0, 4.0 * math.sqrt(sample.size) + 16.0
    ja, jb = max(int(mid - margin), 0), min(int(mid + margin) + 1, sample.size - 1)
    sample.partition([ja, jb])
    a, b = float(sample[ja]), float(sample[jb])
    total = lt_a = le_a = le_b = above = 0
    between: list[NDArray[np.float64]] = []
    for i in range(n_blocks):
        x = part(i)
        total += x.size
        lt_a += int(np.count_nonzero(x < a))
        le_a += int(np.count_nonzero(x <= a))
        if b > a:
            le_b += int(np.count_nonzero(x <= b))
            between.append(x[(x > a) & (x < b)])
        above += int(np.count_nonzero(x > b))
    if b <= a:
        le_b = le_a
    if total == 0:
        return math.nan
    if le_b + above != total:  # NaN compares false both ways: np.median is NaN
        return math.nan
    inside = np.concatenate(between) if between else np.zeros(0)
    ranks = [total // 2] if total % 2 else [total // 2 - 1, total // 2]
    if not (lt_a <= ranks[0] and ranks[-1] < le_b):  # the bracket missed: the plain way
        return _plain_median(part, n_blocks)
    within = sorted({k - le_a for k in ranks if 0 <= k - le_a < inside.size})
    if within:
        inside.partition(within)

    def order_stat(k: int) -> np.float64:
        if k < le_a:
            return np.float64(a)
        if k < le_a + inside.size:
            return np.float64(inside[k - le_a])
        return np.float64(b)

    if len(ranks) == 1:
        return float(order_stat(ranks[0]))
    return float(np.mean(np.array([order_stat(ranks[0]), order_stat(ranks[1])])))


def _plain_median(part: Callable[[int], NDArray[np.float64]], n_blocks: int) -> float:
    """np.median of all the parts together; NaN, and no warning, when there are none."""
    x = np.concatenate([part(i) for i in range(n_blocks)]) if n_blocks else np.zeros(0)
    return float(np.median(x, overwrite_input=True)) if x.size else math.nan  # x is ours
