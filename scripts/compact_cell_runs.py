"""Rewrite the committed robot-cell runs in the compact form (issue 18
item 7, issue 20 item 3): about 126 KB per run by `du` instead of ~184 KB.

    PYTHONPATH=. python scripts/compact_cell_runs.py [STUDY_FOLDER ...]

(default: data/robot_cell and data/robot_cell_confounds).  For every run
`runs/<key>.json` with its tables `runs/<key>/*.parquet`, in this order:

1. the first training episode that succeeded from an empty start and the
   spike ratio are computed from the full old tables (every training
   episode) and stored in the JSON's summary (`first_empty_start_success`,
   `spike_ratio`: what `cell_study.summary_frame` derived from them), and
   the JSON's curve is rounded to 6 significant digits, one row a line;
2. episodes.parquet loses `reward_six_axis` where it equals `reward_scara`
   in every row (a shared reward; `cell_records.read_table` restores it);
3. updates.parquet is coarsened to 5-episode bins (mean of the means, max
   of the maxima);
4. layers.parquet stores its shares (active_mask, mean_momentum,
   active_neuron_share, all in [0, 1]) as float16.

Every file is written atomically, and a run already compact is left as it
is, so running the script again (or on a folder of which a part is new)
changes nothing but the new runs.  `compact_study(folder)` does one study
folder, `cell_records.compact_run(runs, key)` one run (the copy script of
the running sweep calls it on each run it brings in).  The report tables
(summary.csv, ...) do not change: rebuild them with
`python -m gmrl_lite study robot-cell --report-only` to check.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gmrl_lite.cell_records import compact_run

ROOT = Path(__file__).resolve().parents[1]
STUDIES = (ROOT / "data" / "robot_cell", ROOT / "data" / "robot_cell_confounds")


def compact_study(folder: Path) -> tuple[int, int]:
    """Compact every finished run (a JSON with its table folder) of the study
    in `folder`; returns (runs, runs changed)."""
    runs = Path(folder) / "runs"
    keys = sorted(p.stem for p in runs.glob("*.json") if (runs / p.stem).is_dir())
    changed = sum(compact_run(runs, key) for key in keys)
    return len(keys), changed


def main(argv: list[str]) -> int:
    for folder in [Path(a) for a in argv] or STUDIES:
        total, changed = compact_study(folder)
        print(f"{folder}: {total} runs, {changed} rewritten")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
