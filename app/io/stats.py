"""Small statistics of repeated runs: Student's t factor and the 95 % interval of a mean.

scipy loads on the first call, not on import: a command line that never summarises runs never pays it.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence


def t95(df: int) -> float:
    """Two-sided 95 % quantile of Student's t with `df` (>= 1) degrees of freedom."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    from scipy import stats

    return float(stats.t.ppf(0.975, df))


def ci95(xs: Sequence[float]) -> float | None:
    """Half-width of the 95 % t-interval of the mean of `xs`; None below two values."""
    n = len(xs)
    if n < 2:
        return None
    return t95(n - 1) * statistics.stdev(xs) / math.sqrt(n)
