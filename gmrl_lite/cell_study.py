"""The paper's robot-cell study and its confounds, and the paper's claims
judged from their runs (`python -m gmrl_lite study robot-cell`, `... study
robot-cell-confounds`).

The study (`sweeps/robot_cell_study.toml`: WOGM, F-, U-, M- and AM-WGM on the
paper's 2×10 network and the robustness runs on 3×20, 30 seeds each) runs in
this project's setting: GM at twice WOGM's learning rate, 16 cells per update,
exploring starts; the confounds (`sweeps/robot_cell_confounds.toml`, issue 20)
change one of those at a time.  From the runs the sweep engine made,
`write_report` writes into data/robot_cell/:

- `summary.csv`: one row per run (group, setting, seed, figures, spike ratio);
- `table.csv`: per setting, IQM and 95 % bootstrap CI of the figures;
- `claims.csv`: each detailed comparison, ours − other with a 95 % CI;
- `reproduction.csv`: the paper's claims, each with its verdict;

and `write_confounds` into data/robot_cell_confounds/ its `summary.csv` and
`table.csv`, `confounds.csv` (each controlled comparison, a − b [95 % CI] per
figure) and `reproduction.csv` (the claims judged in our setting, in the
paper's single cell, at equal learning rates, and with the learning rate
controlled) and `views.csv` (the comparisons behind each of those verdicts).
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
CONFOUNDS_SPEC = ROOT / "sweeps" / "robot_cell_confounds.toml"
CONFOUNDS_OUT = ROOT / "data" / "robot_cell_confounds"
METHODS = ("wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm")
GM = METHODS[1:]


def summary_frame(root: Path = DEFAULT_OUT) -> pd.DataFrame:
    """One row per finished run of the study in `root`: key, group, method,
    λ, network, variant, seed, seconds, the train_* and test_* figures, the
    first successful episode that started empty (where F-/U-WGM's schedule
    starts) and the spike ratio at the schedule points from it (as the run's
    file stores them; `scripts/compact_cell_runs.py` adds them to an older run)."""
    results, _ = load(root)
    runs = [json.loads((root / "runs" / f"{k}.json").read_text()) for k in results.key]
    config = pd.DataFrame([r["config"] for r in runs], index=results.index)
    stored = pd.DataFrame([r["summary"] for r in runs], index=results.index)
    network = config["body"].map(lambda body: "x".join(map(str, body)))
    return pd.DataFrame(
        {
            "key": results.key,
            "group": network.map({"10x10": "methods"}).fillna("network size"),
            "method": config.method,
            "lam": config.lam,
            "network": network,
            "variant": [variant(r["config"]) for r in runs],
            "seed": config.seed,
            "seconds": results.seconds,
            **results.filter(regex="^(train|test)_"),
            **stored[["first_empty_start_success", "spike_ratio"]],
        }
    )


VARIANTS = (  # (config field, its name in a variant, the study's value, methods)
    ("lr", "lr", PAPER_LR, METHODS),
    ("placement", "placement", "update", GM),
    ("rule", "rule", "improvement", ("am-wgm",)),
    ("alpha", "α", 0.001, ("am-wgm",)),
    ("mask_init", "M₀", 1.0, ("m-wgm", "am-wgm")),
    ("eta_start", "η₀", None, METHODS),
    ("num_envs", "cells", 16, METHODS),
    ("train_start", "start", "random", METHODS),
)


def variant(config: dict) -> str:
    """How a run's config departs from the study's settings (issue 20's
    confounds), e.g. "lr=0.001 placement=grad"; "" for the study's own runs.
    A field a method does not use (WOGM's placement) or left unset is no
    departure."""
    method, parts = config["method"], []
    for field, name, usual, methods in VARIANTS:
        value = config.get(field)
        usual = usual[method] if isinstance(usual, dict) else usual
        if method in methods and value is not None and value != usual:
            text = f"{value:g}" if isinstance(value, float) else value
            parts.append(f"{name}={text}")
    return " ".join(parts)


def setting(row: pd.Series) -> str:
    """A readable name of a run's setting: method, λ for the large network,
    then its variant (if any)."""
    name = row["method"]
    if row["network"] != "10x10":
        name += f" {row['network']}" + (f" λ={row['lam']}" if name != "wogm" else "")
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


FIGURES = (
    "converged",
    "train_first_success_episode",
    "test_success_rate",
    "test_reward_scara",
    "test_task_time_median",
    "test_wp_per_episode",
)
"""The headline figures of a setting (table.csv)."""


def report(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per setting (`by`: setting -> runs), over seeds: IQM and 95 % bootstrap
    CI of the headline figures (`converged`: a lower bound where runs never
    converged)."""
    rows = []
    for name, group in by.items():
        row: dict[str, object] = {"setting": name, "seeds": len(group)}
        for col in FIGURES:
            if len(x := group[col].dropna().to_numpy(float)):
                row[f"{col}_iqm"] = iqm(x)
                row[f"{col}_lo"], row[f"{col}_hi"] = bootstrap_ci(x)
        rows.append(row)
    return pd.DataFrame(rows)


def compare(by: dict[str, pd.DataFrame], comparisons: list[tuple]) -> pd.DataFrame:
    """Per (claim, a, b, figure) of `comparisons`: setting a against b (names
    in `by`: setting -> runs), mean of a − mean of b with a 95 % bootstrap CI,
    P(a better than b) and the verdict on "a is better" (`HIGHER` says which
    way is better); a comparison without values on both sides is left out."""
    rows = []
    for claim, a, b, col in comparisons:
        x, y = (by[s][col].dropna().to_numpy(float) if s in by else [] for s in (a, b))
        if len(x) == 0 or len(y) == 0:
            continue
        lo, hi = difference_ci(x, y)
        sign = 1 if HIGHER[col] else -1
        better = probability_of_improvement(sign * x, sign * y)
        enough = min(len(x), len(y)) >= 2
        judged = verdict(lo, hi, HIGHER[col]) if enough else "too few seeds"
        difference = float(x.mean() - y.mean())
        rows.append((claim, a, b, col, difference, lo, hi, better, judged))
    columns = "claim a b figure difference ci_low ci_high p_improvement verdict"
    return pd.DataFrame(rows, columns=columns.split())


def reproduction(claim_table: pd.DataFrame) -> pd.DataFrame:
    """One row per claim of the paper about the robot cell: the detailed
    comparisons behind it (each ours − other [95 % CI]) and a verdict:
    reproduced (all hold), partly (some), not reproduced (none), or
    contradicted (none holds and some go the other way)."""
    by, rows = claim_table.set_index("claim"), []
    for claim, parts in REPRODUCTION:
        found = [by.loc[p] for p in parts if p in by.index]
        verdicts = [f["verdict"] for f in found]
        held = verdicts.count("reproduced")
        if not found:
            outcome = "not tested"
        elif held == len(found):
            outcome = "reproduced"
        elif held:
            outcome = "partly"
        elif "contradicted" in verdicts:
            outcome = "contradicted"
        else:
            outcome = "not reproduced"
        evidence = "; ".join(
            f"{f.name} ({f['figure']}): {f['difference']:.3g} "
            f"[{f['ci_low']:.3g}, {f['ci_high']:.3g}] → {f['verdict']}"
            for f in found
        )
        rows.append((claim, len(found), held, outcome, evidence))
    columns = ["claim", "comparisons", "held", "verdict", "evidence"]
    return pd.DataFrame(rows, columns=columns)


def _summarise(root: Path, episodes: int) -> tuple[pd.DataFrame, dict]:
    """Write summary.csv and table.csv of the runs in `root`; returns the
    summary and its runs by setting."""
    summary = summary_frame(root)
    by = by_setting(summary, episodes)
    write_table(root / "summary.csv", summary)
    write_table(root / "table.csv", report(by))
    return summary, by


def write_report(root: Path = DEFAULT_OUT, episodes: int = 5000) -> pd.DataFrame:
    """(Re)write summary.csv, table.csv, claims.csv and reproduction.csv of
    the study in `root` from its finished runs; returns the summary."""
    summary, by = _summarise(root, episodes)
    claim_table = compare(by, COMPARISONS)
    write_table(root / "claims.csv", claim_table)
    write_table(root / "reproduction.csv", reproduction(claim_table))
    return summary


def confound_pairs() -> list[tuple[str, str, str]]:
    """(question, a, b): each confound-controlled comparison of setting a with b."""
    pairs = [("WOGM at GM's learning rate", "wogm lr=0.002", "wogm")]
    for m in GM:
        pairs += [
            ("every method at lr 1e-3", f"{m} lr=0.001", "wogm"),
            ("every method at lr 2e-3", m, "wogm lr=0.002"),
            ("GM at half its learning rate", f"{m} lr=0.001", m),
        ]
    against_both = (  # (question, methods, variants): each against wogm and itself
        ("mask on the gradient", ("f-wgm", "u-wgm", "m-wgm"), ("placement=grad",)),
        (
            "AM-WGM's rule and α",
            ("am-wgm",),
            ("rule=paper", "α=0.05", "rule=paper α=0.05"),
        ),
        ("M_ζ starting at 0", ("m-wgm", "am-wgm"), ("M₀=0",)),
        (
            "the first success of any start",
            ("f-wgm", "u-wgm"),
            ("η₀=first_any_success",),
        ),
    )
    for question, methods, variants in against_both:
        for m in methods:
            for v in variants:
                pairs += [(question, f"{m} {v}", "wogm"), (question, f"{m} {v}", m)]
    for start in ("empty", "random"):  # random: the study's own starts, not named
        cell = "cells=1" + (" start=empty" if start == "empty" else "")
        question = f"the paper's single cell, {start} starts"
        pairs += [(question, f"{m} {cell}", f"wogm {cell}") for m in GM]
    return pairs


CONFOUND_FIGURES = ("converged", "test_reward_scara", "test_task_time_median")
SIDE = {
    "reproduced": "a better",
    "contradicted": "b better",
    "inconclusive": "no difference shown",
}


def confounds(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Each confound-controlled comparison on each headline figure: a − b
    [95 % CI], P(a better) and which side the CI says is better."""
    pairs = [(*p, col) for p in confound_pairs() for col in CONFOUND_FIGURES]
    table = compare(by, pairs).rename(columns={"claim": "question"})
    return table.replace({"verdict": SIDE})


VIEWS = {  # the paper's claims judged again, each method's runs replaced by these
    "the paper's single cell": {m: f"{m} cells=1 start=empty" for m in METHODS},
    "every method at lr 1e-3": {m: f"{m} lr=0.001" for m in GM},
    "every method at lr 2e-3": {"wogm": "wogm lr=0.002"},
}
LR_CONTROLLED = ("every method at lr 1e-3", "every method at lr 2e-3")


def _judged(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """The paper's claims judged from the runs `by` setting, by claim, with
    `cell`: "verdict (held/comparisons)"."""
    t = reproduction(compare(by, COMPARISONS)).set_index("claim")
    t["cell"] = (
        t.verdict + " (" + t.held.astype(str) + "/" + t.comparisons.astype(str) + ")"
    )
    return t


def _agreed(verdicts: pd.Series) -> str:
    """The verdict the equal-learning-rate views agree on."""
    v = verdicts.dropna().unique()
    if len(v) == 0:
        return "not controlled"
    return v[0] if len(v) == 1 else "depends on the learning rate"


def _view_runs(by: dict[str, pd.DataFrame], swap: dict[str, str]) -> dict:
    """Each method's runs, `swap`'s setting in place of its own; {} unless all
    five methods have runs there."""
    runs = {m: by[swap.get(m, m)] for m in METHODS if swap.get(m, m) in by}
    return runs if len(runs) == len(METHODS) else {}


def view_claims(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Each comparison behind the verdicts of each view (VIEWS) that ran: the
    view, then `compare`'s columns (a and b the methods, in the view's runs)."""
    frames = [
        compare(_view_runs(by, swap), COMPARISONS).assign(view=name)
        for name, swap in VIEWS.items()
    ]
    table = pd.concat(frames, ignore_index=True)
    return table[["view", *table.columns.drop("view")]]


def controlled_reproduction(by: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per claim of the paper: what it says, our verdict in the study's setting
    (16 cells per update, exploring starts, GM at twice WOGM's learning rate),
    in the paper's single cell, with every method at one learning rate (each
    of VIEWS, on the 2×10 network; "not run" where no comparison could be
    made), and the verdict with the learning rate controlled: the two
    equal-rate verdicts if they agree, else "depends on the learning rate"."""
    ours = _judged(by)
    table = pd.DataFrame({"paper": ours.index.map(PAPER_SAYS), "ours": ours.cell})
    equal_rates = pd.DataFrame(index=ours.index)
    for name, swap in VIEWS.items():
        seen = _judged(_view_runs(by, swap))
        table[name] = seen.cell.where(seen.comparisons > 0, "not run")
        if name in LR_CONTROLLED:
            equal_rates[name] = seen.verdict.where(seen.comparisons > 0)
    table["verdict, learning rate controlled"] = equal_rates.apply(_agreed, axis=1)
    return table.reset_index()


def all_runs() -> dict[str, pd.DataFrame]:
    """The runs of the study and of the confound settings, by setting (from
    the summary.csv each folder's report wrote)."""
    frames = [
        pd.read_csv(root / "summary.csv")
        for root in (DEFAULT_OUT, CONFOUNDS_OUT)
        if (root / "summary.csv").exists()
    ]
    summary = pd.concat(frames, ignore_index=True)
    summary["variant"] = summary["variant"].fillna("") if "variant" in summary else ""
    return by_setting(summary)


def write_confounds() -> pd.DataFrame:
    """(Re)write CONFOUNDS_OUT's summary.csv, table.csv, confounds.csv,
    reproduction.csv (the claims with the learning rate controlled) and
    views.csv (the comparisons behind its verdicts)."""
    summary, _ = _summarise(CONFOUNDS_OUT, 5000)
    by = all_runs()
    write_table(CONFOUNDS_OUT / "confounds.csv", confounds(by))
    write_table(CONFOUNDS_OUT / "reproduction.csv", controlled_reproduction(by))
    write_table(CONFOUNDS_OUT / "views.csv", view_claims(by))
    return summary


def _difference(r: object) -> str:
    """A comparison as the README writes it, difference [CI]: whole numbers
    from 10 up, else 3 digits."""
    figures = (r.difference, r.ci_low, r.ci_high)
    d, lo, hi = (f"{v:.0f}" if abs(v) >= 10 else f"{v:.3g}" for v in figures)
    return f"{d} [{lo}, {hi}]"


def md_table(frame: pd.DataFrame) -> list[str]:
    """The lines of a markdown table of `frame`, its columns the header."""
    rows = [frame.columns, *frame.itertuples(index=False)]
    lines = ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    return [lines[0], "|" + " --- |" * len(frame.columns), *lines[1:]]


TABLE_FIGURES = (  # (table.csv figure, README header, digits)
    ("converged", "converged (episode)", 0),
    ("test_success_rate", "test success", 2),
    ("test_reward_scara", "test reward", 0),
    ("test_task_time_median", "test task time (optimum 83)", 0),
    ("test_wp_per_episode", "pieces / test episode", 1),
)


def markdown(root: Path = DEFAULT_OUT) -> str:
    """The README's two tables of the study in `root`: per setting IQM [95 %
    CI], and the paper's claims with their comparisons (ours − other [CI])."""
    t = pd.read_csv(root / "table.csv")
    table = t[["setting", "seeds"]].copy()
    for name, head, d in TABLE_FIGURES:
        cols = zip(*(t[f"{name}_{k}"] for k in ("iqm", "lo", "hi")), strict=True)
        table[head] = [f"{m:.{d}f} [{lo:.{d}f}, {hi:.{d}f}]" for m, lo, hi in cols]
    claims = claims_markdown(pd.read_csv(root / "claims.csv"))
    return "\n".join([*md_table(table), "", *claims]) + "\n"


def claims_markdown(claims: pd.DataFrame) -> list[str]:
    """A markdown table of the paper's claims judged from `claims` (`compare`'s
    rows): per claim tested, the comparisons that hold, the verdict and each
    comparison's figures."""
    found, rows = claims.set_index("claim"), []
    for r in reproduction(claims).itertuples():
        parts = [found.loc[p] for p in dict(REPRODUCTION)[r.claim] if p in found.index]
        evidence = "; ".join(
            f"{f.a} vs {f.b}, {f.figure}: {_difference(f)}" for f in parts
        )
        if parts:
            held = f"{r.held} of {r.comparisons}"
            rows.append([r.claim, held, f"**{r.verdict}**", evidence])
    head = "the paper's claim|comparisons that hold|verdict|our figures: ours − other [95 % CI]"
    return md_table(pd.DataFrame(rows, columns=head.split("|")))


def views_markdown(views: pd.DataFrame) -> str:
    """Per view that ran (views.csv's rows), its name in bold and the claims
    table behind its verdicts."""
    lines = []
    for name, claims in views.groupby("view", sort=False):
        lines += [f"**{name}**", "", *claims_markdown(claims.drop(columns="view")), ""]
    return "\n".join(lines)


def confounds_table() -> pd.DataFrame:
    """Each controlled comparison as a row: the question, settings a and b
    (their seeds in brackets), and per figure a − b [95 % CI] with the side
    the CI favours and P, the probability that a run of a does better than
    one of b."""
    pairs = pd.read_csv(CONFOUNDS_OUT / "confounds.csv")
    pairs["text"] = [
        f"{_difference(r)} {r.verdict} (P = {r.p_improvement:.2f})"
        for r in pairs.itertuples()
    ]
    seeds = {k: len(g) for k, g in all_runs().items()}
    headers = {figure: header for figure, header, _ in TABLE_FIGURES}
    rows = []
    for (q, a, b), g in pairs.groupby(["question", "a", "b"], sort=False):
        text = dict(zip(g.figure, g.text, strict=True))
        named = (f"{s} ({seeds.get(s, 0)})" for s in (a, b))
        rows.append([q, *named, *(text.get(f, "") for f in CONFOUND_FIGURES)])
    columns = ["question", "a", "b", *(headers[f] for f in CONFOUND_FIGURES)]
    return pd.DataFrame(rows, columns=columns)


def confounds_markdown() -> str:
    """The README's tables of the confounds: the paper's claims with the
    learning rate controlled, and each controlled comparison (a − b [CI])."""
    lines = md_table(pd.read_csv(CONFOUNDS_OUT / "reproduction.csv"))
    views = views_markdown(pd.read_csv(CONFOUNDS_OUT / "views.csv"))
    return "\n".join([*lines, "", *md_table(confounds_table()), "", views])


STUDIES = {  # name: (spec, write the report, the README's tables)
    "robot-cell": (SPEC, write_report, markdown),
    "robot-cell-confounds": (CONFOUNDS_SPEC, write_confounds, confounds_markdown),
}


def main(argv: list[str]) -> int:
    """`python -m gmrl_lite study NAME [--workers N] [--report-only] [--markdown]`
    (NAME in STUDIES; argv: NAME, then the options): run (or resume) the
    study's sweep spec, then rewrite its report tables; `--markdown` prints
    the README's tables."""
    name, *argv = argv
    spec_path, write, tables = STUDIES[name]
    parser = argparse.ArgumentParser(
        prog=f"python -m gmrl_lite study {name}", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--workers", type=int, help="local processes (default: all)")
    parser.add_argument("--report-only", action="store_true", help="only the tables")
    parser.add_argument("--markdown", action="store_true", help="the README's tables")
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
    print(spec.out / "reproduction.csv")
    return 0
