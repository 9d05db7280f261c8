"""Statistics over seeds."""

import warnings

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap, trim_mean

from gmrl_lite.stats import (
    aggregate,
    aggregate_table,
    bootstrap_ci,
    difference_ci,
    iqm,
    normalize,
    performance_profile,
    probability_of_improvement,
    probability_of_improvement_ci,
    stratified_bootstrap_ci,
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


# -- multi-task metrics (rliable's definitions) --------------------------------


def _brute_iqm(x):
    """Mean of the middle half by sorting: rliable/scipy cut floor(n/4) each end."""
    x = np.sort(np.ravel(x))
    k = len(x) // 4
    return x[k : len(x) - k].mean()


def test_aggregate_hand_values():
    assert aggregate([0.5, 1.2, 0.8], "optimality_gap") == pytest.approx(
        np.mean([0.5, 0.0, 0.2])
    )
    assert aggregate([0.5, 1.2, 0.8], "optimality_gap", gamma=0.9) == pytest.approx(
        np.mean([0.4, 0.0, 0.1])
    )
    eight = [7, 1, 100, 3, 5, -50, 2, 4]  # sorted: -50 1 | 2 3 4 5 | 7 100
    assert aggregate(eight, "iqm") == pytest.approx(np.mean([2, 3, 4, 5]))
    assert aggregate([3, 1, 2], "median") == 2.0  # 1-D: one score per task
    # (runs × tasks): mean and median are over the per-task means (1, 4, 10)
    m = np.array([[0.0, 3.0, 10.0], [2.0, 5.0, 10.0]])
    assert aggregate(m, "mean") == pytest.approx(5.0)
    assert aggregate(m, "median") == pytest.approx(4.0)


def test_aggregate_matches_numpy_brute_force():
    scores = np.random.default_rng(7).uniform(-0.5, 1.5, (5, 4))  # runs × tasks
    assert aggregate(scores, "iqm") == pytest.approx(_brute_iqm(scores))
    assert aggregate(scores, "mean") == pytest.approx(scores.sum() / scores.size)
    col_means = [sum(scores[:, j]) / 5 for j in range(4)]
    assert aggregate(scores, "median") == pytest.approx(
        (sorted(col_means)[1] + sorted(col_means)[2]) / 2
    )
    gap = sum(max(0.0, 1.0 - v) for v in scores.ravel()) / scores.size
    assert aggregate(scores, "optimality_gap") == pytest.approx(gap)


def test_stratified_ci_contains_the_point_and_narrows_with_more_runs():
    rng = np.random.default_rng(0)
    means = {"a": 0.7, "b": 0.9, "c": 1.1}  # around gamma = 1, for the gap
    few = {k: rng.normal(mu, 0.3, 5) for k, mu in means.items()}
    many = {k: rng.normal(mu, 0.3, 80) for k, mu in means.items()}
    for stat in ("mean", "median", "iqm", "optimality_gap"):
        p, lo, hi = stratified_bootstrap_ci(few, stat)
        assert lo <= p <= hi and lo < hi
        assert p == pytest.approx(aggregate(np.column_stack(list(few.values())), stat))
        p2, lo2, hi2 = stratified_bootstrap_ci(many, stat)
        assert lo2 <= p2 <= hi2
        assert hi2 - lo2 < 0.6 * (hi - lo)


def test_stratified_ci_matches_a_numpy_brute_force_bootstrap():
    rng = np.random.default_rng(3)
    tasks = [rng.normal(0, 1, 6), rng.normal(3, 2, 4), rng.normal(1, 0.5, 9)]
    n = 20_000
    g = np.random.default_rng(123)
    pooled = np.concatenate(
        [t[g.integers(0, len(t), (n, len(t)))] for t in tasks], axis=1
    )  # each resample: len(t) draws from task t only
    ref_iqm = np.percentile(np.sort(pooled, axis=1)[:, 4:-4].mean(axis=1), [2.5, 97.5])
    _, lo, hi = stratified_bootstrap_ci(tasks, "iqm", n_resamples=n)
    assert (lo, hi) == pytest.approx(tuple(ref_iqm), abs=0.05)
    task_means = [t[g.integers(0, len(t), (n, len(t)))].mean(axis=1) for t in tasks]
    ref_mean = np.percentile(np.mean(task_means, axis=0), [2.5, 97.5])
    _, lo, hi = stratified_bootstrap_ci(tasks, "mean", n_resamples=n)
    assert (lo, hi) == pytest.approx(tuple(ref_mean), abs=0.05)


def test_stratification_never_mixes_runs_across_tasks():
    # Two constant tasks: every stratified resample is the same pool (5 zeros,
    # 5 tens), so the pooled IQM's CI is one point ...
    tasks = {"a": [0.0] * 5, "b": [10.0] * 5}
    assert stratified_bootstrap_ci(tasks, "iqm") == (5.0, 5.0, 5.0)
    # ... which an unstratified bootstrap of the same pool does not give.
    pool = np.concatenate(list(tasks.values()))
    res = bootstrap(
        (pool,),
        lambda x, axis: trim_mean(x, 0.25, axis=axis),
        method="percentile",
        rng=np.random.default_rng(0),
    )
    assert res.confidence_interval.high - res.confidence_interval.low > 1
    # Varying tasks, so scipy resamples: 4 runs in [0, 1] and 4 in [10, 11].
    # A stratified pool always sorts as 4 a's then 4 b's, so its IQM (the top
    # two a's and bottom two b's) lies in [5, 6]; a mixed one could be <= 1.
    tasks = {"a": [0.0, 0.3, 0.7, 1.0], "b": [10.0, 10.2, 10.9, 11.0]}
    p, lo, hi = stratified_bootstrap_ci(tasks, "iqm")
    assert 5 <= lo < p < hi <= 6


def test_degenerate_inputs_give_the_point_as_both_bounds():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no scipy warning may escape
        assert stratified_bootstrap_ci([[2.0], [4.0]], "mean") == (3.0, 3.0, 3.0)
        assert stratified_bootstrap_ci([[1.0] * 4, [1.0] * 2]) == (1.0, 1.0, 1.0)
        # a one-run task next to a varying one: the single run stays fixed
        p, lo, hi = stratified_bootstrap_ci({"a": [5.0], "b": [0.0, 1.0, 2.0]}, "mean")
        assert p == pytest.approx(3.0) and 2.5 <= lo < hi <= 3.5
        pf = performance_profile([[0.2], [0.8]], [0.5])
        assert pf.loc[0, ["fraction", "low", "high"]].tolist() == [0.5, 0.5, 0.5]


def test_inputs_as_mapping_list_array_and_wide_frame_agree():
    m = np.random.default_rng(2).normal(size=(6, 3))
    expected = stratified_bootstrap_ci(list(m.T), "iqm", n_resamples=500)
    assert stratified_bootstrap_ci(m, "iqm", n_resamples=500) == expected
    as_dict = {f"t{j}": m[:, j] for j in range(3)}
    assert stratified_bootstrap_ci(as_dict, "iqm", n_resamples=500) == expected
    frame = pd.DataFrame(as_dict)
    assert stratified_bootstrap_ci(frame, "iqm", n_resamples=500) == expected


def test_probability_of_improvement_ci():
    assert probability_of_improvement_ci([[5, 6, 7], [9, 8]], [[1, 2], [0, 3, 4]]) == (
        1.0,
        1.0,
        1.0,
    )
    same = [[0.1, 0.5, 0.9, 0.3], [2.0, 1.0, 3.0]]
    p, lo, hi = probability_of_improvement_ci(same, same)
    assert p == 0.5 and lo < 0.5 < hi
    # by hand: task 1, 2 wins of 4 pairs -> 0.5; task 2, 2 wins + 2 ties -> 0.75
    p, _, _ = probability_of_improvement_ci([[1, 2], [2, 2]], [[0, 3], [1, 2]])
    assert p == pytest.approx((0.5 + 0.75) / 2)
    # tasks weigh equally, whatever their run counts (pooled pairs would not)
    # (task 1: 1.0, task 2: 0.0; weighting pairs would give 30/36)
    p, _, _ = probability_of_improvement_ci(
        [[1.0] * 10, [0.0] * 2], [[0.0] * 3, [1.0] * 3]
    )
    assert p == pytest.approx(0.5)
    # mappings pair tasks by name, not order
    a, b = {"x": [3, 4], "y": [0, 1]}, {"y": [2, 3], "x": [1, 2]}
    assert probability_of_improvement_ci(a, b)[0] == 0.5  # x: 1.0, y: 0.0


def test_probability_of_improvement_ci_matches_brute_force():
    rng = np.random.default_rng(5)
    a = [rng.integers(0, 5, 6), rng.integers(0, 5, 3)]  # integers: ties happen
    b = [rng.integers(0, 5, 4), rng.integers(0, 5, 7)]
    per_task = []
    for x, y in zip(a, b, strict=True):
        wins = sum((xi > yi) + 0.5 * (xi == yi) for xi in x for yi in y)
        per_task.append(wins / (len(x) * len(y)))
    p, lo, hi = probability_of_improvement_ci(a, b, level=0.9)
    assert p == pytest.approx(np.mean(per_task))
    assert 0 <= lo <= p <= hi <= 1
    assert p == pytest.approx(
        np.mean([probability_of_improvement(x, y) for x, y in zip(a, b, strict=True)])
    )


def test_performance_profile():
    rng = np.random.default_rng(1)
    tasks = {"a": rng.uniform(0.2, 0.9, 8), "b": rng.uniform(0.1, 1.0, 5)}
    taus = np.linspace(0.0, 1.1, 23)
    pf = performance_profile(tasks, taus)
    assert list(pf.columns) == ["tau", "fraction", "low", "high"]
    assert pf["fraction"].iloc[0] == 1.0 and pf["fraction"].iloc[-1] == 0.0
    assert pf.loc[0, ["low", "high"]].tolist() == [1.0, 1.0]
    assert pf.iloc[-1][["low", "high"]].tolist() == [0.0, 0.0]
    for col in ("fraction", "low", "high"):
        assert np.all(np.diff(pf[col]) <= 0), col  # non-increasing in tau
    assert np.all(pf["low"] <= pf["fraction"]) and np.all(pf["fraction"] <= pf["high"])
    brute = [np.mean([np.mean(v > t) for v in tasks.values()]) for t in taus]
    np.testing.assert_allclose(pf["fraction"], brute)


def test_performance_profile_weights_tasks_equally():
    tasks = {"ten": [1.0] * 10, "two": [0.0, 0.0]}  # pooled runs would give 10/12
    pf = performance_profile(tasks, [0.5])
    assert pf["fraction"].tolist() == [0.5]


def test_reproducible_with_the_same_seed():
    rng = np.random.default_rng(4)
    t = [rng.normal(size=7), rng.normal(size=4)]
    u = [rng.normal(size=5), rng.normal(size=6)]
    assert stratified_bootstrap_ci(t, seed=3) == stratified_bootstrap_ci(t, seed=3)
    assert stratified_bootstrap_ci(t, seed=3) != stratified_bootstrap_ci(t, seed=4)
    assert probability_of_improvement_ci(t, u, seed=3) == probability_of_improvement_ci(
        t, u, seed=3
    )
    pd.testing.assert_frame_equal(
        performance_profile(t, [-1, 0, 1], seed=3),
        performance_profile(t, [-1, 0, 1], seed=3),
    )


def test_aggregate_table():
    rng = np.random.default_rng(6)
    rows = [
        {"method": m, "task": task, "seed": s, "score": rng.normal(mu, 0.2)}
        for m, mu in (("A", 0.8), ("B", 0.3))
        for task, n in (("t1", 5), ("t2", 3))
        for s in range(n)
    ]
    df = pd.DataFrame(rows)
    table = aggregate_table(df, "method", "score", task="task", n_resamples=500)
    assert table["method"].tolist() == ["A", "B"]
    assert table["n"].tolist() == [8, 8] and table["n_tasks"].tolist() == [2, 2]
    for stat in ("mean", "median", "iqm", "optimality_gap"):
        assert {stat, f"{stat}_low", f"{stat}_high"} <= set(table.columns)
        assert np.all(table[f"{stat}_low"] <= table[stat])
        assert np.all(table[stat] <= table[f"{stat}_high"])
    a = df[df.method == "A"]
    assert table.loc[0, "iqm"] == pytest.approx(_brute_iqm(a.score))
    t1, t2 = (a[a.task == k].score for k in ("t1", "t2"))
    assert table.loc[0, "mean"] == pytest.approx((t1.mean() + t2.mean()) / 2)
    assert table.loc[0, ["iqm", "iqm_low", "iqm_high"]].tolist() == pytest.approx(
        stratified_bootstrap_ci([t1, t2], "iqm", n_resamples=500)
    )
    one = aggregate_table(df, ["method"], "score", stats=("iqm",), n_resamples=200)
    assert list(one.columns) == ["method", "n", "iqm", "iqm_low", "iqm_high"]


def test_normalize():
    assert normalize(0.5, 0.0, 2.0) == 0.25
    assert normalize(30.0, low=100.0, high=20.0) == pytest.approx(0.875)  # task time
    np.testing.assert_allclose(normalize([1, 2], [0, 1], [2, 5]), [0.5, 0.25])


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: aggregate([], "mean"), "scores"),
        (lambda: aggregate([1.0], "mode"), "stat"),
        (lambda: stratified_bootstrap_ci({}), "scores_by_task"),
        (lambda: stratified_bootstrap_ci([]), "scores_by_task"),
        (lambda: stratified_bootstrap_ci({"a": []}), "scores_by_task"),
        (lambda: stratified_bootstrap_ci([1.0, 2.0]), "scores_by_task"),
        (lambda: stratified_bootstrap_ci([[1.0, 2.0]], level=1.0), "level"),
        (lambda: stratified_bootstrap_ci([[1.0, 2.0]], level=0), "level"),
        (lambda: stratified_bootstrap_ci([[1.0, 2.0]], stat="max"), "stat"),
        (lambda: probability_of_improvement_ci([[1.0]], [[1.0]], level=95), "level"),
        (lambda: probability_of_improvement_ci([[1.0]], [[1.0], [2.0]]), "b_by_task"),
        (lambda: probability_of_improvement_ci({"x": [1]}, {"y": [1]}), "b_by_task"),
        (lambda: probability_of_improvement_ci([], [[1.0]]), "a_by_task"),
        (lambda: performance_profile([[1.0, 2.0]], []), "taus"),
        (lambda: performance_profile({}, [0.5]), "scores_by_task"),
        (lambda: performance_profile([[1.0, 2.0]], [0.5], level=-0.1), "level"),
        (lambda: normalize(1.0, 2.0, 2.0), "high"),
        (lambda: aggregate_table(pd.DataFrame(), "m", "s"), "df"),
        (lambda: aggregate_table(pd.DataFrame({"m": [1]}), "x", "m"), "by"),
        (lambda: aggregate_table(pd.DataFrame({"m": [1]}), "m", "s"), "score"),
        (lambda: aggregate_table(pd.DataFrame({"m": [1]}), "m", "m", "t"), "task"),
        (
            lambda: aggregate_table(pd.DataFrame({"m": [1]}), "m", "m", stats=["x"]),
            "stats",
        ),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()


def test_unknown_stat_lists_the_allowed_ones():
    with pytest.raises(ValueError) as err:
        stratified_bootstrap_ci([[1.0, 2.0]], stat="max")
    for allowed in ("'mean'", "'median'", "'iqm'", "'optimality_gap'"):
        assert allowed in str(err.value)
