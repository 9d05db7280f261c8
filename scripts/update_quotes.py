"""Bring the figures the prose quotes up to date after the README's tables moved.

    git show HEAD:README.md > /tmp/old.md
    PYTHONPATH=. python scripts/readme_tables.py
    PYTHONPATH=. python scripts/update_quotes.py /tmp/old.md notebooks/0[4-7]*.ipynb

A quote is a "d [low, high]" in the README's text or a notebook's markdown.
One that no current table has is found among OLD's tables (as rounded in
the quote, either sign); the same cell of the current README (same table,
same row by its label cells without seed counts, same column, same place in
the cell) gives its new figure: the cell's text as the table writes it,
with the quote's sign and minus sign (a quoted "17 [5.12, 25]" whose cell
became "0.557 [-33, 19]" is written "0.557 [−33, 19]", not rounded to the
old quote's "1").  Prints each change and each quote it cannot place.  The
words around a figure are not touched: read each change, since a CI that
now excludes zero may need "no different" to become "earlier".
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable
from pathlib import Path

NUMBER = r"[−-]?\d[\d.]*"
FIGURE = re.compile(rf"({NUMBER})\s+\[({NUMBER}),\s+({NUMBER})\](?!\s+at \d+ seeds)")
"""A quoted figure, "d [low, high]", unless it says when it was ("… at 10 seeds")."""

Figure = tuple[str, str, str]
"""A figure as its table writes it: ("-754", "-1065", "12")."""


def number(text: str) -> float:
    return float(text.replace("−", "-"))


def decimals(quoted: str) -> int:
    return len(quoted.split(".")[1]) if "." in quoted else 0


def rounded_as(value: float, quoted: str) -> bool:
    """`quoted` is `value` rounded to `quoted`'s decimals (9.67 as "10")."""
    return abs(value - number(quoted)) <= 0.5001 * 10 ** -decimals(quoted)


def minus(text: str) -> str:
    """`text`'s number negated, as written: "-33" for "33", "0" for "0"."""
    if number(text) == 0:
        return text
    return text[1:] if text[0] in "-−" else "-" + text


def negated(t: Figure) -> Figure:
    """The figure of b − a for a − b's: "1988 [1484, 2423] earlier" for −1988 …"""
    return (minus(t[0]), minus(t[2]), minus(t[1]))


def quotes(figure: Figure, quote: tuple[str, str, str]) -> int:
    """1 if `quote` is `figure` as rounded, −1 if it is its negation, else 0."""
    for sign, value in ((1, figure), (-1, negated(figure))):
        if all(rounded_as(number(v), q) for v, q in zip(value, quote, strict=True)):
            return sign
    return 0


def table_cells(text: str) -> dict[tuple, Figure]:
    """Every figure of `text`'s tables by (heading, row label, column, place):
    the heading is the last marker, heading or bold line above the table; the
    label its row's cells without figures, seed counts "(20)" dropped."""
    cells, heading = {}, ""
    for line in text.splitlines():
        if not line.startswith("|"):
            heading = line.strip() if line.startswith(("**", "#", "<!--")) else heading
            continue
        row = [c.strip() for c in line.strip().strip("|").split("|")]
        label = tuple(re.sub(r" \(\d+\)", "", c) for c in row if not FIGURE.search(c))
        for column, cell in enumerate(row):
            for k, m in enumerate(FIGURE.finditer(cell)):
                before = cell[: m.start()].split(";")[-1].strip()  # "a vs b, figure:"
                cells[heading, label, column, before or k] = m.groups()
    return cells


def prose_quotes(text: str) -> list[re.Match]:
    """The quotes in `text` outside its table rows."""
    rows, pos = [], 0
    for line in text.splitlines(keepends=True):
        if line.startswith("|"):
            rows.append((pos, pos + len(line)))
        pos += len(line)
    found = FIGURE.finditer(text)
    return [m for m in found if not any(a <= m.start() < b for a, b in rows)]


def known(m: re.Match, figures: Iterable[Figure]) -> bool:
    """Whether the quote `m` is one of `figures` (as rounded, either sign)."""
    return any(quotes(t, m.groups()) for t in figures)


def stale(text: str, tables: list[Figure]) -> list[str]:
    """The quotes of `text` that no figure of `tables` is."""
    return [m.group(0) for m in prose_quotes(text) if not known(m, tables)]


def update(text: str, old: dict, new: dict, where: str) -> str:
    """`text` with each stale quote of an `old` table cell replaced by that
    cell's `new` figure."""
    pieces, last = [], 0
    for m in prose_quotes(text):
        if known(m, new.values()):
            continue
        hit = next(
            (
                (key, s)
                for key, t in old.items()
                if key in new and (s := quotes(t, m.groups()))
            ),
            None,
        )
        if hit is None:
            print(f"{where}: cannot place {m.group(0)!r}")
            continue
        key, sign = hit
        value = new[key] if sign == 1 else negated(new[key])
        dash = "-" if "-" in m.group(0) else "−"  # the quote's own minus sign
        raw = out = m.group(0)
        for i in (3, 2, 1):  # from the right, so the spans stay valid
            a, b = m.start(i) - m.start(), m.end(i) - m.start()
            out = out[:a] + value[i - 1].replace("-", dash) + out[b:]
        pieces += [text[last : m.start()], out]
        last = m.end()
        print(f"{where}: {raw!r} -> {out!r}  [{key[1]}, column {key[2]}]")
    return "".join(pieces) + text[last:]


def main(argv: list[str]) -> int:
    import nbformat

    old = table_cells(Path(argv[0]).read_text())
    readme = Path("README.md")
    text = readme.read_text()
    new = table_cells(text)
    readme.write_text(update(text, old, new, "README.md"))
    for name in argv[1:]:
        nb = nbformat.read(name, 4)
        for cell in (c for c in nb.cells if c.cell_type == "markdown"):
            cell.source = update(cell.source, old, new, name)
        nbformat.write(nb, name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
