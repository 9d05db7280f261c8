"""The paper's robot-cell study and its confounds: their runs, their
settings, and the paper's claims judged from them (`python -m gmrl_lite study
robot-cell`, `... study robot-cell-confounds`).

The study's runs are the sweep spec `sweeps/robot_cell_study.toml` (WOGM, F-,
U-, M- and AM-WGM on the paper's 2×10 network, and the robustness runs on a
3×20 network, 30 seeds each, 5000 training + 4000 test episodes), run by the
sweep engine into `data/robot_cell/` (results.csv, curves.csv and per run
`runs/<key>.json` and `runs/<key>/{episodes,updates,layers}.parquet`, read
with `cell_records.read_table`).  From them `write_report` writes:

- `summary.csv`: one row per run (group, setting, seed, headline figures,
  spike ratio);
- `table.csv`: per setting, IQM and 95 % bootstrap CI of the figures;
- `claims.csv`: each detailed comparison, ours − other with a 95 % CI;
- `reproduction.csv`: the paper's claims, each with its verdict.

The study compares the methods in this project's setting: GM at twice WOGM's
learning rate, 16 cells per update, exploring starts.  The settings of
`sweeps/robot_cell_confounds.toml` (data/robot_cell_confounds) change one of
those at a time (issue 20): every method at one learning rate, the mask on
the gradient, AM-WGM's rule and α, M_ζ from 0, which successes start the
schedule, the paper's single cell.  From both folders `write_confounds`
writes, into data/robot_cell_confounds/, `summary.csv` and `table.csv` (as
above), `confounds.csv` (each controlled comparison, a − b [95 % CI] per
figure) and `reproduction.csv` (the paper's claims judged in our setting, in
the paper's single cell and at equal learning rates, with the verdict once
the learning rate is controlled).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from gmrl_lite.config import write_table
from gmrl_lite.paper import COMPARISONS, HIGHER, PAPER_LR, PAPER_SAYS, REPRODUCTION
from gmrl_lite.stats import (
    bootstrap_ci,
    difference_ci,
    iqm,
    probability_of_improvement,
    verdict,
)
from gmrl_lite.sweep import Spec, load, run_sweep, write_tables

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
    figures = (
        "converged",
        "train_first_success_episode",
        "test_success_rate",
        "test_reward_scara",
        "test_task_time_median",
        "test_wp_per_episode",
    )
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
        "claim": claim,
        "a": a,
        "b": b,
        "figure": col,
        "difference": float(x.mean() - y.mean()),
        "ci_low": lo,
        "ci_high": hi,
        "p_improvement": probability_of_improvement(sign * x, sign * y),
        "verdict": verdict(lo, hi, better_is_higher=higher)
        if min(len(x), len(y)) >= 2
        else "too few seeds",
    }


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


CONFOUNDS_SPEC = ROOT / "sweeps" / "robot_cell_confounds.toml"
CONFOUNDS_OUT = ROOT / "data" / "robot_cell_confounds"
CONFOUND_FIGURES = ("converged", "test_reward_scara", "test_task_time_median")
SIDE = {
    "reproduced": "a better",
    "contradicted": "b better",
    "inconclusive": "no difference shown",
}


def confound_pairs() -> list[tuple[str, str, str]]:
    """(question, a, b): each confound-controlled comparison of setting a with b."""
    pairs = [("WOGM at GM's learning rate", "wogm lr=0.002", "wogm")]
    for m in METHODS[1:]:
        pairs += [
            ("every method at lr 1e-3", f"{m} lr=0.001", "wogm"),
            ("every method at lr 2e-3", m, "wogm lr=0.002"),
            ("GM at half its learning rate", f"{m} lr=0.001", m),
        ]
    for m in ("f-wgm", "u-wgm", "m-wgm"):
        pairs += [
            ("mask on the gradient", f"{m} placement=grad", "wogm"),
            ("mask on the gradient", f"{m} placement=grad", m),
        ]
    for v in ("rule=paper", "α=0.05", "rule=paper α=0.05"):
        pairs += [
            ("AM-WGM's rule and α", f"am-wgm {v}", "wogm"),
            ("AM-WGM's rule and α", f"am-wgm {v}", "am-wgm"),
        ]
    for m in ("m-wgm", "am-wgm"):
        pairs += [
            ("M_ζ starting at 0", f"{m} M₀=0", "wogm"),
            ("M_ζ starting at 0", f"{m} M₀=0", m),
        ]
    for m in ("f-wgm", "u-wgm"):
        pairs += [
            ("the first success of any start", f"{m} η₀=first_any_success", "wogm"),
            ("the first success of any start", f"{m} η₀=first_any_success", m),
        ]
    for start in ("empty", "random"):
        cell = f"cells=1 start={start}"
        pairs += [
            (f"the paper's single cell, {start} starts", f"{m} {cell}", f"wogm {cell}")
            for m in METHODS[1:]
        ]
    return pairs


def confounds(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Each confound-controlled comparison on each headline figure: a − b
    [95 % CI], P(a better) and which side the CI says is better."""
    rows = []
    for question, a, b in confound_pairs():
        for col in CONFOUND_FIGURES:
            row = compare(by, question, a, b, col, HIGHER[col])
            if row is not None:
                row["verdict"] = SIDE.get(row["verdict"], row["verdict"])
                rows.append({"question": row.pop("claim"), **row})
    return pd.DataFrame(rows)


VIEWS = {  # the paper's claims judged again, each method's runs replaced by these
    "the paper's single cell": {m: f"{m} cells=1 start=empty" for m in METHODS},
    "every method at lr 1e-3": {m: f"{m} lr=0.001" for m in METHODS[1:]},
    "every method at lr 2e-3": {"wogm": "wogm lr=0.002"},
}
LR_CONTROLLED = ("every method at lr 1e-3", "every method at lr 2e-3")


def controlled_reproduction(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per claim of the paper: what it says, our verdict in the study's setting
    (16 cells per update, exploring starts, GM at twice WOGM's learning rate),
    in the paper's single cell, with every method at one learning rate (each
    of VIEWS, on the 2×10 network), and the verdict with the learning rate
    controlled: the two equal-rate verdicts if they agree, else "depends on
    the learning rate"."""
    ours = reproduction(claims(by)).set_index("claim")
    table = pd.DataFrame(
        {
            "claim": ours.index,
            "paper": [PAPER_SAYS[c] for c in ours.index],
            "ours": [
                f"{r.verdict} ({r.held}/{r.comparisons})" for r in ours.itertuples()
            ],
        }
    )
    controlled = {c: [] for c in ours.index}
    for name, swap in VIEWS.items():
        runs = {m: by[swap.get(m, m)] for m in METHODS if swap.get(m, m) in by}
        seen = (
            reproduction(claims(runs)).set_index("claim")
            if len(runs) == len(METHODS)
            else None
        )
        cells = []
        for c in ours.index:
            r = None if seen is None or not seen.loc[c, "comparisons"] else seen.loc[c]
            cells.append(
                "not run" if r is None else f"{r.verdict} ({r.held}/{r.comparisons})"
            )
            if r is not None and name in LR_CONTROLLED:
                controlled[c].append(r.verdict)
        table[name] = cells
    table["verdict, learning rate controlled"] = [
        "not controlled"
        if not v
        else v[0]
        if len(set(v)) == 1
        else "depends on the learning rate"
        for v in controlled.values()
    ]
    return table


def all_runs() -> dict[str, pd.DataFrame]:
    """The runs of the study and of the confound settings, by setting (from
    the summary.csv each folder's report wrote)."""
    frames = [
        pd.read_csv(root / "summary.csv", keep_default_na=True)
        for root in (DEFAULT_OUT, CONFOUNDS_OUT)
        if (root / "summary.csv").exists()
    ]
    summary = pd.concat(frames, ignore_index=True)
    summary["variant"] = summary["variant"].fillna("") if "variant" in summary else ""
    return by_setting(summary)


def write_confounds(episodes: int = 5000) -> pd.DataFrame:
    """(Re)write CONFOUNDS_OUT's summary.csv, table.csv, confounds.csv and
    reproduction.csv (the claims with the learning rate controlled)."""
    summary = summary_frame(CONFOUNDS_OUT)
    write_table(CONFOUNDS_OUT / "summary.csv", summary)
    write_table(CONFOUNDS_OUT / "table.csv", report(summary, episodes))
    by = all_runs()
    write_table(CONFOUNDS_OUT / "confounds.csv", confounds(by))
    write_table(CONFOUNDS_OUT / "reproduction.csv", controlled_reproduction(by))
    return summary


def confounds_markdown() -> str:
    """The README's tables of the confounds: the paper's claims with the
    learning rate controlled, and each controlled comparison (a − b [CI])."""
    table = pd.read_csv(CONFOUNDS_OUT / "reproduction.csv")
    lines = md_table(list(table.columns), list(table.itertuples(index=False)))
    pairs = pd.read_csv(CONFOUNDS_OUT / "confounds.csv")
    seeds = {k: len(g) for k, g in all_runs().items()}
    rows = []
    for (q, a, b), g in pairs.groupby(["question", "a", "b"], sort=False):
        rows.append([q, f"{a} ({seeds.get(a, 0)})", f"{b} ({seeds.get(b, 0)})"])
        for f in CONFOUND_FIGURES:
            r = g[g.figure == f].iloc[:1]
            rows[-1] += [
                f"{num(x.difference)} [{num(x.ci_low)}, {num(x.ci_high)}] {x.verdict}"
                for x in r.itertuples()
            ] or [""]
    head = ["question", "a", "b", *CONFOUND_FIGURES]
    return "\n".join([*lines, "", *md_table(head, rows)]) + "\n"


STUDIES = {  # name: (spec, report folder, write the report, the README's tables)
    "robot-cell": (SPEC, DEFAULT_OUT, write_report, markdown),
    "robot-cell-confounds": (
        CONFOUNDS_SPEC,
        CONFOUNDS_OUT,
        write_confounds,
        confounds_markdown,
    ),
}


def main(argv: list[str]) -> int:
    """`python -m gmrl_lite study NAME [--workers N] [--report-only] [--markdown]`
    (NAME in STUDIES; argv: NAME, then the options): run (or resume) the
    study's sweep spec, then rewrite its report tables; `--markdown` prints
    the README's tables."""
    name, *argv = argv
    spec_path, out, write, tables = STUDIES[name]
    parser = argparse.ArgumentParser(
        prog=f"python -m gmrl_lite study {name}", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="local processes (default: all cores)"
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="only rewrite the tables and the report from the finished runs",
    )
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="print the README's tables of the committed runs",
    )
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.markdown:
        print(tables(), end="")
        return 0
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    spec = Spec.from_file(spec_path)
    spec.out = ROOT / spec.out
    if args.report_only:  # the finished runs' tables, e.g. of a sweep still running
        write_tables(spec)
    else:
        command = ["python", "-m", "gmrl_lite", "study", name, *argv]
        run_sweep(
            spec, workers=args.workers, progress=not args.no_progress, command=command
        )
    write()
    print(out / "reproduction.csv")
    return 0
