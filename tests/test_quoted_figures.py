"""The README's figures are the committed data's.  Its generated tables are
what `scripts/readme_tables.py` writes now, and every "d [low, high]"
in the README's text and the notebooks' markdown is a figure of one of the
README's tables (as rounded in the quote, either sign: "1988 [1484,
2423] episodes earlier" quotes −1988 [−2423, −1484]), unless it says when it
was ("… at 10 seeds").  And the count of finished confound runs the prose
quotes is the committed one.  So a table that moves as runs come in cannot
leave the words behind."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NUMBER = r"[−-]?\d[\d.]*"
FIGURE = re.compile(rf"({NUMBER}) \[({NUMBER}), ({NUMBER})\](?! at \d+ seeds)")
README = (ROOT / "README.md").read_text()


def figures(text: str) -> list[tuple[str, str, str]]:
    """Each "d [low, high]" of `text`, as written (− or -)."""
    return [
        tuple(s.replace("−", "-") for s in m.groups()) for m in FIGURE.finditer(text)
    ]


def rounded_as(value: float, quoted: str) -> bool:
    """`quoted` is `value` rounded to `quoted`'s decimals (9.67 as "10")."""
    decimals = len(quoted.split(".")[1]) if "." in quoted else 0
    return abs(value - float(quoted)) <= 0.5001 * 10**-decimals


def in_tables(quote: tuple[str, str, str], tables: list[tuple[str, str, str]]) -> bool:
    d, low, high = quote
    for row in tables:
        t = [float(v) for v in row]
        for value in (t, [-t[0], -t[2], -t[1]]):  # as in the table, or negated
            if all(rounded_as(v, q) for v, q in zip(value, quote, strict=True)):
                return True
    return False


def prose(text: str) -> str:
    """`text` without its table rows, its lines joined (a quote may wrap)."""
    return " ".join(
        line.strip() for line in text.splitlines() if not line.startswith("|")
    )


def markdown_of(notebook: Path) -> str:
    cells = json.loads(notebook.read_text())["cells"]
    return "\n".join(
        "".join(c["source"]) for c in cells if c["cell_type"] == "markdown"
    )


TABLES = [
    f for line in README.splitlines() if line.startswith("|") for f in figures(line)
]
TEXTS = {"README.md": prose(README)} | {
    p.name: prose(markdown_of(p)) for p in sorted((ROOT / "notebooks").glob("*.ipynb"))
}


def test_the_check_finds_a_stale_figure_and_passes_a_rounded_or_dated_one():
    tables = [("-1988", "-2423", "-1484"), ("0.827", "0.571", "1.09")]
    assert in_tables(("1988", "1484", "2423"), tables)  # negated
    assert in_tables(("0.83", "0.57", "1.09"), tables)  # rounded
    assert not in_tables(("1988", "1484", "2500"), tables)  # stale
    assert not figures("−1713 [−2417, −888] at 10 seeds")  # dated
    assert figures(prose("from 731 [362,\n  1062]")) == [("731", "362", "1062")]


@pytest.mark.parametrize("name", list(TEXTS))
def test_every_quoted_figure_is_in_a_generated_table(name: str):
    assert len(TABLES) > 100
    stale = [q for q in figures(TEXTS[name]) if not in_tables(q, TABLES)]
    assert stale == [], f"{name} quotes figures no README table has: {stale}"


def test_the_quoted_count_of_finished_confound_runs_is_the_committed_one():
    runs = len(list((ROOT / "data" / "robot_cell_confounds" / "runs").glob("*.json")))
    quoted = {
        name: [int(n) for n in re.findall(r"(\d+) of 750", text)]
        for name, text in TEXTS.items()
    }
    assert quoted["README.md"] and quoted["07_network_size.ipynb"]
    assert {n for counts in quoted.values() for n in counts} == {runs}


def test_the_readmes_generated_tables_are_the_committed_datas():
    """Each table between a pair of markers is what `scripts/readme_tables.py`
    writes from the committed data now."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "readme_tables", ROOT / "scripts" / "readme_tables.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name, table in module.TABLES.items():
        shown = README.split(f"<!-- {name}: generated -->\n")[1]
        shown = shown.split(f"\n<!-- end {name} -->")[0]
        assert shown == table(), (
            f"README's {name!r} is not the data's: rerun the script"
        )
