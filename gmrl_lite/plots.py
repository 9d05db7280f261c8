"""Matplotlib figures the notebooks share.  Every function returns its Figure
(and does not show it), so a notebook, a widget or a script decides what to
do with it; matplotlib only, no seaborn."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import colors
from matplotlib.axes import Axes
from matplotlib.figure import Figure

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


def _array(x: object) -> np.ndarray:
    """A 2-D numpy array from a tensor or array (a vector becomes one row)."""
    a = x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)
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
    image = ax.imshow(a, cmap=cmap, norm=norm, aspect="equal", interpolation="nearest")
    ax.set_title(title)
    ax.set_xlabel("input")
    ax.set_ylabel("neuron")
    ax.set_xticks(range(a.shape[1]))
    ax.set_yticks(range(a.shape[0]))
    ax.tick_params(labelsize=6)
    if not colorbar:
        return None
    bar = ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    bar.set_label(label)
    return bar


def plot_mask(ax: Axes, mask: object, *, title: str | None = None) -> None:
    """A 0/1 mask (or a momentum matrix M_ζ in [0, 1]) on `ax`, titled with
    its share of active entries."""
    a = _array(mask)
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
    panels = 3 if momentum is None else 4
    fig, axes = plt.subplots(
        1, panels, figsize=(3.6 * panels, 3.6), layout="constrained"
    )
    positive = d[d > 0]
    low = positive.min() if positive.size else 1e-12
    bar = heatmap(
        axes[0],
        np.maximum(d, low),
        title="D = |u / W|  (bar: — μ, -- λμ)",
        norm=colors.LogNorm(low, max(d.max(), low * 10)),
        label="D (log)",
    )
    for value, style in ((mu, "-"), (lam * mu, "--")):
        if value > 0:
            bar.ax.axhline(value, color="red", ls=style, lw=1.5)
    margin = d - lam * mu
    scale = max(float(np.abs(margin).max()), 1e-12)
    heatmap(
        axes[1],
        margin,
        title=f"D − λμ   (λ = {lam:g}, μ = {mu:.3g})",
        cmap="RdBu_r",
        norm=colors.SymLogNorm(linthresh=max(mu / 10, 1e-12), vmin=-scale, vmax=scale),
        label="≥ 0 kept, < 0 masked",
    )
    plot_mask(axes[2], M, title=f"M = H(D − λμ): {_array(M).mean():.0%} active")
    if momentum is not None:
        plot_mask(axes[3], momentum, title=f"M_ζ: mean {_array(momentum).mean():.2f}")
    if title:
        fig.suptitle(title)
    return fig


def _draw_curves(
    ax: Axes,
    df: pd.DataFrame,
    x: str,
    y: str,
    hue: str | None,
    smooth: int,
    styles: dict | None,
) -> None:
    groups = df.groupby(hue, sort=False) if hue else [(None, df)]
    for key, part in groups:
        values = part[y]
        if smooth > 1:
            values = values.rolling(smooth, min_periods=1).mean()
        style = dict(styles.get(key, {})) if styles else {}
        style.setdefault("color", METHOD_COLORS.get(key))
        ax.plot(part[x], values, label=key, **style)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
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
    """One panel per column in `ys` against `x`, one line per value of `hue`
    (coloured by METHOD_COLORS when the values are method names).

    Args:
        logy: the columns drawn on a log scale.
        smooth: window of a rolling mean (1: none).
        titles: a panel title per column (default: the column name).
        styles: matplotlib keyword arguments per hue value, e.g. {"wogm": {"ls": "--"}}.
        axes: draw into these axes instead of a new figure.
    """
    ys = [ys] if isinstance(ys, str) else list(ys)
    if axes is None:
        fig, axes = plt.subplots(
            1,
            len(ys),
            figsize=(4.2 * len(ys), 3.2),
            layout="constrained",
            squeeze=False,
        )
        axes = axes[0]
    fig = axes[0].figure
    for ax, y in zip(axes, ys, strict=True):
        _draw_curves(ax, df, x, y, hue, smooth, styles)
        if y in logy:
            ax.set_yscale("log")
        ax.set_title((titles or {}).get(y, y))
    if hue:
        axes[-1].legend(fontsize=8)
    if title:
        fig.suptitle(title)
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
    fig, axes = plt.subplots(
        1, 1 + len(ys), figsize=(3.8 * (1 + len(ys)), 3.2), layout="constrained"
    )
    plot_mask(axes[0], mask)
    plot_curves(df, x, ys, hue, logy=logy, axes=axes[1:])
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
    and the reward per episode; rolling means over `window` episodes."""
    ep = pd.DataFrame(episodes)
    ep = ep[ep.phase == "train"] if "phase" in ep else ep
    roll = max(1, min(window, len(ep)))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.4))
    x = ep.episode.to_numpy()
    axes[0].plot(
        x, ep.success.astype(float).rolling(roll, min_periods=1).mean(), label="success"
    )
    axes[0].plot(
        x, ep.locked.astype(float).rolling(roll, min_periods=1).mean(), label="locked"
    )
    axes[0].set(
        title="share of episodes", xlabel="training episode", ylim=(-0.02, 1.02)
    )
    axes[0].legend()
    ok = ep[ep.success]
    if len(ok):
        axes[1].plot(
            ok.episode,
            ok.steps.rolling(max(1, min(roll, len(ok))), min_periods=1).median(),
            label="A2C (successful episodes)",
        )
    axes[1].axhline(optimum, color="k", ls="--", label=f"optimum {optimum}")
    for name, value in (reference or {}).items():
        axes[1].axhline(value, color="grey", ls=":", label=f"{name} {value:g}")
    axes[1].set(title="task time (steps)", xlabel="training episode")
    axes[1].legend(fontsize=8)
    axes[2].plot(x, ep.reward_scara.rolling(roll, min_periods=1).mean())
    axes[2].set(title="reward per episode", xlabel="training episode")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


LIVE_PANELS = {
    "success": "share of successful training episodes",
    "update_abs_sum": "Σ|M∘u| per update (SCARA)",
    "update_std": "rolling std of Σ|M∘u| (SCARA)",
    "lam": "λ (SCARA)",
    "active_mask": "active weights (share, mean over layers)",
    "mean_momentum": "mean of M_ζ (mean over layers)",
}
"""The panels `plot_live_runs` can draw, with their axis labels."""


def schedule_points(result: object) -> list[int]:
    """The training episodes at which a run's schedule fired (F-/U-WGM mask
    recomputations, AM-WGM λ changes): η_start + k·η_repeat up to the end."""
    config, start = result.config, result.schedule["start"]  # type: ignore[attr-defined]
    if start is None or config.method in ("wogm", "m-wgm"):
        return []
    return list(range(int(start), config.episodes + 1, config.eta_repeat))


def _live_curve(result: object, panel: str, window: int) -> pd.DataFrame:
    """One run's curve of a live panel: columns x (training episode), y."""
    ep = result.episodes  # type: ignore[attr-defined]
    ep = ep[ep.phase == "train"]
    up = result.updates  # type: ignore[attr-defined]
    up = up[up.robot == "scara"]
    if panel == "success":
        y = ep.success.astype(float).rolling(
            max(1, min(window, len(ep))), min_periods=1
        )
        return pd.DataFrame({"x": ep.episode, "y": y.mean()})
    if panel == "lam":
        return pd.DataFrame({"x": ep.episode, "y": ep.lam_scara})
    if panel == "update_abs_sum":
        return pd.DataFrame({"x": up.episode, "y": up.update_abs_sum})
    if panel == "update_std":
        y = up.update_abs_sum.rolling(max(2, min(window, len(up))), min_periods=2).std()
        return pd.DataFrame({"x": up.episode, "y": y})
    la = result.layers  # type: ignore[attr-defined]
    if result.config.method == "wogm" or not len(la):  # type: ignore[attr-defined]
        return pd.DataFrame({"x": [], "y": []})  # WOGM has no mask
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
    points (where F-/U-WGM recompute the mask)."""
    from gmrl_lite.stats import iqm_band

    unknown = [p for p in panels if p not in LIVE_PANELS]
    if unknown:
        raise ValueError(
            f"unknown panel {unknown[0]!r}; panels are {list(LIVE_PANELS)}"
        )
    fig, axes = plt.subplots(
        1, len(panels), figsize=(4.6 * len(panels), 3.3), squeeze=False
    )
    groups = {k: v if isinstance(v, list | tuple) else [v] for k, v in results.items()}
    methods = [runs[0].config.method for runs in groups.values()]  # type: ignore[attr-defined]
    for i, (label, runs) in enumerate(groups.items()):
        # the method's colour, unless a method runs twice: then one per label
        distinct = len(set(methods)) == len(methods)
        color = METHOD_COLORS.get(methods[i]) if distinct else f"C{i}"
        episodes = runs[0].config.episodes  # type: ignore[attr-defined]
        for ax, panel in zip(axes[0], panels, strict=True):
            curves = [
                _live_curve(r, panel, window).assign(seed=k) for k, r in enumerate(runs)
            ]
            df = pd.concat(curves).dropna().assign(label=label)
            if not len(df):
                continue
            if len(runs) == 1:
                lw = 0.6 if panel == "update_abs_sum" else 1.5
                ax.plot(df.x, df.y, label=label, color=color, lw=lw)
            else:
                band = iqm_band(df, "x", "y", by="label", bin=max(1, episodes // 60))
                ax.plot(
                    band.x, band.iqm, label=f"{label} (IQM of {len(runs)})", color=color
                )
                ax.fill_between(
                    band.x, band.low, band.high, color=color, alpha=0.2, lw=0
                )
            if points and len(runs) == 1 and panel in ("update_abs_sum", "lam"):
                for p in schedule_points(runs[0]):
                    ax.axvline(p, color=color, ls=":", lw=0.8)
    for ax, panel in zip(axes[0], panels, strict=True):
        ax.set(xlabel="training episode", ylabel=LIVE_PANELS[panel])
        if not ax.lines:  # e.g. a run too short for any layer measurement
            ax.text(
                0.5,
                0.5,
                "no data: the run is too short",
                ha="center",
                va="center",
                transform=ax.transAxes,
                color="0.4",
            )
        elif panel == "update_abs_sum":
            ax.set_yscale("log")
        if panel == "success":
            ax.set_ylim(-0.02, 1.02)
    axes[0][0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
