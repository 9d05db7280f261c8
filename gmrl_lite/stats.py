"""Statistics over seeds that hold up with few runs (Agarwal et al. 2021,
"Deep RL at the Edge of the Statistical Precipice"): the interquartile
mean, percentile-bootstrap confidence intervals (`scipy.stats.bootstrap`),
the difference of two methods, and the probability of improvement.

The multi-task half of the paper follows the definitions of its library,
rliable, but is built on `scipy.stats.bootstrap` rather than on rliable
itself, which pulls in arch, absl and seaborn for what is a few lines here:

* `aggregate`: mean and median of the per-task mean scores, the IQM and the
  optimality gap over all runs of all tasks (rliable's `aggregate_*`);
* `stratified_bootstrap_ci`: percentile CIs from resampling runs *within*
  each task (rliable's `StratifiedBootstrap`): each task is its own sample
  to scipy, so a resample never mixes runs across tasks;
* `probability_of_improvement_ci`: P(X > Y) + ½ P(X = Y), averaged over
  tasks, with both methods' runs resampled per task;
* `performance_profile`: the run-score distribution, the fraction of runs
  scoring above each threshold tau, with CI bands;
* `aggregate_table`: one row per group of a long table, every aggregate
  with its CI; `normalize`: (x − low) / (high − low).

Scores per task come as a mapping {task: runs}, a list of per-task runs, or
a (runs × tasks) array. Tasks may have different numbers of runs (rliable
needs a full matrix); then each task counts equally in the mean, median,
optimality gap, probability of improvement and performance profile, while
the IQM trims the pool of all runs, as rliable does. With equal runs per
task every value is exactly rliable's.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.stats import DegenerateDataWarning, bootstrap, trim_mean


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


def bin_edges(x: pd.Series, bin: float) -> pd.Series:
    """The right edge of each value's bin: (0, bin] -> bin, (bin, 2·bin] -> 2·bin."""
    return -(-x // bin) * bin


def iqm_band(
    df: pd.DataFrame,
    x: str,
    y: str,
    by: str = "setting",
    unit: str = "seed",
    bin: float | None = None,
) -> pd.DataFrame:
    """Per (by, x): the mean of `y` within each unit, then the IQM over the
    units and its 95 % bootstrap CI; `n` counts the units.  With `bin`, x is
    first replaced by the right edge of its bin.  NaN y are left out."""
    d = df[[by, x, unit, y]].dropna(subset=[y])
    if bin is not None:
        d = d.assign(**{x: bin_edges(d[x], bin)})
    per_unit = d.groupby([by, x, unit], sort=True, observed=True)[y].mean()
    rows = []
    for (b, at), values in per_unit.groupby(level=[0, 1], sort=True, observed=True):
        v = values.to_numpy(float)
        low, high = bootstrap_ci(v)
        rows.append((b, at, iqm(v), low, high, len(v)))
    return pd.DataFrame(rows, columns=[by, x, "iqm", "low", "high", "n"])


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


# -- the multi-task metrics of Agarwal et al. 2021 (rliable's definitions) ----

TaskScores = (
    Mapping[str, Sequence[float]]
    | Sequence[Sequence[float]]
    | np.ndarray
    | pd.DataFrame
)
"""Runs per task: {task: runs}, [runs of task 0, runs of task 1, ...], or a
(runs × tasks) array or wide DataFrame (one column per task)."""

AGGREGATES = ("mean", "median", "iqm", "optimality_gap")
"""The statistics `aggregate`, `stratified_bootstrap_ci` and `aggregate_table`
know."""

# Each statistic maps a list of per-task arrays, shape (..., runs of task i),
# to shape (...): the same code computes the point estimate (1-D tasks) and
# the bootstrap distribution (a batch of resamples along the leading axes).
_Stat = Callable[[list[np.ndarray], float], np.ndarray]


def _task_means(tasks: list[np.ndarray]) -> np.ndarray:
    return np.stack([t.mean(axis=-1) for t in tasks], axis=-1)


def _agg_mean(tasks: list[np.ndarray], gamma: float) -> np.ndarray:
    return _task_means(tasks).mean(axis=-1)


def _agg_median(tasks: list[np.ndarray], gamma: float) -> np.ndarray:
    return np.median(_task_means(tasks), axis=-1)


def _agg_iqm(tasks: list[np.ndarray], gamma: float) -> np.ndarray:
    return trim_mean(np.concatenate(tasks, axis=-1), 0.25, axis=-1)


def _agg_optimality_gap(tasks: list[np.ndarray], gamma: float) -> np.ndarray:
    gaps = [np.maximum(gamma - t, 0.0).mean(axis=-1) for t in tasks]
    return np.stack(gaps, axis=-1).mean(axis=-1)


_AGGREGATE_FNS: dict[str, _Stat] = {
    "mean": _agg_mean,
    "median": _agg_median,
    "iqm": _agg_iqm,
    "optimality_gap": _agg_optimality_gap,
}


def _check_stat(stat: object, name: str = "stat") -> str:
    if not isinstance(stat, str) or stat not in _AGGREGATE_FNS:
        allowed = ", ".join(repr(s) for s in AGGREGATES)
        raise ValueError(f"{name} must be one of {allowed}; got {stat!r}")
    return stat


def _check_bootstrap_args(level: float, n_resamples: int) -> None:
    if not isinstance(level, int | float | np.number) or not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), e.g. 0.95; got {level!r}")
    if not isinstance(n_resamples, int | np.integer) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive integer; got {n_resamples!r}")


def _per_task(
    scores_by_task: TaskScores, name: str
) -> tuple[list[str], list[np.ndarray]]:
    """Task names and 1-D float arrays of runs, validated."""
    if isinstance(scores_by_task, pd.DataFrame):  # wide: one column per task
        scores_by_task = {c: scores_by_task[c].to_numpy() for c in scores_by_task}
    if isinstance(scores_by_task, Mapping):
        names = [str(k) for k in scores_by_task]
        raw = list(scores_by_task.values())
    elif isinstance(scores_by_task, np.ndarray):
        if scores_by_task.ndim != 2:
            raise ValueError(
                f"{name} as an array must be 2-D (runs × tasks); got shape "
                f"{scores_by_task.shape} (for one task's runs pass [runs])"
            )
        raw = list(np.asarray(scores_by_task, float).T)
        names = [str(i) for i in range(len(raw))]
    elif isinstance(scores_by_task, str | bytes):
        raise ValueError(f"{name} must hold scores per task; got a string")
    else:
        raw = list(scores_by_task)
        names = [str(i) for i in range(len(raw))]
    if not raw:
        raise ValueError(f"{name} is empty: give at least one task with runs")
    tasks = []
    for task, runs in zip(names, raw, strict=True):
        try:
            arr = np.asarray(runs, float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}: task {task!r} has non-numeric scores") from e
        if arr.ndim != 1:
            raise ValueError(
                f"{name}: task {task!r} must be a 1-D sequence of run scores; got "
                f"shape {arr.shape} (for one task's runs pass [runs])"
            )
        if arr.size == 0:
            raise ValueError(f"{name}: task {task!r} has no runs")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: task {task!r} has non-finite scores")
        tasks.append(arr)
    return names, tasks


def _stratified(
    samples: list[np.ndarray],
    fn: Callable[[list[np.ndarray]], np.ndarray],
    level: float,
    n_resamples: int,
    seed: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point estimate and percentile CI of `fn(samples)`, resampling each
    sample on its own (`scipy.stats.bootstrap`, one sample per stratum).

    A sample with one run or all runs equal resamples to itself, so it is held
    fixed instead of handed to scipy (which rejects one-observation samples);
    if every sample is fixed, or an output does not vary over the resamples,
    its CI is the point estimate."""
    point = np.asarray(fn(samples), float)
    moving = [i for i, s in enumerate(samples) if s.size > 1 and np.ptp(s) > 0]
    if not moving:
        return point, point.copy(), point.copy()

    def statistic(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        batch = resampled[0].shape[:-1]
        full = [np.broadcast_to(s, batch + s.shape) for s in samples]
        for i, r in zip(moving, resampled, strict=True):
            full[i] = r
        out = np.asarray(fn(full))  # batch + output shape; scipy wants batch last
        nb = len(batch)
        return np.moveaxis(out, list(range(nb)), list(range(out.ndim - nb, out.ndim)))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DegenerateDataWarning)
        res = bootstrap(
            tuple(samples[i] for i in moving),
            statistic,
            vectorized=True,
            axis=-1,
            n_resamples=int(n_resamples),
            confidence_level=float(level),
            method="percentile",
            rng=np.random.default_rng(seed),
        )
    flat = np.ptp(res.bootstrap_distribution, axis=-1) == 0
    low = np.where(flat, point, res.confidence_interval.low)
    high = np.where(flat, point, res.confidence_interval.high)
    return point, low, high


def aggregate(
    scores: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    stat: str = "iqm",
    gamma: float = 1.0,
) -> float:
    """One aggregate of a (runs × tasks) score array, as rliable defines it:
    "mean"/"median" of the per-task mean scores, "iqm" (interquartile mean)
    of all runs, "optimality_gap" = mean of max(0, gamma − x) over all runs
    (how far normalised scores fall short of `gamma`; lower is better).

    A 1-D array is one score per task (e.g. a single run each), so every
    statistic reduces to its plain form over the values."""
    stat = _check_stat(stat)
    arr = np.asarray(scores, float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise ValueError(
            f"scores must be 1-D or 2-D (runs × tasks); got shape {arr.shape}"
        )
    if arr.size == 0:
        raise ValueError("scores is empty")
    if not np.all(np.isfinite(arr)):
        raise ValueError("scores has non-finite values")
    return float(_AGGREGATE_FNS[stat](list(arr.T), float(gamma)))


def stratified_bootstrap_ci(
    scores_by_task: TaskScores,
    stat: str = "iqm",
    level: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
    gamma: float = 1.0,
) -> tuple[float, float, float]:
    """(point, low, high) of an `aggregate` statistic over tasks, with a
    percentile CI from the stratified bootstrap: runs are resampled within
    each task (never across), then the aggregate is taken over all tasks, so
    the CI reflects run-to-run noise with the task set held fixed."""
    stat = _check_stat(stat)
    _check_bootstrap_args(level, n_resamples)
    _, tasks = _per_task(scores_by_task, "scores_by_task")
    fn = _AGGREGATE_FNS[stat]
    point, low, high = _stratified(
        tasks, lambda ts: fn(ts, float(gamma)), level, n_resamples, seed
    )
    return float(point), float(low), float(high)


def _paired_tasks(
    a_by_task: TaskScores, b_by_task: TaskScores
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    names_a, a = _per_task(a_by_task, "a_by_task")
    names_b, b = _per_task(b_by_task, "b_by_task")
    keyed = (Mapping, pd.DataFrame)
    if isinstance(a_by_task, keyed) != isinstance(b_by_task, keyed):
        raise ValueError(
            "a_by_task and b_by_task must both be keyed by task (mapping or "
            "DataFrame) or both per-task sequences"
        )
    if isinstance(a_by_task, keyed):
        if set(names_a) != set(names_b):
            raise ValueError(
                f"b_by_task must have the tasks of a_by_task: {sorted(names_a)} vs "
                f"{sorted(names_b)}"
            )
        b_of = dict(zip(names_b, b, strict=True))
        b = [b_of[n] for n in names_a]
    elif len(a) != len(b):
        raise ValueError(
            f"b_by_task must have as many tasks as a_by_task: {len(b)} vs {len(a)}"
        )
    return a, b


def _poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x, y = x[..., :, None], y[..., None, :]
    return (x > y).mean(axis=(-2, -1)) + 0.5 * (x == y).mean(axis=(-2, -1))


def probability_of_improvement_ci(
    a_by_task: TaskScores,
    b_by_task: TaskScores,
    level: float = 0.95,
    seed: int = 0,
    n_resamples: int = 2000,
) -> tuple[float, float, float]:
    """(point, low, high) of the probability that a run of A beats a run of B
    on the same task, P(X > Y) + ½ P(X = Y), averaged over tasks (rliable's
    `probability_of_improvement`); the CI resamples A's and B's runs
    independently within each task. 0.5 means no difference."""
    _check_bootstrap_args(level, n_resamples)
    a, b = _paired_tasks(a_by_task, b_by_task)
    k = len(a)

    def fn(samples: list[np.ndarray]) -> np.ndarray:
        per_task = [_poi(samples[i], samples[k + i]) for i in range(k)]
        return np.stack(per_task, axis=-1).mean(axis=-1)

    point, low, high = _stratified(a + b, fn, level, n_resamples, seed)
    return float(point), float(low), float(high)


def performance_profile(
    scores_by_task: TaskScores,
    taus: Sequence[float] | np.ndarray | float,
    level: float = 0.95,
    seed: int = 0,
    n_resamples: int = 2000,
) -> pd.DataFrame:
    """The run-score distribution (rliable's performance profile): for each
    threshold tau, the fraction of runs scoring above tau, each task weighted
    equally, with stratified-bootstrap CI bands. A curve that lies above
    another everywhere dominates it; columns tau, fraction, low, high."""
    _check_bootstrap_args(level, n_resamples)
    _, tasks = _per_task(scores_by_task, "scores_by_task")
    t = np.atleast_1d(np.asarray(taus, float))
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"taus must be a non-empty 1-D sequence; got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("taus has non-finite values")

    def fn(samples: list[np.ndarray]) -> np.ndarray:
        above = [(s[..., :, None] > t).mean(axis=-2) for s in samples]
        return np.stack(above, axis=-1).mean(axis=-1)  # (..., len(taus))

    point, low, high = _stratified(tasks, fn, level, n_resamples, seed)
    return pd.DataFrame({"tau": t, "fraction": point, "low": low, "high": high})


def aggregate_table(
    df: pd.DataFrame,
    by: str | Sequence[str],
    score: str,
    task: str | None = None,
    stats: Sequence[str] = AGGREGATES,
    level: float = 0.95,
    n_resamples: int = 2000,
    seed: int = 0,
    gamma: float = 1.0,
) -> pd.DataFrame:
    """One row per group `by` of a long table (one row per run): n runs
    (and n_tasks), then each statistic's point and stratified CI as columns
    `<stat>`, `<stat>_low`, `<stat>_high`. Runs are grouped into tasks by the
    column `task`; without it each group is one task (so "median", the median
    of per-task means, equals "mean")."""
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"df must be a pandas DataFrame; got {type(df).__name__}")
    if df.empty:
        raise ValueError("df is empty")
    by_cols = [by] if isinstance(by, str) else list(by)
    if not by_cols:
        raise ValueError("by must name at least one column")
    missing = [c for c in by_cols if c not in df.columns]
    if missing:
        raise ValueError(f"by: no column(s) {missing} in df")
    if score not in df.columns:
        raise ValueError(f"score: no column {score!r} in df")
    if task is not None and task not in df.columns:
        raise ValueError(f"task: no column {task!r} in df")
    stat_list = [stats] if isinstance(stats, str) else list(stats)
    if not stat_list:
        raise ValueError("stats must name at least one statistic")
    for s in stat_list:
        _check_stat(s, "stats")
    _check_bootstrap_args(level, n_resamples)
    if not np.all(np.isfinite(pd.to_numeric(df[score], errors="coerce"))):
        raise ValueError(f"score: column {score!r} has missing or non-numeric values")

    rows = []
    for key, group in df.groupby(by_cols, sort=False, dropna=False):
        if task is None:
            per_task = [group[score].to_numpy(float)]
        else:
            per_task = [
                g[score].to_numpy(float)
                for _, g in group.groupby(task, sort=True, dropna=False)
            ]
        row = dict(zip(by_cols, key, strict=True))
        row["n"] = len(group)
        if task is not None:
            row["n_tasks"] = len(per_task)
        for s in stat_list:
            point, low, high = stratified_bootstrap_ci(
                per_task, s, level, n_resamples, seed, gamma
            )
            row.update({s: point, f"{s}_low": low, f"{s}_high": high})
        rows.append(row)
    return pd.DataFrame(rows)


def normalize(
    x: float | Sequence[float] | np.ndarray,
    low: float | Sequence[float] | np.ndarray,
    high: float | Sequence[float] | np.ndarray,
) -> float | np.ndarray:
    """(x − low) / (high − low): scores on a common scale across tasks, 0 at
    `low` (e.g. a random policy) and 1 at `high` (e.g. the optimum). For a
    lower-is-better score such as task time pass low=random time,
    high=optimal time; `low`/`high` may be per-task arrays (broadcast)."""
    x_, lo, hi = (np.asarray(v, float) for v in (x, low, high))
    if np.any(hi == lo):
        raise ValueError("high must differ from low (the scale would divide by zero)")
    out = (x_ - lo) / (hi - lo)
    return float(out) if out.ndim == 0 else out
