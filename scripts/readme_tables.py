"""Write the README's generated tables from the committed runs.

    PYTHONPATH=. python scripts/readme_tables.py

Replaces what lies between each pair of markers with its table; the prose
around the tables is written by hand and stays as it is:
- ``<!-- confounds tables: generated -->`` … ``<!-- end confounds tables -->``:
  ``python -m gmrl_lite study robot-cell-confounds --markdown``;
- ``<!-- mujoco reproduction: generated -->`` … ``<!-- end mujoco reproduction -->``:
  ``gmrl_lite.results.controlled_verdicts`` of ``data/mujoco-issue/`` and
  ``data/halfcheetah_confounds/`` (their tables: ``python -m gmrl_lite sweep
  sweeps/halfcheetah_confounds.toml --report-only``);
- ``<!-- sb3 level: generated -->`` … ``<!-- end sb3 level -->``:
  ``gmrl_lite.bench.ppo.level_table`` of ``data/halfcheetah_sb3/`` (its runs:
  ``python -m gmrl_lite bench ppo --sets halfcheetah --seeds 3 --steps 1000000
  --out data/halfcheetah_sb3``).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def confounds() -> str:
    command = [sys.executable, "-m", "gmrl_lite", "study", "robot-cell-confounds"]
    return subprocess.run(
        [*command, "--markdown"], check=True, capture_output=True, text=True
    ).stdout.strip()


def mujoco() -> str:
    from gmrl_lite.cell_study import md_table
    from gmrl_lite.results import controlled_verdicts, read

    ours, _ = read(ROOT / "data" / "mujoco-issue")
    controlled, _ = read(ROOT / "data" / "halfcheetah_confounds")
    return "\n".join(md_table(controlled_verdicts(ours, controlled)))


def sb3_level() -> str:
    import pandas as pd

    from gmrl_lite.bench.ppo import level_table
    from gmrl_lite.cell_study import md_table

    results = pd.read_csv(ROOT / "data" / "halfcheetah_sb3" / "results.csv")
    return "\n".join(md_table(level_table(results)))


TABLES = {
    "confounds tables": confounds,
    "mujoco reproduction": mujoco,
    "sb3 level": sb3_level,
}


def main() -> int:
    readme = ROOT / "README.md"
    text = old = readme.read_text()
    for name, table in TABLES.items():
        begin, end = f"<!-- {name}: generated -->", f"<!-- end {name} -->"
        head, rest = text.split(begin)
        _, tail = rest.split(end)
        text = f"{head}{begin}\n{table()}\n{end}{tail}"
    tmp = readme.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(readme)
    print("README.md: generated tables", "unchanged" if text == old else "rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
