"""`python -m gmrl_lite study robot-cell`: the paper's robot-cell study.

WOGM, F-WGM, U-WGM, M-WGM and AM-WGM × 10 seeds on the paper's 2×10
network, and the robustness runs on a 3×20 network (WOGM, M-WGM λ = 0.5,
M-WGM λ = 0.75) × 10 seeds; each 5000 training + 4000 test episodes.

Resumable: each run is keyed by a hash of its config, and a run whose
folder holds `summary.json` is kept and skipped.  Runs go to parallel
processes (one torch thread each).  What is stored per run, compactly, under
`data/robot_cell/runs/<key>/`:

- `episodes.parquet`: every training and test episode (A2C's records);
- `updates.parquet`: per training episode and robot, the mean and the max
  of Σ|M∘u| over that episode's updates (the paper's "gradients
  propagating", and its spikes);
- `layers.parquet`: per 50 training episodes, robot and layer, the mean
  share of active weights and of active neurons;
- `config.json`, `summary.json`.

`data/robot_cell/PROVENANCE.json` names the command, package version, git
commit, date, workers and wall time; `data/robot_cell/summary.csv` has one
row per run.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import pandas as pd

from gmrl_lite.a2c import A2CConfig, provenance, train
from gmrl_lite.config import write_json, write_table
from gmrl_lite.stats import (
    bootstrap_ci,
    difference_ci,
    iqm,
    probability_of_improvement,
    verdict,
)

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = ROOT / "data" / "robot_cell"
METHODS = ("wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm")
LARGE = (20, 20, 20)
BUDGETS = {
    "paper": dict(episodes=5000, test_episodes=4000),
    "ci": dict(episodes=12, test_episodes=4, num_envs=2, test_num_envs=2),
}


def study_configs(
    seeds: int = 10, budget: str = "paper", **overrides: Any
) -> list[tuple[str, A2CConfig]]:
    """(group, config) of every run of the study: `group` is "methods" or
    "network size"."""
    base = {**BUDGETS[budget], **overrides}
    runs = []
    for s in range(seeds):  # seed by seed, so a study cut short is balanced
        runs += [("methods", A2CConfig(method=m, seed=s, **base)) for m in METHODS]
        for method, lam in (("wogm", 0.5), ("m-wgm", 0.5), ("m-wgm", 0.75)):
            runs.append(
                (
                    "network size",
                    A2CConfig(
                        method=method, lam=lam, seed=s, body=LARGE, head=LARGE, **base
                    ),
                )
            )
    return runs


def run_key(config: A2CConfig) -> str:
    """A short hash of the whole config: the run's folder name."""
    text = json.dumps(dataclasses.asdict(config), sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def compact(result: Any, bin_episodes: int = 50) -> dict[str, pd.DataFrame]:
    """The small tables stored for one run."""
    ep = result.episodes.copy()
    for col in ("steps", "episode", "wp1", "wp2", "wp_scara", "wp_six_axis"):
        ep[col] = ep[col].astype("int32")
    for col in ("reward_scara", "reward_six_axis", "lam_scara", "lam_six_axis"):
        ep[col] = ep[col].astype("float32")
    up = result.updates
    updates = (
        up.groupby(["episode", "robot"], sort=True)
        .update_abs_sum.agg(["mean", "max"])
        .rename(columns={"mean": "update_abs_sum", "max": "update_abs_max"})
        .reset_index()
        .astype({"update_abs_sum": "float32", "update_abs_max": "float32"})
    )
    layers = result.layers.copy()
    layers["episode_bin"] = (layers.episode // bin_episodes) * bin_episodes
    layers["active_neuron_share"] = layers.active_neurons / layers.neurons
    layers = (
        layers.groupby(["episode_bin", "robot", "layer"], sort=True)[
            ["active_mask", "mean_momentum", "active_neuron_share", "update_abs_sum"]
        ]
        .mean()
        .reset_index()
        .astype(
            {
                "active_mask": "float32",
                "mean_momentum": "float32",
                "active_neuron_share": "float32",
                "update_abs_sum": "float32",
            }
        )
    )
    return {"episodes": ep, "updates": updates, "layers": layers}


def run_one(
    group: str, config: A2CConfig, folder: str, command: list[str] | None = None
) -> dict[str, Any]:
    """Train and test one run and store its compact tables (atomically, the
    summary last, so a folder with summary.json is complete)."""
    import torch

    torch.set_num_threads(1)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    result = train(config, progress=False)
    seconds = time.perf_counter() - started
    for name, table in compact(result).items():
        write_table(out / f"{name}.parquet", table)
    write_json(out / "config.json", dataclasses.asdict(config))
    summary = {
        **result.summary,
        "group": group,
        "seconds": seconds,
        "provenance": provenance(command),
    }
    write_json(out / "summary.json", summary)
    return summary


def summary_row(
    key: str, group: str, config: A2CConfig, summary: dict[str, Any]
) -> dict[str, Any]:
    train_s, test_s = summary.get("train", {}), summary.get("test", {})
    return {
        "key": key,
        "group": group,
        "method": config.method,
        "lam": config.lam,
        "network": "x".join(map(str, config.body)),
        "seed": config.seed,
        "seconds": summary.get("seconds"),
        **{f"train_{k}": v for k, v in train_s.items()},
        **{f"test_{k}": v for k, v in test_s.items()},
    }


def spike_ratio(
    updates: pd.DataFrame,
    first_success: int | None,
    eta_repeat: int = 1000,
    episodes: int = 5000,
    before: int = 100,
    after: int = 20,
) -> float | None:
    """How much Σ|M∘u| jumps at the schedule's recomputations: at each point
    p = first success + k·η_repeat (k ≥ 1; at k = 0 the first mask only
    switches on), the largest update in the `after` episodes from p over the
    median update of the `before` episodes up to p, averaged over points.
    For WOGM the same points are a control: no mask changes there."""
    if first_success is None or pd.isna(first_success):
        return None
    by_episode = updates.groupby("episode").agg(
        typical=("update_abs_sum", "mean"), peak=("update_abs_max", "max")
    )
    ratios = []
    point = int(first_success) + eta_repeat
    while point + after <= episodes:
        typical = by_episode.typical.loc[point - before : point - 1].median()
        peak = by_episode.peak.loc[point : point + after].max()
        if typical > 0:
            ratios.append(float(peak / typical))
        point += eta_repeat
    return float(sum(ratios) / len(ratios)) if ratios else None


def setting(row: pd.Series) -> str:
    """A readable name of a run's setting: method, λ for the large network."""
    if row["network"] == "10x10":
        return row["method"]
    return f"{row['method']} {row['network']}" + (
        f" λ={row['lam']}" if row["method"] != "wogm" else ""
    )


def report(summary: pd.DataFrame, episodes_limit: int = 5000) -> pd.DataFrame:
    """Per setting, over seeds: IQM and 95 % bootstrap CI of the headline
    figures.  A run that never converged (100-episode success rate ≥ 0.9)
    counts as converging at `episodes_limit` + 1 (a censored value, so the
    IQM is a lower bound there)."""
    summary = summary.copy()
    summary["setting"] = summary.apply(setting, axis=1)
    summary["converged"] = summary["train_converged_episode"].fillna(episodes_limit + 1)
    figures = {
        "converged": "episode the 100-episode training success rate first reached 0.9",
        "train_first_success_episode": "first successful training episode",
        "test_success_rate": "share of the 4000 test episodes that complete 20 + 20",
        "test_reward_scara": "mean test reward per episode (each robot gets the team reward)",
        "test_task_time_median": "median steps of the successful test episodes (optimum 83)",
        "test_wp_per_episode": "work pieces delivered per test episode",
    }
    rows = []
    for name, group in summary.groupby("setting", sort=False):
        row: dict[str, object] = {"setting": name, "seeds": len(group)}
        for col in figures:
            x = group[col].dropna().to_numpy(float)
            if len(x) == 0:
                continue
            lo, hi = bootstrap_ci(x)
            row[f"{col}_iqm"], row[f"{col}_lo"], row[f"{col}_hi"] = iqm(x), lo, hi
        rows.append(row)
    return pd.DataFrame(rows)


def claims(summary: pd.DataFrame) -> pd.DataFrame:
    """The paper's robot-cell claims that a run's summary can judge, each as
    (ours − other) with a 95 % bootstrap CI and P(improvement)."""
    summary = summary.copy()
    summary["setting"] = summary.apply(setting, axis=1)
    summary["converged"] = summary["train_converged_episode"].fillna(5001)
    by = {k: g for k, g in summary.groupby("setting")}
    out = []

    def compare(claim: str, a: str, b: str, col: str, higher: bool) -> None:
        if a not in by or b not in by:
            return
        x, y = by[a][col].dropna().to_numpy(float), by[b][col].dropna().to_numpy(float)
        if len(x) == 0 or len(y) == 0:
            return
        lo, hi = difference_ci(x, y)
        p = (
            probability_of_improvement(x, y)
            if higher
            else probability_of_improvement(-x, -y)
        )
        v = (
            verdict(lo, hi, better_is_higher=higher)
            if min(len(x), len(y)) >= 2
            else "too few seeds"
        )
        out.append(
            {
                "claim": claim,
                "a": a,
                "b": b,
                "figure": col,
                "difference": float(x.mean() - y.mean()),
                "ci_low": lo,
                "ci_high": hi,
                "p_improvement": p,
                "verdict": v,
            }
        )

    for m in METHODS[1:]:
        compare(f"{m} converges faster than wogm", m, "wogm", "converged", higher=False)
        compare(
            f"{m} collects more test reward than wogm",
            m,
            "wogm",
            "test_reward_scara",
            higher=True,
        )
    for m in ("f-wgm", "u-wgm", "m-wgm"):  # (against wogm: above)
        compare(
            f"am-wgm collects more test reward than {m}",
            "am-wgm",
            m,
            "test_reward_scara",
            higher=True,
        )
    for m in ("wogm", "f-wgm", "u-wgm", "am-wgm"):
        compare(
            f"m-wgm has a shorter test task time than {m}",
            "m-wgm",
            m,
            "test_task_time_median",
            higher=False,
        )
    for m in ("f-wgm", "u-wgm"):
        compare(
            f"{m} shows gradient spikes at mask recomputations (vs wogm at the same points)",
            m,
            "wogm",
            "spike_ratio",
            higher=True,
        )
    for name, small, big in (
        ("wogm", "wogm", "wogm 20x20x20"),
        ("m-wgm λ=0.5", "m-wgm", "m-wgm 20x20x20 λ=0.5"),
    ):
        compare(
            f"{name} collects less test reward on 3×20 than on 2×10",
            small,
            big,
            "test_reward_scara",
            higher=True,
        )
        compare(
            f"{name} converges later on 3×20 than on 2×10",
            small,
            big,
            "converged",
            higher=False,
        )
    for lam in (0.5, 0.75):
        big = f"m-wgm 20x20x20 λ={lam}"
        compare(
            f"with 3×20, {big} collects more test reward than wogm 3×20",
            big,
            "wogm 20x20x20",
            "test_reward_scara",
            higher=True,
        )
    return pd.DataFrame(out)


REPRODUCTION = (
    # (the paper's claim, the detailed comparisons (claims()) that test it)
    (
        "GM methods converge faster than WOGM",
        [f"{m} converges faster than wogm" for m in METHODS[1:]],
    ),
    (
        "AM-WGM collects the most reward",
        [f"am-wgm collects more test reward than {m}" for m in METHODS[:4]],
    ),
    (
        "WOGM collects the least reward",
        [f"{m} collects more test reward than wogm" for m in METHODS[1:]],
    ),
    (
        "M-WGM gives the best task time",
        [
            f"m-wgm has a shorter test task time than {m}"
            for m in METHODS
            if m != "m-wgm"
        ],
    ),
    (
        "F-/U-WGM show gradient spikes at mask updates",
        [
            f"{m} shows gradient spikes at mask recomputations (vs wogm at the same points)"
            for m in ("f-wgm", "u-wgm")
        ],
    ),
    (
        "a larger network (3×20) hurts WOGM",
        [
            "wogm collects less test reward on 3×20 than on 2×10",
            "wogm converges later on 3×20 than on 2×10",
        ],
    ),
    (
        "M-WGM beats WOGM on the larger network",
        [
            f"with 3×20, m-wgm 20x20x20 λ={lam} collects more test reward than wogm 3×20"
            for lam in (0.5, 0.75)
        ],
    ),
)


def reproduction(claim_table: pd.DataFrame) -> pd.DataFrame:
    """One row per claim of the paper about the robot cell: the detailed
    comparisons behind it (each ours − other [95 % CI]) and a verdict:
    reproduced (all hold), partly (some), not reproduced (none), or
    contradicted (none holds and some go the other way)."""
    by = claim_table.set_index("claim") if len(claim_table) else pd.DataFrame()
    rows = []
    for claim, parts in REPRODUCTION:
        found = [by.loc[p] for p in parts if p in by.index]
        verdicts = [f["verdict"] for f in found]
        held = verdicts.count("reproduced")
        if not found:
            verdict_ = "not tested"
        elif held == len(found):
            verdict_ = "reproduced"
        elif held:
            verdict_ = "partly"
        elif "contradicted" in verdicts:
            verdict_ = "contradicted"
        else:
            verdict_ = "not reproduced"
        evidence = "; ".join(
            f"{f.name} ({f['figure']}): {f['difference']:.3g} "
            f"[{f['ci_low']:.3g}, {f['ci_high']:.3g}] → {f['verdict']}"
            for f in found
        )
        rows.append(
            {
                "claim": claim,
                "comparisons": len(found),
                "held": held,
                "verdict": verdict_,
                "evidence": evidence,
            }
        )
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite study robot-cell", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help=f"where to store the study (default {DEFAULT_OUT})",
    )
    parser.add_argument(
        "--seeds", type=int, default=10, help="seeds per setting (default 10)"
    )
    parser.add_argument(
        "--budget",
        choices=list(BUDGETS),
        default="paper",
        help="paper: 5000 + 4000 episodes; ci: tiny",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="parallel processes (default: all cores)",
    )
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="only rebuild summary.csv, table.csv and claims.csv from the finished runs",
    )
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.workers < 1:
        parser.error("--seeds and --workers must be >= 1")
    from tqdm.auto import tqdm

    runs = study_configs(args.seeds, args.budget)
    todo = []
    for group, config in runs:
        key = run_key(config)
        if not (args.out / "runs" / key / "summary.json").exists():
            todo.append((group, config, str(args.out / "runs" / key)))
    if args.report_only:
        todo = []
    print(
        f"{len(runs)} runs, {len(runs) - len(todo)} already done, {len(todo)} to run on {args.workers} workers"
    )
    started = time.perf_counter()
    command = [
        "python",
        "-m",
        "gmrl_lite",
        "study",
        "robot-cell",
        *(argv if argv is not None else sys.argv[3:]),
    ]
    made = 0
    try:
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futures = [pool.submit(run_one, *job, command) for job in todo]
            for future in tqdm(
                as_completed(futures),
                total=len(futures),
                disable=args.no_progress,
                unit="run",
            ):
                future.result()
                made += 1
    except KeyboardInterrupt:  # stopped by hand: keep what is finished, say so
        print(
            f"interrupted after {made} of {len(todo)} runs; run the same command again to go on"
        )
    finally:
        _write_tables_and_provenance(
            args, runs, len(todo), made, time.perf_counter() - started, command
        )
    return 0


def _write_tables_and_provenance(
    args: argparse.Namespace,
    runs: list,
    planned: int,
    made: int,
    seconds: float,
    command: list[str],
) -> None:
    rows = []
    for group, config in runs:
        key = run_key(config)
        path = args.out / "runs" / key / "summary.json"
        if path.exists():  # (all of them, unless --report-only on a study under way)
            row = summary_row(key, group, config, json.loads(path.read_text()))
            row["spike_ratio"] = spike_ratio(
                pd.read_parquet(path.parent / "updates.parquet"),
                row.get("train_first_success_episode"),
                config.eta_repeat,
                config.episodes,
            )
            rows.append(row)
    table = pd.DataFrame(rows)
    write_table(args.out / "summary.csv", table)
    write_table(args.out / "table.csv", report(table, BUDGETS[args.budget]["episodes"]))
    claim_table = claims(table)
    write_table(args.out / "claims.csv", claim_table)
    write_table(args.out / "reproduction.csv", reproduction(claim_table))
    if args.report_only:
        print(f"report of {len(rows)} finished runs: {args.out / 'table.csv'}")
        return
    prov_path = args.out / "PROVENANCE.json"
    previous = json.loads(prov_path.read_text()) if prov_path.exists() else {}
    sessions = previous.get("sessions", [])
    sessions.append(
        {
            "runs_planned": planned,
            "runs_made": made,
            "workers": args.workers,
            "seconds": seconds,
            **provenance(command),
        }
    )
    made_by = "python -m gmrl_lite study robot-cell" + (
        "" if args.budget == "paper" else f" --budget {args.budget}"
    )
    write_json(
        prov_path,
        {
            "study": "robot-cell",
            "runs": len(runs),
            "budget": args.budget,
            "seeds": args.seeds,
            # the command that remakes it (the course's provenance convention),
            # with the version, commit and date of the latest session
            "command": made_by,
            "made_by": made_by,
            "version": sessions[-1]["gmrl_lite"],
            "commit": sessions[-1]["git_commit"],
            "date": sessions[-1]["date"],
            "sessions": sessions,
        },
    )
    print(f"{len(rows)} of {len(runs)} runs finished: {args.out / 'summary.csv'}")
