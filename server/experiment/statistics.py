"""The statistics of an experiment: means with bootstrap intervals, paired tests, Holm's correction.

- A mean's 95 % interval is scipy's bias-corrected and accelerated (BCa) bootstrap (Efron 1987) of
  the mean, 9999 resamples drawn from a ``numpy.random.Generator`` of the row's own, seeded by the
  experiment's seed and the row's key (``results.row_rng``: extending a plan moves no other row);
  where every value is the same (a count that is always 0) the interval is that value.
- Two planners on one mission are compared on paired episodes (the same evaluation seeds) by the
  two-sided Wilcoxon signed-rank test (``scipy.stats.wilcoxon``); None where it cannot be computed
  (fewer than 5 pairs, or no pair that differs).
- The p values of a report are one family: Holm's step-down correction (Holm 1979) controls the
  chance of any false finding among them at the level asked for.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["mean_interval", "paired_p_value", "holm", "BOOTSTRAP_RESAMPLES", "MIN_PAIRS"]

BOOTSTRAP_RESAMPLES = 9999
MIN_PAIRS = 5  # the signed-rank test's smallest two-sided p with 5 pairs is 0.0625


def mean_interval(
    values: Sequence[float], rng: np.random.Generator, level: float = 0.95
) -> tuple[float, tuple[float, float]]:
    """``(mean, (low, high))``: the mean of ``values`` and its ``level`` BCa bootstrap interval."""
    data = np.asarray(values, dtype=np.float64)
    if data.size == 0:
        raise ValueError("no values")
    mean = float(data.mean())
    if data.size == 1 or np.all(data == data[0]):
        return mean, (mean, mean)
    from scipy.stats import bootstrap  # here: scipy.stats takes a second to import

    result = bootstrap(
        (data,), np.mean, confidence_level=level, n_resamples=BOOTSTRAP_RESAMPLES, method="BCa", rng=rng
    )
    low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
    if not (np.isfinite(low) and np.isfinite(high)):  # BCa degenerate (e.g. one value differs)
        result = bootstrap(
            (data,),
            np.mean,
            confidence_level=level,
            n_resamples=BOOTSTRAP_RESAMPLES,
            method="percentile",
            rng=rng,
        )
        low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
    return mean, (low, high)


def paired_p_value(a: Sequence[float | None], b: Sequence[float | None]) -> float | None:
    """Two-sided Wilcoxon signed-rank p of the pairs ``(a[k], b[k])`` where both are known."""
    pairs = [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    if len(pairs) < MIN_PAIRS or all(x == y for x, y in pairs):
        return None
    from scipy.stats import wilcoxon

    return float(wilcoxon([x for x, _ in pairs], [y for _, y in pairs]).pvalue)


def holm(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm-adjusted p values, in the order given (None stays None and is not counted).

    Sorted ascending, the ``i``-th of ``m`` (from 0) becomes ``max_{j <= i} min(1, (m - j) p_(j))``.
    """
    known = [(p, k) for k, p in enumerate(p_values) if p is not None]
    known.sort()
    m = len(known)
    adjusted: list[float | None] = [None] * len(p_values)
    running = 0.0
    for i, (p, k) in enumerate(known):
        running = max(running, min(1.0, (m - i) * p))
        adjusted[k] = running
    return adjusted
