"""The course in a real browser: JupyterLab driven by headless Chromium.

Papermill runs every notebook (tests/test_notebooks.py) but never renders a
widget.  Here each notebook, with its CI budget injected by papermill
(`prepare_only`, nothing executed), is opened in JupyterLab served from this
environment on loopback; Run > Run All Cells is clicked; when the kernel is
idle no error may be shown (a traceback in a cell or in a widget's Output, a
widget that failed to render).  In every notebook with a slider labelled `λ`
each such slider is moved with the keyboard and the plot of its view (the
inline PNG in the same cell) must change.  Notebooks whose map entry
(gmrl_lite.course.COURSE_MAP) lists a λ widget must have such a slider.
Then every "train live" button (gmrl_lite.widgets.live_button) is pressed:
a new figure must appear in its box and its progress bar must reach its
total (conditions waited for, never timed).

Self-tests on generated notebooks show the harness can fail: it sees a
slider's plot change, it sees an error inside a widget's Output, and it sees
a live button's figure and full bar, and the one line of a button pressed
before its inputs exist.  Every λ slider of a course notebook sits in a
`SliderExplorer`, which must say "computing…" while it draws a new position
(a MutationObserver sees it however briefly; the self-test's slow explorer
and plain `interactive` slider show the harness tells the two apart).

A page of the static site (`make course`'s export) is opened from file://
with every other request refused: its formulas must be typeset by the
bundled MathJax and its explorer's figure drawn.

Screenshots go to test-artifacts/browser/.  All tests share one JupyterLab
server and one Chromium (xdist group "browser").  Without Chromium they skip,
saying how to install it; `make test` installs it when run as root.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from browser_support import (
    ARTIFACTS,
    DEFAULTS,
    EXPLORER_SOURCE,
    ROOT,
    LabServer,
    Notebook,
    chromium_or_skip,
    launch_browser,
    prepare_notebooks,
    training_cells,
    write_notebook,
)

from gmrl_lite.course import (
    COURSE_MAP,
    MATHJAX,
    bundle_mathjax,
    course_notebooks,
    execute,
    export_html,
    notebook_number,
)

pytestmark = [pytest.mark.xdist_group("browser"), pytest.mark.slow]

NOTEBOOKS = course_notebooks(ROOT / "notebooks")
WITH_LAMBDA_WIDGET = {e.number for e in COURSE_MAP if "λ" in e.widgets}

SLIDER_NB = [
    ("markdown", "# self-test: a λ slider over a plot"),
    ("code", "offset = 0.0"),
    (
        "code",
        "import ipywidgets as w\n"
        "import matplotlib.pyplot as plt\n"
        "import numpy as np\n"
        "from IPython.display import display\n"
        "\n"
        "def view(lam=0.5, zeta=0.9):\n"
        "    x = np.linspace(0, 1, 50)\n"
        "    fig, ax = plt.subplots(figsize=(3, 2))\n"
        "    ax.plot(x, (x > lam * zeta + offset).astype(float))\n"
        "    ax.set_title(f'λ = {lam:.2f}')\n"
        "    plt.show()\n"
        "\n"
        "display(w.interactive(\n"
        "    view,\n"
        "    lam=w.FloatSlider(0.5, min=0, max=2, step=0.1, description='λ', continuous_update=False),\n"
        "    zeta=w.FloatSlider(0.9, min=0, max=0.99, step=0.01, description='ζ', continuous_update=False),\n"
        "))",
    ),
]

EXPLORER_NB = [
    ("markdown", "# self-test: a slow SliderExplorer"),
    ("code", "DELAY = 1.0"),
    (
        "code",
        "import time\n"
        "import matplotlib.pyplot as plt\n"
        "from IPython.display import display\n"
        "from gmrl_lite.widgets import lam_slider, slider_explorer\n"
        "\n"
        "def render(lam):\n"
        "    time.sleep(DELAY)\n"
        "    fig, ax = plt.subplots(figsize=(3, 2))\n"
        "    ax.plot([0, 1], [0, lam])\n"
        "    return fig\n"
        "\n"
        "display(slider_explorer(render, {'lam': lam_slider(0.5)}))",
    ),
]

ERROR_NB = [
    ("markdown", "# self-test: an error inside a widget's Output"),
    ("code", "x = 1"),
    ("code", "import warnings\nwarnings.warn('a warning is not an error')"),
    (
        "code",
        "import ipywidgets as w\n"
        "out = w.Output()\n"
        "with out:\n"
        "    raise ValueError('raised inside an Output widget')\n"
        "out",
    ),
    ("code", "print('the cell after runs')"),
]


LIVE_NB = [
    ("markdown", "# self-test: live buttons"),
    ("code", "STEPS = 5"),
    (
        "code",
        "import time\n"
        "import matplotlib.pyplot as plt\n"
        "from IPython.display import display\n"
        "from gmrl_lite.widgets import live_button\n"
        "\n"
        "def run(advance):\n"
        "    for _ in range(STEPS):\n"
        "        time.sleep(0.2)\n"
        "        advance(1)\n"
        "    fig, ax = plt.subplots(figsize=(3, 2))\n"
        "    ax.plot([0, 1], [0, 1])\n"
        "    return fig\n"
        "\n"
        "display(live_button(run, STEPS))\n"
        "display(live_button(lambda advance: explorer.figure(), STEPS, description='too early'))",
    ),
]


def assert_pressed(name: str, index: int, pressed: dict) -> None:
    """A live button's press drew a new figure and filled its bar."""
    before, after = pressed["before"], pressed["after"]
    new = [src for src in after["images"] if src not in before["images"]]
    assert new, f"{name}: train live button {index} shows no new figure: {after}"
    assert new[0].startswith("data:image/png;base64,"), new[0][:40]
    assert after["count"] is not None, f"{name}: button {index} shows no bar: {after}"
    done, total = after["count"]
    assert done == total > 0, (
        f"{name}: button {index}'s bar stopped at {done}/{total}: {after}"
    )
    assert after["bar_width"] == "100%", after


def assert_training_shows_progress(name: str, path: Path, notebook) -> None:
    """Every code cell of notebook `path` that trains (`training_cells`) shows a bar."""
    missing = sorted(set(training_cells(path)) - set(notebook.cells_with_progress()))
    assert not missing, (
        f"{name}: code cells {missing} (0-based, code cells only) train but show no "
        "progress bar; pass progress=True (ppo.run) or leave a2c.train's default"
    )


PROGRESS_NB = [
    ("markdown", "# self-test: cells that train show progress"),
    (
        "code",
        "from tqdm.auto import tqdm\n"
        "\n"
        "def train(steps, progress=True):\n"
        "    for _ in tqdm(range(steps), disable=not progress):\n"
        "        pass",
    ),
    ("code", "train(3)"),
    ("code", "result = {'quiet': train(3, progress=None)}"),
    ("code", "train(3, progress=False)  # says so: not a training cell"),
]


# taller than a page: its screenshots must take several pages, down to its end
LONG_NB = [
    ("markdown", "# self-test: a notebook longer than a page"),
    ("code", "N = 40"),
    *[("markdown", f"## section {i}\n\nsome text of section {i}") for i in range(40)],
    ("code", "print('the last cell')"),
]


@pytest.fixture(scope="module")
def lab():
    """One JupyterLab server over copies of the notebooks with their CI budgets."""
    chromium = chromium_or_skip()
    scratch = Path(tempfile.mkdtemp(prefix="gmrl-browser-"))
    served = scratch / "root"
    served.mkdir()
    copies = prepare_notebooks(NOTEBOOKS, served, budget=not DEFAULTS)
    selftest = served / "selftest"
    selftest.mkdir()
    copies["selftest_slider"] = write_notebook(
        selftest / "slider.ipynb", SLIDER_NB
    ).relative_to(served)
    copies["selftest_explorer"] = write_notebook(
        selftest / "explorer.ipynb", EXPLORER_NB
    ).relative_to(served)
    copies["selftest_error"] = write_notebook(
        selftest / "error.ipynb", ERROR_NB
    ).relative_to(served)
    copies["selftest_progress"] = write_notebook(
        selftest / "progress.ipynb", PROGRESS_NB
    ).relative_to(served)
    copies["selftest_long"] = write_notebook(
        selftest / "long.ipynb", LONG_NB
    ).relative_to(served)
    copies["selftest_live"] = write_notebook(
        selftest / "live.ipynb", LIVE_NB
    ).relative_to(served)
    server = LabServer(served, scratch).start()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        context = launch_browser(playwright, chromium, scratch / "chromium-profile")
        try:
            yield server, context, copies
        finally:
            context.close()
            server.stop()
    shutil.rmtree(scratch, ignore_errors=True)


def _open_and_run(lab, name: str) -> tuple[Notebook, dict]:
    server, context, copies = lab
    if name not in copies:
        pytest.fail(
            f"{name}.ipynb has no check module tests/nbchecks/{name}.py: no CI budget"
        )
    page = context.new_page()
    notebook = Notebook(page, name)
    notebook.open(server.url(copies[name]))
    summary = notebook.run_all()
    return notebook, summary


def _close(lab, notebook: Notebook) -> None:
    server = lab[0]
    notebook.page.close()
    server.shutdown_kernels()


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_in_jupyterlab(lab, nb: Path):
    notebook, summary = _open_and_run(lab, nb.stem)
    try:
        shown = notebook.shown_errors()
        if shown:
            notebook.page.locator(".jp-OutputArea-output").filter(
                has_text="Traceback"
            ).first.scroll_into_view_if_needed()
        notebook.screenshot("run")
        notebook.screenshot_pages("run")
        assert not summary["model_errors"], f"{nb.name}: {summary['model_errors']}"
        assert not shown, f"{nb.name} shows errors in JupyterLab:\n" + "\n\n".join(
            shown
        )
        assert summary["executed"] == summary["cells"], (
            f"{nb.name}: only {summary['executed']} of {summary['cells']} code cells ran"
        )
        assert_training_shows_progress(
            nb.name, lab[0].root_dir / lab[2][nb.stem], notebook
        )

        sliders = notebook.sliders("λ")
        count = sliders.count()
        if notebook_number(nb) in WITH_LAMBDA_WIDGET:
            assert count > 0, (
                f"{nb.name}: the course map promises a λ widget, but no slider labelled "
                "'λ' is shown"
            )
        for i in range(count):
            moved = notebook.move_slider(i, "λ")
            assert moved["value_after"] != moved["value_before"], (
                f"{nb.name}: λ slider {i} did not move"
            )
            assert moved["changed"], (
                f"{nb.name}: λ slider {i} moved {moved['value_before']} -> "
                f"{moved['value_after']} but its plot did not change"
            )
            assert moved["in_explorer"] and moved["computing_seen"], (
                f"{nb.name}: λ slider {i} is not in a SliderExplorer that says "
                f"'computing…' while it draws a new position: {moved['in_explorer']=}"
            )
        if count:
            notebook.screenshot("after-sliders")
        shown = notebook.shown_errors()
        assert not shown, f"{nb.name}: moving λ shows errors:\n" + "\n\n".join(shown)

        buttons = notebook.buttons("train live").count()
        for i in range(buttons):
            assert_pressed(nb.name, i, notebook.press_button(i, "train live"))
        if buttons:
            notebook.screenshot("after-buttons")
        shown = notebook.shown_errors()
        assert not shown, f"{nb.name}: train live shows errors:\n" + "\n\n".join(shown)
    finally:
        _close(lab, notebook)


SITE_NB = [
    (
        "markdown",
        "# offline\n\n$$D = |u / W|, \\qquad M = H(D - \\lambda\\mu)$$\n\nInline $\\lambda$.",
    ),
    ("code", EXPLORER_SOURCE),
]

_TYPESET = """() => window.MathJax && MathJax.Hub && MathJax.Hub.queue.pending === 0
  && document.querySelectorAll('.mjx-chtml').length >= 2"""


@pytest.mark.skipif(
    not (MATHJAX / "MathJax.js").exists(),
    reason=f"no MathJax at {MATHJAX}: apt-get install libjs-mathjax (make test does)",
)
def test_a_site_page_typesets_its_formulas_and_shows_its_figure_offline(lab, tmp_path):
    """A page as `make course` writes it (bundled MathJax, no widget state),
    opened from file:// with every other request refused."""
    source = write_notebook(tmp_path / "offline.ipynb", SITE_NB)
    execute(source, tmp_path / "executed.ipynb", {})
    site = tmp_path / "site"
    url = bundle_mathjax(site, log=lambda _: None)
    export_html(tmp_path / "executed.ipynb", site / "offline.html", mathjax_url=url)
    page, refused = lab[1].new_page(), []

    def only_files(route):
        if route.request.url.startswith("file:"):
            return route.continue_()
        refused.append(route.request.url)
        return route.abort()

    page.route("**/*", only_files)
    try:
        page.goto((site / "offline.html").as_uri())
        page.wait_for_function(_TYPESET, timeout=60_000)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "site-offline.png"), full_page=True)
        text = page.inner_text("body")
        assert "$$" not in text and "\\qquad" not in text
        images = page.evaluate(
            "() => [...document.images].map(i => i.complete && i.naturalWidth)"
        )
        assert images and all(w > 0 for w in images)
    finally:
        page.close()


def test_harness_sees_a_slider_change_its_plot(lab):
    notebook, summary = _open_and_run(lab, "selftest_slider")
    try:
        assert summary["executed"] == summary["cells"] == 2
        assert notebook.shown_errors() == []
        assert notebook.sliders("λ").count() == 1
        assert notebook.sliders("ζ").count() == 1
        moved = notebook.move_slider(0, "λ")
        assert (moved["value_before"], moved["value_after"]) == ("0.50", "0.60")
        assert moved["changed"] and moved["after"][0].startswith(
            "data:image/png;base64,"
        )
        assert not moved["in_explorer"] and not moved["computing_seen"]
    finally:
        _close(lab, notebook)


def test_harness_sees_a_slow_explorer_say_computing(lab):
    notebook, summary = _open_and_run(lab, "selftest_explorer")
    try:
        assert summary["executed"] == summary["cells"] == 2
        moved = notebook.move_slider(0, "λ")
        assert moved["changed"] and moved["in_explorer"] and moved["computing_seen"]
        assert notebook.shown_errors() == []
    finally:
        _close(lab, notebook)


def test_harness_sees_an_error_in_a_widget_output(lab):
    notebook, summary = _open_and_run(lab, "selftest_error")
    try:
        notebook.screenshot("run")
        shown = notebook.shown_errors()
        assert len(shown) == 1 and "raised inside an Output widget" in shown[0], shown
        assert summary["model_errors"] == []  # the kernel's reply was fine
        assert summary["executed"] == summary["cells"]
    finally:
        _close(lab, notebook)


def test_harness_sees_a_live_button_draw_and_one_line_when_not_ready(lab):
    notebook, summary = _open_and_run(lab, "selftest_live")
    try:
        assert summary["executed"] == summary["cells"] == 2
        assert notebook.buttons("train live").count() == 1
        pressed = notebook.press_button(0, "train live")
        assert_pressed("selftest_live", 0, pressed)
        assert pressed["after"]["count"] == [5, 5]
        early = notebook.press_button(0, "too early", expect_figure=False)
        text = early["after"]["text"]
        assert "not ready" in text and "explorer" in text and "\n" not in text, text
        assert early["after"]["images"] == [] and early["after"]["count"] is None
        notebook.screenshot("pressed")
        assert notebook.shown_errors() == []
    finally:
        _close(lab, notebook)


def test_harness_sees_a_training_cell_without_progress(lab):
    notebook, summary = _open_and_run(lab, "selftest_progress")
    try:
        assert summary["executed"] == summary["cells"] == 4
        path = lab[0].root_dir / lab[2]["selftest_progress"]
        assert training_cells(path) == [1, 2]
        assert notebook.cells_with_progress() == [1]
        with pytest.raises(AssertionError, match=r"code cells \[2\]"):
            assert_training_shows_progress("selftest_progress", path, notebook)
    finally:
        _close(lab, notebook)


def test_harness_screenshots_a_long_notebook_page_by_page(lab):
    notebook, summary = _open_and_run(lab, "selftest_long")
    try:
        assert summary["executed"] == summary["cells"] == 2
        pages = notebook.screenshot_pages("run")
        assert len(pages) > 1 and all(p.exists() for p in pages), pages
        assert len({p.read_bytes() for p in pages}) == len(pages)  # each page differs
        at_end = notebook.page.evaluate(
            "() => { const s = document.querySelector('.jp-NotebookPanel "
            ".jp-WindowedPanel-outer'); "
            "return s.scrollTop + s.clientHeight >= s.scrollHeight - 1; }"
        )
        assert at_end  # the last page shows the notebook's end
    finally:
        _close(lab, notebook)


def test_prepare_notebooks_injects_the_ci_budget_or_keeps_the_defaults(tmp_path):
    import json

    nb = ROOT / "notebooks" / "02_robot_cell.ipynb"
    sources = {}
    for budget in (True, False):
        dest = tmp_path / str(budget)
        dest.mkdir()
        copy = dest / prepare_notebooks([nb], dest, budget=budget)[nb.stem]
        cells = json.loads(copy.read_text())["cells"]
        sources[budget] = "".join("".join(c["source"]) for c in cells)
    assert "EPISODES = 40" in sources[True]  # tests/nbchecks/02_robot_cell.py
    assert "EPISODES = 40" not in sources[False]
    assert "EPISODES = 500" in sources[False]  # the notebook's own default
