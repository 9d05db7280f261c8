"""The README's figures are the committed data's.  Its generated tables are
what `scripts/readme_tables.py` writes now, and every "d [low, high]" in the
README's text and the notebooks' markdown is a figure of one of the README's
tables (as rounded in the quote, either sign: "1988 [1484, 2423] episodes
earlier" quotes −1988 [−2423, −1484]), unless it says when it was ("… at 10
seeds").  And the count of finished confound runs the prose quotes is the
committed one.  So a table that moves as runs come in cannot leave the words
behind (`scripts/update_quotes.py` brings them up to date)."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def script(name: str):
    """A module of scripts/, loaded from its file."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


quotes = script("update_quotes")
TABLES = list(quotes.table_cells(README).values())


def markdown_of(notebook: Path) -> str:
    cells = json.loads(notebook.read_text())["cells"]
    return "\n".join(
        "".join(c["source"]) for c in cells if c["cell_type"] == "markdown"
    )


TEXTS = {"README.md": README} | {
    p.name: markdown_of(p) for p in sorted((ROOT / "notebooks").glob("*.ipynb"))
}


def test_a_quote_is_found_rounded_negated_wrapped_or_dated():
    tables = [("-1988", "-2423", "-1484"), ("0.827", "0.571", "1.09")]
    assert quotes.stale("1988 [1484, 2423] earlier; 0.83 [0.57, 1.09]", tables) == []
    assert quotes.stale("by 1988\n  [1484, 2500]", tables) == ["1988\n  [1484, 2500]"]
    assert quotes.stale("−1713 [−2417, −888] at 10 seeds", tables) == []
    assert quotes.stale("| row | 1 [2, 3] |\n", tables) == []  # a table's own


def test_update_writes_the_cells_new_figure_as_the_quote_wrote_the_old():
    old = "**t**\n\n| q | a (10) | x |\n| --- | --- | --- |\n| lr | f (10) | -731 [-1062, -362] |\n"
    new = old.replace("(10)", "(20)").replace("-731 [-1062, -362]", "-754 [-1065, 12]")
    text = "converges 731 [362,\n  1062] later; 9.9 [1, 2]"
    out = quotes.update(text, quotes.table_cells(old), quotes.table_cells(new), "t")
    assert out == "converges 754 [−12,\n  1065] later; 9.9 [1, 2]"  # 9.9: not placed


def test_update_writes_the_new_cell_as_the_table_does():
    old = "**t**\n\n| q | a (10) | x |\n| --- | --- | --- |\n| lr | f (10) | 17 [5.12, 25] |\n"
    new = old.replace("(10)", "(20)").replace("17 [5.12, 25]", "0.557 [-33, 19]")
    text = "collects more (17 [5.1, 25]); less by −17 [−25, −5.1]"
    out = quotes.update(text, quotes.table_cells(old), quotes.table_cells(new), "t")
    # not "1 [−33, 19]" (the old quote's rounding) nor "−33.00" (its decimals)
    assert out == "collects more (0.557 [−33, 19]); less by −0.557 [−19, 33]"


@pytest.mark.parametrize("name", list(TEXTS))
def test_every_quoted_figure_is_in_a_readme_table(name: str):
    assert len(TABLES) > 100
    stale = quotes.stale(TEXTS[name], TABLES)
    assert stale == [], f"{name} quotes figures no README table has: {stale}"


def test_the_quoted_count_of_finished_confound_runs_is_the_committed_one():
    runs = len(list((ROOT / "data" / "robot_cell_confounds" / "runs").glob("*.json")))
    counted = r"(\d+) of 750|[Aa]ll (750) runs"  # "660 of 750 runs", "All 750 runs"
    quoted = {
        name: [int(a or b) for a, b in re.findall(counted, " ".join(text.split()))]
        for name, text in TEXTS.items()
    }
    assert quoted["README.md"] and quoted["07_network_size.ipynb"]
    assert {n for counts in quoted.values() for n in counts} == {runs}


def test_the_readmes_generated_tables_are_the_committed_datas():
    """Each table between a pair of markers is what `scripts/readme_tables.py`
    writes from the committed data now."""
    for name, table in script("readme_tables").TABLES.items():
        shown = README.split(f"<!-- {name}: generated -->\n")[1]
        shown = shown.split(f"\n<!-- end {name} -->")[0]
        assert shown == table(), (
            f"README's {name!r} is not the data's: rerun the script"
        )
