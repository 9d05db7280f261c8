"""The robot-cell paper figures: the IQM band statistics on hand-made data,
and every figure drawn from the committed study."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from figure_checks import layout_problems
from matplotlib.figure import Figure

from gmrl_lite import figures
from gmrl_lite.cell_study import DEFAULT_OUT, METHODS
from gmrl_lite.figures import (
    NETWORK_SETTINGS,
    PAPER_FIGURES,
    TAGS,
    iqm_band,
    load_study,
    plot_band,
)
from gmrl_lite.plots import method_names
from gmrl_lite.stats import iqm

EXPECTED = {
    "gradients": METHODS,
    "active_neurons": METHODS,
    "rewards_by_network": NETWORK_SETTINGS,
    "outputs_by_network": NETWORK_SETTINGS,
    "active_gradients_by_network": NETWORK_SETTINGS[1:2] + NETWORK_SETTINGS[3:],
    "rewards_per_method": METHODS,
    "convergence": METHODS,
    "task_time": METHODS,
    "work_pieces": METHODS,
}

OUTCOME_FIGURES = {"outputs_by_network", "work_pieces"}
"""Work pieces sit at the ceiling (40) for every setting: these figures
count the seeds that deliver the whole order instead (figures._outcomes)."""


@pytest.fixture(scope="module")
def study():
    if not (DEFAULT_OUT / "summary.csv").exists():
        pytest.skip("the committed robot-cell study is not in this checkout")
    return load_study()


def frame(values_per_seed: dict[int, list[float]], x: float = 0.0) -> pd.DataFrame:
    rows = [
        {"setting": "a", "x": x, "seed": s, "y": v}
        for s, values in values_per_seed.items()
        for v in values
    ]
    return pd.DataFrame(rows)


# -- iqm_band ------------------------------------------------------------------


def test_iqm_band_gives_the_iqm_over_seeds_and_a_ci_around_it():
    band = iqm_band(
        frame({s: [v] for s, v in enumerate([1, 2, 3, 4, 5, 6, 7, 1000])}), "x", "y"
    )
    assert list(band.columns) == ["setting", "x", "iqm", "low", "high", "n"]
    (row,) = band.itertuples()
    assert row.iqm == pytest.approx(4.5)  # the mean of 3, 4, 5, 6: the outlier is cut
    assert row.n == 8
    assert row.low <= row.iqm <= row.high and row.low < row.high


def test_the_ci_collapses_when_all_seeds_agree():
    (row,) = iqm_band(frame({s: [3.0, 3.0] for s in range(5)}), "x", "y").itertuples()
    assert row.iqm == row.low == row.high == 3.0


def test_each_seed_is_averaged_before_the_iqm():
    # seed 0 has 1000 rows of 0, the others one row each: seed 0 is one value
    data = frame({0: [0.0] * 1000, 1: [10.0], 2: [20.0], 3: [30.0], 4: [40.0]})
    (row,) = iqm_band(data, "x", "y").itertuples()
    assert row.n == 5
    assert row.iqm == pytest.approx(iqm([0, 10, 20, 30, 40]))  # 20, not ~0


def test_binning_groups_x_into_right_edged_bins():
    data = pd.DataFrame(
        {"setting": "a", "seed": 0, "x": np.arange(1, 301), "y": np.arange(1, 301)}
    )
    band = iqm_band(data, "x", "y", bin=100)
    assert band.x.tolist() == [100, 200, 300]  # (0, 100] -> 100, (100, 200] -> 200
    assert band.iqm.tolist() == pytest.approx([50.5, 150.5, 250.5])
    assert iqm_band(data[data.x <= 101], "x", "y", bin=100).x.tolist() == [100, 200]


def test_iqm_band_keeps_settings_apart_and_drops_missing_values():
    data = pd.concat(
        [
            frame({0: [1.0], 1: [np.nan], 2: [3.0]}),
            frame({0: [5.0]}).assign(setting="b"),
        ]
    )
    band = iqm_band(data, "x", "y").set_index("setting")
    assert band.loc["a", "n"] == 2 and band.loc["a", "iqm"] == pytest.approx(2.0)
    assert band.loc["b", "n"] == 1 and band.loc["b", "iqm"] == 5.0


def test_plot_band_draws_a_line_and_a_band_per_setting_in_order():
    data = pd.concat([frame({s: [s + k] for s in range(4)}, x=k) for k in range(3)])
    data = pd.concat([data, data.assign(setting="b", y=data.y * 2)])
    fig, ax = plt.subplots()
    plot_band(ax, iqm_band(data, "x", "y"), x="x", label_order=["b", "a"])
    assert [line.get_label() for line in ax.get_lines()] == ["b", "a"]
    assert len(ax.collections) == 2
    plt.close(fig)


# -- the study -------------------------------------------------------------------


def test_load_study_names_a_missing_folder(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_study(missing)


def test_the_study_tables_carry_the_run_tags_and_are_cached(study):
    runs = len(pd.read_csv(DEFAULT_OUT / "results.csv"))  # the finished runs
    assert len(study.summary) == runs >= 80 and "setting" in study.summary
    for name in ("episodes", "updates", "layers"):
        table = getattr(study, name)
        assert set(TAGS) <= set(table.columns)
        assert table.setting.notna().all() and table.key.nunique() == runs
        assert getattr(study, name) is table  # read once
    assert set(study.episodes.phase) == {"train", "test"}
    assert (study.episodes.work_pieces == study.episodes.wp1 + study.episodes.wp2).all()
    assert study.optimum == 83


@pytest.mark.parametrize("name", list(PAPER_FIGURES))
def test_each_paper_figure_draws_every_setting(study, name):
    fig = PAPER_FIGURES[name](study)
    try:
        assert isinstance(fig, Figure)
        title = fig.get_suptitle()
        assert "IQM over" in title and "95 % bootstrap CI" in title
        axes = fig.get_axes()
        assert len(axes) >= 2 and all(ax.get_title() for ax in axes)
        assert all(ax.get_xlabel() or ax.get_xticklabels() for ax in axes)
        (legend,) = fig.legends  # one legend, under the panels
        labels = {t.get_text() for t in legend.get_texts()}
        assert layout_problems(fig) == []  # readable at JupyterLab's width
        if name in OUTCOME_FIGURES:  # the settings on the ticks, seeds in bars
            ticks = [t.get_text().replace("\n", " ") for t in axes[0].get_yticklabels()]
            assert ticks == [method_names(s) for s in EXPECTED[name]]
            assert set(figures.OUTCOMES) <= labels and axes[1].get_ylabel()
            return
        assert all(ax.get_ylabel() for ax in axes)
        assert {method_names(s) for s in EXPECTED[name]} <= labels  # as the paper
        lines = {line.get_label() for ax in axes for line in ax.get_lines()}
        assert set(EXPECTED[name]) <= lines
    finally:
        plt.close(fig)


def test_convergence_shows_the_seeds_that_never_converged(study):
    fig = figures.fig_convergence(study)
    never = study.summary[study.summary.setting.isin(METHODS)]
    never = never.train_converged_episode.isna().sum()
    assert never > 0  # the committed study has such runs: they must be drawn
    marks = [
        c
        for ax in fig.get_axes()
        for c in ax.collections
        if c.get_label().startswith("never converged")
    ]
    assert len(marks) == 1 and len(marks[0].get_offsets()) == never
    assert f"{never} runs" in marks[0].get_label()
    plt.close(fig)


def test_task_time_is_drawn_against_the_optimum(study):
    fig = figures.fig_task_time(study)
    optimum = [
        line
        for ax in fig.get_axes()
        for line in ax.get_lines()
        if line.get_label().startswith("optimum")
    ]
    assert optimum and all(np.allclose(line.get_ydata(), 83) for line in optimum)
    # seeds without a successful test episode are counted, not hidden
    ticks = [t.get_text() for t in fig.get_axes()[1].get_xticklabels()]
    assert any("n=" in t for t in ticks)
    plt.close(fig)


@pytest.mark.parametrize("name", sorted(OUTCOME_FIGURES))
def test_outcome_figures_count_every_seed_once(study, name):
    """Each setting's bars add up to its runs, binned by the share of test
    episodes that deliver all 40 pieces; the binning agrees with the
    summary's test success rate, and no bar sits at a ceiling."""
    fig = PAPER_FIGURES[name](study)
    ax = fig.get_axes()[0]
    settings = EXPECTED[name]
    widths = np.array([b.get_width() for b in ax.patches]).reshape(3, len(settings))
    runs = study.summary.setting.value_counts()
    assert widths.sum(axis=0).tolist() == [runs[s] for s in settings]
    stuck = study.summary.set_index("setting").test_success_rate < 0.05
    stuck = stuck.groupby(level=0).sum()
    assert widths[2].tolist() == [stuck[s] for s in settings]  # "< 5 %"
    assert widths[0].min() < widths.sum(axis=0).max()  # not every seed at the top
    assert "40" not in ax.get_xlabel() and ax.get_xlabel() == "seeds"
    plt.close(fig)
