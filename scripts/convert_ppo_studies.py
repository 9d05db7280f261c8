"""One-off (issue 19): convert the old PPO study tables into sweep folders.

The old runner (gmrl_lite/ppo_studies.py, removed) wrote data/<study>/ as
summary.csv, curves.csv, evals.csv, table.csv and its own PROVENANCE.json.
This rewrites each folder in place in the sweep engine's format, what
`gmrl_lite.sweep.load` reads: results.csv (one row per run, keyed by the old
run name: these keys are NOT those of a fresh plan of the matching spec, whose
trainer and ppo.Config changed since), curves.csv (the curves, and the
evaluations as rows with eval_return) and PROVENANCE.json (the sweep schema,
the old provenance under "converted_from").  Every number is copied as read;
the script checks that `gmrl_lite.results.table` of the converted runs equals
the old table.csv in every figure, then removes the old files.

    python scripts/convert_ppo_studies.py   # from the repository root, once
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pandas as pd

from gmrl_lite.config import write_json, write_table
from gmrl_lite.results import read, table

FOLDERS = {  # folder: the spec that remakes it with the current trainer
    "data/cartpole": "sweeps/cartpole_study.toml",
    "data/mujoco": "sweeps/mujoco_small.toml",
    "data/mujoco-issue": "sweeps/mujoco_issue.toml",
    "data/atari": "sweeps/atari_small.toml",
}
CELL = ["env_id", "method", "seed"]


def run_name(env_id: str, method: str, seed: int) -> str:
    """The old runner's run name, the converted run's key."""
    return f"{env_id.replace('/', '_')}__{method}__s{seed}"


def convert(folder: Path, spec: str, commit: str) -> None:
    from gmrl_lite.sweep import Spec

    old = json.loads((folder / "PROVENANCE.json").read_text())
    summary = pd.read_csv(folder / "summary.csv")
    curves = pd.read_csv(folder / "curves.csv")
    evals = pd.read_csv(folder / "evals.csv")
    keys = [run_name(*cell) for cell in summary[CELL].itertuples(index=False)]
    steps = summary["env_id"].map(old["steps_per_env"])
    results = summary[CELL].assign(total_timesteps=steps)
    results = pd.concat([results, summary.drop(columns=CELL)], axis=1)
    results.insert(0, "key", keys)
    key_of = dict(zip(map(tuple, summary[CELL].to_numpy().tolist()), keys, strict=True))
    rows = pd.concat([curves, evals], ignore_index=True)  # curves first, then evals
    rows.insert(0, "key", [key_of[tuple(c)] for c in rows[CELL].to_numpy().tolist()])
    order = {key: i for i, key in enumerate(keys)}  # one run's rows together
    rows = rows.sort_values("key", key=lambda k: k.map(order), kind="stable")
    rows = rows.drop(columns=CELL)
    write_table(folder / "results.csv", results)
    write_table(folder / "curves.csv", rows)
    # the check: the converted runs give the old table's figures, all of them
    back, _ = read(folder)
    new = table(back)
    before = pd.read_csv(folder / "table.csv")
    pd.testing.assert_frame_equal(new[before.columns], before, check_exact=True)
    sweep = Spec.from_file(spec)
    write_json(
        folder / "PROVENANCE.json",
        {
            "sweep": sweep.name,
            "command": f"python -m gmrl_lite sweep {spec}",
            "runs": len(results),
            "runs_finished": len(results),
            "trainer": "ppo",
            "seeds": sorted(int(s) for s in results["seed"].unique()),
            "base": sweep.base,
            "grid": sweep.grid,
            "sample": [],
            "version": old["package_version"],
            "commit": old["git_commit"],
            "date": old["date"],
            "made_by": (
                f"the old PPO study runner (gmrl_lite/ppo_studies.py) at commit "
                f"{old['git_commit']}: {old['command']}; converted to this format "
                f"by scripts/convert_ppo_studies.py at commit {commit} (numbers "
                "copied as read; gmrl_lite.results.table of them equals the old "
                "table.csv in every figure)"
            ),
            "keys": (
                "the old run names <env>__<method>__s<seed>, not the keys of a "
                f"fresh plan of {spec}: ppo.py was rewritten and its Config changed "
                f"since, so `command` remakes the study into {sweep.out}/ with new "
                "keys (and new numbers), never into this folder"
            ),
            "sessions": [],
            "converted_from": old,
        },
    )
    for name in ("summary.csv", "evals.csv", "table.csv"):
        (folder / name).unlink()


def main() -> None:
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    for folder, spec in FOLDERS.items():
        convert(Path(folder), spec, commit)
        print(f"{folder}: converted, table.csv figures identical")


if __name__ == "__main__":
    main()
