"""The paper's robot-cell study: its runs, their settings, and the paper's
claims judged from them (`python -m gmrl_lite study robot-cell`).

The runs are the sweep spec `sweeps/robot_cell_study.toml` (WOGM, F-, U-,
M- and AM-WGM on the paper's 2×10 network, and the robustness runs on a
3×20 network, 30 seeds each, 5000 training + 4000 test episodes), run by
the sweep engine into `data/robot_cell/` (results.csv, curves.csv and per
run `runs/<key>.json` and `runs/<key>/{episodes,updates,layers}.parquet`,
see `cell_records.compact`; read them with `cell_records.read_table`).  From them this module writes:

- `summary.csv`: one row per run (group, setting, seed, headline figures,
  spike ratio);
- `table.csv`: per setting, IQM and 95 % bootstrap CI of the figures;
- `claims.csv`: each detailed comparison, ours − other with a 95 % CI;
- `reproduction.csv`: the paper's claims, each with its verdict.

The same claims with the confounds controlled: `gmrl_lite.cell_confounds`.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from gmrl_lite.config import write_table
from gmrl_lite.paper import COMPARISONS, HIGHER, PAPER_LR, REPRODUCTION
from gmrl_lite.stats import (
    bootstrap_ci,
    difference_ci,
    iqm,
    probability_of_improvement,
    verdict,
)
from gmrl_lite.sweep import Spec, load, run_sweep

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "sweeps" / "robot_cell_study.toml"
DEFAULT_OUT = ROOT / "data" / "robot_cell"
METHODS = ("wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm")


def summary_frame(root: Path = DEFAULT_OUT) -> pd.DataFrame:
    """One row per finished run of the study in `root`: key, group, method,
    λ, network, variant, seed, seconds, the train_* and test_* figures, the
    first successful episode that started empty (where F-/U-WGM's schedule
    starts) and the spike ratio at the schedule points from it (as the run's
    file stores them; `cell_records.compact_run` adds them to an older run)."""
    results, _ = load(root)
    rows = []
    for _, r in results.iterrows():
        run = json.loads((root / "runs" / f"{r.key}.json").read_text())
        config, stored = run["config"], run["summary"]
        network = "x".join(map(str, config["body"]))
        rows.append(
            {
                "key": r.key,
                "group": "methods" if network == "10x10" else "network size",
                "method": config["method"],
                "lam": config["lam"],
                "network": network,
                "variant": variant(config),
                "seed": config["seed"],
                "seconds": r.seconds,
                **{k: r[k] for k in results if k.startswith(("train_", "test_"))},
                "first_empty_start_success": stored["first_empty_start_success"],
                "spike_ratio": stored["spike_ratio"],
            }
        )
    return pd.DataFrame(rows)


def variant(config: dict) -> str:
    """How a run's config departs from the study's settings (issue 20's
    confounds), e.g. "lr=0.001 placement=grad"; "" for the study's own runs."""
    method, parts = config["method"], []
    if config.get("lr") is not None and config["lr"] != PAPER_LR[method]:
        parts.append(f"lr={config['lr']:g}")
    if config.get("placement", "update") != "update" and method != "wogm":
        parts.append(f"placement={config['placement']}")
    if method == "am-wgm" and config.get("rule", "improvement") != "improvement":
        parts.append(f"rule={config['rule']}")
    if method == "am-wgm" and config.get("alpha", 0.001) != 0.001:
        parts.append(f"α={config['alpha']:g}")
    if method in ("m-wgm", "am-wgm") and config.get("mask_init", 1.0) != 1.0:
        parts.append(f"M₀={config['mask_init']:g}")
    if config.get("eta_start") is not None:
        parts.append(f"η₀={config['eta_start']}")
    if config.get("num_envs", 16) != 16:
        parts.append(f"cells={config['num_envs']}")
    if config.get("train_start", "random") != "random":
        parts.append(f"start={config['train_start']}")
    return " ".join(parts)


def setting(row: pd.Series) -> str:
    """A readable name of a run's setting: method, λ for the large network,
    then its variant (if any)."""
    name = row["method"]
    if row["network"] != "10x10":
        name = f"{row['method']} {row['network']}" + (
            f" λ={row['lam']}" if row["method"] != "wogm" else ""
        )
    extra = row.get("variant", "")
    return f"{name} {extra}" if isinstance(extra, str) and extra else name


def by_setting(
    summary: pd.DataFrame, episodes_limit: int = 5000
) -> dict[str, pd.DataFrame]:
    """The runs of each setting (`setting`), in the order of their first run.
    A run that never converged (100-episode success rate ≥ 0.9) counts as
    converging at `episodes_limit` + 1 (`converged`, a censored value)."""
    converged = summary["train_converged_episode"].fillna(episodes_limit + 1)
    summary = summary.assign(
        setting=summary.apply(setting, axis=1), converged=converged
    )
    return dict(list(summary.groupby("setting", sort=False)))


def report(summary: pd.DataFrame, episodes_limit: int = 5000) -> pd.DataFrame:
    """Per setting, over seeds: IQM and 95 % bootstrap CI of the headline
    figures (`converged`: a lower bound where runs never converged)."""
    figures = ("converged", "train_first_success_episode", "test_success_rate",
               "test_reward_scara", "test_task_time_median", "test_wp_per_episode")  # fmt: skip
    rows = []
    for name, group in by_setting(summary, episodes_limit).items():
        row: dict[str, object] = {"setting": name, "seeds": len(group)}
        for col in figures:
            x = group[col].dropna().to_numpy(float)
            if len(x):
                lo, hi = bootstrap_ci(x)
                row[f"{col}_iqm"], row[f"{col}_lo"], row[f"{col}_hi"] = iqm(x), lo, hi
        rows.append(row)
    return pd.DataFrame(rows)


def compare(
    by: dict, claim: str, a: str, b: str, col: str, higher: bool
) -> dict | None:
    """Setting `a` against `b` (names in `by`: setting -> runs) on figure
    `col`: mean of a − mean of b with a 95 % bootstrap CI, P(a better than b)
    and the verdict on "a is better"; None if either has no value."""
    if a not in by or b not in by:
        return None
    x, y = by[a][col].dropna().to_numpy(float), by[b][col].dropna().to_numpy(float)
    if len(x) == 0 or len(y) == 0:
        return None
    lo, hi = difference_ci(x, y)
    sign = 1 if higher else -1
    return {
        "claim": claim, "a": a, "b": b, "figure": col,
        "difference": float(x.mean() - y.mean()), "ci_low": lo, "ci_high": hi,
        "p_improvement": probability_of_improvement(sign * x, sign * y),
        "verdict": verdict(lo, hi, better_is_higher=higher)
        if min(len(x), len(y)) >= 2 else "too few seeds",
    }  # fmt: skip


def claims(summary: pd.DataFrame | dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Each of the paper's `COMPARISONS` that the runs can judge, as (ours −
    other) with a 95 % bootstrap CI and P(improvement).  `summary`: one row
    per run, or its runs by setting (`by_setting`)."""
    by = summary if isinstance(summary, dict) else by_setting(summary)
    rows = [compare(by, *c, HIGHER[c[3]]) for c in COMPARISONS]
    return pd.DataFrame([r for r in rows if r is not None])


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
        rows.append((claim, len(found), held, verdict_, evidence))
    columns = ["claim", "comparisons", "held", "verdict", "evidence"]
    return pd.DataFrame(rows, columns=columns)


def write_report(root: Path = DEFAULT_OUT, episodes: int = 5000) -> pd.DataFrame:
    """(Re)write summary.csv, table.csv, claims.csv and reproduction.csv of
    the study in `root` from its finished runs; returns the summary."""
    summary = summary_frame(root)
    write_table(root / "summary.csv", summary)
    write_table(root / "table.csv", report(summary, episodes))
    claim_table = claims(summary)
    write_table(root / "claims.csv", claim_table)
    write_table(root / "reproduction.csv", reproduction(claim_table))
    return summary


def num(x: float) -> str:
    """A figure as the README writes it: whole numbers from 10 up, else 3 digits."""
    return f"{x:.0f}" if abs(x) >= 10 else f"{x:.3g}"


TABLE_FIGURES = (  # (table.csv figure, README header, digits)
    ("converged", "converged (episode)", 0),
    ("test_success_rate", "test success", 2),
    ("test_reward_scara", "test reward", 0),
    ("test_task_time_median", "test task time (optimum 83)", 0),
    ("test_wp_per_episode", "pieces / test episode", 1),
)


def md_table(head: list[str], rows: list[list[object]]) -> list[str]:
    """The lines of a markdown table."""
    cells = ["| " + " | ".join(map(str, r)) + " |" for r in [head, *rows]]
    return [cells[0], "|" + " --- |" * len(head), *cells[1:]]


def markdown(root: Path = DEFAULT_OUT) -> str:
    """The README's two tables of the study in `root`: per setting IQM [95 %
    CI], and the paper's claims with their comparisons (ours − other [CI])."""
    rows = []
    for _, r in pd.read_csv(root / "table.csv").iterrows():
        rows.append([r.setting, r.seeds])
        for name, _, d in TABLE_FIGURES:
            lo, mid, hi = (r[f"{name}_{k}"] for k in ("lo", "iqm", "hi"))
            rows[-1].append(f"{mid:.{d}f} [{lo:.{d}f}, {hi:.{d}f}]")
    lines = md_table(["setting", "seeds", *(h for _, h, _ in TABLE_FIGURES)], rows)
    claim_table, rows = pd.read_csv(root / "claims.csv").set_index("claim"), []
    for _, r in pd.read_csv(root / "reproduction.csv").iterrows():
        parts = dict(REPRODUCTION)[r.claim]
        found = [claim_table.loc[p] for p in parts if p in claim_table.index]
        evidence = "; ".join(
            f"{f.a} vs {f.b}, {f.figure}: {num(f.difference)} "
            f"[{num(f.ci_low)}, {num(f.ci_high)}]"
            for f in found
        )
        rows.append(
            [r.claim, f"{r.held} of {r.comparisons}", f"**{r.verdict}**", evidence]
        )
    head = [
        "the paper's claim",
        "comparisons that hold",
        "verdict",
        "our figures: ours − other [95 % CI]",
    ]
    return "\n".join([*lines, "", *md_table(head, rows)]) + "\n"


def study_cli(argv: list[str] | None, name: str, spec_path: Path,
              write: Callable[[], Path], tables: Callable[[], str], about: str) -> int:  # fmt: skip
    """`python -m gmrl_lite study NAME [--workers N] [--report-only] [--markdown]`:
    run (or resume) the sweep spec at `spec_path`, then `write()` its report
    tables; `--markdown` prints `tables()`, the README's tables."""
    parser = argparse.ArgumentParser(prog=f"python -m gmrl_lite study {name}", description=about)  # fmt: skip
    parser.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")  # fmt: skip
    parser.add_argument("--report-only", action="store_true", help="only rewrite the report tables from the finished runs")  # fmt: skip
    parser.add_argument("--markdown", action="store_true", help="print the README's tables of the committed runs")  # fmt: skip
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.markdown:
        print(tables(), end="")
        return 0
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if not args.report_only:
        spec = Spec.from_file(spec_path)
        spec.out = ROOT / spec.out
        command = ["python", "-m", "gmrl_lite", "study", name, *(argv or [])]
        run_sweep(spec, workers=args.workers, progress=not args.no_progress, command=command)  # fmt: skip
    print(write())
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite study robot-cell ...` (see `study_cli`)."""

    def write() -> Path:
        write_report(DEFAULT_OUT)
        return DEFAULT_OUT / "reproduction.csv"

    return study_cli(argv, "robot-cell", SPEC, write, markdown, __doc__.split("\n")[0])
