"""Statistics over seeds."""

import numpy as np
import pytest

from gmrl_lite.stats import (
    bootstrap_ci,
    difference_ci,
    iqm,
    probability_of_improvement,
    verdict,
)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5
    assert iqm([1, 2, 3, 4, 5, 6, 7, 1000]) == 4.5  # an outlier does not move it


def test_bootstrap_ci_brackets_the_statistic():
    x = np.random.default_rng(0).normal(10, 2, 40)
    lo, hi = bootstrap_ci(x)
    assert lo < iqm(x) < hi and 8 < lo < hi < 12
    lo_m, hi_m = bootstrap_ci(x, stat="mean")
    assert lo_m < x.mean() < hi_m
    assert bootstrap_ci([3.0, 3.0, 3.0]) == (3.0, 3.0)


def test_difference_ci_and_verdicts():
    rng = np.random.default_rng(1)
    a, b = rng.normal(5, 1, 30), rng.normal(0, 1, 30)
    lo, hi = difference_ci(a, b)
    assert 3.5 < lo < 5 < hi < 6.5
    assert verdict(lo, hi) == "reproduced"
    assert verdict(-hi, -lo) == "contradicted"
    assert verdict(-1, 1) == "inconclusive"
    assert verdict(-3, -1, better_is_higher=False) == "reproduced"  # e.g. task time


def test_probability_of_improvement():
    assert probability_of_improvement([2, 3], [0, 1]) == 1.0
    assert probability_of_improvement([0, 1], [2, 3]) == 0.0
    assert probability_of_improvement([1, 2], [1, 2]) == pytest.approx(0.5)
