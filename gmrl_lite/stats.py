"""Statistics over seeds that hold up with few runs (Agarwal et al. 2021,
"Deep RL at the Edge of the Statistical Precipice"), on `scipy.stats`: the
interquartile mean, percentile-bootstrap CIs, differences, the probability
of improvement, verdicts and IQM bands; and rliable's multi-task metrics
without rliable's dependencies, their CIs from the stratified bootstrap
(runs resampled *within* each task).  Tasks may have different numbers of
runs: each task then counts equally, except in the IQM, which trims the pool
of all runs, as rliable does; with equal runs per task every value is rliable's.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.stats import DegenerateDataWarning, bootstrap, trim_mean


def _iqm(a: np.ndarray, axis: int = -1) -> np.ndarray:
    return trim_mean(a, 0.25, axis=axis)


def iqm(x: Sequence[float]) -> float:
    """Interquartile mean: the mean of the middle 50 % (scipy's trim_mean 0.25)."""
    return float(_iqm(np.asarray(x, float)))


def _bootstrap(samples, statistic, level, n_resamples=2000, seed=0):
    """scipy's percentile bootstrap of a vectorised statistic: every CI here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DegenerateDataWarning)
        return bootstrap(
            tuple(samples),
            statistic,
            vectorized=True,
            axis=-1,
            n_resamples=int(n_resamples),
            confidence_level=float(level),
            method="percentile",
            rng=np.random.default_rng(seed),
        )


def bootstrap_ci(
    x: Sequence[float], stat: str = "iqm", level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of the IQM (or the mean) of `x`."""
    x = np.asarray(x, float)
    if len(x) < 2 or np.all(x == x[0]):
        return float(x.mean()), float(x.mean())
    fn = _iqm if stat == "iqm" else np.mean
    ci = _bootstrap((x,), fn, level, seed=seed).confidence_interval
    return float(ci.low), float(ci.high)


def difference_ci(
    a: Sequence[float], b: Sequence[float], level: float = 0.95, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of mean(a) − mean(b), independent samples."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        d = float(a.mean() - b.mean())
        return d, d

    def diff(x: np.ndarray, y: np.ndarray, axis: int) -> np.ndarray:
        return np.mean(x, axis=axis) - np.mean(y, axis=axis)

    ci = _bootstrap((a, b), diff, level, seed=seed).confidence_interval
    return float(ci.low), float(ci.high)


def _poi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x, y = x[..., :, None], y[..., None, :]
    return (x > y).mean(axis=(-2, -1)) + 0.5 * (x == y).mean(axis=(-2, -1))


def probability_of_improvement(a: Sequence[float], b: Sequence[float]) -> float:
    """P(X > Y) + ½ P(X = Y) for X from `a`, Y from `b` (the Mann–Whitney U
    statistic over |a|·|b|): the chance a run of A beats a run of B."""
    return float(_poi(np.asarray(a, float), np.asarray(b, float)))


def verdict(low: float, high: float, better_is_higher: bool = True) -> str:
    """'reproduced' if the CI of (claimed better − other) is above 0 (below,
    when lower is better), 'contradicted' if on the other side, else
    'inconclusive'."""
    if not better_is_higher:
        low, high = -high, -low
    return "reproduced" if low > 0 else "contradicted" if high < 0 else "inconclusive"


def bin_edges(x: pd.Series, bin: float) -> pd.Series:
    """The right edge of each value's bin: (0, bin] -> bin, (bin, 2·bin] -> 2·bin."""
    return -(-x // bin) * bin


def iqm_columns(values: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column of a (units × points) array: the IQM over the units and its
    95 % bootstrap CI, the units resampled jointly for every column (one
    vectorised bootstrap: a learning curve's bins at once)."""
    v = np.asarray(values, float).T  # points × units: resample the last axis
    point = _iqm(v)
    if v.shape[-1] < 2:
        return point, point, point
    ci = _bootstrap((v,), _iqm, 0.95).confidence_interval
    return point, ci.low, ci.high


def iqm_band(
    df: pd.DataFrame,
    x: str,
    y: str,
    by: str = "setting",
    unit: str = "seed",
    bin: float | None = None,
) -> pd.DataFrame:
    """Per (by, x): the mean of `y` within each unit, then the IQM over the
    units and its 95 % bootstrap CI (`iqm_columns`: the units resampled
    jointly across x when every unit has every x, else per x); `n` counts
    the units.  With `bin`, x is first replaced by the right edge of its
    bin.  NaN y are left out."""
    d = df[[by, x, unit, y]].dropna(subset=[y])
    if bin is not None:
        d = d.assign(**{x: bin_edges(d[x], bin)})
    per_unit = d.groupby([by, x, unit], sort=True, observed=True)[y].mean()
    parts = []
    for b, values in per_unit.groupby(level=0, sort=True, observed=True):
        wide = values.droplevel(0).unstack(0)  # units × x
        v = wide.to_numpy(float)
        has = ~np.isnan(v)
        if has.all():
            point, low, high = iqm_columns(v)
        else:  # units missing at some x: each x over the units it has
            cols = [
                iqm_columns(col[ok, None]) for col, ok in zip(v.T, has.T, strict=True)
            ]
            point, low, high = (np.array([c[i][0] for c in cols]) for i in range(3))
        band = {x: wide.columns, "iqm": point, "low": low, "high": high}
        parts.append(pd.DataFrame({by: b, **band, "n": has.sum(0)}))
    if not parts:
        return pd.DataFrame(columns=[by, x, "iqm", "low", "high", "n"])
    return pd.concat(parts, ignore_index=True)


# -- the multi-task metrics of Agarwal et al. 2021 (rliable's definitions) ----

TaskScores = Mapping[str, Sequence[float]] | Sequence[Sequence[float]] | ArrayLike
"""Runs per task: {task: runs}, [runs of task 0, runs of task 1, ...], or a
(runs × tasks) array or wide DataFrame (one column per task)."""


def _task_means(tasks: list[np.ndarray]) -> np.ndarray:
    return np.stack([t.mean(axis=-1) for t in tasks], axis=-1)


# Each maps per-task arrays of shape (..., runs of task i) and gamma to shape
# (...): one code for the point estimate and for a batch of resamples.
_AGGREGATE_FNS: dict[str, Callable[[list[np.ndarray], float], np.ndarray]] = {
    "mean": lambda ts, gamma: _task_means(ts).mean(axis=-1),
    "median": lambda ts, gamma: np.median(_task_means(ts), axis=-1),
    "iqm": lambda ts, gamma: _iqm(np.concatenate(ts, axis=-1)),
    "optimality_gap": lambda ts, gamma: np.stack(
        [np.maximum(gamma - t, 0.0).mean(axis=-1) for t in ts], axis=-1
    ).mean(axis=-1),
}
AGGREGATES = tuple(_AGGREGATE_FNS)  # what aggregate and its CIs know


def _check(level=0.5, n_resamples=1, stat="mean", name="stat") -> None:
    if not isinstance(stat, str) or stat not in _AGGREGATE_FNS:
        allowed = ", ".join(repr(s) for s in AGGREGATES)
        raise ValueError(f"{name} must be one of {allowed}; got {stat!r}")
    if not isinstance(level, int | float | np.number) or not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), e.g. 0.95; got {level!r}")
    if not isinstance(n_resamples, int | np.integer) or n_resamples < 1:
        raise ValueError(f"n_resamples must be a positive integer; got {n_resamples!r}")


def _per_task(scores: TaskScores, name: str) -> dict[str, np.ndarray]:
    """{task: 1-D float array of its runs}, validated; unnamed tasks are "0", "1"..."""
    if isinstance(scores, pd.DataFrame):  # wide: one column per task
        scores = {c: scores[c].to_numpy() for c in scores}
    if isinstance(scores, np.ndarray):  # (runs × tasks)
        scores = list(np.asarray(scores, float).T)
    raw = scores if isinstance(scores, Mapping) else dict(enumerate(scores))
    if not raw:
        raise ValueError(f"{name} is empty: give at least one task with runs")
    tasks = {}
    for task, runs in raw.items():
        try:
            tasks[str(task)] = arr = np.asarray(runs, float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name}: task {task!r} has non-numeric scores") from e
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            msg = "must be a non-empty 1-D sequence of finite run scores"
            raise ValueError(f"{name}: task {task!r} {msg}; got shape {arr.shape}")
    return tasks


def _stratified(samples, fn, level, n_resamples, seed):
    """Point estimate, low and high of `fn(samples)`, each sample resampled
    on its own. A sample with one run or all runs equal resamples to itself,
    so it is held fixed instead of handed to scipy (which rejects samples of
    one); an output that never varies gets the point as its CI."""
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

    res = _bootstrap([samples[i] for i in moving], statistic, level, n_resamples, seed)
    flat = np.ptp(res.bootstrap_distribution, axis=-1) == 0
    low = np.where(flat, point, res.confidence_interval.low)
    return point, low, np.where(flat, point, res.confidence_interval.high)


def aggregate(scores: ArrayLike, stat: str = "iqm", gamma: float = 1.0) -> float:
    """One aggregate of a (runs × tasks) score array, as rliable defines it:
    "mean"/"median" of the per-task mean scores, "iqm" (interquartile mean)
    of all runs, "optimality_gap" = mean of max(0, gamma − x) over all runs
    (how far normalised scores fall short of `gamma`; lower is better).
    A 1-D array is one score per task, so every statistic is its plain form."""
    _check(stat=stat)
    arr = np.asarray(scores, float)
    tasks = _per_task(arr[None, :] if arr.ndim == 1 else arr, "scores")
    return float(_AGGREGATE_FNS[stat](list(tasks.values()), float(gamma)))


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
    each task (never across), so the CI reflects run-to-run noise with the
    task set held fixed."""
    _check(level, n_resamples, stat)
    tasks = list(_per_task(scores_by_task, "scores_by_task").values())
    fn = _AGGREGATE_FNS[stat]
    out = _stratified(tasks, lambda ts: fn(ts, float(gamma)), level, n_resamples, seed)
    return tuple(float(v) for v in out)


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
    independently within each task. 0.5 means no difference. Tasks pair
    by name (mappings), or by position (sequences)."""
    _check(level, n_resamples)
    a = _per_task(a_by_task, "a_by_task")
    b = _per_task(b_by_task, "b_by_task")
    if set(a) != set(b):
        raise ValueError(f"b_by_task must have the tasks of a_by_task; got {[*b]}")
    samples = [*a.values(), *(b[task] for task in a)]
    k = len(a)

    def fn(s: list[np.ndarray]) -> np.ndarray:
        return np.stack([_poi(s[i], s[k + i]) for i in range(k)], axis=-1).mean(axis=-1)

    return tuple(float(v) for v in _stratified(samples, fn, level, n_resamples, seed))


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
    _check(level, n_resamples)
    tasks = list(_per_task(scores_by_task, "scores_by_task").values())
    t = np.atleast_1d(np.asarray(taus, float))
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)):
        raise ValueError(f"taus must be finite numbers, at least one; got {taus!r}")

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
    if not isinstance(df, pd.DataFrame) or df.empty:
        raise ValueError(f"df must be a non-empty pandas DataFrame; got {df!r:.80}")
    by_cols = [by] if isinstance(by, str) else list(by)
    stat_list = [stats] if isinstance(stats, str) else list(stats)
    named = {"by": by_cols, "score": [score], "task": [] if task is None else [task]}
    for arg, cols in named.items():
        missing = [c for c in cols if c not in df.columns]
        if missing or not cols and arg == "by":
            raise ValueError(f"{arg} must name column(s) of df; no column(s) {missing}")
    for s in stat_list or [None]:  # none: an error that names the allowed ones
        _check(level, n_resamples, s, "stats")
    if not np.all(np.isfinite(pd.to_numeric(df[score], errors="coerce"))):
        raise ValueError(f"score: column {score!r} has missing or non-numeric values")
    rows = []
    for key, group in df.groupby(by_cols, sort=False, dropna=False):
        tasks = [("", group)] if task is None else group.groupby(task, dropna=False)
        per_task = [g[score].to_numpy(float) for _, g in tasks]
        row = dict(zip(by_cols, key, strict=True), n=len(group))
        if task is not None:
            row["n_tasks"] = len(per_task)
        for s in stat_list:
            ci = stratified_bootstrap_ci(per_task, s, level, n_resamples, seed, gamma)
            row.update(zip((s, f"{s}_low", f"{s}_high"), ci, strict=True))
        rows.append(row)
    return pd.DataFrame(rows)


def normalize(x: ArrayLike, low: ArrayLike, high: ArrayLike) -> float | np.ndarray:
    """(x − low) / (high − low): scores on a common scale across tasks, 0 at
    `low` (e.g. a random policy) and 1 at `high` (e.g. the optimum). For a
    lower-is-better score such as task time pass low=random time,
    high=optimal time; `low`/`high` may be per-task arrays (broadcast)."""
    x_, lo, hi = (np.asarray(v, float) for v in (x, low, high))
    if np.any(hi == lo):
        raise ValueError("high must differ from low (the scale would divide by zero)")
    out = (x_ - lo) / (hi - lo)
    return float(out) if out.ndim == 0 else out
