"""Matplotlib figures the notebooks share.  Every function returns its Figure
(and does not show it), so a notebook, a widget or a script decides what to
do with it; matplotlib only, no seaborn.

Every figure is drawn for what a student sees: JupyterLab's output area at
its default width is about 900 px and the inline backend draws 100 px per
inch, so a figure is `WIDTH` inches wide (wider ones are shrunk, and their
text with them), its text is at least `MIN_FONT` points, its layout is
matplotlib's constrained layout (nothing clipped), one legend sits under the
panels, and columns are named by `LABELS` (λ, not ``lam``).
`layout_problems(fig)` lists what breaks these rules; a panel without data
says so instead of raising.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import colors
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.ticker import MaxNLocator
from matplotlib.transforms import blended_transform_factory

WIDTH = 8.8
"""Figure width in inches: with the inline backend's 0.1 in of padding a
side, 900 px at 100 dpi, the width of JupyterLab's output area."""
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
"""One colour per GM method, the same in every notebook."""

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
    "eta_start": "η_start",
    "eta_repeat": "η_repeat",
    "method": "method",
    "body": "hidden layers",
    # what GM measures
    "update_abs_sum": "Σ|M∘u|, size of the applied update",
    "update_abs_max": "largest Σ|M∘u| per bin",
    "update_std": "rolling std of Σ|M∘u|",
    "active": "share of weights active (M = 1)",
    "active_mask": "share of weights active (M = 1)",
    "mean_momentum": "mean of M_ζ",
    "active_momentum": "share of M_ζ ≥ 0.5",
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
}
"""Column → what a figure or table calls it: the one mapping of the course."""


def label(column: object) -> str:
    """The plain name of a column (`LABELS`), else the column with spaces."""
    return LABELS.get(str(column), str(column).replace("_", " "))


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
        nrows,
        ncols,
        figsize=size,
        layout="constrained",
        squeeze=False,
        **kwargs,
    )
    flat = list(axes.flat)
    for ax in flat[n:]:
        fig.delaxes(ax)
    return fig, flat[:n]


def no_data(ax: Axes, text: str = "no data") -> None:
    """Say on `ax` that there is nothing to draw (instead of an empty frame)."""
    ax.text(
        0.5,
        0.5,
        text,
        ha="center",
        va="center",
        transform=ax.transAxes,
        color="0.35",
        fontsize=10,
        wrap=True,
    )


def legend_below(
    fig: Figure, axes: Sequence[Axes] | None = None, *, ncols: int | None = None
) -> Legend | None:
    """One legend under the panels, each label once, in as many columns as
    fit the figure's width (needs constrained layout)."""
    entries: dict[str, Any] = {}
    for ax in axes if axes is not None else fig.axes:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            if text and not text.startswith("_"):
                entries.setdefault(text, handle)
        if ax.get_legend():
            ax.get_legend().remove()
    if not entries:
        return None

    def make(n: int) -> Legend:
        return fig.legend(
            list(entries.values()),
            list(entries),
            loc="outside lower center",
            ncols=n,
            fontsize=SMALL,
            frameon=False,
        )

    if ncols:
        return make(ncols)
    renderer = getattr(fig.canvas, "get_renderer", lambda: None)()
    for n in range(len(entries), 0, -1):  # as many columns as fit the width
        legend = make(n)
        if renderer is None or n == 1:
            return legend
        if legend.get_window_extent(renderer).width <= 0.97 * fig.bbox.width:
            return legend
        legend.remove()
    return None


# -- masks ----------------------------------------------------------------------


def _array(x: object) -> np.ndarray:
    """A 2-D numpy array from a tensor or array (a vector becomes one row)."""
    a = x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)
    if a.size == 0:
        return a.reshape(0, 0)
    return a.reshape(1, -1) if a.ndim == 1 else a.reshape(a.shape[0], -1)


def heatmap(
    ax: Axes,
    values: object,
    *,
    title: str = "",
    cmap: str | colors.Colormap = "viridis",
    norm: colors.Normalize | None = None,
    colorbar: bool = True,
    label: str = "",
):
    """Draw a layer (rows = output neurons, columns = inputs) on `ax`;
    returns the colorbar (or None)."""
    a = _array(values)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("input")
    ax.set_ylabel("neuron")
    if a.size == 0:
        no_data(ax, "no weights")
        return None
    image = ax.imshow(a, cmap=cmap, norm=norm, aspect="equal", interpolation="nearest")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=5, integer=True))
    ax.tick_params(labelsize=SMALL)
    if not colorbar:
        return None
    bar = ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    bar.set_label(label, fontsize=SMALL)
    bar.ax.tick_params(labelsize=SMALL)
    return bar


def plot_mask(ax: Axes, mask: object, *, title: str | None = None) -> None:
    """A 0/1 mask (or a momentum matrix M_ζ in [0, 1]) on `ax`, titled with
    its share of active entries."""
    a = _array(mask)
    if a.size == 0:
        heatmap(ax, a, title=title or "M: no weights")
        return
    binary = np.isin(a, (0.0, 1.0)).all()
    heatmap(
        ax,
        a,
        title=title
        if title is not None
        else (f"M: {a.mean():.0%} active" if binary else f"M_ζ: mean {a.mean():.2f}"),
        cmap=MASK_CMAP if binary else "Greys",
        norm=colors.Normalize(0, 1),
        colorbar=not binary,
    )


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
    d = _array(D)
    mu = float(mu)
    fig, axes = panel_grid(3 if momentum is None else 4, height=3.0)
    if d.size == 0:
        for ax in axes:
            heatmap(ax, d)
        if title:
            fig.suptitle(title)
        return fig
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
        title=f"D − λμ\n(λ = {lam:g}, μ = {mu:.3g})",
        cmap="RdBu_r",
        norm=colors.SymLogNorm(linthresh=max(mu / 10, 1e-12), vmin=-scale, vmax=scale),
        label="≥ 0 kept, < 0 masked",
    )
    bar.set_ticks([-scale, 0, scale], labels=[f"{-scale:.2g}", "0", f"{scale:.2g}"])
    plot_mask(axes[2], M, title=f"M = H(D − λμ)\n{_array(M).mean():.0%} active")
    if momentum is not None:
        plot_mask(axes[3], momentum, title=f"M_ζ\nmean {_array(momentum).mean():.2f}")
    if title:
        fig.suptitle(title)
    return fig


# -- curves ---------------------------------------------------------------------


def _draw_curves(
    ax: Axes,
    df: pd.DataFrame,
    x: str,
    y: str,
    hue: str | None,
    smooth: int,
    styles: dict | None,
) -> None:
    """One line per value of `hue` (a single point is a dot); "no data"
    when `df` has no value of `y`."""
    if len(df) and y in df:
        groups = df.groupby(hue, sort=False) if hue else [(None, df)]
        for key, part in groups:
            part = part.dropna(subset=[y])
            if not len(part):
                continue
            values = part[y]
            if smooth > 1:
                values = values.rolling(smooth, min_periods=1).mean()
            style = dict(styles.get(key, {})) if styles else {}
            style.setdefault("color", METHOD_COLORS.get(key))
            if len(part) == 1:
                style.setdefault("marker", "o")
            name = None if key is None else label(key)
            ax.plot(part[x], values, label=name, **style)
    elif len(df):
        raise ValueError(f"no column {y!r}; the columns are {list(df.columns)}")
    if not ax.lines:
        no_data(ax, f"no data: {label(y)}")
    ax.grid(alpha=0.3)


def plot_curves(
    df: pd.DataFrame,
    x: str,
    ys: str | Sequence[str],
    hue: str | None = "method",
    *,
    logy: Sequence[str] = (),
    smooth: int = 1,
    titles: dict[str, str] | None = None,
    styles: dict | None = None,
    title: str | None = None,
    axes: Sequence[Axes] | None = None,
) -> Figure:
    """One panel per column in `ys` against `x` (four: 2 × 2), one line per
    value of `hue` (coloured by METHOD_COLORS when the values are method
    names), one legend under the panels; a panel's title is its column's
    plain name (`LABELS`).  An empty `df` draws "no data" panels.

    Args:
        logy: the columns drawn on a log scale.
        smooth: window of a rolling mean (1: none).
        titles: a panel title per column (default: `label(column)`).
        styles: matplotlib keyword arguments per hue value, e.g. {"wogm": {"ls": "--"}}.
        axes: draw into these axes instead of a new figure (legend in the last).
    """
    ys = [ys] if isinstance(ys, str) else list(ys)
    own = axes is None
    if own:
        fig, axes = panel_grid(len(ys))
    fig = axes[0].figure
    ncols = axes[0].get_subplotspec().get_gridspec().ncols if own else len(axes)
    for i, (ax, y) in enumerate(zip(axes, ys, strict=True)):
        _draw_curves(ax, df, x, y, hue, smooth, styles)
        if y in logy and ax.lines:
            ax.set_yscale("log")
        ax.set_title((titles or {}).get(y, label(y)), fontsize=10)
        if not own or i >= len(ys) - ncols:  # the bottom row
            ax.set_xlabel(label(x))
    if hue and own:
        legend_below(fig, axes)
    elif hue and any(ax.get_legend_handles_labels()[0] for ax in axes):
        axes[-1].legend(fontsize=SMALL)
    if title:
        fig.suptitle(title)
    return fig


def plot_seed_curves(
    df: pd.DataFrame,
    x: str,
    ys: str | Sequence[str],
    hue: str = "method",
    *,
    unit: str = "seed",
    bin: float | None = None,
    title: str | None = None,
    order: Sequence[str] | None = None,
) -> Figure:
    """Learning curves of a study: per value of `hue`, the IQM over the
    `unit`s (seeds) of each column in `ys` against `x`, with its 95 %
    bootstrap band (`gmrl_lite.stats.iqm_band`; `bin`: x in bins of this
    width); NaN values are left out, so tables of different rows (training
    curves and evaluations) can be stacked into one `df`."""
    from gmrl_lite.stats import iqm_band

    ys = [ys] if isinstance(ys, str) else list(ys)
    fig, axes = panel_grid(len(ys), height=3.0)
    seeds = 0
    for ax, y in zip(axes, ys, strict=True):
        if len(df) and y in df:
            band = iqm_band(df, x, y, by=hue, unit=unit, bin=bin)
            names = order or list(dict.fromkeys(df[hue].dropna()))
            for name in names:
                part = band[band[hue] == name].sort_values(x)
                if not len(part):
                    continue
                color = METHOD_COLORS.get(name)
                marker = "o" if len(part) == 1 else None
                ax.plot(part[x], part.iqm, label=name, color=color, marker=marker)
                ax.fill_between(
                    part[x], part.low, part.high, color=color, alpha=0.2, lw=0
                )
                seeds = max(seeds, int(part.n.max()))
        if not ax.lines:
            no_data(ax, f"no data: {label(y)}")
        ax.set_title(label(y), fontsize=10)
        ax.set_xlabel(label(x))
        ax.grid(alpha=0.3)
    legend_below(fig, axes)
    caption = f"IQM over {seeds} {unit}s, 95 % bootstrap band" if seeds else ""
    fig.suptitle("\n".join(t for t in (title, caption) if t) or None)
    return fig


def plot_mask_with_curves(
    mask: object,
    df: pd.DataFrame,
    *,
    x: str = "step",
    ys: Sequence[str] = ("test_loss", "mean_momentum"),
    hue: str | None = "method",
    logy: Sequence[str] = ("test_loss",),
    title: str | None = None,
) -> Figure:
    """A layer's mask beside a short training curve: what a λ/ζ widget draws."""
    fig, axes = panel_grid(1 + len(ys), height=3.0)
    plot_mask(axes[0], mask)
    plot_curves(df, x, ys, hue, logy=logy, axes=axes[1:])
    legend_below(fig, axes[1:])
    if title:
        fig.suptitle(title)
    return fig


def plot_robot_cell_training(
    episodes: object,
    optimum: int,
    *,
    reference: dict[str, float] | None = None,
    window: int = 100,
    title: str | None = None,
) -> Figure:
    """Three panels over training episodes of one robot-cell run: the share
    of successful episodes, the task time of the successful ones against the
    optimum (and `reference` task times such as the rule-based controller's),
    and the reward per episode; rolling means over `window` episodes.  A run
    without training episodes draws "no data" panels."""
    ep = pd.DataFrame(episodes)
    ep = ep[ep.phase == "train"] if "phase" in ep else ep
    roll = max(1, min(window, len(ep)))
    fig, axes = panel_grid(3, height=3.0, sharex=True)
    x = ep.episode.to_numpy() if len(ep) else np.array([])
    marker = "o" if len(ep) == 1 else None
    if len(ep):
        for column in ("success", "locked"):
            share = ep[column].astype(float).rolling(roll, min_periods=1).mean()
            axes[0].plot(x, share, label=column, marker=marker)
        ok = ep[ep.success]
        if len(ok):
            axes[1].plot(
                ok.episode,
                ok.steps.rolling(max(1, min(roll, len(ok))), min_periods=1).median(),
                label="A2C (successful episodes)",
                marker="o" if len(ok) == 1 else None,
            )
        reward = ep.reward_scara.rolling(roll, min_periods=1).mean()
        axes[2].plot(x, reward, label="_reward", marker=marker)
    axes[1].axhline(optimum, color="k", ls="--", label=f"optimum {optimum}")
    for name, value in (reference or {}).items():
        axes[1].axhline(value, color="grey", ls=":", label=f"{name} {value:g}")
    axes[0].set_ylim(-0.02, 1.02)
    for ax, what in zip(
        axes,
        ("share of episodes", "task time (steps)", "reward per episode"),
        strict=True,
    ):
        ax.set_title(what, fontsize=10)
        ax.set_xlabel("training episode")
        ax.grid(alpha=0.3)
    if not len(ep):
        for ax in axes:
            no_data(ax, "no training episode yet")
    elif not ep.success.any():
        no_data(axes[1], "no successful episode yet")
    legend_below(fig, axes)
    if title:
        fig.suptitle(title)
    return fig


LIVE_PANELS = {
    p: LABELS[p]
    for p in (
        "success",
        "update_abs_sum",
        "update_std",
        "lam",
        "active_mask",
        "mean_momentum",
    )
}
"""The panels `plot_live_runs` can draw, with their titles (the SCARA's
network; layer measurements are means over its layers)."""


def schedule_points(result: object) -> list[int]:
    """The training episodes at which a run's schedule fired (F-/U-WGM mask
    recomputations, AM-WGM λ changes): η_start + k·η_repeat up to the end."""
    config, start = result.config, result.schedule["start"]  # type: ignore[attr-defined]
    if start is None or config.method in ("wogm", "m-wgm"):
        return []
    return list(range(int(start), config.episodes + 1, config.eta_repeat))


def _live_curve(result: object, panel: str, window: int) -> pd.DataFrame:
    """One run's curve of a live panel: columns x (training episode), y."""
    empty = pd.DataFrame({"x": [], "y": []})
    ep = result.episodes  # type: ignore[attr-defined]
    ep = ep[ep.phase == "train"] if len(ep) else ep
    up = result.updates  # type: ignore[attr-defined]
    up = up[up.robot == "scara"] if len(up) else up
    if panel in ("success", "lam") and not len(ep):
        return empty
    if panel == "success":
        y = ep.success.astype(float).rolling(
            max(1, min(window, len(ep))), min_periods=1
        )
        return pd.DataFrame({"x": ep.episode, "y": y.mean()})
    if panel == "lam":
        return pd.DataFrame({"x": ep.episode, "y": ep.lam_scara})
    if panel in ("update_abs_sum", "update_std") and not len(up):
        return empty
    if panel == "update_abs_sum":
        return pd.DataFrame({"x": up.episode, "y": up.update_abs_sum})
    if panel == "update_std":
        y = up.update_abs_sum.rolling(max(2, min(window, len(up))), min_periods=2).std()
        return pd.DataFrame({"x": up.episode, "y": y})
    la = result.layers  # type: ignore[attr-defined]
    if result.config.method == "wogm" or not len(la):  # type: ignore[attr-defined]
        return empty  # WOGM has no mask
    la = la[la.robot == "scara"].groupby("episode")[panel].mean()
    return pd.DataFrame({"x": la.index, "y": la.to_numpy()})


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
    points (where F-/U-WGM recompute the mask).  A panel without data (a
    run too short to measure) says so."""
    from gmrl_lite.stats import iqm_band

    unknown = [p for p in panels if p not in LIVE_PANELS]
    if unknown:
        raise ValueError(
            f"unknown panel {unknown[0]!r}; panels are {list(LIVE_PANELS)}"
        )
    fig, axes = panel_grid(len(panels), height=3.0)
    groups = {k: v if isinstance(v, list | tuple) else [v] for k, v in results.items()}
    groups = {k: v for k, v in groups.items() if len(v)}
    methods = [runs[0].config.method for runs in groups.values()]  # type: ignore[attr-defined]
    for i, (name, runs) in enumerate(groups.items()):
        # the method's colour, unless a method runs twice: then one per label
        distinct = len(set(methods)) == len(methods)
        color = METHOD_COLORS.get(methods[i]) if distinct else f"C{i}"
        episodes = runs[0].config.episodes  # type: ignore[attr-defined]
        for ax, panel in zip(axes, panels, strict=True):
            curves = [
                _live_curve(r, panel, window).assign(seed=k) for k, r in enumerate(runs)
            ]
            df = pd.concat(curves).dropna().assign(label=name)
            if not len(df):
                continue
            marker = "o" if df.x.nunique() == 1 else None
            if len(runs) == 1:
                lw = 0.6 if panel == "update_abs_sum" else 1.5
                ax.plot(df.x, df.y, label=name, color=color, lw=lw, marker=marker)
            else:
                band = iqm_band(df, "x", "y", by="label", bin=max(1, episodes // 60))
                ax.plot(
                    band.x,
                    band.iqm,
                    label=f"{name} (IQM of {len(runs)})",
                    color=color,
                    marker=marker,
                )
                ax.fill_between(
                    band.x, band.low, band.high, color=color, alpha=0.2, lw=0
                )
            if points and len(runs) == 1 and panel in ("update_abs_sum", "lam"):
                for p in schedule_points(runs[0]):
                    ax.axvline(p, color=color, ls=":", lw=0.8)
    for ax, panel in zip(axes, panels, strict=True):
        ax.set_xlabel("training episode")
        ax.set_title(LIVE_PANELS[panel], fontsize=10)
        ax.grid(alpha=0.3)
        if not ax.lines:  # e.g. a run too short for any layer measurement
            no_data(ax, "no data: the run is too short")
        elif panel == "update_abs_sum":
            ax.set_yscale("log")
        if panel == "success":
            ax.set_ylim(-0.02, 1.02)
    legend_below(fig, axes)
    if title:
        fig.suptitle(title)
    return fig


# -- studies --------------------------------------------------------------------


def short_env(env_id: str) -> str:
    """'ALE/Gopher-v5' → 'Gopher', 'HalfCheetah-v5' → 'HalfCheetah'."""
    return str(env_id).split("/")[-1].split("-v")[0]


def _percent(v: float) -> str:
    return f"{v:+.1f} %" if abs(v) >= 1 else f"{v:+.2f} %"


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
    notes = notes or {}
    if not envs:
        no_data(ax)
        ax.set_title(title, fontsize=10)
        return ax
    y = np.arange(len(envs))
    height = 0.8 / len(methods)
    found = []
    for k, method in enumerate(methods):
        values = np.array([changes.get(e, {}).get(method, np.nan) for e in envs])
        at = y - 0.4 + height * (k + 0.5)
        ax.barh(at, values, height, color=METHOD_COLORS.get(method), label=method)
        for where, v in zip(at, values, strict=True):
            if np.isfinite(v):
                found.append(v)
                ax.annotate(
                    _percent(v),
                    (v, where),
                    xytext=(3 if v >= 0 else -3, 0),
                    textcoords="offset points",
                    ha="left" if v >= 0 else "right",
                    va="center",
                    fontsize=SMALL,
                )
    low, high = min([0.0, *found]), max([0.0, *found])
    span = max(high - low, 1.0)
    margin = 0.8 * span  # room for the values written at the bars' ends
    ax.set_xlim(
        low - (margin if low < 0 else 0.05 * span),
        high + (margin if high > 0 else 0.05 * span),
    )
    row = blended_transform_factory(ax.transAxes, ax.transData)
    for i, env in enumerate(envs):
        if not any(np.isfinite(changes.get(env, {}).get(m, np.nan)) for m in methods):
            text = notes.get(env, "no data")
            ax.text(
                0.5,
                i,
                text,
                transform=row,
                ha="center",
                va="center",
                color="0.35",
                fontsize=SMALL,
            )
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(y, [short_env(e) for e in envs])
    ax.set_ylim(len(envs) - 0.5, -0.5)  # the first env on top
    ax.set_xlabel("% change over WOGM")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    return ax


def percent_change_notes(
    rows: Sequence[Mapping[str, Any]], metric: str = "max_avg_return"
) -> dict[str, str]:
    """Why an env of a study's `rows` has no % change over WOGM: not run,
    no score, or WOGM's mean is 0 (a percentage of 0 means nothing)."""
    notes = {}
    for env in dict.fromkeys(r["env_id"] for r in rows):
        scores = [r.get(metric) for r in rows if r["env_id"] == env]
        base = [
            r.get(metric) for r in rows if r["env_id"] == env and r["method"] == "wogm"
        ]
        base = [b for b in base if b is not None and np.isfinite(b)]
        finite = [v for v in scores if v is not None and np.isfinite(v)]
        if not finite:
            notes[env] = "no score recorded"
        elif not base:
            notes[env] = "no WOGM score"
        elif np.mean(base) == 0:
            same = all(v == 0 for v in finite)
            notes[env] = "every method scored 0" if same else "WOGM scored 0"
    return notes


def iqm_table(
    table: pd.DataFrame | Sequence[Mapping[str, Any]],
    metrics: Sequence[str],
    *,
    index: str | Sequence[str] = "method",
    digits: int = 0,
) -> pd.DataFrame:
    """A study table (columns n, <metric>_iqm, <metric>_ci_low,
    <metric>_ci_high) as a student reads it: the seeds, and one column per
    metric, "IQM [low, high]", named by `LABELS`: narrow enough to fit."""
    t = pd.DataFrame(table)
    index = [index] if isinstance(index, str) else list(index)
    out = pd.DataFrame(
        index=pd.MultiIndex.from_frame(t[index])
        if len(index) > 1
        else pd.Index(t[index[0]], name=label(index[0]))
    )
    if "n" in t:
        out["seeds"] = t["n"].to_numpy()
    for m in metrics:
        cells = []
        for r in t.to_dict("records"):
            mid, lo, hi = (r.get(f"{m}_{k}") for k in ("iqm", "ci_low", "ci_high"))
            ok = all(v is not None and np.isfinite(v) for v in (mid, lo, hi))
            cells.append(
                f"{mid:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]" if ok else "–"
            )
        out[f"{label(m)}, IQM [95 % CI]"] = cells
    return out
