"""The median of a short array of finite values, without ``np.median``'s wrapper.

``np.median`` costs 17-20 µs a call whatever the size of a short array (its argument
handling, the NaN test, the mean of the middle pair); a fleet's flight asks for a dozen medians
(unit checks, the vertical profile, the cross-check's noise), so 2-3 µs instead is measurable
(bench/bench_fleet.py).  The same value as ``np.median`` to the bit for finite values: the
same partition, and the middle pair's mean (a + b) / 2 as 0.5 · (a + b), exact scaling both.
"""

from __future__ import annotations

import math

import numpy as np


def median(a: np.ndarray) -> float:
    """``float(np.median(a))`` for a non-empty 1-D array of finite values (NaN is not tested for:
    the callers have filtered it out)."""
    k = a.size // 2
    part = np.partition(a, [k - 1, k] if a.size % 2 == 0 else k)
    return float(part[k]) if a.size % 2 else float(0.5 * (part[k - 1] + part[k]))


def nan_median(a: np.ndarray) -> float:
    """``float(np.nanmedian(a))`` for a 1-D array of finite values and NaN (NaN when it holds no
    value, without np.nanmedian's warning): 40-60 µs a call there (a masked array below 600
    values)."""
    kept = a[~np.isnan(a)]
    return median(kept) if kept.size else math.nan
