"""The paper's robot-cell study: its spec has the paper's runs, and the
report tables follow from the runs the sweep engine made."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gmrl_lite import cell_study
from gmrl_lite.cell_records import read_table, spike_ratio
from gmrl_lite.paper import REPRODUCTION
from gmrl_lite.sweep import Spec, plan, run_sweep


def test_the_study_has_the_papers_runs():
    runs = plan(Spec.from_file(cell_study.SPEC))
    small = [r.config for r in runs if r.config["body"] == [10, 10]]
    assert sorted({c["method"] for c in small}) == sorted(cell_study.METHODS)
    assert len(small) == 5 * 30
    large = [r.config for r in runs if r.config["body"] == [20, 20, 20]]
    assert len(large) == 3 * 30 and all(c["head"] == [20, 20, 20] for c in large)
    assert {(c["method"], c["lam"]) for c in large} == {
        ("wogm", 0.5),
        ("m-wgm", 0.5),
        ("m-wgm", 0.75),
    }
    assert all(
        c["episodes"] == 5000 and c["test_episodes"] == 4000 for c in small + large
    )
    assert {tuple(c["block"]) for c in small} == {
        tuple(range(k, k + 10)) for k in (0, 10, 20)
    }
    assert len({r.key for r in runs}) == 240


def test_the_report_follows_from_the_finished_runs(tmp_path):
    spec = Spec.from_file(cell_study.SPEC)
    spec.out, spec.seeds, spec.seed_block = tmp_path, [0], 1
    spec.base = dict(
        episodes=12, test_episodes=4, test_num_envs=2
    )  # 16 cells: no variant
    run_sweep(spec, workers=2, progress=False)
    summary = cell_study.write_report(tmp_path, episodes=12)
    assert len(summary) == 8 and summary.key.is_unique
    assert set(summary.group) == {"methods", "network size"}
    assert (summary.network[summary.group == "network size"] == "20x20x20").all()
    table = pd.read_csv(tmp_path / "table.csv")
    assert len(table) == 8 and table.seeds.eq(1).all()  # one row per setting
    assert {"test_success_rate_iqm", "test_success_rate_lo", "converged_iqm"} <= set(
        table.columns
    )
    claims = pd.read_csv(tmp_path / "claims.csv")
    assert (claims.verdict == "too few seeds").all()  # one seed cannot judge a claim
    reproduction = pd.read_csv(tmp_path / "reproduction.csv")
    assert len(reproduction) == len(REPRODUCTION)
    key = summary.key.iloc[0]
    up = read_table(tmp_path / "runs" / key, "updates")
    assert {"episode", "robot", "update_abs_sum", "update_abs_max"} <= set(up.columns)
    assert (up.update_abs_max >= up.update_abs_sum).all()
    prov = json.loads((tmp_path / "PROVENANCE.json").read_text())
    assert prov["runs"] == prov["runs_finished"] == 8


def test_spike_ratio_measures_the_jump_after_each_recomputation():
    episodes = np.arange(1, 3001)
    mean = np.ones(len(episodes))
    peak = np.ones(len(episodes))
    for point in (1100, 2100):  # first success 100, η_repeat 1000
        peak[point + 4] = 3.0  # a spike 4 episodes after the recomputation
    updates = pd.DataFrame(
        {"episode": episodes, "update_abs_sum": mean, "update_abs_max": peak}
    )
    assert spike_ratio(updates, 100, 1000, 3000) == pytest.approx(3.0)
    assert spike_ratio(updates, None, 1000, 3000) is None
    assert spike_ratio(updates, 2990, 1000, 3000) is None  # no point after the first
    flat = updates.assign(update_abs_max=1.0)
    assert spike_ratio(flat, 100, 1000, 3000) == pytest.approx(1.0)


def test_reproduction_verdicts_follow_their_comparisons():
    from gmrl_lite.cell_study import reproduction

    claim, parts = REPRODUCTION[0]

    def table(verdicts):
        return pd.DataFrame(
            {
                "claim": parts[: len(verdicts)],
                "figure": "converged",
                "difference": -1.0,
                "ci_low": -2.0,
                "ci_high": 0.5,
                "verdict": verdicts,
            }
        )

    def verdict_of(verdicts):
        out = reproduction(table(verdicts)).set_index("claim")
        return out.loc[claim, "verdict"], out.loc[claim, "held"]

    n = len(parts)
    assert verdict_of(["reproduced"] * n) == ("reproduced", n)
    assert verdict_of(["reproduced"] + ["inconclusive"] * (n - 1)) == ("partly", 1)
    assert verdict_of(["inconclusive"] * n)[0] == "not reproduced"
    assert (
        verdict_of(["contradicted"] + ["inconclusive"] * (n - 1))[0] == "contradicted"
    )
    others = reproduction(table(["reproduced"])).set_index("claim")
    assert others.loc[REPRODUCTION[-1][0], "verdict"] == "not tested"


def test_the_readme_shows_the_committed_study():
    """The README's two robot-cell tables are what `study robot-cell
    --markdown` renders from the committed data, line for line."""
    readme = (cell_study.ROOT / "README.md").read_text()
    lines = cell_study.markdown().splitlines()
    missing = [line for line in lines if line and line not in readme]
    assert len(lines) > 10 and not missing, missing[:3]


def test_a_variant_names_how_a_run_departs_from_the_study():
    from gmrl_lite.cell_study import variant

    base = dict(method="m-wgm", lr=None, placement="update", rule="improvement",
                alpha=0.001, mask_init=1.0, num_envs=16, train_start="random")  # fmt: skip
    assert variant(base) == ""
    assert variant({**base, "lr": 2e-3}) == ""  # the paper's GM rate, spelled out
    assert (
        variant({**base, "lr": 1e-3, "placement": "grad"}) == "lr=0.001 placement=grad"
    )
    assert variant({**base, "mask_init": 0.0}) == "M₀=0"
    assert variant({**base, "rule": "paper"}) == ""  # M-WGM has no rule for λ
    am = {**base, "method": "am-wgm", "rule": "paper", "alpha": 0.05}
    assert variant(am) == "rule=paper α=0.05"
    assert variant({**base, "method": "wogm", "lr": 2e-3}) == "lr=0.002"
    assert (
        variant({**base, "num_envs": 1, "train_start": "empty"})
        == "cells=1 start=empty"
    )


def test_every_confound_comparison_names_settings_the_sweeps_run():
    from gmrl_lite.cell_study import confound_pairs, variant

    sweeps = Path(__file__).resolve().parents[1] / "sweeps"
    names = set()
    for spec in ("robot_cell_study", "robot_cell_confounds"):
        for run in plan(Spec.from_file(sweeps / f"{spec}.toml")):
            if run.config["body"] == [10, 10]:
                extra = variant(run.config)
                names.add(run.config["method"] + (f" {extra}" if extra else ""))
    compared = {name for _, a, b in confound_pairs() for name in (a, b)}
    assert compared <= names, sorted(compared - names)
    assert {"f-wgm cells=1", "f-wgm cells=1 start=empty"} <= compared


def _runs(means: dict[str, float], seeds: int = 12, spread: float = 10.0) -> dict:
    """Synthetic runs by setting: `converged` around each setting's mean
    (the other figures alike), seeds with a small fixed spread."""
    offsets = np.linspace(-spread, spread, seeds)
    return {
        name: pd.DataFrame(
            {
                "converged": m + offsets,
                "test_reward_scara": -m + offsets,
                "test_task_time_median": m + offsets,
                "spike_ratio": np.nan,
            }
        )  # fmt: skip
        for name, m in means.items()
    }


def test_controlled_verdicts_judge_each_claim_at_equal_learning_rates():
    from gmrl_lite.cell_study import METHODS, confounds, controlled_reproduction

    # GM converges faster than WOGM only through its doubled learning rate:
    # at 2e-3 and at 1e-3 every method converges alike
    means = {"wogm": 2000.0, **{m: 1000.0 for m in METHODS[1:]}}
    means |= {"wogm lr=0.002": 1000.0, **{f"{m} lr=0.001": 2000.0 for m in METHODS[1:]}}
    table = controlled_reproduction(_runs(means)).set_index("claim")
    row = table.loc["GM methods converge faster than WOGM"]
    assert row["ours"] == "reproduced (4/4)"
    assert row["every method at lr 1e-3"] == "not reproduced (0/4)"
    assert row["every method at lr 2e-3"] == "not reproduced (0/4)"
    assert row["verdict, learning rate controlled"] == "not reproduced"
    assert (
        table.loc["a larger network (3×20) hurts WOGM", "every method at lr 1e-3"]
        == "not run"
    )
    assert (
        table.loc[
            "a larger network (3×20) hurts WOGM", "verdict, learning rate controlled"
        ]
        == "not controlled"
    )

    # GM faster at 2e-3 only: the verdict depends on the learning rate
    means |= {"wogm lr=0.002": 2000.0}
    row = controlled_reproduction(_runs(means)).set_index("claim").loc[
        "GM methods converge faster than WOGM"]  # fmt: skip
    assert row["every method at lr 2e-3"] == "reproduced (4/4)"
    assert row["verdict, learning rate controlled"] == "depends on the learning rate"

    pairs = confounds(_runs(means))
    lr = pairs[
        (pairs.question == "every method at lr 1e-3") & (pairs.figure == "converged")
    ]
    assert len(lr) == 4 and (lr.b == "wogm").all()
    assert (lr.verdict == "no difference shown").all()  # 2000 against 2000
    half = pairs[
        (pairs.question == "GM at half its learning rate")
        & (pairs.figure == "converged")
    ]
    assert (half.verdict == "b better").all()  # lr 1e-3 converges 1000 episodes later
    assert set(pairs.question) == {"WOGM at GM's learning rate", "every method at lr 1e-3",
                                   "every method at lr 2e-3", "GM at half its learning rate"}  # fmt: skip


def test_each_views_verdict_comes_with_the_comparisons_behind_it():
    """views.csv (and --markdown's last tables) give, per view of VIEWS, each
    comparison behind its verdicts: in the single cell M-WGM's task time
    beats F-WGM's only, and AM-WGM collects less than M-WGM."""
    from gmrl_lite.cell_study import METHODS, VIEWS, view_claims, views_markdown

    cell = {m: f"{m} cells=1 start=empty" for m in METHODS}
    means = {m: 1000.0 for m in METHODS} | {cell[m]: 1000.0 for m in METHODS}
    runs = _runs(means | {cell["f-wgm"]: 1100.0})  # F-WGM's task time longer
    runs[cell["am-wgm"]]["test_reward_scara"] -= 100  # AM-WGM collects less
    claims = view_claims(runs)
    assert set(claims.view) == {"the paper's single cell"}  # equal rates: not run
    one = claims.set_index(["claim", "figure"])
    time = one.xs("test_task_time_median", level="figure")
    time = time[time.a == "m-wgm"].set_index("b")
    assert time.loc["f-wgm", "verdict"] == "reproduced"  # 1000 < 1100
    assert (time.drop("f-wgm").verdict != "reproduced").all()
    most = one.xs("test_reward_scara", level="figure")
    most = most[(most.a == "am-wgm") & (most.b == "m-wgm")].iloc[0]
    assert most.verdict == "contradicted" and most.difference == pytest.approx(-100)

    text = views_markdown(claims)
    assert "**the paper's single cell**" in text and "every method at lr" not in text
    row = next(line for line in text.splitlines() if "best task time" in line)
    assert "| 1 of 4 | **partly** |" in row and "m-wgm vs f-wgm" in row
    assert list(VIEWS)[0] == "the paper's single cell"


def test_the_confounds_table_gives_each_comparisons_probability_of_improvement():
    from gmrl_lite.cell_study import CONFOUNDS_OUT, confounds_table

    pairs = pd.read_csv(CONFOUNDS_OUT / "confounds.csv")
    first = pairs[pairs.figure == "converged"].iloc[0]
    row = confounds_table().iloc[0]
    assert (row.question, row.a.split(" (")[0]) == (first.question, first.a)
    cell = row["converged (episode)"]
    assert cell.endswith(f"{first.verdict} (P = {first.p_improvement:.2f})"), cell


def test_the_readme_shows_the_committed_confounds():
    """The README's confounds tables are what `study robot-cell-confounds
    --markdown` renders from data/robot_cell_confounds, line for line."""
    from gmrl_lite.cell_study import confounds_markdown

    readme = (cell_study.ROOT / "README.md").read_text()
    lines = confounds_markdown().splitlines()
    missing = [line for line in lines if line and line not in readme]
    assert len(lines) > 10 and not missing, missing[:3]
