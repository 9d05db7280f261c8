"""Answers from a committed sweep grid (`data/sweeps/<name>/`): the notebooks'
sliders pick a grid point and see its seeds' learning curves at once, with
no training.

`load_grid("robot_cell")` reads what `python -m gmrl_lite sweep
sweeps/robot_cell_grid.toml` made.  A point is chosen by field values
(`method="m-wgm", lam=0.5, zeta=0.99`); a field not given takes the value
the runs of that method share (the config default), so the WOGM baseline is
simply `method="wogm"`.  Curves are the IQM over seeds with a 95 % bootstrap
band (`gmrl_lite.stats`); with the grid's 5 seeds a band is a rough guide,
the 30-seed study in `data/robot_cell/` is the evidence.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy.stats import bootstrap, trim_mean

from gmrl_lite.plots import (
    METHOD_COLORS,
    SMALL,
    WIDTH,
    label,
    legend_below,
    no_data,
    panel_grid,
)
from gmrl_lite.stats import bootstrap_ci, iqm
from gmrl_lite.sweep import load

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "data" / "sweeps"


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float | int) and isinstance(b, float | int):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def _cell(value: Any) -> Any:
    """A value as the results table holds it (lists as JSON text)."""
    return json.dumps(list(value)) if isinstance(value, list | tuple) else value


@dataclass
class Grid:
    """One sweep's results (a row per run) and learning curves (by key)."""

    name: str
    results: pd.DataFrame
    curves: pd.DataFrame
    fields: list[str]
    """The swept fields (the results' columns before the metrics)."""

    def runs(self, **where: Any) -> pd.DataFrame:
        """The runs of one point.  A field not given takes the one value the
        matching runs share, or else its default (the runs whose block did
        not set it); otherwise ValueError lists the choices."""
        rows = self.results
        for name, value in where.items():
            if name not in rows:
                raise ValueError(f"unknown field {name!r}; fields are {self.fields}")
            rows = rows[[_same(v, _cell(value)) for v in rows[name]]]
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
        rows = self.results
        for name, value in where.items():
            rows = rows[[_same(v, _cell(value)) for v in rows[name]]]
        return sorted(rows[field].dropna().unique().tolist())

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
        keys = set(self.runs(**where).key)
        c = self.curves[self.curves.key.isin(keys)]
        x = "episode_bin" if "episode_bin" in c else "global_step"
        if not len(c) or y not in c:
            return pd.DataFrame({x: [], "iqm": [], "low": [], "high": []})
        a = c.pivot_table(index="key", columns=x, values=y, aggfunc="mean")
        values, at = a.dropna(axis=1).to_numpy(float), a.dropna(axis=1).columns
        if not values.size:
            return pd.DataFrame({x: [], "iqm": [], "low": [], "high": []})
        point = trim_mean(values, 0.25, axis=0)
        low = high = point
        if len(values) >= 2:  # all bins at once: resample seeds (rows)
            res = bootstrap(
                (values,),
                lambda v, axis: trim_mean(v, 0.25, axis=axis),
                axis=0,
                n_resamples=2000,
                method="percentile",
                rng=np.random.default_rng(0),
            )
            low, high = res.confidence_interval.low, res.confidence_interval.high
        return pd.DataFrame({x: at, "iqm": point, "low": low, "high": high})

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
    fields = []
    for block in prov.get("grid", []) + prov.get("sample", []):
        fields += [
            k for k in block if k not in fields and k not in ("samples", "sample_seed")
        ]
    fields = [f for f in [*fields, "seed"] if f in results]
    return Grid(name, results, curves, fields)


def plot_band(
    ax: Axes, band: pd.DataFrame, label: str, color: str | None = None
) -> None:
    """An IQM line with its shaded confidence band."""
    x = band.columns[0]
    marker = "o" if len(band) == 1 else None
    ax.plot(band[x], band.iqm, label=label, color=color, marker=marker)
    ax.fill_between(band[x], band.low, band.high, color=color, alpha=0.2, linewidth=0)


def plot_points(
    grid: Grid,
    points: Sequence[dict[str, Any]],
    ys: Sequence[str] = ("success", "update_abs_max"),
    *,
    labels: Sequence[str] | None = None,
    title: str = "",
    logy: Sequence[str] = ("update_abs_sum", "update_abs_max"),
) -> Figure:
    """One panel per curve `ys` (titled by `LABELS`), one IQM band per grid
    point, one legend under the panels; a point without curves says so."""
    fig, axes = panel_grid(len(ys), height=3.0)
    labels = labels or [", ".join(f"{k}={v}" for k, v in p.items()) for p in points]
    n = 0
    for point, name in zip(points, labels, strict=True):
        n = max(n, len(grid.runs(**point)))
        color = METHOD_COLORS.get(point.get("method")) if len(points) <= 5 else None
        if sum(p.get("method") == point.get("method") for p in points) > 1:
            color = None
        for ax, y in zip(axes, ys, strict=True):
            band = grid.band(y, **point)
            if len(band):
                plot_band(ax, band, name, color)
    xlabel = "training episode" if "episode_bin" in grid.curves else "environment step"
    for ax, y in zip(axes, ys, strict=True):
        ax.set_xlabel(xlabel)
        ax.set_title(label(y), fontsize=10)
        ax.grid(alpha=0.3)
        if not ax.lines:
            no_data(ax, "no curves at these grid points")
        elif y in logy:
            ax.set_yscale("log")
        if y == "success":
            ax.set_ylim(-0.02, 1.02)
    legend_below(fig, axes)
    fig.suptitle(f"{title}  (IQM over {n} seeds, 95 % bootstrap band)".strip())
    return fig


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
    fig, ax = plt.subplots(
        figsize=(min(WIDTH, 1.0 * cols + 2.6), 0.5 * rows + 1.7),
        layout="constrained",
    )
    ax.set(xlabel=label(table.columns.name), ylabel=label(table.index.name))
    ax.set_title(title, fontsize=10)
    a = table.to_numpy(float)
    if not a.size or not np.isfinite(a).any():
        no_data(ax)
        return fig
    image = ax.imshow(a, cmap=cmap, aspect="auto")
    ax.set_xticks(range(cols), [_tick(v) for v in table.columns])
    ax.set_yticks(range(rows), [_tick(v) for v in table.index])
    for i, j in np.ndindex(a.shape):
        if np.isfinite(a[i, j]):
            r, g, b, _ = image.cmap(image.norm(a[i, j]))
            color = "k" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "w"
            ax.text(
                j,
                i,
                format(a[i, j], fmt),
                ha="center",
                va="center",
                fontsize=10,
                color=color,
            )
    bar = fig.colorbar(image, ax=ax)
    bar.set_label(bar_label, fontsize=SMALL)
    return fig


def grid_slider(
    label: str, values: Sequence[Any], value: Any = None
) -> widgets.SelectionSlider:
    """A slider over a grid's values (label exactly as given, e.g. "λ")."""
    values = list(values)
    if not values:
        raise ValueError(f"no grid values for the {label} slider")
    value = values[len(values) // 2] if value is None else value
    return widgets.SelectionSlider(
        options=[(f"{v:g}" if isinstance(v, float) else str(v), v) for v in values],
        value=value,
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
    else:
        fig = ax.figure
    for value in grid.values(by, **where):
        rows = []
        for xv in grid.values(x, **where, **{by: value}):
            try:
                m = grid.metric(metric, fill, **where, **{by: value, x: xv})
            except ValueError:
                continue
            rows.append((xv, m["iqm"], m["low"], m["high"]))
        if rows:
            xs, mid, low, high = map(np.asarray, zip(*rows, strict=True))
            err = [mid - low, high - mid]
            ax.errorbar(
                xs, mid, yerr=err, marker="o", capsize=3, label=f"{label(by)}={value:g}"
            )
    if baseline is not None:
        m = grid.metric(metric, fill, **baseline)
        ax.axhline(m["iqm"], color="k", ls=":", label="wogm")
        ax.axhspan(m["low"], m["high"], color="k", alpha=0.1, lw=0)
    ax.set(xlabel=label(x), ylabel=label(metric))
    ax.grid(alpha=0.3)
    if not ax.lines and not ax.containers:
        no_data(ax)
    elif own:
        legend_below(fig)
    else:
        ax.legend(fontsize=SMALL)
    return fig
