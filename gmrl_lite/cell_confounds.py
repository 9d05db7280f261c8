"""What reproduces on the robot cell with the confounds controlled (issue 20):
`python -m gmrl_lite study robot-cell-confounds`.

The study (`gmrl_lite.cell_study`, data/robot_cell) compares the methods in
this project's setting: GM at twice WOGM's learning rate, 16 cells per
update, exploring starts.  The settings of `sweeps/robot_cell_confounds.toml`
(data/robot_cell_confounds) change one of those at a time: every method at
one learning rate, the mask on the gradient, AM-WGM's rule and α, M_ζ from 0,
which successes start the schedule, the paper's single cell.  From both
folders this module writes, into data/robot_cell_confounds/:

- `summary.csv`, `table.csv`: per run, and per setting IQM [95 % CI];
- `confounds.csv`: each controlled comparison, a − b [95 % CI] per figure;
- `reproduction.csv`: the paper's claims judged in our setting, in the
  paper's single cell and at equal learning rates, with the verdict once the
  learning rate is controlled.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from gmrl_lite.cell_study import (
    DEFAULT_OUT,
    METHODS,
    ROOT,
    by_setting,
    claims,
    compare,
    md_table,
    num,
    report,
    reproduction,
    study_cli,
    summary_frame,
)
from gmrl_lite.config import write_table
from gmrl_lite.paper import HIGHER, PAPER_SAYS

CONFOUNDS_SPEC = ROOT / "sweeps" / "robot_cell_confounds.toml"
CONFOUNDS_OUT = ROOT / "data" / "robot_cell_confounds"
CONFOUND_FIGURES = ("converged", "test_reward_scara", "test_task_time_median")
SIDE = {"reproduced": "a better", "contradicted": "b better",
        "inconclusive": "no difference shown"}  # fmt: skip


def confound_pairs() -> list[tuple[str, str, str]]:
    """(question, a, b): each confound-controlled comparison of setting a with b."""
    pairs = [("WOGM at GM's learning rate", "wogm lr=0.002", "wogm")]
    for m in METHODS[1:]:
        pairs += [("every method at lr 1e-3", f"{m} lr=0.001", "wogm"),
                  ("every method at lr 2e-3", m, "wogm lr=0.002"),
                  ("GM at half its learning rate", f"{m} lr=0.001", m)]  # fmt: skip
    for m in ("f-wgm", "u-wgm", "m-wgm"):
        pairs += [("mask on the gradient", f"{m} placement=grad", "wogm"),
                  ("mask on the gradient", f"{m} placement=grad", m)]  # fmt: skip
    for v in ("rule=paper", "α=0.05", "rule=paper α=0.05"):
        pairs += [("AM-WGM's rule and α", f"am-wgm {v}", "wogm"),
                  ("AM-WGM's rule and α", f"am-wgm {v}", "am-wgm")]  # fmt: skip
    for m in ("m-wgm", "am-wgm"):
        pairs += [("M_ζ starting at 0", f"{m} M₀=0", "wogm"),
                  ("M_ζ starting at 0", f"{m} M₀=0", m)]  # fmt: skip
    for m in ("f-wgm", "u-wgm"):
        pairs += [("the first success of any start", f"{m} η₀=first_any_success", "wogm"),
                  ("the first success of any start", f"{m} η₀=first_any_success", m)]  # fmt: skip
    for start in ("empty", "random"):
        cell = f"cells=1 start={start}"
        pairs += [(f"the paper's single cell, {start} starts", f"{m} {cell}", f"wogm {cell}")
                  for m in METHODS[1:]]  # fmt: skip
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
    table = pd.DataFrame({"claim": ours.index, "paper": [PAPER_SAYS[c] for c in ours.index],
                          "ours": [f"{r.verdict} ({r.held}/{r.comparisons})" for r in ours.itertuples()]})  # fmt: skip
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
        "not controlled" if not v else v[0] if len(set(v)) == 1 else "depends on the learning rate"
        for v in controlled.values()
    ]  # fmt: skip
    return table


def all_runs() -> dict[str, pd.DataFrame]:
    """The runs of the study and of the confound settings, by setting (from
    the summary.csv each folder's report wrote)."""
    frames = [pd.read_csv(root / "summary.csv", keep_default_na=True)
              for root in (DEFAULT_OUT, CONFOUNDS_OUT) if (root / "summary.csv").exists()]  # fmt: skip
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


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite study robot-cell-confounds ...` (see `cell_study.study_cli`)."""

    def write() -> Path:
        write_confounds()
        return CONFOUNDS_OUT / "reproduction.csv"

    about = __doc__.split("\n")[0]
    return study_cli(argv, "robot-cell-confounds", CONFOUNDS_SPEC, write, confounds_markdown, about)  # fmt: skip
