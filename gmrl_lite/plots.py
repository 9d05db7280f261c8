"""Matplotlib figures the notebooks share, each returned (not shown).

Drawn for JupyterLab's output area (~900 px at 100 px per inch): `WIDTH`
inches wide, text of at least `MIN_FONT` points, constrained layout, one
legend under the panels, columns named by `LABELS` (λ, not ``lam``); a
panel without data says so instead of raising.
"""

import math
import re
import textwrap
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import colors
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.ticker import MaxNLocator, ScalarFormatter
from matplotlib.transforms import blended_transform_factory

from gmrl_lite.stats import iqm_band

WIDTH = 8.8
"""Figure width in inches: 900 px at 100 dpi with 0.1 in of padding a side."""
DPI = 100
"""The inline backend's pixels per inch."""
MIN_FONT = 9.0
"""The smallest text, in points at the size a student sees it."""
SMALL = 9.0
"""Legends, tick labels of crowded axes, cell values."""

METHOD_COLORS = {
    "wogm": "tab:gray",
    "f-wgm": "tab:blue",
    "u-wgm": "tab:orange",
    "m-wgm": "tab:green",
    "am-wgm": "tab:red",
}
"""One colour per GM method, the same in every notebook, in the paper's order."""


def paper_order(methods: Iterable[object]) -> list[str]:
    """The distinct `methods`, in the paper's order (WOGM … AM-WGM), others last."""
    given = list(dict.fromkeys(map(str, methods)))
    known = [m for m in METHOD_COLORS if m in given]
    return known + [m for m in given if m not in known]


MASK_CMAP = colors.ListedColormap(["#d9d9d9", "#1a1a1a"])
"""Mask heatmaps: light grey = 0 (masked), black = 1 (active)."""

LABELS = {
    # axes
    "step": "optimizer step",
    "global_step": "environment step",
    "episode": "training episode",
    "episode_bin": "training episode",
    # the GM hyperparameters
    "lam": "λ",
    "zeta": "ζ",
    "alpha": "α",
    "eta_start": "$\\eta_\\mathrm{start}$",
    "eta_repeat": "$\\eta_\\mathrm{repeat}$",
    "method": "method",
    "body": "hidden layers",
    # what GM measures
    "update_abs_sum": "Σ|M∘u|, size of the applied update",
    "update_abs_max": "largest Σ|M∘u| per bin",
    "update_std": "rolling std of Σ|M∘u|",
    "active": "share of weights active (M = 1)",
    "active_mask": "share of weights active (M = 1)",
    "mean_momentum": "mean of $M_\\zeta$",
    "active_momentum": "share of $M_\\zeta$ ≥ 0.5",
    "masked_moved": "share of masked weights that moved",
    # supervised learning
    "loss": "training loss",
    "test_loss": "test loss",
    # the robot cell
    "success": "share of successful training episodes",
    "reward": "reward per training episode",
    "reward_scara": "team reward per episode",
    "steps": "steps per episode",
    "task_time": "task time (steps)",
    "work_pieces": "work pieces per episode (of 40)",
    "train_converged_episode": "converged episode",
    "test_success_rate": "test success rate",
    "test_reward_scara": "test reward",
    "test_task_time_median": "test task time (median, steps)",
    # PPO
    "avg_return": "training return (moving average of 100 episodes)",
    "episode_return": "training episode return",
    "eval_return": "evaluation return",
    "max_avg_return": "max moving-average return",
    "final_eval_return": "final evaluation return",
    "best_eval_return": "best evaluation return",
    "v_loss": "value loss",
    "pg_loss": "policy loss",
    "entropy": "policy entropy",
    "grad_norm": "gradient norm",
    "sps": "steps per second",
    "iqm": "IQM",
}
"""Column → what a figure or table calls it: the one mapping of the course."""


def label(column: object) -> str:
    """The plain name of a column (`LABELS`), else the column with spaces."""
    return LABELS.get(str(column), method_names(str(column).replace("_", " ")))


_METHOD_IDS = re.compile(r"(?<![\w-])(am-wgm|m-wgm|f-wgm|u-wgm|wogm)(?![\w-])")
_BODIES = re.compile(r"(?<![\w×])(\d+)(?:x\1)+(?![\w×])")


def method_names(text: str) -> str:
    """`text` with each method id written as the paper does (m-wgm → M-WGM),
    and each setting's hidden layers too (20x20x20 → 3×20)."""
    text = _METHOD_IDS.sub(lambda m: m.group(1).upper(), text)
    return _BODIES.sub(lambda m: f"{m.group(0).count('x') + 1}×{m.group(1)}", text)


def panel_grid(
    n: int, *, height: float = 2.8, ncols: int | None = None, **kwargs: Any
) -> tuple[Figure, list[Axes]]:
    """A `WIDTH`-wide figure of `n` panels in constrained layout, in rows of
    at most three (four panels: 2 × 2), each row `height` inches high (one
    panel: three quarters of the width, a little higher)."""
    n = max(1, n)
    ncols = ncols or (2 if n == 4 else min(n, 3))
    nrows = math.ceil(n / ncols)
    size = (WIDTH, height * nrows) if n > 1 else (0.75 * WIDTH, height + 0.6)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=size, layout="constrained", squeeze=False, **kwargs
    )
    flat = list(axes.flat)
    for ax in flat[n:]:
        fig.delaxes(ax)
    return fig, flat[:n]


def no_data(ax: Axes, text: str = "no data") -> None:
    """Say on `ax` that there is nothing to draw (instead of an empty frame),
    in lines short enough to stay inside the panel."""
    wrap = max(10, int(8.4 * ax.get_position().width * ax.figure.get_figwidth()))
    kw = {"ha": "center", "va": "center", "color": "0.35", "fontsize": 10}  # 12 ch/in
    ax.text(0.5, 0.5, textwrap.fill(text, wrap), transform=ax.transAxes, **kw)


def min_span(ax: Axes, span: float) -> float:
    """Widen `ax`'s y range to at least `span` about its lines (a value that
    barely moves reads flat); returns how far the lines move."""
    ys = np.concatenate([np.asarray(li.get_ydata(), float) for li in ax.lines])
    low, high = np.nanmin(ys), np.nanmax(ys)
    if high - low < span:
        ax.set_ylim((low + high - span) / 2, (low + high + span) / 2)
    return float(high - low)


def dress(
    ax: Axes,
    title: str,
    xlabel: str | None = None,
    *,
    empty: str | None = "no data",
    grid: str = "both",
) -> Axes:
    """One styling per panel: a 10-pt title, the x label (whole-number ticks when
    it counts episodes, updates, steps), a light grid, `empty` if it has no line."""
    ax.set_title(title, fontsize=10)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
        if re.search(r"episode|update|step|iteration", xlabel):
            whole = MaxNLocator("auto", integer=True, steps=[1, 2, 2.5, 5, 10])
            ax.xaxis.set_major_locator(whole)  # AutoLocator's ticks, but whole
    ax.grid(alpha=0.3, axis=grid)
    if isinstance(formatter := ax.yaxis.get_major_formatter(), ScalarFormatter):
        formatter.set_useOffset(False)  # ticks read 2.08, not 0.001 and "+2.079"
    if empty and not ax.lines:
        no_data(ax, empty)
    return ax


def legend_below(fig: Figure, axes: Sequence[Axes] | None = None) -> Legend | None:
    """One legend under the panels, each label once, in as many columns as
    fit the figure's width (needs constrained layout)."""
    entries: dict[str, Any] = {}
    for ax in axes if axes is not None else fig.axes:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            if text and not text.startswith("_"):
                entries.setdefault(method_names(text), handle)
        if ax.get_legend():
            ax.get_legend().remove()
    renderer = getattr(fig.canvas, "get_renderer", lambda: None)()
    kw = {"loc": "outside lower center", "fontsize": SMALL, "frameon": False}
    for n in range(len(entries), 0, -1):
        legend = fig.legend(list(entries.values()), list(entries), ncols=n, **kw)
        if renderer is None or n == 1:
            return legend
        if legend.get_window_extent(renderer).width <= 0.97 * fig.bbox.width:
            return legend  # as many columns as fit the width
        legend.remove()
    return None


def finish(
    fig: Figure, axes: Sequence[Axes] | None = None, title: str | None = None
) -> Figure:
    """The legend under `axes` (default: all; []: none) and the title."""
    legend_below(fig, axes)
    if title:
        fig.suptitle(title)
    return fig


def plot_band(
    ax: Axes,
    band: pd.DataFrame,
    by: str = "setting",
    x: str = "episode",
    label_order: Sequence[str] | None = None,
    style: Callable[[str], dict[str, Any]] | None = None,
) -> Axes:
    """Per value of `by` of a `stats.iqm_band` table, a line (the IQM) and a
    shaded band (its CI); `style(name)`: the line's matplotlib keywords
    (default: the method's colour, `METHOD_COLORS`)."""
    for name in label_order or list(dict.fromkeys(band[by])):
        part = band[band[by] == name].sort_values(x)
        if len(part):
            kw = style(name) if style else {"color": METHOD_COLORS.get(name)}
            marker = "o" if len(part) == 1 else None
            (line,) = ax.plot(part[x], part.iqm, label=str(name), marker=marker, **kw)
            color = line.get_color()  # the band in its line's colour, cycled too
            ax.fill_between(part[x], part.low, part.high, alpha=0.2, lw=0, color=color)
    return ax


# -- masks ----------------------------------------------------------------------


def _array(x: object) -> np.ndarray:
    """A 2-D numpy array from a tensor or array (a vector becomes one row)."""
    a = np.atleast_2d(x.detach().cpu().numpy() if hasattr(x, "detach") else x)
    return a.reshape(len(a), -1) if a.size else a.reshape(0, 0)


def heatmap(
    ax: Axes,
    values: object,
    *,
    title: str = "",
    cmap: str | colors.Colormap = "viridis",
    norm: colors.Normalize | None = None,
    label: str | None = "",
):
    """Draw a layer (rows = output neurons, columns = inputs) on `ax`, with a
    colour bar named `label` (None: no bar); returns the bar (or None)."""
    a = _array(values)
    ax.set(xlabel="input", ylabel="neuron")
    ax.set_title(title, fontsize=10)
    if a.size == 0:
        no_data(ax, "no weights")
        return None
    image = ax.imshow(a, cmap=cmap, norm=norm, aspect="equal", interpolation="nearest")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=5, integer=True))
    ax.tick_params(labelsize=SMALL)
    if label is None:
        return None
    bar = ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    bar.set_label(label, fontsize=SMALL)
    bar.ax.tick_params(labelsize=SMALL)
    return bar


def plot_mask(ax: Axes, mask: object, *, title: str | None = None) -> None:
    """A 0/1 mask (or a momentum matrix M_ζ in [0, 1]) on `ax`, titled with
    its share of active entries."""
    a = _array(mask)
    binary = a.size > 0 and np.isin(a, (0.0, 1.0)).all()
    if title is None and a.size:
        share = f"M: {a.mean():.0%} active"
        title = share if binary else f"$M_\\zeta$: mean {a.mean():.2f}"
    kw = {"cmap": MASK_CMAP if binary else "Greys", "norm": colors.Normalize(0, 1)}
    bar = heatmap(ax, a, title=title or "M: no weights", **kw)
    if binary and bar is not None:  # the key: two colours, two ticks
        bar.set_ticks([0.25, 0.75], labels=["0 masked", "1 active"])


def plot_mask_anatomy(
    D: object,
    mu: float,
    M: object,
    lam: float,
    *,
    momentum: object | None = None,
    title: str | None = None,
) -> Figure:
    """The mask of one layer, in three heatmaps: the decision matrix D (log
    colour, with μ and λμ marked on its colour bar), D − λμ (red ≥ 0: kept,
    blue < 0: masked) and M = H(D − λμ); a fourth shows M_ζ when given."""
    d, mu = _array(D), float(mu)
    fig, axes = panel_grid(3 if momentum is None else 4, height=3.0)
    if d.size == 0:
        for ax in axes:
            heatmap(ax, d)
        return finish(fig, [], title)
    positive = d[d > 0]
    low = positive.min() if positive.size else 1e-12
    bar = heatmap(
        axes[0],
        np.maximum(d, low),
        title="D = |u / W|\n(bar: — μ, -- λμ)",
        norm=colors.LogNorm(low, max(d.max(), low * 10)),
        label="D (log)",
    )
    for value, style in ((mu, "-"), (lam * mu, "--")):
        if value > 0:
            bar.ax.axhline(value, color="red", ls=style, lw=1.5)
    margin = d - lam * mu
    scale = max(float(np.abs(margin).max()), 1e-12)
    bar = heatmap(
        axes[1],
        margin,
        title=f"D − λμ (λ = {lam:g}, μ = {mu:.3g})\nred ≥ 0 kept, blue < 0 masked",
        cmap="RdBu_r",
        norm=colors.SymLogNorm(linthresh=max(mu / 10, 1e-12), vmin=-scale, vmax=scale),
    )
    bar.set_ticks([-scale, 0, scale], labels=[f"{-scale:.2g}", "0", f"{scale:.2g}"])
    for ax in axes[1:]:
        ax.set_ylabel("")  # the rows are the same neurons as in the first panel
    plot_mask(axes[2], M, title=f"M = H(D − λμ)\n{_array(M).mean():.0%} active")
    if momentum is not None:
        plot_mask(
            axes[3], momentum, title=f"$M_\\zeta$\nmean {_array(momentum).mean():.2f}"
        )
    return finish(fig, [], title)


# -- curves ---------------------------------------------------------------------


def plot_curves(
    df: pd.DataFrame,
    x: str,
    ys: str | Sequence[str],
    hue: str | None = "method",
    *,
    logy: Sequence[str] = (),
    smooth: int = 1,
    titles: dict[str, str] | None = None,
    unit: str | None = None,
    bin: float | None = None,
    order: Sequence[str] | None = None,
    title: str | None = None,
    axes: Sequence[Axes] | None = None,
) -> Figure:
    """One panel per column in `ys` against `x` (four: 2 × 2), one line per
    value of `hue` (a single point: a dot; method names coloured by
    `METHOD_COLORS`), one legend under the panels; an empty `df` draws
    "no data" panels.

    Args:
        logy: the columns drawn on a log scale.
        smooth: window of a rolling mean (1: none).
        titles: a panel title per column (default: `label(column)`).
        unit: a study's curves: per value of `hue`, the IQM over the `unit`s
            (seeds) and its 95 % bootstrap band (`stats.iqm_band`; `bin`: x in
            bins of this width; NaN left out, so training and evaluation rows
            can be stacked into one `df`).
        order: the values of `hue` to draw, in this order (default: all).
        axes: draw into these axes instead of a new figure (legend in the last).
    """
    ys = [ys] if isinstance(ys, str) else list(ys)
    own = axes is None
    fig, axes = panel_grid(len(ys)) if own else (axes[0].figure, axes)
    ncols = axes[0].get_subplotspec().get_gridspec().ncols if own else len(axes)
    names = list(order or dict.fromkeys(df[hue].dropna())) if hue and len(df) else []
    seeds = 0
    for i, (ax, y) in enumerate(zip(axes, ys, strict=True)):
        if len(df) and y not in df:
            raise ValueError(f"no column {y!r}; the columns are {list(df.columns)}")
        if unit and len(df):
            band = iqm_band(df, x, y, by=hue, unit=unit, bin=bin)
            band = band[band[hue].isin(names)]
            plot_band(ax, band, hue, x, names)
            seeds = max(seeds, int(band.n.max()) if len(band) else 0)
        for key in [] if unit or not len(df) else names if hue else [None]:
            part = (df[df[hue] == key] if hue else df).dropna(subset=[y])
            v = part[y].rolling(smooth, min_periods=1).mean() if smooth > 1 else part[y]
            kw = dict(color=METHOD_COLORS.get(key), marker="o" if len(v) == 1 else None)
            if len(part):
                ax.plot(part[x], v, label=None if key is None else label(key), **kw)
        if y in logy and ax.lines:
            ax.set_yscale("log")
        bottom = not own or i >= len(ys) - ncols
        name = (titles or {}).get(y, label(y))
        dress(ax, name, label(x) if bottom else None, empty=f"no data: {label(y)}")
    if hue and own:
        legend_below(fig, axes)
    elif hue and any(ax.get_legend_handles_labels()[0] for ax in axes):
        axes[-1].legend(fontsize=SMALL)
    caption = f"IQM over {seeds} {unit}s, 95 % bootstrap band" if seeds else ""
    return finish(fig, [], "\n".join(t for t in (title, caption) if t))


def plot_mask_with_curves(
    mask: object, df: pd.DataFrame, *, title: str | None = None
) -> Figure:
    """A layer's mask beside a short training curve (test loss and the mean
    of M_ζ over optimizer steps, per method): what a λ/ζ widget draws."""
    fig, axes = panel_grid(3, height=3.0)
    plot_mask(axes[0], mask)
    ys = ["test_loss", "mean_momentum"]
    plot_curves(df, "step", ys, logy=["test_loss"], axes=axes[1:])
    return finish(fig, axes[1:], title)


def plot_robot_cell_training(
    episodes: object,
    optimum: int,
    *,
    reference: dict[str, float] | None = None,
    window: int = 100,
    title: str | None = None,
) -> Figure:
    """Three panels over training episodes of one robot-cell run: the share
    of successful (and locked) episodes, the task time of the successful
    ones against the optimum (and `reference` task times such as the
    rule-based controller's), and the reward per episode; rolling means over
    `window` episodes."""
    ep = pd.DataFrame(episodes)
    ep = ep[ep.phase == "train"] if "phase" in ep else ep
    ok = ep[ep.success] if len(ep) else ep
    fig, axes = panel_grid(3, height=3.0, sharex=True)
    roll = {"window": max(1, window), "min_periods": 1}
    for column in ("success", "locked") if len(ep) else ():
        share = ep[column].astype(float).rolling(**roll).mean()
        axes[0].plot(ep.episode, share, label=column)
    if len(ok):
        median = ok.steps.rolling(**roll).median()
        axes[1].plot(ok.episode, median, label="A2C (successful episodes)")
    if len(ep):
        axes[2].plot(ep.episode, ep.reward_scara.rolling(**roll).mean())
    for line in (line for ax in axes for line in ax.lines):
        if len(line.get_xdata()) == 1:
            line.set_marker("o")  # a single point: a dot
    empty = "no successful episode yet" if len(ep) else "no training episode yet"
    whats = ("share of episodes", "task time (steps)", "reward per episode")
    for ax, what in zip(axes, whats, strict=True):
        dress(ax, what, "training episode", empty=empty)
    axes[0].set_ylim(-0.02, 1.02)
    axes[1].axhline(optimum, color="k", ls="--", label=f"optimum {optimum}")
    for name, value in (reference or {}).items():
        axes[1].axhline(value, color="grey", ls=":", label=f"{name} {value:g}")
    return finish(fig, axes, title)


_LIVE = "success update_abs_sum update_std lam active_mask mean_momentum"
LIVE_PANELS = {p: LABELS[p] for p in _LIVE.split()}
"""The panels `plot_live_runs` can draw (the SCARA's network), with titles."""


def schedule_points(result: object) -> list[int]:
    """The training episodes at which a run's schedule fired (F-/U-WGM mask
    recomputations, AM-WGM λ changes): η_start + k·η_repeat up to the end."""
    config, start = result.config, result.schedule["start"]  # type: ignore[attr-defined]
    if start is None or config.method in ("wogm", "m-wgm"):
        return []
    return list(range(int(start), config.episodes + 1, config.eta_repeat))


def _live_curve(result: object, panel: str, window: int) -> pd.DataFrame:
    """One run's curve of a live panel: columns x (training episode), y."""
    ep, up, la = result.episodes, result.updates, result.layers  # type: ignore[attr-defined]
    ep = ep[ep.phase == "train"] if len(ep) else ep
    up = up[up.robot == "scara"] if len(up) else up
    if panel == "success" and len(ep):
        y = ep.success.astype(float).rolling(max(1, window), min_periods=1).mean()
        return pd.DataFrame({"x": ep.episode, "y": y})
    if panel == "lam" and len(ep):
        return pd.DataFrame({"x": ep.episode, "y": ep.lam_scara})
    if panel == "update_abs_sum" and len(up):
        return pd.DataFrame({"x": up.episode, "y": up.update_abs_sum})
    if panel == "update_std" and len(up):
        y = up.update_abs_sum.rolling(max(2, window), min_periods=2).std()
        return pd.DataFrame({"x": up.episode, "y": y})
    if panel in ("active_mask", "mean_momentum") and len(la):
        if result.config.method != "wogm":  # type: ignore[attr-defined]
            la = la[la.robot == "scara"].groupby("episode")[panel].mean()
            return pd.DataFrame({"x": la.index, "y": la.to_numpy()})
    return pd.DataFrame({"x": [], "y": []})  # no data yet (WOGM: no mask)


def plot_live_runs(
    results: dict[str, object],
    panels: Sequence[str] = ("success", "update_abs_sum", "lam"),
    *,
    window: int = 100,
    points: bool = True,
    title: str | None = None,
) -> Figure:
    """Side-by-side panels of live robot-cell runs over training episodes,
    `{label: RunResult or a list of them}`: a list (several seeds) is drawn
    as the IQM over its seeds with a 95 % bootstrap band, per bin of about a
    60th of the run.  `points`: dotted lines at a single run's schedule
    points (where F-/U-WGM recompute the mask)."""
    unknown = [p for p in panels if p not in LIVE_PANELS]
    if unknown:
        raise ValueError(f"unknown panel {unknown[0]!r}; panels: {list(LIVE_PANELS)}")
    fig, axes = panel_grid(len(panels), height=3.0)
    groups = {k: v if isinstance(v, list | tuple) else [v] for k, v in results.items()}
    groups = {k: v for k, v in groups.items() if len(v)}
    methods = [runs[0].config.method for runs in groups.values()]  # type: ignore[attr-defined]
    distinct = len(set(methods)) == len(methods)  # else: one colour per label
    for i, (name, runs) in enumerate(groups.items()):
        color = METHOD_COLORS.get(methods[i]) if distinct else f"C{i}"
        n = len(runs)
        shown = name if n == 1 else f"{name} (IQM of {n})"
        for ax, panel in zip(axes, panels, strict=True):
            curves = [
                _live_curve(r, panel, window).assign(seed=k) for k, r in enumerate(runs)
            ]
            df = pd.concat(curves).dropna().assign(label=shown)
            if n > 1 and len(df):
                width = max(1, runs[0].config.episodes // 60)  # type: ignore[attr-defined]
                band = iqm_band(df, "x", "y", by="label", bin=width)
                plot_band(ax, band, "label", "x", style=lambda _, c=color: {"color": c})
            elif len(df):
                marker = "o" if df.x.nunique() == 1 else None
                lw = 0.6 if panel == "update_abs_sum" else 1.5
                ax.plot(df.x, df.y, label=name, color=color, lw=lw, marker=marker)
                fired = points and panel in ("update_abs_sum", "lam")
                for p in schedule_points(runs[0]) if fired else []:
                    ax.axvline(p, color=color, ls=":", lw=0.8)
    for ax, panel in zip(axes, panels, strict=True):
        too_short = "no data: the run is too short"
        dress(ax, LIVE_PANELS[panel], "training episode", empty=too_short)
        if panel == "update_abs_sum" and ax.lines:
            ax.set_yscale("log")
        if panel == "success":
            ax.set_ylim(-0.02, 1.02)
        if panel == "lam" and ax.lines:
            min_span(ax, 0.1)
    return finish(fig, axes, title)


# -- studies --------------------------------------------------------------------


def plot_percent_change(
    ax: Axes,
    changes: Mapping[str, Mapping[str, float]],
    *,
    envs: Sequence[str] | None = None,
    notes: Mapping[str, str] | None = None,
    title: str = "",
    methods: Sequence[str] = ("m-wgm", "am-wgm"),
) -> Axes:
    """Horizontal bars, `{env: {method: % change over WOGM}}`: a row per env
    (in `envs` order, default: as in `changes`), a bar per GM method with its
    value written at its end, so a −0.1 % bar beside a −70 % one still
    reads; an env without a value shows its `notes` text (default "no
    data").  Axes sharing y across panels keep the envs in line."""
    envs = list(changes if envs is None else envs)
    if not envs:
        return dress(ax, title)
    values = [[changes.get(e, {}).get(m, np.nan) for e in envs] for m in methods]
    values = np.array(values, dtype=float)
    height = 0.8 / len(methods)
    at_end = {"textcoords": "offset points", "va": "center", "fontsize": SMALL}
    at_end |= {"ha": "right", "xytext": (-3, 0)}  # a negative bar's; a positive's below
    for k, method in enumerate(methods):
        at = np.arange(len(envs)) - 0.4 + height * (k + 0.5)
        ax.barh(at, values[k], height, color=METHOD_COLORS.get(method), label=method)
        for where, v in zip(at, values[k], strict=True):
            if np.isfinite(v):
                text = f"{v:+.1f} %" if abs(v) >= 1 else f"{v:+.2f} %"
                side = {"ha": "left", "xytext": (3, 0)} if v >= 0 else {}
                ax.annotate(text, (v, where), **(at_end | side))
    found = values[np.isfinite(values)]
    low, high = min([0.0, *found]), max([0.0, *found])
    span = max(high - low, 1.0)  # 0.8 span: room for the values at the bars' ends
    ax.set_xlim(
        low - (0.8 if low < 0 else 0.05) * span,
        high + (0.8 if high > 0 else 0.05) * span,
    )
    row = blended_transform_factory(ax.transAxes, ax.transData)
    centre = {"ha": "center", "va": "center", "color": "0.35", "fontsize": SMALL}
    for i, env in enumerate(envs):
        if not np.isfinite(values[:, i]).any():
            ax.text(0.5, i, (notes or {}).get(env, "no data"), transform=row, **centre)
    ax.axvline(0, color="black", lw=0.8)
    short = [str(e).split("/")[-1].split("-v")[0] for e in envs]  # ALE/Gopher-v5
    ax.set_yticks(range(len(envs)), short)
    ax.set_ylim(len(envs) - 0.5, -0.5)  # the first env on top
    return dress(ax, title, "% change over WOGM", empty=None, grid="x")
