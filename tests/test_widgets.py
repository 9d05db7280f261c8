"""The cached slider explorer and the live-training button."""

from __future__ import annotations

import matplotlib

matplotlib.use("agg")

import base64

import IPython.core.formatters
import ipywidgets as widgets
import matplotlib.pyplot as plt
import pytest

from gmrl_lite.plots import plot_curves, plot_mask_anatomy, plot_mask_with_curves
from gmrl_lite.supervised import snapshot_layer, train_supervised
from gmrl_lite.widgets import (
    COMPUTING,
    SliderExplorer,
    lam_slider,
    live_button,
    slider_explorer,
    zeta_slider,
)


def line_render(calls):
    def render(lam, zeta=0.5):
        calls.append((lam, zeta))
        fig, ax = plt.subplots(figsize=(2, 2))
        ax.plot([0, 1], [0, lam * zeta])
        ax.set_ylim(0, 2)
        return fig

    return render


def shown_png(box: SliderExplorer) -> bytes:
    (out,) = box.output.outputs
    return out["data"]["image/png"]


def shown_png_bytes(box: SliderExplorer) -> bytes:
    return base64.b64decode(shown_png(box))


def test_sliders_are_labelled_and_wait_for_release():
    lam, zeta = lam_slider(), zeta_slider()
    assert lam.description == "λ" and zeta.description == "ζ"
    assert not lam.continuous_update and not zeta.continuous_update


def test_explorer_redraws_for_a_new_lambda_and_caches_revisits():
    calls = []
    box = slider_explorer(
        line_render(calls), {"lam": lam_slider(0.5), "zeta": zeta_slider(0.95)}
    )
    assert isinstance(box, widgets.VBox)
    assert box.renders == 1 and len(box.output.outputs) == 1
    first_fig, first_png = box.figure(), box.png()
    box.sliders["lam"].value = 1.0
    assert box.renders == 2
    assert box.png() != first_png
    assert box.png(lam=1.0) == box.png()
    box.sliders["lam"].value = 0.5  # revisit: no new render, same figure
    assert box.renders == 2
    assert box.figure() is first_fig and box.png() == first_png
    assert len(calls) == 2


def test_explorer_displays_its_view_with_the_figure_as_a_plain_png():
    """One display: JupyterLab draws the widget view, a page without widget
    state (nbconvert) the PNG of the figure shown now; no render of its own."""
    box = slider_explorer(line_render([]), {"lam": lam_slider(0.5)})
    box.sliders["lam"].value = 1.0
    data, _ = IPython.core.formatters.DisplayFormatter().format(box)
    view = data["application/vnd.jupyter.widget-view+json"]
    assert view["model_id"] == box.model_id
    assert base64.b64decode(data["image/png"]) == box.png() == shown_png_bytes(box)
    assert box.renders == 2


def test_explorer_says_computing_while_it_renders_a_new_position():
    statuses = []  # the status label's text at each render

    def render(lam):
        statuses.append(box.status.value if statuses else None)  # first: in __init__
        fig, ax = plt.subplots(figsize=(2, 2))
        ax.plot([0, 1], [0, lam])
        return fig

    box = slider_explorer(render, {"lam": lam_slider(0.5)})
    assert box.status.value == "" and "gm-explorer" in box._dom_classes
    box.sliders["lam"].value = 1.0  # a new position: computing…, then cleared
    assert statuses == [None, COMPUTING] and box.status.value == ""
    box.sliders["lam"].value = 0.5  # from the cache: no render
    assert len(statuses) == 2 and box.status.value == ""


def test_positions_are_rounded_to_the_slider_step():
    calls = []
    box = slider_explorer(line_render(calls), {"lam": lam_slider(0.3)})
    assert box.key(lam=0.1 + 0.2) == box.key(lam=0.3) == (("lam", 0.3),)
    box.figure(lam=0.30000000000000004)
    assert box.renders == 1


def test_cache_size_bounds_memory():
    box = SliderExplorer(line_render([]), {"lam": lam_slider(0.0)}, cache_size=2)
    for lam in (0.5, 1.0, 1.5):
        box.figure(lam=lam)
    assert len(box._cache) == 2


def test_live_button_runs_with_progress_and_shows_the_figure():
    seen = []

    def run(advance):
        for _ in range(5):
            advance(1)
            seen.append(box.bar.n)
        fig, ax = plt.subplots()
        return fig

    box = live_button(run, total=5)
    box.button.click()
    assert not box.button.disabled
    assert seen == [1, 2, 3, 4, 5]  # the bar moved with the run, not at its end
    assert box.bar.n == box.bar.total == 5
    assert box.progress.children == (box.bar.container,)
    # the figure is the Output's only output, set from the kernel (no capture)
    (out,) = box.output.outputs
    assert out["output_type"] == "display_data" and "image/png" in out["data"]


def test_live_button_never_overshoots_its_bar():
    def run(advance):
        advance(3)
        advance(10)
        return plt.figure()

    box = live_button(run, total=5)
    box.button.click()
    assert box.bar.n == 5


def test_live_button_pressed_too_early_says_so_in_one_line():
    def run(advance):
        return explorer.figure()  # noqa: F821  # the slider cell has not run

    box = live_button(run, total=5)
    box.button.click()
    (out,) = box.output.outputs
    assert out["output_type"] == "stream"
    assert out["text"].count("\n") == 1 and "not ready" in out["text"]
    assert "explorer" in out["text"] and "Traceback" not in out["text"]
    assert box.progress.children == () and not box.button.disabled


def test_live_button_shows_other_errors_with_their_traceback():
    def run(advance):
        raise ValueError("broken")

    box = live_button(run, total=5)
    box.button.click()
    (out,) = box.output.outputs
    assert out["output_type"] == "error" and out["ename"] == "ValueError"
    assert not box.button.disabled


def test_a2c_train_tells_a_progress_callback_of_every_episode():
    from gmrl_lite.a2c import A2CConfig, train

    steps = []
    cfg = A2CConfig(episodes=3, test_episodes=2, num_envs=2, block=(0, 1))
    train(cfg, progress=steps.append)
    assert sum(steps) == 2 * 5 and all(n > 0 for n in steps)


@pytest.fixture(scope="module")
def layer():
    return snapshot_layer(steps=30, seed=0)


def test_plots_return_figures(layer):
    from gmrl_lite.masks import decision_matrix, heaviside_mask, run_threshold

    w, u = layer
    d = decision_matrix(u, w)
    mu = run_threshold(d)
    m = heaviside_mask(d, 0.5 * mu)
    fig = plot_mask_anatomy(d, float(mu), m, 0.5, momentum=m * 0.5)
    assert len(fig.axes) >= 4
    df = train_supervised("m-wgm", steps=20)
    assert len(plot_curves(df, "step", ["loss", "active"]).axes) == 2
    assert plot_mask_with_curves(m, df).axes
    plt.close("all")


def test_live_runs_plot_a_run_too_short_for_layer_measurements():
    """Two training episodes: no layer row yet (they come every 10 updates);
    the figure says so in the empty panel instead of raising."""
    from gmrl_lite.a2c import A2CConfig, train
    from gmrl_lite.plots import plot_live_runs

    cfg = A2CConfig(method="m-wgm", episodes=2, test_episodes=1, num_envs=1)
    (result,) = train(cfg, progress=False)
    assert result.layers.empty
    fig = plot_live_runs({"short": result}, ("success", "mean_momentum", "lam"))
    texts = [" ".join(t.get_text().split()) for ax in fig.axes for t in ax.texts]
    assert texts == ["no data: the run is too short"]  # wrapped to its panel
    assert fig.axes[0].lines and fig.axes[2].lines
    plt.close(fig)


def test_live_runs_draw_several_seeds_as_an_iqm_with_a_band():
    from gmrl_lite.a2c import A2CConfig, train
    from gmrl_lite.plots import plot_live_runs

    cfg = A2CConfig(method="m-wgm", block=(0, 1, 2), episodes=30, test_episodes=1,
                    num_envs=2, layer_stats_every=2)  # fmt: skip
    results = train(cfg, progress=False)
    fig = plot_live_runs(
        {"m-wgm": results, "one": results[0]}, ("success", "mean_momentum")
    )
    for ax in fig.axes:
        assert [line.get_label() for line in ax.lines] == ["m-wgm (IQM of 3)", "one"]
        assert len(ax.collections) == 1  # the band of the three seeds
    plt.close(fig)
