"""The one reader of sweep results (`python -m gmrl_lite sweep`): select runs
by their fields and aggregate them with `gmrl_lite.stats`, for the sliders,
the figures and the notebooks.

`read` gives a folder's runs and curves; `table`, `percent_change` and
`verdicts` aggregate them per env and method (the PPO studies: sweeps/
cartpole_study.toml, mujoco_*.toml, atari_*.toml, and the tables converted
from the old study runner in data/cartpole/, data/mujoco/, data/mujoco-issue/,
data/atari/), judged in the robot cell's vocabulary (`stats.verdict`:
reproduced / contradicted / inconclusive).

`load_grid("robot_cell")` reads a committed grid (`data/sweeps/<name>/`, what
`python -m gmrl_lite sweep sweeps/robot_cell_grid.toml` made): the sliders
pick a point by field values (`method="m-wgm", lam=0.5, zeta=0.99`) and see
its seeds' learning curves at once, with no training.  A field not given
takes the value the runs of that method share (the config default), so the
WOGM baseline is simply `method="wogm"`.  Curves are the IQM over seeds with a
95 % bootstrap band; with a grid's 5 seeds a band is a rough guide, the
30-seed study in `data/robot_cell/` is the evidence.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from pandas.io.formats.style import Styler

from gmrl_lite.paper import PAPER_MUJOCO
from gmrl_lite.plots import (
    METHOD_COLORS,
    SMALL,
    WIDTH,
    dress,
    finish,
    label,
    legend_below,
    method_names,
    min_span,
    no_data,
    panel_grid,
    paper_order,
    plot_band,
)
from gmrl_lite.stats import bootstrap_ci, difference_ci, iqm, iqm_band, verdict
from gmrl_lite.sweep import load

SWEEPS = Path(__file__).resolve().parents[1] / "data" / "sweeps"
METRICS = ("max_avg_return", "final_eval_return")
"""max_avg_return: the paper's metric, the maximum over training of the moving
average of the last 100 training-episode returns; final_eval_return: the
deterministic policy after training (10 episodes; Atari: 3)."""
GM = ("m-wgm", "am-wgm")
"""The GM methods of the PPO studies."""
ONE_SEED = ("one seed: no CI", "one seed: no verdict")
"""What `claims_table` shows for a comparison of one seed (n = 1) instead of
a zero-wide interval and a verdict: one seed has no spread to judge by."""


def read(folder: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(results, curves) of a sweep folder: one row per run, and the runs'
    curves by key (a PPO curve: training rows, and evaluation rows with
    `eval_return`), each curve row with its run's env_id, method and seed."""
    results, curves = load(folder)
    names = [c for c in ("env_id", "method", "seed") if c in results]
    if len(curves) and names:
        curves = curves.merge(results[["key", *names]], on="key", how="left")
    return results, curves


def _same(a: Any, b: Any) -> bool:
    """Whether a results cell `a` is `b`: numbers to 1e-9; a list, that list
    as the table holds it (JSON text) or any of its values."""
    if isinstance(b, list | tuple | set):
        return _same(a, json.dumps(list(b))) or any(_same(a, v) for v in b)
    if isinstance(a, float | int) and isinstance(b, float | int):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def select(results: pd.DataFrame, **where: Any) -> pd.DataFrame:
    """The runs whose fields are the given values (`_same`); ValueError for
    a field the results do not have."""
    for name, value in where.items():
        if name not in results:
            raise ValueError(f"unknown field {name!r}; fields are {list(results)}")
        results = results[[_same(v, value) for v in results[name]]]
    return results


def table(results: pd.DataFrame) -> pd.DataFrame:
    """Per env and method: n, and per metric (`METRICS`) mean, std, IQM and
    its 95 % bootstrap CI over seeds (6 significant digits)."""
    rows = []
    for (env, method), part in results.groupby(["env_id", "method"], sort=True):
        entry: dict[str, Any] = {"env_id": env, "method": method, "n": len(part)}
        for m in METRICS:
            x = pd.to_numeric(part[m], errors="coerce").dropna() if m in part else []
            if not len(x):
                continue
            std = float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
            figures = zip(
                ("mean", "std", "iqm", "ci_low", "ci_high"),
                (np.mean(x), std, iqm(x), *bootstrap_ci(x)),
                strict=True,
            )
            for name, v in figures:
                entry[f"{m}_{name}"] = float(f"{v:.6g}") if np.isfinite(v) else None
        rows.append(entry)
    return pd.DataFrame(rows)


def _against_wogm(results: pd.DataFrame, metric: str) -> list[tuple]:
    """(env, GM method, its scores, WOGM's scores) for each env (sorted) and
    GM method where both have scores on `metric`."""
    scored = results.assign(score=pd.to_numeric(results[metric], errors="coerce"))
    scores = scored.dropna(subset="score").groupby(["env_id", "method"]).score
    scores = scores.apply(list)
    return [
        (env, method, scores[env, method], scores[env, "wogm"])
        for env in scores.index.unique("env_id")
        for method in GM
        if (env, method) in scores and (env, "wogm") in scores
    ]


def percent_change(
    results: pd.DataFrame, metric: str = "max_avg_return"
) -> dict[str, dict[str, float]]:
    """{env: {GM method: % change of its mean over WOGM's mean}} (the
    paper's charts); an env whose WOGM mean is 0 or missing has none."""
    out: dict[str, dict[str, float]] = {}
    for env, method, x, wogm in _against_wogm(results, metric):
        if base := float(np.mean(wogm)):
            change = 100 * (float(np.mean(x)) - base) / abs(base)
            out.setdefault(env, {})[method] = change
    return out


def verdicts(results: pd.DataFrame, metric: str = "max_avg_return") -> pd.DataFrame:
    """Per env and GM method, the claim "GM beats WOGM" on our seeds: the 95 %
    bootstrap CI of the difference of means, and `stats.verdict` of it
    (fewer than 2 seeds on either side: inconclusive)."""
    rows = []
    for env, method, x, wogm in _against_wogm(results, metric):
        lo, hi = difference_ci(x, wogm)
        n = min(len(x), len(wogm))
        judged = verdict(lo, hi) if n >= 2 else "inconclusive"
        difference = float(np.mean(x) - np.mean(wogm))
        rows.append((env, method, metric, n, difference, lo, hi, judged))
    columns = "env_id method metric n difference ci_low ci_high verdict"
    return pd.DataFrame(rows, columns=columns.split())


def controlled_verdicts(
    ours: pd.DataFrame, controlled: pd.DataFrame, metric: str = "max_avg_return"
) -> pd.DataFrame:
    """What reproduces on MuJoCo (issue 20), one row per claim of the paper
    (M-WGM and AM-WGM beat WOGM on each of its four envs): the paper's
    means, ours with every method in its own settings (difference: verdict),
    ours against `controlled`'s WOGM (run with GM's settings) and the verdict
    with the settings controlled, "not controlled" on an env `controlled`
    did not run.  Then `controlled`'s other GM runs (a variant, e.g. the mask
    on the gradient) against that WOGM, and WOGM's level beside the paper's.
    Figures: difference of means [95 % CI] (n seeds; the steps when not 1M)."""
    wogm = controlled[controlled.method == "wogm"]
    variant = controlled[controlled.method != "wogm"]
    envs = list(dict.fromkeys([*PAPER_MUJOCO, *ours.env_id, *controlled.env_id]))
    budget = ours.get("total_timesteps", pd.Series(1_000_000, index=ours.index))
    steps = budget.groupby(ours.env_id).max()  # env → its runs' steps

    def seeds(n: int, env: str) -> str:
        """ "n = 5", and the steps when not 1M, unbroken where a table wraps."""
        k = int(steps.get(env, 1_000_000)) // 1000
        text = f"n = {n}" if k == 1000 else f"n = {n}, {k}k steps"
        return text.replace(" ", "\u00a0")

    def judged(results: pd.DataFrame) -> dict[tuple[str, str], tuple[str, str]]:
        """(env, GM method) → (its difference to WOGM in `results`, verdict)."""
        out = {}
        for r in verdicts(results, metric).itertuples():
            if r.n == 1:
                out[r.env_id, r.method] = (_one_seed(r.difference), ONE_SEED[1])
            else:
                ci = _ci(r.difference, r.ci_low, r.ci_high)
                out[r.env_id, r.method] = (f"{ci} ({seeds(r.n, r.env_id)})", r.verdict)
        return out

    gm = ours[(ours.method != "wogm") & ours.env_id.isin(wogm.env_id)]
    own, fair = judged(ours), judged(pd.concat([gm, wogm]))
    rows = []
    for env in envs:
        paper = PAPER_MUJOCO.get(env, {})
        for m in paper_order(m for m in paper if m != "wogm"):
            said = f"{paper[m][0]} vs {paper['wogm'][0]}"
            text, verdict_ = own.get((env, m), ("not run", None))
            got = text if verdict_ in (None, ONE_SEED[1]) else f"{text}: {verdict_}"
            fair_text, fair_verdict = fair.get((env, m), ("not run", "not controlled"))
            claim = f"{method_names(m)} beats WOGM on {env}"
            rows.append([claim, said, got, fair_text, fair_verdict])
    where = {"grad": "gradient", "update": "Adam's update"}
    placements = ", ".join(where[p] for p in sorted(set(variant.get("placement", []))))
    for (env, m), (text, verdict_) in judged(pd.concat([variant, wogm])).items():
        claim = f"{method_names(m)} (mask on the {placements}) beats WOGM on {env}"
        rows.append([claim, "not in the paper", "not run", text, verdict_])

    def level(r: pd.DataFrame, env: str) -> str:
        """WOGM's IQM [95 % CI] on `env` (`table`'s figures)."""
        t = table(r[(r.env_id == env) & (r.method == "wogm")])
        if t.empty:
            return "not run"
        ci = t.iloc[0][[f"{metric}_{k}" for k in ("iqm", "ci_low", "ci_high")]]
        return f"{_ci(*ci)} ({seeds(t.iloc[0].n, env)})"

    for env in envs:
        mean, std = PAPER_MUJOCO.get(env, {}).get("wogm", ("–", "–"))
        claim = f"WOGM's level on {env} (IQM)"
        rows.append([claim, f"{mean} ± {std}", level(ours, env), level(wogm, env), "–"])
    return pd.DataFrame(rows, columns=CONTROLLED_COLUMNS)


CONTROLLED_COLUMNS = (
    "claim",
    "paper: GM vs WOGM (mean of 10 seeds)",
    "ours, each method in its own settings",
    "ours, WOGM with GM's settings",
    "verdict, settings controlled",
)


@dataclass
class Grid:
    """One sweep's results (a row per run) and learning curves (by key)."""

    name: str
    results: pd.DataFrame
    curves: pd.DataFrame
    fields: list[str]
    """The swept fields (the results' columns before the metrics)."""

    def runs(self, **where: Any) -> pd.DataFrame:
        """The runs of one point (`select`).  A field not given takes the one
        value the matching runs share, or else its default (the runs whose
        block did not set it); otherwise ValueError lists the choices."""
        rows = select(self.results, **where)
        if rows.empty:
            raise ValueError(f"no run in the {self.name} grid with {where}")
        for name in self.fields:
            if name in where or name == "seed" or rows[name].nunique(dropna=False) < 2:
                continue
            if "set_fields" in rows:  # prefer the runs that left it at its default
                default = rows[[name not in json.loads(f) for f in rows.set_fields]]
                if len(default) and default[name].nunique(dropna=False) == 1:
                    rows = default
                    continue
            choices = sorted(rows[name].dropna().unique().tolist())
            raise ValueError(f"{where}: choose {name} among {choices}")
        return rows

    def values(self, field: str, **where: Any) -> list[Any]:
        """The grid's values of `field` among the runs matching `where`."""
        return sorted(select(self.results, **where)[field].dropna().unique().tolist())

    def metric(
        self, metric: str, fill: float | None = None, **where: Any
    ) -> dict[str, float]:
        """IQM over the point's seeds of a results column, with its CI;
        `fill` replaces missing values (a run that never converged)."""
        x = self.runs(**where)[metric]
        x = (x if fill is None else x.fillna(fill)).dropna().to_numpy(float)
        if len(x) == 0:
            return {"iqm": math.nan, "low": math.nan, "high": math.nan, "n": 0}
        low, high = bootstrap_ci(x)
        return {"iqm": iqm(x), "low": low, "high": high, "n": int(len(x))}

    def band(self, y: str, **where: Any) -> pd.DataFrame:
        """Per curve bin: the IQM of `y` over the point's seeds and its CI."""
        c = self.curves[self.curves.key.isin(set(self.runs(**where).key))]
        x = "episode_bin" if "episode_bin" in c else "global_step"
        if not len(c) or y not in c:
            return pd.DataFrame({x: [], "iqm": [], "low": [], "high": []})
        band = iqm_band(c.assign(all=0), x, y, by="all", unit="key")
        return band[[x, "iqm", "low", "high"]]

    def table(
        self, metric: str, x: str, y: str, fill: float | None = None, **where: Any
    ) -> pd.DataFrame:
        """IQM of `metric` over seeds for every (y, x) of the grid: a heatmap."""
        out = pd.DataFrame(
            index=self.values(y, **where), columns=self.values(x, **where), dtype=float
        )
        for yv in out.index:
            for xv in out.columns:
                try:
                    at = {**where, x: xv, y: yv}
                    out.loc[yv, xv] = self.metric(metric, fill, **at)["iqm"]
                except ValueError:
                    pass
        out.index.name, out.columns.name = y, x
        return out


def load_grid(name: str = "robot_cell", root: str | Path = SWEEPS) -> Grid:
    """The sweep in `root/name` (FileNotFoundError naming the command that makes it)."""
    folder = Path(root) / name
    if not (folder / "results.csv").exists():
        raise FileNotFoundError(
            f"no sweep results in {folder}: run "
            f"`python -m gmrl_lite sweep sweeps/{name}_grid.toml`"
        )
    results, curves = load(folder)
    prov = json.loads((folder / "PROVENANCE.json").read_text())
    blocks = prov.get("grid", []) + prov.get("sample", [])
    fields = [k for b in blocks for k in b if k not in ("samples", "sample_seed")]
    fields = [f for f in dict.fromkeys([*fields, "seed"]) if f in results]
    return Grid(name, results, curves, fields)


def plot_points(
    grid: Grid,
    points: Sequence[dict[str, Any]],
    ys: Sequence[str] = ("success", "update_abs_max"),
    *,
    labels: Sequence[str] | None = None,
    title: str = "",
    logy: Sequence[str] = ("update_abs_sum", "update_abs_max"),
) -> Figure:
    """One panel per curve `ys` (titled by `LABELS`), one IQM line with its
    shaded band per grid point, one legend under the panels; a point
    without curves says so."""
    fig, axes = panel_grid(len(ys), height=3.0)
    labels = labels or [", ".join(f"{k}={v}" for k, v in p.items()) for p in points]
    methods = [p.get("method") for p in points]
    for point, name in zip(points, labels, strict=True):
        own = len(points) <= 5 and methods.count(point.get("method")) == 1
        color = METHOD_COLORS.get(point.get("method")) if own else None
        for ax, y in zip(axes, ys, strict=True):
            band = grid.band(y, **point).assign(point=name)
            x, style = band.columns[0], lambda _: {"color": color}  # noqa: B023
            plot_band(ax, band, by="point", x=x, style=style)
    xlabel = "training episode" if "episode_bin" in grid.curves else "environment step"
    for ax, y in zip(axes, ys, strict=True):
        dress(ax, label(y), xlabel, empty="no curves at these grid points")
        if ax.lines and y in logy:
            ax.set_yscale("log")
        if y == "success":
            ax.set_ylim(-0.02, 1.02)
        if y == "lam" and ax.lines:  # AM-WGM's λ moves by α per schedule point
            ax.set_title(
                f"λ (its IQM moves by {min_span(ax, 0.1):.2g} at most)", fontsize=10
            )
    n = max((len(grid.runs(**p)) for p in points), default=0)
    return finish(fig, axes, f"{title}  (IQM over {n} seeds, 95 % bootstrap band)")


def _tick(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float | int | np.number) else str(v)


def plot_table(
    table: pd.DataFrame,
    *,
    title: str = "",
    fmt: str = ".0f",
    cmap: str = "viridis_r",
    bar_label: str = "",
) -> Figure:
    """A heatmap of `Grid.table` with the values written in the cells, its
    axes named by `LABELS` (λ, ζ, …), at most `WIDTH` wide; `bar_label`
    names the colour bar.  An empty table says "no data"."""
    rows, cols = table.shape
    size = (min(WIDTH, 1.0 * cols + 2.6), 0.5 * rows + 1.7)
    fig, ax = plt.subplots(figsize=size, layout="constrained")
    ax.set(xlabel=label(table.columns.name), ylabel=label(table.index.name))
    if len(ax.get_ylabel()) <= 2:  # a Greek letter reads upright
        ax.set_ylabel(ax.get_ylabel(), rotation=0, labelpad=12, va="center")
    ax.set_title(title, fontsize=10)
    a = table.to_numpy(float)
    if not a.size or not np.isfinite(a).any():
        no_data(ax)
        return fig
    image = ax.imshow(a, cmap=cmap, aspect="auto")
    ax.set_xticks(range(cols), [_tick(v) for v in table.columns])
    ax.set_yticks(range(rows), [_tick(v) for v in table.index])
    for (i, j), v in np.ndenumerate(a):
        if np.isfinite(v):
            r, g, b, _ = image.cmap(image.norm(v))
            color = "k" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "w"
            ax.text(j, i, format(v, fmt), ha="center", va="center", color=color)
    fig.colorbar(image, ax=ax).set_label(bar_label, fontsize=SMALL)
    return fig


def grid_slider(
    label: str, values: Sequence[Any], value: Any = None
) -> widgets.SelectionSlider:
    """A slider over a grid's values (label exactly as given, e.g. "λ")."""
    values = list(values)
    if not values:
        raise ValueError(f"no grid values for the {label} slider")
    return widgets.SelectionSlider(
        options=[(f"{v:g}" if isinstance(v, float) else str(v), v) for v in values],
        value=values[len(values) // 2] if value is None else value,
        description=label,
        continuous_update=False,
    )


def plot_sensitivity(
    grid: Grid,
    metric: str,
    x: str,
    by: str,
    *,
    fill: float | None = None,
    baseline: dict[str, Any] | None = None,
    ax: Axes | None = None,
    **where: Any,
) -> Figure:
    """`metric` against `x`, one line per value of `by` (IQM over seeds with
    95 % bootstrap error bars); `baseline` a point drawn as a horizontal band."""
    own = ax is None
    if ax is None:
        fig, ax = plt.subplots(figsize=(WIDTH * 0.75, 3.6), layout="constrained")
    fig = ax.figure
    for value in grid.values(by, **where):
        rows = []
        for xv in grid.values(x, **where, **{by: value}):
            try:
                m = grid.metric(metric, fill, **where, **{by: value, x: xv})
            except ValueError:
                continue
            rows.append((xv, m["iqm"], m["iqm"] - m["low"], m["high"] - m["iqm"]))
        if rows:
            xs, mid, *err = map(np.asarray, zip(*rows, strict=True))
            kw = {"marker": "o", "capsize": 3, "label": f"{label(by)}={value:g}"}
            ax.errorbar(xs, mid, yerr=err, **kw)
    if baseline is not None:
        m = grid.metric(metric, fill, **baseline)
        ax.axhline(m["iqm"], color="k", ls=":", label="wogm")
        ax.axhspan(m["low"], m["high"], color="k", alpha=0.1, lw=0)
    dress(ax, "", label(x)).set_ylabel(label(metric))
    if ax.lines and own:
        legend_below(fig)
    elif ax.lines:
        ax.legend(fontsize=SMALL)
    return fig


def percent_change_notes(
    rows: Sequence[Mapping[str, Any]], metric: str = "max_avg_return"
) -> dict[str, str]:
    """Why an env of a study's `rows` has no % change over WOGM: not run,
    no score, or WOGM's mean is 0 (a percentage of 0 means nothing)."""
    d = pd.DataFrame(list(rows), columns=["env_id", "method", metric])
    d[metric] = d[metric].astype(float).replace([np.inf, -np.inf], np.nan)
    notes = {}
    for env, part in d.groupby("env_id", sort=False):
        score = part[metric].dropna()
        base = part.loc[part.method == "wogm", metric].dropna()
        if not len(score):
            notes[env] = "no score recorded"
        elif not len(base):
            notes[env] = "no WOGM score"
        elif base.mean() == 0:
            notes[env] = f"{'every method' if (score == 0).all() else 'WOGM'} scored 0"
    return notes


def _ci(point: float, low: float, high: float, digits: int | None = None) -> str:
    """ "point [low, high]" in `digits` decimals (default: 0 from 10 up, else 2)."""
    if not np.isfinite([point, low, high]).all():
        return "–"
    d = digits if digits is not None else 0 if max(abs(low), abs(high)) >= 10 else 2
    return f"{point:.{d}f} [{low:.{d}f}, {high:.{d}f}]"


def _one_seed(point: float) -> str:
    """ "point (one seed: no CI)", in `_ci`'s default decimals."""
    if not np.isfinite(point):
        return ONE_SEED[0]
    return f"{point:.{0 if abs(point) >= 10 else 2}f} ({ONE_SEED[0]})"


def iqm_table(
    table: pd.DataFrame | Sequence[Mapping[str, Any]],
    metrics: Sequence[str],
    *,
    index: str | Sequence[str] = "method",
    digits: int = 0,
) -> pd.DataFrame:
    """A study table (columns n, <metric>_iqm, <metric>_ci_low, _ci_high),
    or `stats.aggregate_table`'s (n, n_tasks, <stat>, <stat>_low, _high), as
    a student reads it: the seeds (runs, tasks), and one column per metric,
    "IQM [low, high]", named by `LABELS`: narrow enough to fit.  Methods
    come in the paper's order (WOGM, F-, U-, M-, AM-WGM), not the alphabet's."""
    t = pd.DataFrame(table)
    index = [index] if isinstance(index, str) else list(index)
    if index == ["method"]:
        t = t.sort_values("method", key=lambda s: s.map(paper_order(s).index))
    keys = t.set_index(index).index
    if len(index) == 1:  # a method or setting as the paper writes it (M-WGM)
        keys = pd.Index([method_names(str(k)) for k in keys], name=label(index[0]))
    out = pd.DataFrame(index=keys)
    counts = {"runs" if "n_tasks" in t else "seeds": "n", "tasks": "n_tasks"}
    out = out.assign(**{k: t[c].to_numpy() for k, c in counts.items() if c in t})
    for m in metrics:  # a study's <m>_iqm, _ci_low, _ci_high; else <m>, _low, _high
        kind = (
            ("_iqm", "_ci_low", "_ci_high")
            if f"{m}_iqm" in t
            else ("", "_low", "_high")
        )
        name = f"{label(m)}{', IQM' if kind[0] else ''} [95 % CI]"
        cis = t.reindex(columns=[m + k for k in kind]).to_numpy(float)
        out[name] = [_ci(*v, digits) for v in cis]
    return out


def claims_table(claims: pd.DataFrame | Sequence[Mapping[str, Any]]) -> Styler:
    """Claims (a study's claims.csv rows, or `verdicts`) as a student reads
    them: the whole claim, "difference [95 % CI]", "P(improvement)" when
    known, and the verdict; no index, wrapped to JupyterLab's width.  A row
    of one seed (n = 1) shows its difference with `ONE_SEED` instead."""
    c = pd.DataFrame(claims).reset_index(drop=True)
    if "claim" not in c:  # verdicts: per env, metric and GM method against WOGM
        c["claim"] = [
            f"{m} beats wogm on {e.split('/')[-1]}, {label(x)} (n\u00a0=\u00a0{n})"
            for e, m, x, n in zip(c.env_id, c.method, c.metric, c.n, strict=True)
        ]
    one = c["n"].eq(1).to_numpy() if "n" in c else np.zeros(len(c), bool)
    out = pd.DataFrame({"claim": c.claim.map(method_names)})
    cis = c.reindex(columns=["difference", "ci_low", "ci_high"]).to_numpy(float)
    out["difference [95 % CI]"] = [
        _one_seed(v[0]) if alone else _ci(*v) for v, alone in zip(cis, one, strict=True)
    ]
    if "p_improvement" in c:
        p = c.p_improvement.map("{:.2f}".format)
        out["P(improvement)"] = p.where(~one, "–")
    out["verdict"] = c.verdict.where(~one, ONE_SEED[1])
    wrap = {"text-align": "left", "white-space": "normal", "max-width": "32em"}
    styled = out.style.hide(axis="index").set_properties(["claim"], **wrap)
    head = [{"selector": "th.col0", "props": list(wrap.items())}]  # "claim" too
    return styled.set_table_styles(head)


def runs_table(
    runs: pd.DataFrame, columns: Sequence[str], by: Sequence[str] = ("method", "lam")
) -> Styler:
    """A sweep's runs named by their setting ("M-WGM λ=0.25" from the fields
    `by`; WOGM by its name alone), not by their key hash, then the seed and
    `columns` named by `LABELS`, to two decimals."""
    out = runs[["seed", *columns]].rename(columns=label)
    names = [
        [r[by[0]], *(f"{label(f)}={r[f]:g}" for f in by[1:])]
        for _, r in runs.iterrows()
    ]
    names = [" ".join(n if n[0] != "wogm" else n[:1]) for n in names]
    out.insert(0, "setting", [method_names(n) for n in names])
    return out.style.hide(axis="index").format(precision=2)
