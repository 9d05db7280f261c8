"""Rewrite stored robot-cell runs in the form `cell_records.save` writes
(issue 18 item 7, issue 20 item 3): about 80 KB per run (JSON and tables)
instead of ~115 KB (the first compact form) or ~184 KB (the original one).

    PYTHONPATH=. python scripts/compact_cell_runs.py [STUDY_FOLDER ...]

(default: data/robot_cell and data/robot_cell_confounds).  For every run
`runs/<key>.json` with its tables `runs/<key>/*.parquet`, in this order:

1. if the JSON's summary lacks them, the first training episode that
   succeeded from an empty start and the spike ratio, from the full old
   tables (every training episode: what `cell_study.summary_frame` derived
   from them); the JSON's curve rounded to 6 significant digits, one row a
   line;
2. episodes.parquet without the columns `cell_records.derived_columns`
   gives (`reward_six_axis` of a shared reward, `wp_six_axis`);
3. updates.parquet per 5 training episodes (mean of the means, max of the
   maxima), from a table per episode;
4. layers.parquet per 100 training episodes (the mean of the finer bins, or
   of the rows every `layer_stats_every` updates);

every table in `cell_records.parquet_bytes`' encoding.  A file is replaced
(atomically) only when its new bytes differ, so running the script again,
or on a folder of which a part is new, changes nothing but the new runs.
`compact_study(folder)` does one study folder, `compact_run(runs, key)` one
run (for a script that brings in runs of a sweep still writing the old form).
The report tables (summary.csv, ...) do not change: rebuild them with
`python -m gmrl_lite study robot-cell --report-only` to check.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from gmrl_lite.cell_records import (
    UPDATE_BIN,
    coarse_layers,
    coarse_updates,
    compact_episodes,
    parquet_bytes,
    read_table,
    round_figures,
    schedule_figures,
)
from gmrl_lite.config import dumps_json, write_atomic

ROOT = Path(__file__).resolve().parents[1]
STUDIES = (ROOT / "data" / "robot_cell", ROOT / "data" / "robot_cell_confounds")
FIGURES = {"first_empty_start_success", "spike_ratio"}


def replace(path: Path, data: bytes | str) -> bool:
    """Write `data` to `path` atomically unless it holds it already; returns
    whether it wrote."""
    data = data.encode() if isinstance(data, str) else data
    if path.exists() and path.read_bytes() == data:
        return False
    write_atomic(path, data)
    return True


def compact_run(runs: Path, key: str) -> bool:
    """Rewrite the stored run `key` in `runs` (runs/<key>.json and
    runs/<key>/*.parquet) in the current form, the JSON first (its figures
    need the old per-episode updates).  Idempotent: returns whether any
    file changed."""
    path, folder = Path(runs) / f"{key}.json", Path(runs) / key
    data = json.loads(path.read_text())
    updates = pd.read_parquet(folder / "updates.parquet")
    if not FIGURES <= set(data["summary"]):
        if (updates.episode % UPDATE_BIN == 0).all():
            raise ValueError(f"{folder}: coarse updates but no figures in {path.name}")
        episodes, config = read_table(folder, "episodes"), data["config"]
        data["summary"].update(
            schedule_figures(
                episodes, updates, config["eta_repeat"], config["episodes"]
            )
        )
    if "curve" in data:
        data["curve"] = round_figures(data["curve"])
    changed = replace(path, dumps_json(data, rows="curve") + "\n")
    tables = {
        "episodes": compact_episodes(read_table(folder, "episodes")),
        "updates": coarse_updates(updates),
        "layers": coarse_layers(pd.read_parquet(folder / "layers.parquet")),
    }
    for name, table in tables.items():
        changed |= replace(folder / f"{name}.parquet", parquet_bytes(table))
    return changed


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
