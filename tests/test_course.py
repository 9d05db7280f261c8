"""The static course site (gmrl_lite.course): order, titles, index page, one real build."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest
from browser_support import EXPLORER_SOURCE

from gmrl_lite.course import (
    COURSE_MAP,
    MATHJAX,
    build,
    bundle_mathjax,
    course_notebooks,
    notebook_number,
    notebook_title,
    write_index,
)

ROOT = Path(__file__).resolve().parents[1]


def _nb(path: Path, heading: str) -> Path:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell(f"Some text\n\n## {heading}\n\nmore")]
    nbformat.write(nb, str(path))
    return path


def test_the_map_is_the_whole_course_in_order():
    assert [e.number for e in COURSE_MAP] == [f"{n:02d}" for n in range(12)]
    assert "λ" in COURSE_MAP[1].widgets and COURSE_MAP[0].widgets == ()


def test_notebooks_are_ordered_by_prefix_and_titled_by_first_heading(tmp_path: Path):
    for name in ("10_atari.ipynb", "02_cell.ipynb", "00_start.ipynb", "notes.ipynb"):
        _nb(tmp_path / name, f"Title of {name}")
    found = course_notebooks(tmp_path)
    assert [p.name for p in found] == [
        "00_start.ipynb",
        "02_cell.ipynb",
        "10_atari.ipynb",
    ]
    assert notebook_title(found[1]) == "Title of 02_cell.ipynb"
    assert notebook_number(found[2]) == "10"
    with pytest.raises(ValueError, match="NN_name.ipynb"):
        notebook_number("notes.ipynb")


def test_index_links_built_notebooks_in_teaching_order(tmp_path: Path):
    built = [
        {
            "number": "02",
            "title": "Two",
            "html": "02_b.html",
            "seconds": 3.0,
            "error": None,
        },
        {
            "number": "00",
            "title": "Zero",
            "html": "00_a.html",
            "seconds": 1.0,
            "error": None,
        },
        {
            "number": "12",
            "title": "Extra",
            "html": "12_c.html",
            "seconds": 1.0,
            "error": "Boom",
        },
    ]
    page = write_index(tmp_path, built, budget="ci", command="x").read_text()
    links = re.findall(r'href="([^"]+)"', page)
    assert links == ["00_a.html", "02_b.html", "12_c.html"]
    assert "failed: Boom" in page and "tiny CI budgets" in page


@pytest.fixture(scope="module")
def start_here_site(tmp_path_factory) -> Path:
    """The site built from notebook 00 alone at the CI budget (the one real build)."""
    out = tmp_path_factory.mktemp("course")
    build(
        out,
        budget="ci",
        notebooks=[ROOT / "notebooks" / "00_start_here.ipynb"],
        log=lambda _: None,
    )
    return out


def test_build_executes_and_exports_start_here(start_here_site: Path):
    page = (start_here_site / "00_start_here.html").read_text()
    assert "Start here" in page
    assert "recorded" not in page and "x-gmrl-record" not in page  # records: invisible
    assert 'href="00_start_here.html"' in (start_here_site / "index.html").read_text()
    with pytest.raises(ValueError, match="budget must be one of"):
        build(start_here_site, budget="huge")


@pytest.mark.skipif(
    not (MATHJAX / "MathJax.js").exists(),
    reason=f"no MathJax at {MATHJAX}: apt-get install libjs-mathjax (make test does, as root)",
)
def test_pages_render_formulas_from_the_bundled_mathjax(start_here_site: Path):
    page = (start_here_site / "00_start_here.html").read_text()
    assert '<script src="mathjax/MathJax.js?config=TeX-AMS_CHTML-full,Safe">' in page
    assert not re.search(r"https://[^\"']*mathjax", page, re.IGNORECASE)
    assert (start_here_site / "mathjax" / "MathJax.js").is_file()
    assert (start_here_site / "mathjax" / "jax" / "output" / "CommonHTML").is_dir()


def test_without_mathjax_the_pages_use_the_cdn_and_say_so(tmp_path: Path):
    said = []
    assert bundle_mathjax(tmp_path, source=tmp_path / "none", log=said.append) is None
    assert len(said) == 1 and "network access" in said[0] and "libjs-mathjax" in said[0]
    assert not (tmp_path / "mathjax").exists()


def test_a_page_shows_an_explorer_as_its_figure_with_no_widget_scripts(tmp_path: Path):
    """An executed explorer keeps its widget state in the notebook; the page
    drops it, so the explorer's first figure shows as a plain PNG offline."""
    from gmrl_lite.course import execute, export_html

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(EXPLORER_SOURCE)]
    source, executed = tmp_path / "explorer.ipynb", tmp_path / "executed.ipynb"
    nbformat.write(nb, str(source))
    execute(source, executed, {})
    assert nbformat.read(str(executed), as_version=4).metadata.get("widgets")
    export_html(executed, tmp_path / "explorer.html")
    page = (tmp_path / "explorer.html").read_text()
    assert re.search(r'<img [^>]*src="data:image/png;base64,', page)
    assert "application/vnd.jupyter.widget-state+json" not in page
    assert "unpkg.com" not in page and "@jupyter-widgets/html-manager" not in page
