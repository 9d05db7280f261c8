"""Write the README's generated confounds tables from the committed runs.

    PYTHONPATH=. python scripts/readme_tables.py

Replaces what lies between ``<!-- confounds tables: generated -->`` and
``<!-- end confounds tables -->`` with the output of
``python -m gmrl_lite study robot-cell-confounds --markdown``; the prose
around the tables is written by hand and stays as it is.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BEGIN, END = "<!-- confounds tables: generated -->", "<!-- end confounds tables -->"


def main() -> int:
    readme = Path(__file__).resolve().parents[1] / "README.md"
    command = [sys.executable, "-m", "gmrl_lite", "study", "robot-cell-confounds"]
    tables = subprocess.run(
        [*command, "--markdown"], check=True, capture_output=True, text=True
    ).stdout.strip()
    text = readme.read_text()
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    new = f"{head}{BEGIN}\n{tables}\n{END}{tail}"
    tmp = readme.with_suffix(".md.tmp")
    tmp.write_text(new)
    tmp.replace(readme)
    print("README.md: confounds tables", "unchanged" if new == text else "rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
