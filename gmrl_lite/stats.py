"""Statistics over seeds that hold up with few runs (Agarwal et al. 2021,
"Deep RL at the Edge of the Statistical Precipice"): the interquartile
mean, percentile-bootstrap confidence intervals (`scipy.stats.bootstrap`),
the difference of two methods, and the probability of improvement.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import bootstrap, trim_mean


def iqm(x: Sequence[float]) -> float:
    """Interquartile mean: the mean of the middle 50 % (scipy's trim_mean 0.25)."""
    return float(trim_mean(np.asarray(x, float), 0.25))


def _iqm_axis(a: np.ndarray, axis: int) -> np.ndarray:
    return trim_mean(a, 0.25, axis=axis)


def bootstrap_ci(
    x: Sequence[float], stat: str = "iqm", level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of the IQM (or the mean) of `x`."""
    x = np.asarray(x, float)
    if len(x) < 2 or np.all(x == x[0]):
        return float(x.mean()), float(x.mean())
    fn = _iqm_axis if stat == "iqm" else np.mean
    res = bootstrap(
        (x,),
        fn,
        confidence_level=level,
        n_resamples=2000,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def difference_ci(
    a: Sequence[float], b: Sequence[float], level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of mean(a) − mean(b), independent samples."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        d = float(a.mean() - b.mean())
        return d, d
    res = bootstrap(
        (a, b),
        lambda x, y, axis: np.mean(x, axis=axis) - np.mean(y, axis=axis),
        confidence_level=level,
        n_resamples=2000,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def probability_of_improvement(a: Sequence[float], b: Sequence[float]) -> float:
    """P(X > Y) + ½ P(X = Y) for X from `a`, Y from `b` (the Mann–Whitney U
    statistic over |a|·|b|): the chance a run of A beats a run of B."""
    a, b = np.asarray(a, float)[:, None], np.asarray(b, float)[None, :]
    return float((a > b).mean() + 0.5 * (a == b).mean())


def verdict(low: float, high: float, better_is_higher: bool = True) -> str:
    """'reproduced' if the CI of (claimed better − other) is above 0 (below,
    when lower is better), 'contradicted' if on the other side, else
    'inconclusive'."""
    if not better_is_higher:
        low, high = -high, -low
    if low > 0:
        return "reproduced"
    if high < 0:
        return "contradicted"
    return "inconclusive"
