"""The course as a static site: `python -m gmrl_lite.course` (or `make course`).

Each `notebooks/NN_*.ipynb` is executed with papermill at a budget (`BUDGETS`)
and exported with nbconvert into `build/course/`, beside an `index.html` with
the course map (`COURSE_MAP`, which notebook 00 draws too).  Executed copies
live only under `build/`: the sources stay stripped.
"""

from __future__ import annotations

import argparse
import html
import json
import os
import re
import runpy
import shutil
import sys
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, NamedTuple

from gmrl_lite.config import git

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = {
    "default": "each notebook's own parameters, the figures a reader sees in JupyterLab",
    "ci": "the tiny CI budgets of tests/nbchecks: the numbers are a smoke test, not results",
}
"""The budgets a site is built with, and what each means."""
MATHJAX = Path("/usr/share/javascript/mathjax")
"""Debian's MathJax 2.7 (`apt-get install libjs-mathjax`; `make course` does it)."""
_MATHJAX_PARTS = (
    "MathJax.js", "config/TeX-AMS_CHTML-full.js", "config/Safe.js", "config/local",
    "extensions", "jax/element", "jax/input/TeX", "jax/output/CommonHTML",
    "jax/output/PreviewHTML", "fonts/HTML-CSS/TeX/woff", "localization/en",
)  # fmt: skip


class CourseBuildError(RuntimeError):
    """Some notebooks failed to execute (the site was still written, marking them)."""


class Entry(NamedTuple):
    """A notebook of the map: `NN` prefix, title, idea, sliders (or views)."""

    number: str
    title: str
    idea: str
    widgets: tuple[str, ...]


COURSE_MAP: tuple[Entry, ...] = (
    Entry("00", "start here", "what the course covers, how to run it, where `data/` came from", ()),
    Entry("01", "gradient monitoring from the ground up", "D, μ, M on one layer; WOGM vs F-/U-/M-WGM on a small supervised task", ("λ", "ζ")),
    Entry("02", "the robot cell", "the two-robot manufacturing cell, its rewards, its locked states, its optimum", ()),
    Entry("03", "A2C without GM", "the two-robot learning problem; the WOGM baseline against the optimum", ()),
    Entry("04", "VGM: F-WGM and U-WGM", "masks on a schedule; η_start, η_repeat, λ; spikes at mask updates", ("λ", "η")),
    Entry("05", "M-WGM", "the momentum matrix; ζ; variance of the applied update", ("λ", "ζ")),
    Entry("06", "AM-WGM", "λ adapting to reward; the paper's rule vs the sign-safe rule", ("λ", "ζ", "α")),
    Entry("07", "network size", "2×10 vs 3×20; active weights adjust themselves", ("λ",)),
    Entry("08", "CartPole with PPO", "GM replacing PPO's gradient clipping", ("λ", "ζ")),
    Entry("09", "MuJoCo", "InvertedDoublePendulum live, the four-task study, a rendered rollout", ("λ", "ζ")),
    Entry("10", "Atari RAM", "the paper's ten games from RAM, no frame skip", ()),
    Entry("11", "hyperparameter study", "λ×ζ sensitivity, probability of improvement, honest statistics", ("grid views",)),
)  # fmt: skip


def course_notebooks(notebooks_dir: str | Path = ROOT / "notebooks") -> list[Path]:
    """The course's notebooks (`NN_name.ipynb`) in `notebooks_dir`, in teaching order."""
    return sorted(Path(notebooks_dir).glob("[0-9][0-9]_*.ipynb"))  # by name


def notebook_number(path: str | Path) -> str:
    """The `NN` prefix of a course notebook's file name."""
    name = Path(path).name
    if not re.match(r"^\d\d_", name):
        raise ValueError(f"{name}: a course notebook is named NN_name.ipynb")
    return name[:2]


def notebook_title(notebook: str | Path | dict) -> str:
    """The text of the first markdown heading of a notebook (its file stem if none)."""
    is_dict = isinstance(notebook, dict)
    nb = notebook if is_dict else json.loads(Path(notebook).read_text())
    for cell in nb.get("cells", []):
        source = "".join(cell["source"]) if cell.get("cell_type") == "markdown" else ""
        if heading := re.search(r"^#{1,6}\s+(.+?)\s*#*\s*$", source, re.MULTILINE):
            return heading.group(1)
    return "untitled" if is_dict else Path(notebook).stem


def data_provenance(data_dir: str | Path = ROOT / "data") -> list[dict[str, Any]]:
    """The `PROVENANCE.json` of each study under `data_dir` (and `sweeps/`), with
    `study` (its folder) added: the `command` that remade it, and by convention
    the `gmrl_lite` `version`, the git `commit` and the `date`."""
    data_dir, found = Path(data_dir), []
    paths = [
        p for s in ("*", "sweeps/*") for p in data_dir.glob(f"{s}/PROVENANCE.json")
    ]
    for path in sorted(paths):
        entry = json.loads(path.read_text())
        if not isinstance(entry, dict) or "command" not in entry:
            raise ValueError(f"{path}: provenance is a JSON object with a 'command'")
        found.append({**entry, "study": path.parent.relative_to(data_dir).as_posix()})
    return found


def ci_parameters(
    notebook: str | Path, checks_dir: str | Path = ROOT / "tests" / "nbchecks"
) -> dict[str, Any]:
    """The CI budget of a notebook: `PARAMETERS` of `tests/nbchecks/NAME.py`."""
    path = Path(checks_dir) / f"{Path(notebook).stem}.py"
    if not path.exists():
        raise FileNotFoundError(f"{path.stem}: no CI budget (no check module {path})")
    return dict(runpy.run_path(str(path))["PARAMETERS"])


def execute(notebook: Path, out: Path, parameters: dict[str, Any]) -> None:
    """Run `notebook` with papermill (cwd: its folder) into `out`, with figures
    as inline PNGs and the widget state stored, as JupyterLab would show them."""
    import papermill

    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    papermill.execute_notebook(
        str(notebook),
        str(out),
        parameters=parameters,
        kernel_name="python3",
        cwd=str(notebook.parent),
        progress_bar=False,
        request_save_on_cell_execute=False,
    )


def bundle_mathjax(out_dir: Path, source: Path = MATHJAX, log=print) -> str | None:
    """Copy the MathJax parts that TeX with CommonHTML output needs (1.5 MB)
    into `out_dir/mathjax/`, so that formulas render offline; return the pages'
    `mathjax_url`.  Without `source`: None (nbconvert's CDN), said once."""
    if not (source / "MathJax.js").exists():
        log(
            f"[course] no MathJax at {source}: formulas need network access (a CDN); "
            "for offline pages: apt-get install libjs-mathjax (or make course as root)"
        )
        return None
    for part in _MATHJAX_PARTS:
        src, dst = source / part, out_dir / "mathjax" / part
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dst)
    return "mathjax/MathJax.js?config=TeX-AMS_CHTML-full,Safe"


def export_html(
    notebook: Any, out: Path, *, mathjax_url: str | None = None, **kw: Any
) -> None:
    """Export a notebook (an `.ipynb` path, or a notebook node) without its
    records to a standalone HTML page in JupyterLab's look (`kw`: HTMLExporter's
    options; `mathjax_url` None: nbconvert's CDN).  The widget state is left out:
    a page has no kernel, and without the state every widget output falls back
    to the plain figure or text it carries, with no widget scripts from a CDN."""
    import nbformat
    from nbconvert import HTMLExporter

    from gmrl_lite.notebook import without_records

    if isinstance(notebook, Path):
        notebook = nbformat.read(str(notebook), as_version=4)
    kw.update({"mathjax_url": mathjax_url} if mathjax_url else {})
    exporter = HTMLExporter(template_name="lab", **kw)
    notebook = without_records(notebook)
    notebook.get("metadata", {}).pop("widgets", None)
    body, _ = exporter.from_notebook_node(notebook)
    out.write_text(body, encoding="utf-8")


def write_index(
    out_dir: Path, built: list[dict[str, Any]], *, budget: str, command: str, **kw: Any
) -> Path:
    """Write `index.html` (through `export_html(..., **kw)`): the course map,
    linking each notebook `built` (dicts of its `number`, `title`, `html` page
    or None, `seconds`, `error` or None); notebooks not in the map last."""
    import nbformat

    by_number = {b["number"]: b for b in built}
    entries = {entry.number: entry for entry in COURSE_MAP}
    for number, b in sorted(by_number.items()):
        entries.setdefault(number, Entry(number, b["title"], "", ()))
    written = {notebook_number(p) for p in course_notebooks()}
    rows = ["| # | notebook | the idea | widgets | run time |", "|---|---|---|---|---|"]
    for number, title, idea, widgets in entries.values():
        b, seconds = by_number.get(number), ""
        if b is None:
            here = number in written
            title += " (not in this build)" if here else " (not written yet)"
        else:
            title, seconds = _text(b["title"]), f"{b['seconds']:.0f} s"
            title = f"[{title}]({b['html']})" if b["html"] else title
            title += f" (failed: {_text(b['error'])})" if b["error"] else ""
        widgets = ", ".join(widgets) or "–"
        rows.append(f"| {number} | {title} | {idea} | {widgets} | {seconds} |")
    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    date = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    text = f"""# gmrl_lite: Gradient Monitored Reinforcement Learning, the course

The notebooks in teaching order, executed with the **{budget}** budget
({BUDGETS[budget]}).  Widgets are shown as they were saved; to move the
sliders, open the notebooks in JupyterLab (`make lab`).

{chr(10).join(rows)}

Built {date} from commit {commit} with `{command}`."""
    cell, meta = nbformat.v4.new_markdown_cell(text), {"title": "gmrl_lite: the course"}
    nb = nbformat.v4.new_notebook(cells=[cell], metadata=meta)
    export_html(nb, out_dir / "index.html", exclude_anchor_links=True, **kw)
    return out_dir / "index.html"


def _text(text: str) -> str:
    """Text for a Markdown table cell: HTML escaped, `|` too."""
    return html.escape(text).replace("|", "&#124;")


def build(
    out_dir: str | Path = ROOT / "build" / "course",
    *,
    budget: str = "default",
    notebooks: list[Path] | None = None,
    log=print,
) -> Path:
    """Execute and export the course into `out_dir`; return the index page's path.

    `notebooks` defaults to every `NN_*.ipynb` under `notebooks/`.  A notebook
    that fails is marked on the index page (its half-executed copy is kept
    under `out_dir/executed/`) and, once the site is written, raises
    CourseBuildError.
    """
    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {list(BUDGETS)}, got {budget!r}")
    out_dir = Path(out_dir)
    (out_dir / "executed").mkdir(parents=True, exist_ok=True)
    notebooks = course_notebooks() if notebooks is None else list(map(Path, notebooks))
    if not notebooks:
        raise FileNotFoundError("no course notebooks (NN_name.ipynb) to build")
    kw = {"mathjax_url": bundle_mathjax(out_dir, log=log)}
    built = []
    for nb in notebooks:
        parameters = ci_parameters(nb) if budget == "ci" else {}
        budget_text = f"{budget} budget" + (f", {parameters}" if parameters else "")
        log(f"[course] {nb.name}: executing ({budget_text})")
        start, executed = time.perf_counter(), out_dir / "executed" / nb.name
        error = None
        try:
            execute(nb, executed, parameters)
        except Exception as err:  # papermill's error: keep building, report at the end
            last = str(err).strip().splitlines() or [""]
            error = f"{type(err).__name__}: {last[-1]}"
            log(f"[course] {nb.name}: FAILED: {err}")
        page = f"{nb.stem}.html" if executed.exists() else None
        if page:
            export_html(executed, out_dir / page, **kw)
        seconds = time.perf_counter() - start
        log(f"[course] {nb.name}: {seconds:.1f} s -> {out_dir / str(page)}")
        entry = dict(number=notebook_number(nb), title=notebook_title(nb), html=page)
        built.append({**entry, "seconds": seconds, "error": error})
    command = f"python -m gmrl_lite.course --budget {budget}"
    index = write_index(out_dir, built, budget=budget, command=command, **kw)
    failed = [f"{b['number']} ({b['error']})" for b in built if b["error"]]
    log(f"[course] {len(built)} notebook(s), {len(failed)} failed, index: {index}")
    if failed:
        summary = f"{len(failed)} notebook(s) failed: {', '.join(failed)}; see {index}"
        raise CourseBuildError(summary)
    return index


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite.course [--budget default|ci] [--out DIR] [NOTEBOOK ...]`."""
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite.course",
        description="Execute the course notebooks and export them as a static HTML site.",
    )
    budgets = "; ".join(f"{name}: {means}" for name, means in BUDGETS.items())
    parser.add_argument("--budget", choices=BUDGETS, default="default", help=budgets)
    out = ROOT / "build" / "course"
    parser.add_argument("--out", default=out, help="output folder (build/course)")
    parser.add_argument("notebooks", nargs="*", help="the notebooks (default: all)")
    args = parser.parse_args(argv)
    notebooks = [Path(p).resolve() for p in args.notebooks] or None
    try:
        index = build(args.out, budget=args.budget, notebooks=notebooks)
    except CourseBuildError as err:
        print(f"[course] {err}", file=sys.stderr)
        return 1
    print(f"[course] built {index}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
