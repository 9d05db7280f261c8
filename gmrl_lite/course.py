"""The course as a static site: `python -m gmrl_lite.course` (or `make course`).

Every notebook under `notebooks/` is executed with papermill at a chosen
budget and exported to HTML with nbconvert into `build/course/`, next to an
`index.html` that links them in teaching order (by the `NN_` prefix of the
file name; each title is the notebook's first markdown heading).

Budgets:
  default  the notebooks' own `parameters` cells: the figures a reader sees
           in JupyterLab, so this is what `make course` builds;
  ci       the tiny budgets of `tests/nbchecks/NAME.py` (`PARAMETERS`): the
           numbers are not meaningful, but the whole site builds in minutes.

Executed copies live only under `build/` (gitignored): sources stay stripped.

`COURSE_MAP` is the map of the course (what each notebook teaches, and its
widgets); notebook 00 and the index page both draw it from here.
"""

from __future__ import annotations

import argparse
import html
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BUDGETS = ("default", "ci")
MATHJAX = Path("/usr/share/javascript/mathjax")
"""Debian's MathJax 2.7 (`apt-get install libjs-mathjax`; `make course` does it)."""
_MATHJAX_PARTS = (
    "MathJax.js", "config/TeX-AMS_CHTML-full.js", "config/Safe.js", "config/local",
    "extensions", "jax/element", "jax/input/TeX", "jax/output/CommonHTML",
    "jax/output/PreviewHTML", "fonts/HTML-CSS/TeX/woff", "localization/en",
)  # fmt: skip


class CourseBuildError(RuntimeError):
    """Some notebooks failed to execute (the site was still written, marking them)."""


@dataclass(frozen=True)
class Entry:
    """One notebook of the course map."""

    number: str
    """The two-digit prefix that orders the notebooks (`00` ... `11`)."""
    title: str
    """Its short title, as in the map."""
    idea: str
    """What it teaches."""
    widgets: tuple[str, ...]
    """The sliders (or views) it offers; empty when none."""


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
    found = Path(notebooks_dir).glob("[0-9][0-9]_*.ipynb")
    return sorted(found, key=lambda p: (p.name[:2], p.name))


def notebook_number(path: str | Path) -> str:
    """The `NN` prefix of a course notebook's file name."""
    name = Path(path).name
    if not re.match(r"^\d\d_", name):
        raise ValueError(f"{name}: a course notebook is named NN_name.ipynb")
    return name[:2]


def notebook_title(notebook: str | Path | dict) -> str:
    """The text of the first markdown heading of a notebook (its file stem if none)."""
    nb = (
        notebook
        if isinstance(notebook, dict)
        else json.loads(Path(notebook).read_text())
    )
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "markdown":
            continue
        source = (
            cell["source"]
            if isinstance(cell["source"], str)
            else "".join(cell["source"])
        )
        for line in source.splitlines():
            heading = re.match(r"^#{1,6}\s+(.+?)\s*#*\s*$", line)
            if heading:
                return heading.group(1)
    return Path(notebook).stem if not isinstance(notebook, dict) else "untitled"


def data_provenance(data_dir: str | Path = ROOT / "data") -> list[dict[str, Any]]:
    """The studies committed under `data_dir`: each `data/<study>/PROVENANCE.json`.

    Every committed result names what made it: the `command` that remakes it,
    and (by convention) the `gmrl_lite` `version`, the git `commit` and the
    `date`.  Returns one dict per study, with `study` (its folder name) added.
    """
    found = []
    data_dir = Path(data_dir)
    paths = [
        *data_dir.glob("*/PROVENANCE.json"),
        *data_dir.glob("sweeps/*/PROVENANCE.json"),
    ]
    for path in sorted(paths):
        entry = json.loads(path.read_text())
        if not isinstance(entry, dict) or "command" not in entry:
            raise ValueError(
                f"{path}: a provenance file is a JSON object with a 'command'"
            )
        # the folder names it (a sweep: sweeps/<name>)
        found.append({**entry, "study": path.parent.relative_to(data_dir).as_posix()})
    return found


def ci_parameters(
    notebook: str | Path, checks_dir: str | Path = ROOT / "tests" / "nbchecks"
) -> dict[str, Any]:
    """The CI budget of a notebook: `PARAMETERS` of `tests/nbchecks/NAME.py`."""
    path = Path(checks_dir) / f"{Path(notebook).stem}.py"
    if not path.exists():
        raise FileNotFoundError(
            f"{Path(notebook).name} has no check module {path}: no CI budget"
        )
    spec = importlib.util.spec_from_file_location(f"nbcheck_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return dict(module.PARAMETERS)


def _git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def execute(
    notebook: Path, out: Path, parameters: dict[str, Any], *, timeout: int | None = None
) -> dict:
    """Run `notebook` with papermill (cwd: its folder) into `out`; return the executed notebook.

    Figures are kept as inline PNGs (matplotlib's inline backend) and the
    widget state is stored, so the HTML shows what JupyterLab would.
    """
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
        execution_timeout=timeout,
    )
    return json.loads(out.read_text())


def bundle_mathjax(out_dir: Path, source: Path = MATHJAX, log=print) -> str | None:
    """Copy MathJax into `out_dir/mathjax/`; return the pages' relative `mathjax_url`.

    nbconvert's pages load MathJax from a CDN, so offline every formula stays
    raw LaTeX; JupyterLab renders from its own copy, and so does the site.
    Only what TeX with CommonHTML output needs is copied (about 1.5 MB of
    Debian's 54 MB tree).  Without `source`: None (the CDN), saying so once.
    """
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


def export_html(executed: Path, out: Path, *, mathjax_url: str | None = None) -> None:
    """Export an executed notebook to a standalone HTML page (JupyterLab's look).

    `mathjax_url`: where the page loads MathJax from (default: nbconvert's CDN).
    """
    import nbformat
    from nbconvert import HTMLExporter

    from gmrl_lite.notebook import without_records

    local = {"mathjax_url": mathjax_url} if mathjax_url else {}
    body, _ = HTMLExporter(template_name="lab", **local).from_notebook_node(
        without_records(nbformat.read(str(executed), as_version=4))
    )
    out.write_text(body, encoding="utf-8")


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>gmrl_lite: the course</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 62rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.45; }}
table {{ border-collapse: collapse; width: 100%; }}
th, td {{ text-align: left; padding: .35rem .6rem; border-bottom: 1px solid #ddd; vertical-align: top; }}
td.num {{ font-variant-numeric: tabular-nums; }}
.missing {{ color: #888; }}
footer {{ margin-top: 2rem; color: #666; font-size: .9rem; }}
</style>
</head>
<body>
<h1>gmrl_lite: Gradient Monitored Reinforcement Learning, the course</h1>
<p>The notebooks in teaching order, executed with the <b>{budget}</b> budget
({budget_note}).  Widgets are shown as they were saved; to move the sliders,
open the notebooks in JupyterLab (<code>make lab</code>).</p>
<table>
<thead><tr><th>#</th><th>notebook</th><th>the idea</th><th>widgets</th><th>run time</th></tr></thead>
<tbody>
{rows}
</tbody>
</table>
<footer>Built {date} from commit {commit} with <code>{command}</code>.</footer>
</body>
</html>
"""

_BUDGET_NOTE = {
    "default": "each notebook's own parameters, the figures a reader sees in JupyterLab",
    "ci": "the tiny CI budgets of tests/nbchecks: the numbers are a smoke test, not results",
}


def write_index(
    out_dir: Path, built: list[dict[str, Any]], *, budget: str, command: str
) -> Path:
    """Write `index.html`: the course map, linking every notebook built."""
    by_number = {b["number"]: b for b in built}
    written = {notebook_number(p) for p in course_notebooks()}
    rows = []
    for entry in COURSE_MAP:
        b = by_number.pop(entry.number, None)
        note = "not in this build" if entry.number in written else "not written yet"
        rows.append(_row(entry.number, b, entry.title, entry.idea, entry.widgets, note))
    for number, b in sorted(by_number.items()):  # notebooks the map does not know yet
        rows.append(_row(number, b, b["title"], "", (), ""))
    page = _PAGE.format(
        budget=html.escape(budget),
        budget_note=html.escape(_BUDGET_NOTE[budget]),
        rows="\n".join(rows),
        date=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        commit=html.escape(_git_commit()),
        command=html.escape(command),
    )
    index = out_dir / "index.html"
    index.write_text(page, encoding="utf-8")
    return index


def _row(
    number: str,
    built: dict[str, Any] | None,
    title: str,
    idea: str,
    widgets: tuple[str, ...],
    missing_note: str,
) -> str:
    widgets_text = html.escape(", ".join(widgets) or "–")
    if built is None:
        cells = [number, f"{html.escape(title)} ({missing_note})"]
        seconds = ""
    elif built["html"] is None:
        cells = [
            number,
            f"{html.escape(built['title'])} (failed: {html.escape(built['error'])})",
        ]
        seconds = f"{built['seconds']:.0f} s"
    else:
        link = (
            f'<a href="{html.escape(built["html"])}">{html.escape(built["title"])}</a>'
        )
        if built["error"]:
            link += f" (failed: {html.escape(built['error'])})"
        cells = [number, link]
        seconds = f"{built['seconds']:.0f} s"
    idea_html = re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(idea))
    cells += [idea_html, widgets_text, seconds]
    cls = ' class="missing"' if built is None else ""
    return (
        f"<tr{cls}>"
        + "".join(
            f'<td class="num">{c}</td>' if i in (0, 4) else f"<td>{c}</td>"
            for i, c in enumerate(cells)
        )
        + "</tr>"
    )


def build(
    out_dir: str | Path = ROOT / "build" / "course",
    *,
    budget: str = "default",
    notebooks: list[Path] | None = None,
    timeout: int | None = None,
    log=print,
) -> Path:
    """Execute and export the course into `out_dir`; return the index page's path.

    `notebooks` defaults to every `NN_*.ipynb` under `notebooks/`.  A notebook
    that fails stops the build with papermill's error (the half-executed
    copy is kept under `out_dir/executed/` for inspection).  The pages render
    formulas from a local copy of MathJax (`bundle_mathjax`) when installed.
    """
    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {list(BUDGETS)}, got {budget!r}")
    out_dir = Path(out_dir)
    executed_dir = out_dir / "executed"
    executed_dir.mkdir(parents=True, exist_ok=True)
    notebooks = (
        course_notebooks() if notebooks is None else [Path(p) for p in notebooks]
    )
    if not notebooks:
        raise FileNotFoundError("no course notebooks (NN_name.ipynb) to build")
    mathjax_url = bundle_mathjax(out_dir, log=log)
    built = []
    for nb in notebooks:
        parameters = ci_parameters(nb) if budget == "ci" else {}
        log(
            f"[course] {nb.name}: executing ({budget} budget{', ' + str(parameters) if parameters else ''})"
        )
        start = time.perf_counter()
        executed = executed_dir / nb.name
        error = None
        try:
            execute(nb, executed, parameters, timeout=timeout)
        except Exception as err:  # papermill's error: keep building, report at the end
            error = f"{type(err).__name__}: {str(err).strip().splitlines()[-1] if str(err).strip() else ''}"
            log(f"[course] {nb.name}: FAILED: {err}")
        page = f"{nb.stem}.html"
        if executed.exists():
            export_html(executed, out_dir / page, mathjax_url=mathjax_url)
        seconds = time.perf_counter() - start
        log(f"[course] {nb.name}: {seconds:.1f} s -> {out_dir / page}")
        built.append(
            {
                "number": notebook_number(nb),
                "title": notebook_title(nb),
                "html": page if executed.exists() else None,
                "seconds": seconds,
                "error": error,
            }
        )
    command = f"python -m gmrl_lite.course --budget {budget}"
    index = write_index(out_dir, built, budget=budget, command=command)
    failed = [b for b in built if b["error"]]
    log(f"[course] {len(built)} notebook(s), {len(failed)} failed, index: {index}")
    if failed:
        names = ", ".join(f"{b['number']} ({b['error']})" for b in failed)
        raise CourseBuildError(
            f"{len(failed)} notebook(s) failed: {names}; see {index}"
        )
    return index


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite.course [--budget default|ci] [--out DIR] [NOTEBOOK ...]`."""
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite.course",
        description="Execute the course notebooks and export them as a static HTML site.",
    )
    parser.add_argument(
        "--budget",
        choices=BUDGETS,
        default="default",
        help="default: the notebooks' own parameters (the real figures); "
        "ci: the tiny budgets of tests/nbchecks (a quick smoke build)",
    )
    parser.add_argument(
        "--out",
        default=str(ROOT / "build" / "course"),
        help="output folder (default: build/course)",
    )
    parser.add_argument(
        "--timeout",
        type=int,
        default=None,
        help="seconds allowed per cell (default: no limit)",
    )
    parser.add_argument(
        "notebooks",
        nargs="*",
        help="notebooks to build (default: all of notebooks/NN_*.ipynb)",
    )
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    notebooks = [Path(p).resolve() for p in args.notebooks] or None
    start = time.perf_counter()
    try:
        index = build(
            args.out, budget=args.budget, notebooks=notebooks, timeout=args.timeout
        )
    except CourseBuildError as err:
        print(f"[course] {err} ({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        return 1
    print(f"[course] built {index} in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
