"""The robot-cell figures of the paper, drawn from the committed study in
`data/robot_cell/` (`python -m gmrl_lite study robot-cell`).

Every curve and bar is the interquartile mean (IQM) over seeds with a 95 %
percentile-bootstrap confidence band (`gmrl_lite.stats`): each seed is first
reduced to one value per point, so a seed with many rows does not weigh more.

Training episodes start at a random progress of the order, test episodes
empty: so task time and work pieces come from the test episodes (the paper
reports "the deployment of the agents"), rewards (a team reward) over
training and, beside them, over the test.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from gmrl_lite.cell_records import LAYER_BIN, read_table
from gmrl_lite.cell_study import DEFAULT_OUT, METHODS, setting
from gmrl_lite.envs.optimal import optimal_task_time
from gmrl_lite.plots import (
    METHOD_COLORS,
    SMALL,
    WIDTH,
    dress,
    label,
    legend_below,
    method_names,
    no_data,
    panel_grid,
    plot_band,
)
from gmrl_lite.stats import bin_edges, iqm_band

TAGS = ["key", "group", "setting", "method", "network", "lam", "seed"]
"""The run columns added to every per-run table."""
_LARGE = ("wogm 20x20x20", "m-wgm 20x20x20 λ=0.5", "m-wgm 20x20x20 λ=0.75")
NETWORK_SETTINGS = ("wogm", "m-wgm", *_LARGE)
"""The robustness comparison: the 3×20 runs beside the 2×10 WOGM and M-WGM."""
BIN = 100  # training episodes per point of a curve
CONVERGED = 0.9  # converged: the 100-episode training success rate reaches it
QUANTILES = np.linspace(0, 1, 41)  # of each seed's distribution over test episodes


@dataclass
class Study:
    """A study folder: the run summary (with a `setting` column) and every
    run's tables, read and concatenated on first use, then cached."""

    root: Path
    summary: pd.DataFrame

    def _table(self, name: str) -> pd.DataFrame:
        runs = self.root / "runs"
        parts = [read_table(runs / k, name).assign(key=k) for k in self.summary.key]
        table = pd.concat(parts, ignore_index=True)
        half = [c for c in table.columns if table[c].dtype == np.float16]
        table = table.astype(dict.fromkeys(half, "float64"))  # stored in 16 bits
        return table.merge(self.summary[TAGS], on="key", how="left")

    @cached_property
    def episodes(self) -> pd.DataFrame:
        """Every train and test episode, plus `work_pieces` = wp1 + wp2."""
        ep = self._table("episodes")
        return ep.assign(work_pieces=ep.wp1 + ep.wp2)

    @cached_property
    def updates(self) -> pd.DataFrame:
        """Per 5 training episodes (`episode`: the bin's end) and robot: mean
        and max Σ|M∘u| of the updates."""
        return self._table("updates")

    @cached_property
    def layers(self) -> pd.DataFrame:
        """Per bin of LAYER_BIN training episodes, robot and layer: active weights and neurons;
        `episode` is the bin's end (episodes done), capped at the last one."""
        la = self._table("layers")
        end = self.summary.train_episodes.max()
        return la.assign(episode=np.minimum(la.episode_bin + LAYER_BIN, end))

    @cached_property
    def optimum(self) -> int:
        """The optimal task time as the runs stored it (else computed: ~0.1 s)."""
        path = self.root / "runs" / f"{self.summary.key.iloc[0]}.json"
        stored = json.loads(path.read_text())["summary"].get("optimal_task_time")
        return int(stored) if stored is not None else optimal_task_time()


def load_study(root: str | Path = DEFAULT_OUT) -> Study:
    """The study in `root`; FileNotFoundError naming it if there is none."""
    root = Path(root)
    path = root / "summary.csv"
    if not path.is_file():
        raise FileNotFoundError(
            f"no robot-cell study at {root}: {path} is missing "
            f"(make it with `python -m gmrl_lite study robot-cell`)"
        )
    summary = pd.read_csv(path)
    summary["setting"] = summary.apply(setting, axis=1)
    return Study(root, summary)


def _style(name: str) -> dict[str, str]:
    """The method's colour (plots.METHOD_COLORS); dashed on the 3×20 network."""
    method, _, rest = name.partition(" ")
    color = "tab:purple" if "λ=0.75" in rest else METHOD_COLORS.get(method, "black")
    return {"color": color, "ls": "--" if rest else "-"}


def _plot(
    ax: Axes, band: pd.DataFrame, order: Sequence[str], x: str = "episode"
) -> Axes:
    """The IQM bands of the settings in `order` (`plots.plot_band`, styled
    by `_style`); "no data" when `band` is empty."""
    plot_band(ax, band, x=x, label_order=order, style=_style)
    return dress(ax, ax.get_title())  # the grid; "no data" when nothing was drawn


def _bars(
    ax: Axes, study: Study, df: pd.DataFrame, y: str, order: Sequence[str]
) -> pd.DataFrame:
    """Per setting: an IQM bar with its CI, each seed's mean a dot; the tick
    says n/N when only n of the setting's N runs have a value."""
    seeds = df.groupby(["setting", "seed"])[y].mean().dropna().reset_index()
    band = iqm_band(seeds.assign(all=0), "all", y).set_index("setting").reindex(order)
    runs = study.summary.setting.value_counts()
    ticks = []
    for i, (name, b) in enumerate(band.iterrows()):
        color, ls = _style(name).values()
        err = [[b.iqm - b.low], [b.high - b.iqm]]
        hatch = "//" if ls == "--" else None
        ax.bar(i, b.iqm, yerr=err, alpha=0.45, capsize=4, color=color, hatch=hatch)
        v = seeds.loc[seeds.setting == name, y]
        ax.scatter(i + np.linspace(-0.2, 0.2, len(v)), v, s=12, c="k", zorder=3)
        n, total = len(v), runs.get(name, 0)
        ticks.append(method_names(name) + ("" if n == total else f" n={n}/{total}"))
    # five or more: turned 30°, on one line each (broken lines would overlap);
    # fewer: level, broken before the network and λ
    turn = {"rotation": 30, "ha": "right"} if len(order) > 4 else {}
    if not turn:
        ticks = [
            t.replace(" 3×20", "\n3×20").replace(" λ", "\nλ").replace(" n=", "\nn=")
            for t in ticks
        ]
    ax.set_xticks(range(len(order)), ticks, fontsize=SMALL, **turn)
    ax.grid(alpha=0.3, axis="y")
    if not len(seeds):
        no_data(ax)
    return band.reset_index()


def _finish(
    fig: Figure, title: str, bands: list[pd.DataFrame], note: str = ""
) -> Figure:
    """Title, the caption 'IQM over N seeds, 95 % bootstrap CI', panel
    titles at 10 pt and one legend under the panels."""
    n = sorted(set(pd.concat([b.n for b in bands]).dropna().astype(int))) or [0]
    seeds = f"{n[0]}" if len(n) == 1 else f"{n[0]}–{n[-1]}"
    caption = f"IQM over {seeds} seeds, 95 % bootstrap CI" + (note and f"; {note}")
    fig.suptitle(f"{title}\n{caption}", fontsize=11)
    for ax in fig.axes:
        ax.title.set_fontsize(10)
    legend_below(fig)
    return fig


def _curve_and_bars(
    study: Study, settings: Sequence[str], y: str, title: str, note: str = ""
) -> Figure:
    """Left: rewards over training, or else the per-seed distribution over
    the test episodes (quantiles); right: the mean per seed over the test."""
    ep = study.episodes[study.episodes.setting.isin(settings)]
    ep = ep[ep.success.astype(bool)] if y == "steps" else ep  # task time: successful
    test = ep[ep.phase == "test"]
    fig, (ax, bx) = panel_grid(2, height=4.2, width_ratios=(3, 2))
    if y == "reward_scara":
        x, curve = "episode", iqm_band(ep[ep.phase == "train"], "episode", y, bin=BIN)
        ax.set(title="over training", xlabel="training episode")
        note = "training episodes start at random progress, test episodes empty"
    else:
        q = test.groupby(["setting", "seed"])[y].quantile(QUANTILES)
        x, q = "q", q.rename_axis(["setting", "seed", "q"]).reset_index()
        curve = iqm_band(q, x, y)
        ax.set(title="over the test episodes: quantiles per seed")
        ax.set_xlabel("share of a seed's test episodes with a smaller value")
    _plot(ax, curve, settings, x)
    bars = _bars(bx, study, test, y, settings)
    tests = study.summary.test_episodes.max()
    what = label("task_time" if y == "steps" else y)  # steps of successful episodes
    bx.set(title=f"mean per seed, {tests} test episodes", ylabel=what)
    ax.set_ylabel(what)
    for a in (ax, bx) if y == "steps" else ():
        a.axhline(study.optimum, c="k", ls=":", label=f"optimum ({study.optimum})")
    return _finish(fig, title, [curve, bars], note)


def fig_gradients(study: Study, methods: Sequence[str] = METHODS) -> Figure:
    """Paper Fig. "Gradients propagating through the network": Σ|M∘u| of
    the applied update per backward pass, both robots' networks; the mean,
    and the max per bin (F-/U-WGM spike at their mask recomputations)."""
    up = study.updates[study.updates.setting.isin(methods)]
    mean = iqm_band(up, "episode", "update_abs_sum", bin=BIN)
    peak = up.assign(episode=bin_edges(up.episode, BIN))
    peak = peak.groupby(["setting", "seed", "episode"]).update_abs_max.max()
    peak = iqm_band(peak.reset_index(), "episode", "update_abs_max")
    fig, axes = panel_grid(2, height=4.2)
    for ax, band, what in zip(axes, (mean, peak), ("mean", "max"), strict=True):
        _plot(ax, band, methods)
        ax.set(title=f"{what} per {BIN} episodes", xlabel="training episode")
        ax.set_ylabel("Σ|M∘u| per backward pass")
    axes[1].set_yscale("log")
    note = "F-/U-WGM recompute masks at first success + k·1000 episodes"
    title = "Gradients propagating through the network (2×10)"
    return _finish(fig, title, [mean, peak], note)


def fig_active_neurons(study: Study, methods: Sequence[str] = METHODS) -> Figure:
    """Paper Fig. "Active neurons in back-prop": share of the neurons (rows
    of a weight matrix) with any active weight, over training and per layer."""
    la = study.layers[study.layers.setting.isin(methods)]
    la = la[la.layer.astype(str).str.endswith(".weight")]
    names = la.layer.astype(str).str.removesuffix(".weight")
    order = sorted(set(names), key=lambda n: (n.split(".")[0] != "body", n))
    la = la.assign(pct=100 * la.active_neuron_share, position=names.map(order.index))
    curve = iqm_band(la, "episode", "pct", bin=BIN)
    per_layer = iqm_band(la, "position", "pct")
    fig, (ax, bx) = panel_grid(2, height=4.2)
    _plot(ax, curve, methods)
    _plot(bx, per_layer, methods, "position")
    ax.set(title="mean over weight layers", xlabel="training episode")
    bx.set(title="per layer, mean over training", xlabel="layer")
    bx.set_xticks(range(len(order)), order, rotation=30, ha="right", fontsize=SMALL)
    for a in (ax, bx):
        a.set_ylabel("active neurons (%)")
    title = "Active neurons in back-propagation (2×10)"
    return _finish(fig, title, [curve, per_layer])


def fig_rewards_by_network(study: Study) -> Figure:
    """Paper Fig. "Rewards collected by the agents of different network sizes"."""
    title = "Rewards by network size (2×10 vs 3×20)"
    return _curve_and_bars(study, NETWORK_SETTINGS, "reward_scara", title)


def fig_outputs_by_network(study: Study) -> Figure:
    """Paper Fig. "Output by different NN sizes", told by the seeds (`_outcomes`)."""
    title = "Whole orders delivered, by network size (2×10 vs 3×20)"
    return _outcomes(study, NETWORK_SETTINGS, title)


def fig_active_gradients_by_network(study: Study) -> Figure:
    """Paper Fig. "Comparison of active gradient percentage by network size":
    the share of weights with M = 1, and the mean of M_ζ (the share of the
    update M-WGM lets through), over weight layers; WOGM has 100 % always."""
    settings = [s for s in NETWORK_SETTINGS if not s.startswith("wogm")]
    la = study.layers[study.layers.setting.isin(settings)]
    la = la[la.layer.astype(str).str.endswith(".weight")]
    fig, axes = panel_grid(2, height=4.2)
    bands = []
    cols = {"active_mask": "M = 1", "mean_momentum": "$M_\\zeta$"}
    for ax, (col, what) in zip(axes, cols.items(), strict=True):
        band = iqm_band(la.assign(pct=100 * la[col]), "episode", "pct", bin=BIN)
        _plot(ax, band, settings)
        ax.set(title=f"mean of {what} over weight layers", xlabel="training episode")
        ax.set_ylabel("active weights (%)")
        bands.append(band)
    title = "Active gradient percentage by network size"
    return _finish(fig, title, bands, "WOGM: 100 %")


def fig_rewards_per_method(study: Study) -> Figure:
    """Paper Fig. "Rewards collected by each algorithm" (2×10)."""
    title = "Rewards per method (2×10)"
    return _curve_and_bars(study, METHODS, "reward_scara", title)


def fig_convergence(study: Study) -> Figure:
    """Paper Fig. "Convergence speed of algorithms": the 100-episode rolling
    training success rate, and the episode each seed converged at; a seed
    that never converged is a red x, counted as episodes + 1 (as table.csv)."""
    tr = study.episodes[study.episodes.setting.isin(METHODS)]
    tr = tr[tr.phase == "train"].sort_values(["key", "episode"])
    win = tr.success.astype(float).groupby(tr.key).rolling(100, min_periods=100).mean()
    tr = tr.assign(rate=win.reset_index(level=0, drop=True))
    curve = iqm_band(tr[tr.episode % (BIN // 2) == 0], "episode", "rate")
    fig, (ax, bx) = panel_grid(2, height=4.2, width_ratios=(3, 2))
    _plot(ax, curve, METHODS)
    ax.axhline(CONVERGED, c="k", ls=":", label=f"converged ({CONVERGED:g})")
    ax.set(title="over the last 100 training episodes", xlabel="training episode")
    ax.set_ylabel("success rate")
    return _finish(fig, "Convergence speed (2×10)", [curve, _converged(bx, study)])


def _converged(ax: Axes, study: Study, order: Sequence[str] = METHODS) -> pd.DataFrame:
    """The episode each seed converged at (`_bars`); a seed that never
    converged is a red x, counted as episodes + 1 (as table.csv)."""
    s = study.summary[study.summary.setting.isin(order)]
    limit = int(s.train_episodes.max())
    s = s.assign(converged=s.train_converged_episode.fillna(limit + 1))
    bars = _bars(ax, study, s, "converged", order)
    never = s[s.train_converged_episode.isna()]
    at = [list(order).index(m) for m in never.setting]
    label = f"never converged: {len(never)} runs (counted as {limit + 1})"
    ax.scatter(at, never.converged, marker="x", s=50, c="red", zorder=4, label=label)
    ax.set(title="episode of convergence per seed", ylabel="training episode")
    return bars


OUTCOMES = {"≥ 95 %": "0.3", "5–95 %": "0.6", "< 5 % (one piece type)": "0.85"}
"""A seed's share of test episodes delivering the whole order (20 + 20 pieces)."""


def _outcomes(study: Study, order: Sequence[str], title: str) -> Figure:
    """Work pieces, told by the seeds (their IQM sits at the ceiling of 40):
    left, each setting's seeds by their share of test episodes that deliver
    all 40 pieces (< 5 %: stuck at one piece type, ~20); right, the episode
    each seed converged at."""
    test = study.episodes[study.episodes.phase == "test"]
    share = test[test.setting.isin(order)].groupby(["setting", "key"]).success.mean()
    bins = pd.cut(share, [0, 0.05, 0.95, 2], right=False, labels=list(OUTCOMES)[::-1])
    counts = pd.crosstab(share.index.get_level_values(0), bins)
    counts = counts.reindex(index=order, columns=list(OUTCOMES), fill_value=0)
    fig, (ax, bx) = panel_grid(2, height=5.0)
    for k, (name, color) in enumerate(OUTCOMES.items()):
        at = np.arange(len(order)) + 0.27 * (k - 1)
        bar = ax.barh(at, counts[name], 0.27, color=color, label=name)
        ax.bar_label(bar, padding=2, fontsize=SMALL)
    short = [method_names(n).replace(" λ", "\nλ") for n in order]
    ax.set_yticks(range(len(order)), short, fontsize=SMALL)
    top = 1.12 * max(1, counts.to_numpy().max())
    ax.set(xlabel="seeds", xlim=(0, top), ylim=(len(order) - 0.5, -0.5))
    ax.set_title("seeds by share of test episodes\nthat deliver all 40 pieces")
    if not len(share):
        no_data(ax)
    bars = _converged(bx, study, order)
    return _finish(fig, title, [bars], "test episodes start empty")


def fig_task_time(study: Study) -> Figure:
    """Paper Fig. "Steps taken to complete the given target": task time of
    the successful test episodes, against the optimum."""
    title = "Task time of the successful test episodes (2×10)"
    note = "seeds with no successful test episode have no task time (n/N)"
    return _curve_and_bars(study, METHODS, "steps", title, note)


def fig_work_pieces(study: Study) -> Figure:
    """Paper Fig. "Work-pieces completed in each episode", told by the seeds
    (`_outcomes`): the IQM is 40 for every method."""
    return _outcomes(study, METHODS, "Whole orders delivered per method (2×10)")


def fig_spikes(
    study: Study,
    methods: Sequence[str] = ("wogm", "f-wgm", "u-wgm"),
    before: int = 100,
    after: int = 100,
    eta_repeat: int = 1000,
) -> Figure:
    """The spikes, aligned: Σ|M∘u| (max per episode) around each mask
    recomputation after the first (the first success from an empty start
    + k·η_repeat, k ≥ 1: where the schedule of F-/U-WGM puts them),
    relative to the median of the `before` episodes up to it.  Each seed's
    points fall at other episodes, so only aligning them shows the spikes;
    WOGM at the same points is the control."""
    rows = []
    summary = study.summary[study.summary.setting.isin(methods)]
    up = study.updates.groupby(["key", "episode"]).update_abs_max.max()
    typical = study.updates.groupby(["key", "episode"]).update_abs_sum.mean()
    for run in summary.itertuples():
        if pd.isna(run.first_empty_start_success):
            continue
        peak, base = up.loc[run.key], typical.loc[run.key]
        point = int(run.first_empty_start_success) + eta_repeat
        while point + after <= run.train_episodes:
            ref = base.loc[point - before : point - 1].median()
            window = peak.loc[point - before : point + after]
            rows += [
                (run.setting, run.seed, e - point, v / ref)
                for e, v in window.items()
                if ref > 0
            ]
            point += eta_repeat
    d = pd.DataFrame(rows, columns=["setting", "seed", "offset", "ratio"])
    band = iqm_band(d, "offset", "ratio", bin=5)
    fig, ax = plt.subplots(figsize=(WIDTH, 3.6), layout="constrained")
    _plot(ax, band, methods, "offset")
    ax.axvline(0, c="k", ls=":", lw=0.8)
    ax.set(
        xlabel="training episodes from a mask recomputation",
        ylabel="Σ|M∘u| (max) / median before",
        title="aligned at the recomputations",
    )
    note = "5-episode bins; WOGM: the same episodes, no mask"
    return _finish(fig, "Gradient spikes at mask recomputations (2×10)", [band], note)


PAPER_FIGURES: dict[str, Callable[[Study], Figure]] = {
    "gradients": fig_gradients,
    "active_neurons": fig_active_neurons,
    "rewards_by_network": fig_rewards_by_network,
    "outputs_by_network": fig_outputs_by_network,
    "active_gradients_by_network": fig_active_gradients_by_network,
    "rewards_per_method": fig_rewards_per_method,
    "convergence": fig_convergence,
    "task_time": fig_task_time,
    "work_pieces": fig_work_pieces,
}
"""The paper's nine robot-cell figures, in its order."""
