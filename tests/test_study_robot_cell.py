"""The robot-cell study command: every run once, resumable, compact output."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from gmrl_lite.studies import robot_cell as study


def test_the_study_has_the_papers_runs():
    runs = study.study_configs(seeds=10)
    methods = [c.method for g, c in runs if g == "methods"]
    assert sorted(set(methods)) == sorted(study.METHODS) and len(methods) == 50
    large = [(c.method, c.lam, c.body, c.head) for g, c in runs if g == "network size"]
    assert len(large) == 30
    assert {(m, lam) for m, lam, _, _ in large} == {
        ("wogm", 0.5),
        ("m-wgm", 0.5),
        ("m-wgm", 0.75),
    }
    assert all(b == (20, 20, 20) and h == (20, 20, 20) for _, _, b, h in large)
    assert all(c.episodes == 5000 and c.test_episodes == 4000 for _, c in runs)
    assert len({study.run_key(c) for _, c in runs}) == 80


def test_study_runs_resumes_and_keeps_each_result_once(tmp_path):
    args = [
        "--out",
        str(tmp_path),
        "--seeds",
        "1",
        "--budget",
        "ci",
        "--workers",
        "2",
        "--no-progress",
    ]
    assert study.main(args) == 0
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert len(summary) == 8 and summary.key.is_unique
    table = pd.read_csv(tmp_path / "table.csv")
    assert len(table) == 8 and table.seeds.eq(1).all()  # one row per setting
    assert {"test_success_rate_iqm", "test_success_rate_lo", "converged_iqm"} <= set(
        table.columns
    )
    claims = pd.read_csv(tmp_path / "claims.csv")
    assert (claims.verdict == "too few seeds").all()  # one seed cannot judge a claim
    run_dirs = sorted((tmp_path / "runs").iterdir())
    assert len(run_dirs) == 8
    for d in run_dirs:
        assert sorted(p.name for p in d.iterdir()) == [
            "config.json",
            "episodes.parquet",
            "layers.parquet",
            "summary.json",
            "updates.parquet",
        ]
    ep = pd.read_parquet(run_dirs[0] / "episodes.parquet")
    assert (ep.phase == "train").sum() == 12 and (ep.phase == "test").sum() == 4
    up = pd.read_parquet(run_dirs[0] / "updates.parquet")
    assert {"episode", "robot", "update_abs_sum", "update_abs_max"} <= set(up.columns)
    assert (up.update_abs_max >= up.update_abs_sum).all()
    # a run lost (its summary gone, as after a crash) is made again; the rest is kept
    kept = (run_dirs[1] / "episodes.parquet").stat().st_mtime_ns
    (run_dirs[0] / "summary.json").unlink()
    assert study.main(args) == 0
    assert (run_dirs[0] / "summary.json").exists()
    assert (run_dirs[1] / "episodes.parquet").stat().st_mtime_ns == kept
    assert len(pd.read_csv(tmp_path / "summary.csv")) == 8
    prov = json.loads((tmp_path / "PROVENANCE.json").read_text())
    assert [s["runs_made"] for s in prov["sessions"]] == [8, 1]
    assert [s["runs_planned"] for s in prov["sessions"]] == [8, 1]
    one = json.loads((run_dirs[1] / "summary.json").read_text())
    assert one["provenance"]["command"].startswith(
        "python -m gmrl_lite study robot-cell"
    )
    assert prov["made_by"].startswith("python -m gmrl_lite study robot-cell")
    assert (
        prov["command"] == prov["made_by"]
        and prov["date"] == prov["sessions"][-1]["date"]
    )
    assert all(
        s["git_commit"] is None or len(s["git_commit"]) == 40 for s in prov["sessions"]
    )


def test_spike_ratio_measures_the_jump_after_each_recomputation():
    from gmrl_lite.studies.robot_cell import spike_ratio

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
    from gmrl_lite.studies.robot_cell import REPRODUCTION, reproduction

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
