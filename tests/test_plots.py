"""The shared figures as a student reads them (gmrl_lite.plots, and the
plotting code of figures.py and results.py): plain names instead of column
names, text of at least 9 pt at JupyterLab's width, nothing clipped or
overlapping, and a "no data" panel, not an exception, for a run with zero
or one update or episode."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from figure_checks import layout_problems
from matplotlib.figure import Figure

from gmrl_lite import figures, plots, results
from gmrl_lite.cell_study import METHODS, setting
from gmrl_lite.figures import NETWORK_SETTINGS, PAPER_FIGURES, Study
from gmrl_lite.plots import LABELS, WIDTH, label, legend_below, method_names


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def texts(fig: Figure) -> list[str]:
    """Every text a figure holds (titles, labels, notes, legends); a note
    wrapped to its panel's width reads as one line."""
    found = fig.findobj(matplotlib.text.Text)
    return [" ".join(t.get_text().split("\n")) for t in found if t.get_text()]


def says_no_data(fig: Figure) -> bool:
    return any(t.startswith("no ") for t in texts(fig))


def readable(fig: Figure) -> Figure:
    """Assert what a student sees: nothing under 9 pt, clipped or overlapping."""
    assert fig.get_figwidth() <= WIDTH + 1e-9
    problems = layout_problems(fig)
    assert not problems, problems
    return fig


# -- the checker itself ------------------------------------------------------------


def test_layout_problems_finds_small_clipped_and_overlapping_text():
    fig, ax = plt.subplots(figsize=(4, 3), layout="constrained")
    ax.set_title("fine")
    assert layout_problems(fig) == []
    ax.text(0.5, 0.5, "tiny", fontsize=6, transform=ax.transAxes)
    ax.text(0.5, 0.5, "on top", fontsize=12, transform=ax.transAxes)
    fig.text(0.99, 0.5, "off the edge of the figure", fontsize=12)
    problems = " | ".join(layout_problems(fig))
    assert "'tiny': 6.0 pt" in problems
    assert "'off the edge of the figure': outside the figure" in problems
    assert "'tiny' overlaps 'on top'" in problems


def test_a_figure_wider_than_the_output_area_shrinks_its_text():
    fig, ax = plt.subplots(figsize=(18, 3), layout="constrained")  # shown at half
    ax.set_title("ten points", fontsize=10)
    assert any(p.startswith("'ten points': 5.0 pt") for p in layout_problems(fig))


def test_a_legend_over_the_bars_is_found():
    fig, ax = plt.subplots(figsize=(4, 3), layout="constrained")
    ax.bar([0, 1, 2], [5, 5, 5], label="bars")
    ax.legend(loc="center")
    assert any("covers the data" in p for p in layout_problems(fig))


# -- names ------------------------------------------------------------------------


def test_labels_name_the_gm_hyperparameters_in_greek():
    assert [label(c) for c in ("lam", "zeta", "eta_repeat", "alpha")] == [
        "λ",
        "ζ",
        r"$\eta_\mathrm{repeat}$",
        "α",
    ]
    assert label("test_loss") == "test loss" == LABELS["test_loss"]
    assert label("some_new_column") == "some new column"


def test_methods_come_in_the_papers_order_each_once_others_last():
    given = ["am-wgm", "sb3", "wogm", "m-wgm", "wogm", "f-wgm", "ours"]
    assert plots.paper_order(given) == [
        "wogm",
        "f-wgm",
        "m-wgm",
        "am-wgm",
        "sb3",
        "ours",
    ]
    assert plots.paper_order(pd.Series(["u-wgm", "wogm"])) == ["wogm", "u-wgm"]
    assert plots.paper_order([]) == []


def test_method_ids_read_as_the_paper_writes_them():
    assert (
        method_names("m-wgm lr=0.001 vs wogm, am-wgm")
        == "M-WGM lr=0.001 vs WOGM, AM-WGM"
    )
    assert method_names("swogm m-wgm2") == "swogm m-wgm2"  # only whole ids
    assert method_names("m-wgm 20x20x20 λ=0.5") == "M-WGM 3×20 λ=0.5"
    assert method_names("wogm 10x10, 10x20") == "WOGM 2×10, 10x20"  # equal layers only
    fig, ax = plt.subplots(layout="constrained")
    ax.plot([0, 1], label="f-wgm")
    legend = legend_below(fig)
    assert [t.get_text() for t in legend.get_texts()] == ["F-WGM"]


def curves_frame(steps: int = 30) -> pd.DataFrame:
    rows = [
        {
            "method": m,
            "step": s,
            "test_loss": 1 / (s + 1),
            "update_abs_sum": 10.0 - k,
            "active": 1.0 if m == "wogm" else 0.5,
            "mean_momentum": 1.0 - s / 100,
        }
        for k, m in enumerate(("wogm", "f-wgm", "u-wgm", "m-wgm"))
        for s in range(steps)
    ]
    return pd.DataFrame(rows)


def test_the_four_panel_comparison_reads_at_jupyterlab_width():
    ys = ["test_loss", "update_abs_sum", "active", "mean_momentum"]
    fig = readable(
        plots.plot_curves(curves_frame(), "step", ys, logy=["test_loss"], title="t")
    )
    axes = fig.get_axes()
    assert [ax.get_title() for ax in axes] == [label(y) for y in ys]
    assert "test_loss" not in texts(fig) and "update_abs_sum" not in texts(fig)
    assert axes[0].get_subplotspec().get_gridspec().get_geometry() == (2, 2)
    assert axes[-1].get_xlabel() == "optimizer step"
    # one legend, under the panels, with every method, at 9 pt or more
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        "WOGM",
        "F-WGM",
        "U-WGM",
        "M-WGM",
    ]
    assert all(t.get_fontsize() >= 9 for t in legend.get_texts())
    assert not any(ax.get_legend() for ax in axes)


def test_heatmap_axes_are_named_in_greek():
    table = pd.DataFrame(
        [[1.0, 2.0], [3.0, 4.0]],
        index=pd.Index([0.9, 0.99], name="zeta"),
        columns=pd.Index([0.25, 0.5], name="lam"),
    )
    fig = readable(results.plot_table(table, title="converged episode"))
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("λ", "ζ")
    cells = [t for t in ax.texts if t.get_text() in {"1", "2", "3", "4"}]
    assert len(cells) == 4 and all(t.get_fontsize() >= 9 for t in cells)


def test_a_wide_heatmap_is_kept_within_the_width():
    table = pd.DataFrame(
        np.arange(24.0).reshape(2, 12),
        index=pd.Index([250, 1000], name="eta_repeat"),
        columns=pd.Index(np.round(np.linspace(0.1, 1.2, 12), 2), name="lam"),
    )
    fig = readable(results.plot_table(table))
    assert fig.axes[0].get_ylabel() == r"$\eta_\mathrm{repeat}$"


# -- plots.py: zero and one row ---------------------------------------------------------


@pytest.mark.parametrize("rows", [0, 1])
def test_plot_curves_with_no_or_one_step(rows):
    df = curves_frame(rows) if rows else pd.DataFrame()
    fig = readable(plots.plot_curves(df, "step", ["test_loss", "active"]))
    if rows:
        assert all(ax.lines for ax in fig.axes)  # one dot per method
        assert {line.get_marker() for line in fig.axes[0].lines} == {"o"}
    else:
        assert says_no_data(fig)
        assert "no data: test loss" in texts(fig)


def test_plot_curves_names_a_missing_column():
    with pytest.raises(ValueError, match="no column 'nope'"):
        plots.plot_curves(curves_frame(3), "step", ["nope"])


def test_plot_curves_into_given_axes_keeps_its_legend_there():
    fig, axes = plt.subplots(1, 2)
    plots.plot_curves(curves_frame(3), "step", ["test_loss", "active"], axes=axes)
    assert axes[-1].get_legend() is not None and not fig.legends


@pytest.mark.parametrize("rows", [0, 1])
def test_plot_curves_over_seeds_with_no_or_one_point(rows):
    df = pd.DataFrame(
        {"method": ["wogm"] * rows, "seed": [0] * rows, "global_step": [256] * rows}
    ).assign(avg_return=[20.0] * rows)
    fig = readable(plots.plot_curves(df, "global_step", ["avg_return"], unit="seed"))
    if rows:
        assert fig.axes[0].lines and "IQM over 1 seeds" in fig.get_suptitle()
    else:
        assert says_no_data(fig)


def test_plot_curves_draws_the_iqm_over_seeds_with_a_band():
    df = pd.DataFrame(
        [
            {"method": m, "seed": s, "global_step": x, "eval_return": x * (s + 1)}
            for m in ("wogm", "m-wgm")
            for s in range(5)
            for x in (1, 2, 3)
        ]
    )
    fig = readable(plots.plot_curves(df, "global_step", "eval_return", unit="seed"))
    (ax,) = fig.axes
    assert [line.get_label() for line in ax.lines] == ["wogm", "m-wgm"]
    assert len(ax.collections) == 2  # the bands
    assert np.allclose(ax.lines[0].get_ydata(), [3, 6, 9])  # IQM of 1..5 × x
    assert ax.get_title() == "evaluation return"
    assert "IQM over 5 seeds, 95 % bootstrap band" in fig.get_suptitle()


@pytest.mark.parametrize("size", [0, 1])
def test_mask_figures_with_no_or_one_weight(size):
    d = np.full((size, size), 0.5)
    fig = plots.plot_mask_anatomy(d, 0.5, d >= 0.5, 0.5, momentum=d)
    readable(fig)
    assert says_no_data(fig) == (size == 0)
    fig = plots.plot_mask_with_curves(d, pd.DataFrame(), title="t")
    readable(fig)
    assert says_no_data(fig)


def test_mask_anatomy_of_a_layer_that_never_moved():
    zeros = np.zeros((4, 3))  # u = 0: no update yet, D = 0 and μ = 0
    readable(plots.plot_mask_anatomy(zeros, 0.0, np.ones((4, 3)), 0.5))


def episodes_frame(n: int) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "phase": ["train"] * n,
            "episode": np.arange(1, n + 1),
            "success": [True] * n,
            "locked": [False] * n,
            "steps": [90] * n,
            "reward_scara": [100.0] * n,
            "lam_scara": [0.5] * n,
        }
    )


@pytest.mark.parametrize("n", [0, 1])
def test_robot_cell_training_with_no_or_one_episode(n):
    fig = readable(
        plots.plot_robot_cell_training(
            episodes_frame(n), 83, reference={"rule-based": 95}, title="t"
        )
    )
    assert says_no_data(fig) == (n == 0)
    assert [ax.get_title() for ax in fig.axes] == [
        "share of episodes",
        "task time (steps)",
        "reward per episode",
    ]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "optimum 83" in labels and "rule-based 95" in labels


def test_robot_cell_training_with_no_success_says_so():
    fig = readable(
        plots.plot_robot_cell_training(episodes_frame(5).assign(success=False), 83)
    )
    assert "no successful episode yet" in texts(fig)


def live_run(n: int, method: str = "f-wgm") -> SimpleNamespace:
    """A RunResult's tables for a run of n training episodes (one update and
    one layer measurement per episode)."""
    updates = pd.DataFrame(
        {"robot": ["scara"] * n, "episode": np.arange(1, n + 1), "update_abs_sum": 1.0}
    )
    layers = pd.DataFrame(
        {
            "robot": ["scara"] * n,
            "episode": np.arange(1, n + 1),
            "update": np.arange(n),
            "active_mask": 0.5,
            "mean_momentum": 0.7,
        }
    )
    config = SimpleNamespace(method=method, episodes=n, eta_repeat=10)
    return SimpleNamespace(
        config=config,
        episodes=episodes_frame(n),
        updates=updates,
        layers=layers,
        schedule={"start": None},
    )


@pytest.mark.parametrize("n", [0, 1])
def test_live_runs_with_no_or_one_episode(n):
    panels = ("success", "update_abs_sum", "update_std", "lam", "mean_momentum")
    runs = {"wogm": live_run(n, "wogm"), "f-wgm": live_run(n)}
    fig = readable(plots.plot_live_runs(runs, panels))
    assert says_no_data(fig)  # no std of one update; WOGM has no M_ζ
    assert [ax.get_title() for ax in fig.axes] == [plots.LIVE_PANELS[p] for p in panels]
    seeds = readable(plots.plot_live_runs({"f-wgm": [live_run(n), live_run(n)]}))
    assert says_no_data(seeds) == (n == 0)


def test_live_runs_reject_an_unknown_panel():
    with pytest.raises(ValueError, match="unknown panel 'nope'"):
        plots.plot_live_runs({"a": live_run(3)}, ("nope",))


# -- percent change bars and study tables ------------------------------------------------


def test_percent_change_writes_each_value_and_notes_a_missing_env():
    fig, axes = plots.panel_grid(2, sharey=True)
    changes = {"Ant-v5": {"m-wgm": -70.0, "am-wgm": -40.0}, "IDP-v5": {"m-wgm": -0.09}}
    envs = ["Ant-v5", "IDP-v5", "Hopper-v5"]
    plots.plot_percent_change(axes[0], changes, envs=envs, title="ours")
    plots.plot_percent_change(axes[1], {}, envs=envs, notes={"Ant-v5": "not run"})
    plots.legend_below(fig)
    readable(fig)
    written = [t.get_text() for t in axes[0].texts]
    assert {"-70.0 %", "-40.0 %", "-0.09 %"} <= set(written)  # a tiny bar reads
    assert "no data" in written  # Hopper: no value in the first panel
    assert "not run" in [t.get_text() for t in axes[1].texts]
    assert [t.get_text() for t in axes[0].get_yticklabels()] == ["Ant", "IDP", "Hopper"]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["M-WGM", "AM-WGM"]


def test_percent_change_with_no_env():
    fig, ax = plt.subplots(layout="constrained")
    plots.plot_percent_change(ax, {}, title="nothing")
    assert says_no_data(readable(fig))


def test_percent_change_notes_say_why_there_is_no_percentage():
    rows = [
        {"env_id": "Pitfall", "method": m, "max_avg_return": 0.0}
        for m in ("wogm", "m-wgm")
    ] + [
        {"env_id": "Solaris", "method": "wogm", "max_avg_return": None},
        {"env_id": "Skiing", "method": "wogm", "max_avg_return": -10.0},
    ]
    assert results.percent_change_notes(rows) == {
        "Pitfall": "every method scored 0",
        "Solaris": "no score recorded",
    }
    assert results.percent_change_notes([]) == {}


def test_iqm_table_is_one_readable_column_per_metric():
    table = pd.DataFrame(
        [
            {
                "method": "wogm",
                "n": 10,
                "final_eval_return_iqm": 500.0,
                "final_eval_return_ci_low": 499.4,
                "final_eval_return_ci_high": 500.0,
            },
            {"method": "m-wgm", "n": 0},
        ]
    )
    out = results.iqm_table(table, ["final_eval_return"])
    assert list(out.columns) == ["seeds", "final evaluation return, IQM [95 % CI]"]
    assert out.loc["WOGM"].tolist() == [10, "500 [499, 500]"]
    assert out.loc["M-WGM"].tolist() == [0, "–"]
    empty = results.iqm_table(table.iloc[:0], ["final_eval_return"])
    assert len(empty) == 0 and "seeds" in empty


# -- figures.py: a study of runs with zero or one episode ------------------------------------


def tiny_study(tmp_path: Path, n: int) -> Study:
    """A robot-cell study of one run per setting, each of n training and n
    test episodes, n updates and n layer measurements."""
    settings = sorted(set(METHODS) | set(NETWORK_SETTINGS))
    summary = []
    for i, name in enumerate(settings):
        method, _, rest = name.partition(" ")
        network = "20x20x20" if rest else "10x10"
        lam = float(rest.split("λ=")[1]) if "λ=" in rest else 0.5
        summary.append(
            {
                "key": f"k{i}",
                "group": "g",
                "method": method,
                "network": network,
                "lam": lam,
                "seed": 0,
                "train_episodes": n,
                "test_episodes": n,
                "train_converged_episode": np.nan,
                "first_empty_start_success": np.nan if n == 0 else 1,
            }
        )
    summary = pd.DataFrame(summary)
    summary["setting"] = summary.apply(setting, axis=1)
    tags = summary[figures.TAGS]
    episodes = pd.concat(
        [
            episodes_frame(n).assign(phase=phase, wp1=10, wp2=10, work_pieces=20)
            for phase in ("train", "test")
        ]
    )
    runs = tags.merge(pd.DataFrame({"key": summary.key}), on="key")
    study = Study(tmp_path, summary)
    study.__dict__.update(
        episodes=runs.merge(episodes.assign(join=1), how="cross"),
        updates=runs.merge(
            pd.DataFrame(
                {
                    "robot": ["scara"] * n,
                    "episode": np.arange(1, n + 1),
                    "update_abs_sum": 1.0,
                    "update_abs_max": 2.0,
                }
            ),
            how="cross",
        ),
        layers=runs.merge(
            pd.DataFrame(
                {
                    "robot": ["scara"] * n,
                    "layer": ["body.0.weight"] * n,
                    "episode": np.arange(1, n + 1),
                    "active_neuron_share": 1.0,
                    "active_mask": 0.5,
                    "mean_momentum": 0.7,
                }
            ),
            how="cross",
        ),
        optimum=83,
    )
    return study


@pytest.mark.parametrize("n", [0, 1])
@pytest.mark.parametrize("name", [*PAPER_FIGURES, "spikes"])
def test_paper_figures_of_runs_with_no_or_one_episode(tmp_path, name, n):
    study = tiny_study(tmp_path, n)
    fig = figures.fig_spikes(study) if name == "spikes" else PAPER_FIGURES[name](study)
    if n == 0 or name == "spikes":  # one episode: no window around a spike
        assert says_no_data(fig)
    else:
        readable(fig)


# -- results.py (grids): a grid point without curves, one bin, no values ---------------------------------


@pytest.fixture
def toy_grid(tmp_path):
    rows = [
        {"key": f"k{i}", "method": m, "lam": lam, "zeta": 0.9, "seed": 0, "score": i}
        for i, (m, lam) in enumerate([("wogm", 0.5), ("m-wgm", 0.25), ("m-wgm", 0.5)])
    ]
    curves = [{"key": "k0", "episode_bin": 50, "success": 0.5}]  # one bin, one run
    out = tmp_path / "toy"
    out.mkdir()
    pd.DataFrame(rows).to_csv(out / "results.csv", index=False)
    pd.DataFrame(curves).to_csv(out / "curves.csv", index=False)
    blocks = [{"method": ["wogm"]}, {"method": ["m-wgm"], "lam": [0.25, 0.5]}]
    (out / "PROVENANCE.json").write_text(json.dumps({"grid": blocks}))
    return results.load_grid("toy", tmp_path)


def test_plot_points_with_one_bin_and_with_no_curves(toy_grid):
    fig = readable(
        results.plot_points(
            toy_grid,
            [dict(method="wogm"), dict(method="m-wgm", lam=0.5)],
            ("success",),
            labels=["wogm", "m-wgm λ=0.5"],
            title="toy",
        )
    )
    (ax,) = fig.axes
    assert [line.get_label() for line in ax.lines] == ["wogm"]  # one dot
    assert ax.get_title() == "share of successful training episodes"
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["WOGM"]
    assert results.Grid.band(toy_grid, "success", method="m-wgm", lam=0.5).empty
    fig = readable(results.plot_points(toy_grid, [dict(method="m-wgm", lam=0.25)]))
    assert "no curves at these grid points" in texts(fig)


def test_plot_table_and_sensitivity_with_no_values(toy_grid):
    empty = toy_grid.table("score", "lam", "zeta", method="nothing")
    assert says_no_data(readable(results.plot_table(empty, title="t")))
    fig = results.plot_sensitivity(toy_grid, "score", "lam", "zeta", method="nothing")
    assert says_no_data(readable(fig))


def test_plot_sensitivity_names_its_axes_and_lines(toy_grid):
    fig = readable(
        results.plot_sensitivity(
            toy_grid,
            "score",
            "lam",
            "zeta",
            baseline=dict(method="wogm"),
            method="m-wgm",
        )
    )
    ax = fig.axes[0]
    assert ax.get_xlabel() == "λ"
    assert {t.get_text() for t in fig.legends[0].get_texts()} == {"ζ=0.9", "WOGM"}


@pytest.mark.parametrize("rows", [0, 1])
def test_the_summaries_behind_the_figures_take_no_or_one_row(toy_grid, rows):
    from gmrl_lite.stats import iqm_band

    df = pd.DataFrame({"setting": ["a"] * rows, "x": [1] * rows, "seed": [0] * rows})
    band = iqm_band(df.assign(y=[2.0] * rows), "x", "y", bin=10)
    assert list(band.columns) == ["setting", "x", "iqm", "low", "high", "n"]
    assert len(band) == rows and (band.iqm == 2.0).all() and (band.n == 1).all()
    toy_grid.results["late"] = [0.0, np.nan, np.nan] if rows else np.nan
    m = toy_grid.metric("late", method="wogm")  # a run with no value: n = 0
    assert m["n"] == rows and (m["iqm"] == 0 if rows else np.isnan(m["iqm"]))


def test_a_one_letter_axis_reads_upright_and_ticks_carry_no_offset():
    table = pd.DataFrame(
        [[1.0, 2.0], [3.0, 4.0]],
        index=pd.Index([0.9, 0.99], name="zeta"),
        columns=pd.Index([0.25, 0.5], name="lam"),
    )
    ax = readable(results.plot_table(table)).axes[0]
    assert ax.get_ylabel() == "ζ" and ax.yaxis.label.get_rotation() == 0
    fig, ax = plt.subplots(layout="constrained")
    ax.plot([0, 1], [2.0791, 2.0795])
    plots.dress(ax, "entropy")
    fig.canvas.draw()
    assert ax.yaxis.get_offset_text().get_text() == ""  # no "+2.079"


def test_a_counting_axis_ticks_whole_numbers_on_a_two_episode_run():
    fig, (counts, other) = plt.subplots(1, 2, layout="constrained")
    for ax, xlabel in ((counts, "training episode"), (other, "λ")):
        ax.plot([1, 2], [0.0, 1.0])
        plots.dress(ax, "success", xlabel)
    fig.canvas.draw()
    ticks = counts.get_xticks()
    shown = ticks[(ticks >= 1) & (ticks <= 2)]
    assert len(shown) >= 2 and np.all(shown == np.round(shown))  # no 1.5
    assert np.any(other.get_xticks() % 1 != 0)  # a value axis keeps its fractions
    fig, ax = plt.subplots(figsize=(4, 2.5))  # a panel of 08's width
    ax.plot([10_000, 100_000], [0.0, 1.0])
    plots.dress(ax, "evaluation return", "environment step")
    fig.canvas.draw()
    low, high = ax.get_xlim()
    assert len([t for t in ax.get_xticks() if low <= t <= high]) <= 6  # not crowded


# -- the screenshot review (#21 items 4 and 6) ------------------------------------


def test_a_long_no_data_note_stays_inside_its_panel():
    fig, axes = plots.panel_grid(3)
    long = "no data: training return (moving average of 100 episodes)"
    plots.no_data(axes[0], long)
    fig.canvas.draw()
    (note,) = axes[0].texts
    box, panel = note.get_window_extent(), axes[0].get_window_extent()
    assert panel.x0 <= box.x0 and box.x1 <= panel.x1  # was wider than the panel
    assert " ".join(note.get_text().split("\n")) == long  # every word, wrapped
    readable(fig)


def test_mask_anatomy_has_a_key_for_M_and_no_label_over_the_next_panel():
    rng = np.random.default_rng(0)
    d = rng.lognormal(size=(10, 10))
    fig = readable(plots.plot_mask_anatomy(d, d.mean(), d >= d.mean(), 1.0))
    bars = fig.axes[3:]  # the colour bars, after the three panels
    assert len(bars) == 3  # D, D − λμ and M each have a key
    assert [t.get_text() for t in bars[2].get_yticklabels()] == ["0 masked", "1 active"]
    assert bars[1].get_ylabel() == ""  # its meaning is in the panel's title
    assert "kept" in fig.axes[1].get_title() and "masked" in fig.axes[1].get_title()


def test_min_span_keeps_a_value_that_barely_moves_flat():
    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [0.5, 0.5, 0.499])
    assert plots.min_span(ax, 0.1) == pytest.approx(0.001)
    low, high = ax.get_ylim()
    assert high - low == pytest.approx(0.1) and low < 0.499 < 0.5 < high
    ax.plot([0, 1], [0.0, 1.0])  # moves more than the span: left alone
    before = ax.get_ylim()
    assert plots.min_span(ax, 0.1) == pytest.approx(1.0) and ax.get_ylim() == before


def test_plot_points_says_how_far_lambda_moves(toy_grid):
    curves = pd.DataFrame(
        {"key": ["k0"] * 3, "episode_bin": [50, 100, 150], "lam": [0.5, 0.5, 0.499]}
    )
    toy_grid.curves = curves
    fig = readable(results.plot_points(toy_grid, [dict(method="wogm")], ("lam",)))
    (ax,) = fig.axes
    assert ax.get_title() == "λ (its IQM moves by 0.001 at most)"
    low, high = ax.get_ylim()
    assert high - low >= 0.1 - 1e-12  # not 0.499–0.500 across the whole panel


def test_plot_band_shades_each_band_in_its_lines_colour():
    """A line without a set colour takes the next one of the cycle; its band
    must take the same (07's four grid points had every band light blue)."""
    import matplotlib.colors as mcolors

    from gmrl_lite.plots import plot_band

    band = pd.DataFrame(
        {
            "point": ["a", "a", "b", "b"],
            "episode": [1, 2, 1, 2],
            "iqm": [0.1, 0.2, 0.3, 0.4],
            "low": [0.0, 0.1, 0.2, 0.3],
            "high": [0.2, 0.3, 0.4, 0.5],
        }
    )
    fig, ax = plt.subplots()
    plot_band(ax, band, by="point", style=lambda _: {"color": None})
    lines = [mcolors.to_rgb(line.get_color()) for line in ax.lines]
    fills = [tuple(c.get_facecolor()[0][:3]) for c in ax.collections]
    assert lines[0] != lines[1]
    assert np.allclose(fills, lines)
    plt.close(fig)
