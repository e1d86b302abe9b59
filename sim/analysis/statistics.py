"""Statistics of pass/fail trials: the exact (Clopper-Pearson) interval of a pass probability.

One definition for every floor that judges trials (campaigns, validation requirements, the
JSBSim-plant dispersions), on scipy's beta quantiles.
"""

from __future__ import annotations

import scipy.stats


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact two-sided ``confidence`` interval of a binomial proportion ``k / n``
    (``(0, 1)`` for no trials)."""
    if n <= 0:
        return (0.0, 1.0)
    a = 1.0 - confidence
    lo = 0.0 if k == 0 else float(scipy.stats.beta.ppf(a / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(scipy.stats.beta.ppf(1 - a / 2, k + 1, n - k))
    return lo, hi
