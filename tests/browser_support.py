"""JupyterLab in headless Chromium, for tests/test_browser.py.

- `chromium_or_skip()` finds Debian's Chromium (skips the caller, saying how
  to install it, when it is missing).
- `prepare_notebooks()` writes copies of the notebooks with their CI budget
  injected by papermill (`prepare_only=True`: nothing is executed) into a
  folder that mirrors the repository, so `../data` still resolves.  With
  `GMRL_BROWSER_DEFAULTS=1` nothing is injected: the notebooks run at their
  own defaults, as a student gets them (slow: timeouts are longer), and the
  screenshots go to `test-artifacts/browser-defaults/`.
- `LabServer` runs `jupyter lab` from this Python's environment on loopback,
  with a random token and throw-away settings, config and workspace folders.
- `Notebook` drives one notebook in a Playwright page: open it, Run All from
  the menu, wait until the kernel is idle, list the errors shown, screenshot
  the whole notebook page by page, move a slider and watch its plot, and
  press a live button and wait for its figure and its full progress bar.
"""

from __future__ import annotations

import ast
import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKS = Path(__file__).parent / "nbchecks"
# the notebooks' own parameters instead of their CI budgets (see the docstring)
DEFAULTS = os.environ.get("GMRL_BROWSER_DEFAULTS", "") not in ("", "0")
ARTIFACTS = ROOT / "test-artifacts" / ("browser-defaults" if DEFAULTS else "browser")

# Started headless on a closed network: without the background-networking
# flags Chromium's own connections are refused and it stalls.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
INSTALL_HINT = (
    "install Debian's Chromium as root: `apt-get update && apt-get install -y chromium "
    "chromium-driver` (make test does this itself when it runs as root)"
)

OPEN_TIMEOUT_MS = 180_000
SLOW = 8 if DEFAULTS else 1  # the defaults train for minutes, not seconds
RUN_TIMEOUT_MS = 900_000 * SLOW
REDRAW_TIMEOUT_MS = 180_000 * SLOW
LIVE_TIMEOUT_MS = 900_000 * SLOW


def chromium_or_skip() -> str:
    """The path of Debian's Chromium; skip the test (saying why) when there is none."""
    path = (
        os.environ.get("GMRL_CHROMIUM")
        or shutil.which("chromium")
        or "/usr/bin/chromium"
    )
    if not Path(path).exists():
        pytest.skip(
            f"Chromium is not installed, so the browser test cannot run: {INSTALL_HINT}"
        )
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def prepare_notebooks(
    notebooks: list[Path], dest: Path, *, budget: bool = True
) -> dict[str, Path]:
    """Copies of `notebooks` with their CI `PARAMETERS` injected, under `dest/notebooks/`.

    `dest` mirrors the repository (its other top-level entries are symlinked),
    so a notebook's relative paths (`../data/...`) work as in `notebooks/`.
    Returns {notebook stem: path of the copy relative to `dest`}; a notebook
    without a check module (so without a CI budget) is left out.  With
    `budget=False` nothing is injected: each copy keeps its own defaults.
    """
    import papermill

    from gmrl_lite.course import ci_parameters

    nb_dest = dest / "notebooks"
    nb_dest.mkdir(parents=True)
    skip = {"notebooks", "build", "runs", "test-artifacts", ".venv", ".git"}
    for entry in ROOT.iterdir():
        if entry.name not in skip and not entry.name.startswith("."):
            (dest / entry.name).symlink_to(entry)
    for entry in (ROOT / "notebooks").iterdir():  # data files next to the notebooks
        if entry.suffix != ".ipynb" and not entry.name.startswith("."):
            (nb_dest / entry.name).symlink_to(entry)
    copies = {}
    for nb in notebooks:
        try:
            parameters = ci_parameters(nb, CHECKS)
        except FileNotFoundError:
            continue  # no CI budget: its test fails, saying so
        out = nb_dest / nb.name
        papermill.execute_notebook(
            str(nb),
            str(out),
            parameters=parameters if budget else {},
            prepare_only=True,
            kernel_name="python3",
            progress_bar=False,
        )
        copies[nb.stem] = out.relative_to(dest)
    return copies


# Calls that train (a2c.train, sweep.run_sweep, ppo.run): a cell making one
# outside a def must show a progress bar, unless the call says progress=False.
TRAINING_CALLS = {"train", "run_sweep", "ppo.run"}


def training_cells(path: Path) -> list[int]:
    """Indices, among the code cells of notebook `path`, of the cells that train."""
    cells = [
        c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"
    ]

    def trains(node: ast.AST) -> bool:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            return False  # a definition trains only when called
        if isinstance(node, ast.Call) and ast.unparse(node.func) in TRAINING_CALLS:
            quiet = any(k.arg == "progress" and isinstance(k.value, ast.Constant)
                        and k.value.value is False for k in node.keywords)  # fmt: skip
            if not quiet:
                return True
        return any(trains(child) for child in ast.iter_child_nodes(node))

    found = []
    for i, cell in enumerate(cells):
        source = "".join(cell["source"])
        lines = [
            ln for ln in source.splitlines() if not ln.lstrip().startswith(("%", "!"))
        ]
        if trains(ast.parse("\n".join(lines))):
            found.append(i)
    return found


class LabServer:
    """`jupyter lab` serving `root_dir` on 127.0.0.1 with a random token."""

    def __init__(self, root_dir: Path, scratch: Path):
        self.root_dir = root_dir
        self.port = free_port()
        self.token = secrets.token_hex(16)
        self.base = f"http://127.0.0.1:{self.port}"
        config = scratch / "config"
        (config / "labconfig").mkdir(parents=True)
        # no "would you like news?" toast over the notebook
        (config / "labconfig" / "page_config.json").write_text(
            '{"disabledExtensions": {"@jupyterlab/apputils-extension:announcements": true}}'
        )
        settings = scratch / "settings" / "@jupyterlab" / "notebook-extension"
        settings.mkdir(parents=True)
        # render every cell, even off screen, so the whole notebook can be checked
        (settings / "tracker.jupyterlab-settings").write_text(
            '{"windowingMode": "none"}'
        )
        self.env = dict(
            os.environ,
            JUPYTER_CONFIG_DIR=str(config),
            JUPYTERLAB_SETTINGS_DIR=str(scratch / "settings"),
            JUPYTERLAB_WORKSPACES_DIR=str(scratch / "workspaces"),
            JUPYTER_RUNTIME_DIR=str(scratch / "runtime"),
            MPLBACKEND="module://matplotlib_inline.backend_inline",
        )
        self.log_path = scratch / "jupyterlab.log"
        self.process: subprocess.Popen | None = None

    def start(self, timeout: float = 120.0) -> LabServer:
        jupyter = Path(sys.executable).with_name("jupyter")
        cmd = [
            str(jupyter),
            "lab",
            "--no-browser",
            "--allow-root",
            "--ServerApp.ip=127.0.0.1",
            f"--ServerApp.port={self.port}",
            "--ServerApp.port_retries=0",
            f"--IdentityProvider.token={self.token}",
            f"--ServerApp.root_dir={self.root_dir}",
            "--LabApp.expose_app_in_browser=True",
            "--LabApp.news_url=None",
            "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
        ]
        log = self.log_path.open("w")
        self.process = subprocess.Popen(
            cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT
        )
        deadline = time.monotonic() + timeout
        while True:
            if self.process.poll() is not None:
                raise RuntimeError(
                    f"JupyterLab exited at start:\n{self.log_path.read_text()[-3000:]}"
                )
            try:
                self.api("status")
                return self
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                if time.monotonic() > deadline:
                    raise RuntimeError(
                        f"JupyterLab did not answer within {timeout:.0f} s:\n"
                        f"{self.log_path.read_text()[-3000:]}"
                    ) from None
                time.sleep(0.3)

    def api(self, path: str, method: str = "GET") -> bytes:
        request = urllib.request.Request(
            f"{self.base}/api/{path}",
            method=method,
            headers={"Authorization": f"token {self.token}"},
        )
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.read()

    def url(self, relpath: Path | str) -> str:
        return (
            f"{self.base}/lab/tree/{Path(relpath).as_posix()}?reset&token={self.token}"
        )

    def shutdown_kernels(self) -> None:
        import json

        for session in json.loads(self.api("sessions")):
            self.api(f"sessions/{session['id']}", method="DELETE")

    def stop(self) -> None:
        if self.process and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)


def launch_browser(playwright: Any, chromium: str, profile: Path) -> Any:
    """A headless Chromium context with a new, empty user-data-dir."""
    return playwright.chromium.launch_persistent_context(
        str(profile),
        executable_path=chromium,
        headless=True,
        args=CHROMIUM_ARGS,
        viewport={"width": 1400, "height": 1000},
    )


# --- JavaScript run in the page (JupyterLab exposes `window.jupyterapp`) ---

_KERNEL_READY = """() => {
  const nb = window.jupyterapp && window.jupyterapp.shell.currentWidget;
  const kernel = nb && nb.sessionContext && nb.sessionContext.session
    && nb.sessionContext.session.kernel;
  return !!(kernel && kernel.connectionStatus === 'connected' && kernel.status === 'idle'
    && nb.content && nb.content.widgets.length > 0);
}"""

_RUN_FINISHED = """() => {
  const nb = window.jupyterapp.shell.currentWidget;
  const kernel = nb.sessionContext.session.kernel;
  if (kernel.status !== 'idle') return false;
  const code = nb.content.widgets.filter(c => c.model.type === 'code');
  if (code.some(c => c.promptNode.textContent.includes('*'))) return false;
  return code.some(c => c.model.executionCount !== null);
}"""

_SUMMARY = """() => {
  const nb = window.jupyterapp.shell.currentWidget;
  const code = nb.content.widgets.filter(c => c.model.type === 'code');
  const errors = [];
  code.forEach((c, i) => {
    const outputs = c.model.outputs;
    for (let k = 0; k < outputs.length; k++) {
      const o = outputs.get(k).toJSON();
      if (o.output_type === 'error') errors.push(`code cell ${i}: ${o.ename}: ${o.evalue}`);
    }
  });
  return {
    cells: code.length,
    executed: code.filter(c => c.model.executionCount !== null).length,
    model_errors: errors,
  };
}"""

# Errors as the reader sees them: a traceback rendered anywhere (a cell's
# output or inside an Output widget, where a slider callback's error lands)
# and widgets that failed to render.
_SHOWN_ERRORS = """() => {
  const found = [];
  for (const el of document.querySelectorAll('.jp-Notebook .jp-OutputArea-output')) {
    if (el.querySelector('.jp-OutputArea-output')) continue;  // only the innermost
    const text = el.innerText || '';
    if (text.includes('Traceback (most recent call last)') || /^\\s*-{20,}\\s*\\n\\s*\\w+(Error|Exception)\\b/.test(text)
        || text.includes('Error displaying widget') || text.includes('Failed to load model class')) {
      found.push(text.slice(0, 1500));
    }
  }
  return found;
}"""


# Scrolls the current notebook to `top` (px); returns where it is and how tall.
_SCROLL_TO = """top => {
  const node = window.jupyterapp.shell.currentWidget.content.node;
  const scroller = node.querySelector('.jp-WindowedPanel-outer') || node;
  scroller.scrollTop = top;
  return {top: scroller.scrollTop, height: scroller.clientHeight, total: scroller.scrollHeight};
}"""


def slider_label_pattern(label: str) -> re.Pattern:
    return re.compile(rf"^\s*{re.escape(label)}\s*$")


class Notebook:
    """One notebook open in JupyterLab, in its own page."""

    def __init__(self, page: Any, name: str):
        self.page = page
        self.name = name

    def open(self, url: str) -> None:
        self.page.goto(url)
        self.page.wait_for_function(_KERNEL_READY, timeout=OPEN_TIMEOUT_MS, polling=250)

    def run_all(self) -> dict[str, Any]:
        """Run > Run All Cells, as a reader would; wait until the kernel is idle."""
        self.page.get_by_role("menuitem", name="Run", exact=True).click()
        self.page.get_by_role("menuitem", name=re.compile(r"^Run All Cells")).click()
        self.page.wait_for_function(_RUN_FINISHED, timeout=RUN_TIMEOUT_MS, polling=500)
        self.page.wait_for_timeout(1000)  # let widgets and images finish rendering
        return self.page.evaluate(_SUMMARY)

    def shown_errors(self) -> list[str]:
        return self.page.evaluate(_SHOWN_ERRORS)

    def cells_with_progress(self) -> list[int]:
        """Indices of the code cells whose output shows a tqdm bar (a progress widget)."""
        return self.page.evaluate(_CELLS_WITH_PROGRESS)

    def screenshot(self, suffix: str) -> Path:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        path = ARTIFACTS / f"{self.name}-{suffix}.png"
        self.page.screenshot(path=str(path))
        return path

    def screenshot_pages(self, suffix: str) -> list[Path]:
        """The whole notebook as a reader scrolls through it, one screenshot a page.

        The notebook's scroller is moved down by a viewport's height (less a
        strip of overlap, so no line is cut unseen) until its end; saved as
        `NAME-SUFFIX-pNN.png`, after removing the pages of an earlier run.
        """
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        for old in ARTIFACTS.glob(f"{self.name}-{suffix}-p*.png"):
            old.unlink()
        paths = []
        top = 0
        while True:
            at = self.page.evaluate(_SCROLL_TO, top)
            self.page.wait_for_timeout(300)  # let the scrolled-to outputs paint
            path = ARTIFACTS / f"{self.name}-{suffix}-p{len(paths) + 1:02d}.png"
            self.page.screenshot(path=str(path))
            paths.append(path)
            if at["top"] + at["height"] >= at["total"] - 1:
                return paths
            top = at["top"] + max(at["height"] - 80, 100)

    def sliders(self, label: str) -> Any:
        """The slider widgets whose description is exactly `label`."""
        page = self.page
        return page.locator(".widget-slider").filter(
            has=page.locator(".widget-label", has_text=slider_label_pattern(label))
        )

    def move_slider(self, index: int, label: str = "λ") -> dict[str, Any]:
        """Move the `index`-th `label` slider one step with the keyboard; wait for its plot.

        The handle is focused and an arrow key pressed: for a slider with
        continuous_update=False this is a release, so the value is sent to
        the kernel once.  The plot is every image in the slider's cell
        (its view's Output); returns the readouts and image sources before and after.
        """
        page = self.page
        slider = self.sliders(label).nth(index)
        slider.scroll_into_view_if_needed()
        # the slider's own cell (a filter on the cells would match every cell
        # holding some λ slider when a notebook has several)
        cell = slider.locator(
            "xpath=ancestor::div[contains(concat(' ', normalize-space(@class), ' '),"
            " ' jp-CodeCell ')][1]"
        )
        images = cell.locator(".jp-OutputArea-output img")
        images.first.wait_for(timeout=REDRAW_TIMEOUT_MS)
        before = images.evaluate_all("els => els.map(e => e.src)")
        readout = slider.locator(".widget-readout")
        value_before = readout.inner_text()
        # a SliderExplorer says "computing…" while it renders: watch for it
        explorer = slider.locator(
            "xpath=ancestor::div[contains(concat(' ', normalize-space(@class), ' '),"
            " ' gm-explorer ')][1]"
        )
        in_explorer = explorer.count() > 0
        if in_explorer:
            explorer.evaluate(_WATCH_COMPUTING)
        handle = slider.locator(".noUi-handle").first
        handle.focus()
        page.keyboard.press("ArrowRight")
        page.wait_for_timeout(300)
        if readout.inner_text() == value_before:  # at its maximum: go the other way
            page.keyboard.press("ArrowLeft")
            page.keyboard.press("ArrowLeft")
        value_after = readout.inner_text()
        changed = True
        try:
            page.wait_for_function(
                """([cell, before]) => {
                  const now = Array.from(cell.querySelectorAll('.jp-OutputArea-output img')).map(e => e.src);
                  return now.length > 0 && JSON.stringify(now) !== JSON.stringify(before);
                }""",
                arg=[cell.element_handle(), before],
                timeout=REDRAW_TIMEOUT_MS,
                polling=250,
            )
        except Exception as err:  # playwright's TimeoutError
            if "Timeout" not in type(err).__name__:
                raise
            changed = False
        after = images.evaluate_all("els => els.map(e => e.src)")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        cell.screenshot(path=str(ARTIFACTS / f"{self.name}-{label}{index}-moved.png"))
        seen = in_explorer and explorer.evaluate("box => box.dataset.sawComputing")
        return {
            "value_before": value_before,
            "value_after": value_after,
            "before": before,
            "after": after,
            "changed": changed,
            "in_explorer": in_explorer,
            "computing_seen": seen == "1",
        }

    def buttons(self, description: str = "train live") -> Any:
        """The widget buttons labelled exactly `description`."""
        return self.page.locator(".jupyter-widgets.widget-button").filter(
            has_text=slider_label_pattern(description)
        )

    def press_button(
        self, index: int, description: str = "train live", *, expect_figure: bool = True
    ) -> dict[str, Any]:
        """Press the `index`-th `description` button; wait until it is enabled again
        and, with `expect_figure`, until its box shows a new image.

        Waits on conditions only (generous timeout).  Returns the box's state
        before and after: images, the Output's text, the bar's width and its
        "n/total" count.
        """
        page = self.page
        button = self.buttons(description).nth(index)
        button.scroll_into_view_if_needed()
        box = button.locator(
            "xpath=ancestor::div[contains(concat(' ', normalize-space(@class), ' '),"
            " ' widget-vbox ')][1]"
        )
        before = box.evaluate(_LIVE_STATE)
        button.click()
        page.wait_for_function(
            """([box, before, expectFigure]) => {
              const button = box.querySelector('button');
              if (!button || button.disabled) return false;
              const out = box.querySelector('.widget-output');
              const images = Array.from(box.querySelectorAll('.jp-OutputArea-output img')).map(e => e.src);
              if (out && /Traceback|Error/.test(out.innerText)) return true;  // fail at once
              if (expectFigure) return images.some(src => !before.includes(src));
              return !!(out && out.innerText.trim());
            }""",
            arg=[box.element_handle(), before["images"], expect_figure],
            timeout=LIVE_TIMEOUT_MS,
            polling=250,
        )
        page.wait_for_timeout(500)  # let the last bar update render
        after = box.evaluate(_LIVE_STATE)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        slug = re.sub(r"\W+", "-", description).strip("-")
        box.screenshot(path=str(ARTIFACTS / f"{self.name}-{slug}{index}-pressed.png"))
        return {"before": before, "after": after}


# The code cells (in order) whose output area holds a progress widget: a
# tqdm.notebook bar (tqdm.auto in a kernel with ipywidgets).
_CELLS_WITH_PROGRESS = """() => Array.from(document.querySelectorAll('.jp-Notebook .jp-CodeCell'))
  .map((cell, i) => cell.querySelector('.jp-OutputArea .widget-hprogress') ? i : -1)
  .filter(i => i >= 0)"""


# Marks a SliderExplorer's box once its status label has said "computing…"
# (gmrl_lite.widgets.COMPUTING), however briefly: a MutationObserver sees
# every DOM change the widget messages make, painted or not.
_WATCH_COMPUTING = """box => {
  box.dataset.sawComputing = '';
  const look = () => {
    if (/computing/.test(box.innerText)) box.dataset.sawComputing = '1';
  };
  if (box._computingObserver) box._computingObserver.disconnect();
  box._computingObserver = new MutationObserver(look);
  box._computingObserver.observe(box, {subtree: true, childList: true, characterData: true});
}"""


# The state of a live button's box (gmrl_lite.widgets.live_button): the
# button, then the tqdm bar (a widget HBox: label, progress, "n/total ..."),
# then the Output with the figure.
_LIVE_STATE = """box => {
  const button = box.querySelector('button');
  const bar = box.querySelector('.widget-hprogress .progress-bar');
  const counts = Array.from(box.querySelectorAll('.widget-html-content'))
    .map(e => e.textContent.match(/(\\d+)\\/(\\d+)/)).filter(m => m);
  return {
    disabled: !!(button && button.disabled),
    images: Array.from(box.querySelectorAll('.jp-OutputArea-output img')).map(e => e.src),
    text: (box.querySelector('.widget-output') || box).innerText.trim(),
    bar_width: bar ? bar.style.width : null,
    count: counts.length ? [Number(counts[0][1]), Number(counts[0][2])] : null,
  };
}"""


EXPLORER_SOURCE = (
    "import matplotlib.pyplot as plt\n"
    "from gmrl_lite.widgets import lam_slider, slider_explorer\n\n"
    "def render(lam):\n"
    "    fig, ax = plt.subplots()\n"
    "    ax.plot([0, 1], [0, lam])\n"
    "    return fig\n\n"
    "slider_explorer(render, {'lam': lam_slider(0.5)})"
)
"""A cell that shows a one-slider explorer (the static-site tests' page)."""


def write_notebook(path: Path, cells: list[tuple[str, str]]) -> Path:
    """A small notebook from (kind, source) pairs; the first code cell is the parameters cell."""
    import nbformat

    nb = nbformat.v4.new_notebook()
    tagged = False
    for kind, source in cells:
        if kind == "markdown":
            nb.cells.append(nbformat.v4.new_markdown_cell(source))
        else:
            cell = nbformat.v4.new_code_cell(source)
            if not tagged:
                cell.metadata["tags"] = ["parameters"]
                tagged = True
            nb.cells.append(cell)
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nbformat.write(nb, str(path))
    return path
