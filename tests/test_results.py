"""The results reader (gmrl_lite.results), the converted PPO study folders,
and the PPO studies as sweep specs (`study NAME`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gmrl_lite import cli, results
from gmrl_lite.notebook import frames_to_gif
from gmrl_lite.paper import PAPER_MUJOCO, paper_percent_change
from gmrl_lite.sweep import Spec, load, plan

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"

# figures of the old runner's table.csv (commit 28cb91d), before the conversion:
# (env, method): n, max_avg_return IQM, CI low, CI high, final_eval_return IQM
OLD_TABLES = {
    "cartpole": {("CartPole-v1", "wogm"): (10, 500.0, 498.975, 500.0, 500.0)},
    "mujoco": {
        ("HalfCheetah-v5", "wogm"): (5, -228.776, -244.257, -211.221, None),
        ("InvertedDoublePendulum-v5", "wogm"): (5, 265.645, 258.405, 270.127, None),
    },
    "mujoco-issue": {
        ("HalfCheetah-v5", "am-wgm"): (5, 1342.32, 1253.51, 2087.15, 1580.75),
        ("HalfCheetah-v5", "wogm"): (5, 1293.89, 1233.13, 2437.74, 1443.04),
        ("Ant-v5", "wogm"): (5, -24.0964, -28.3806, -19.8655, None),
    },
    "atari": {("ALE/BattleZone-v5", "wogm"): (1, 3142.86, 3142.86, 3142.86, None)},
}
RUNS = {"cartpole": 30, "mujoco": 30, "mujoco-issue": 51, "atari": 30}


@pytest.mark.parametrize("name", sorted(OLD_TABLES))
def test_a_converted_folder_gives_the_old_table(name):
    folder = DATA / name
    runs, curves = results.read(folder)
    assert len(runs) == RUNS[name] and runs.key.is_unique
    assert set(curves.key) == set(runs.key)  # every run has its curve
    assert curves.eval_return.notna().any() and curves.avg_return.notna().any()
    table = results.table(runs).set_index(["env_id", "method"])
    for cell, (n, iqm, low, high, final) in OLD_TABLES[name].items():
        row = table.loc[cell]
        assert row.n == n
        m = "max_avg_return"
        assert (row[f"{m}_iqm"], row[f"{m}_ci_low"], row[f"{m}_ci_high"]) == (
            iqm,
            low,
            high,
        )
        if final is not None:
            assert row.final_eval_return_iqm == final
    prov = json.loads((folder / "PROVENANCE.json").read_text())
    assert prov["trainer"] == "ppo" and prov["runs"] == len(runs)
    assert prov["command"].startswith("python -m gmrl_lite sweep sweeps/")
    old = prov["converted_from"]
    assert old["git_commit"] in prov["made_by"] and "ppo_studies" in prov["made_by"]
    assert old["runs_done"] == len(runs)
    # its keys are the old run names, not those of a fresh plan of its spec
    spec = Spec.from_file(ROOT / prov["command"].split()[-1])
    assert not set(runs.key) & {r.key for r in plan(spec)}
    assert spec.out != folder.relative_to(ROOT)  # a remake goes elsewhere


def rows(scores: dict[str, list[float]]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {"env_id": "E", "method": m, "seed": s, "max_avg_return": v}
            for m, values in scores.items()
            for s, v in enumerate(values)
        ]
    )


def test_verdicts_speak_the_robot_cells_vocabulary():
    base = [0.0, 1.0, 2.0, 3.0, 4.0]
    runs = rows(
        {"wogm": base, "m-wgm": [v + 100 for v in base], "am-wgm": [4, 0, 3, 1, 2]}
    )
    v = results.verdicts(runs).set_index("method")
    assert v.verdict.to_dict() == {"m-wgm": "reproduced", "am-wgm": "inconclusive"}
    assert v.loc["m-wgm", "difference"] == pytest.approx(100.0)
    worse = rows({"wogm": base, "m-wgm": [v - 50 for v in base]})
    assert results.verdicts(worse).verdict.tolist() == ["contradicted"]
    one_seed = rows({"wogm": [0.0], "m-wgm": [100.0]})  # one seed decides nothing
    assert results.verdicts(one_seed).verdict.tolist() == ["inconclusive"]


def test_table_percent_change_and_the_papers_numbers():
    runs = rows({"wogm": [1.0, 2.0, 3.0, 100.0], "m-wgm": [4.0, 4.0, 4.0, 4.0]})
    runs.loc[len(runs)] = {"env_id": "E", "method": "am-wgm", "seed": 0}  # no score
    t = results.table(runs).set_index("method")
    assert t.loc["wogm", "max_avg_return_iqm"] == pytest.approx(2.5)
    assert t.loc["wogm", "max_avg_return_mean"] == pytest.approx(26.5)
    assert t.loc["m-wgm", "max_avg_return_std"] == 0.0
    assert t.loc["am-wgm", "n"] == 1 and np.isnan(t.loc["am-wgm", "max_avg_return_iqm"])
    change = results.percent_change(runs)
    assert change == {"E": {"m-wgm": pytest.approx(100 * (4 - 26.5) / 26.5)}}
    assert results.percent_change(rows({"wogm": [0.0], "m-wgm": [1.0]})) == {}
    assert list(results.select(runs, method=["m-wgm", "am-wgm"]).method.unique()) == [
        "m-wgm",
        "am-wgm",
    ]
    paper = paper_percent_change()
    assert paper["HalfCheetah-v5"]["am-wgm"] == pytest.approx(100 * 437 / 3600)
    assert PAPER_MUJOCO["HalfCheetah-v5"]["wogm"] == (3600, 1447)


def test_read_joins_the_runs_fields_to_the_curves(tmp_path):
    pd.DataFrame(
        [{"key": "a", "env_id": "E", "method": "wogm", "seed": 1, "x": 1.0}]
    ).to_csv(tmp_path / "results.csv", index=False)
    pd.DataFrame(
        [
            {"key": "a", "global_step": 8, "avg_return": 2.0},
            {"key": "a", "global_step": 16, "eval_return": 3.0},
        ]
    ).to_csv(tmp_path / "curves.csv", index=False)
    runs, curves = results.read(tmp_path)
    assert runs.equals(load(tmp_path)[0])
    assert curves[["method", "seed"]].drop_duplicates().values.tolist() == [["wogm", 1]]


def test_gif_of_frames():
    frames = [np.full((8, 8, 3), i * 40, np.uint8) for i in range(4)]
    assert frames_to_gif(frames)[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.parametrize("name", sorted(cli.STUDIES))
def test_study_name_is_a_short_name_for_its_spec(name, capsys):
    spec = Spec.from_file(cli.SWEEPS / cli.STUDIES[name])
    assert spec.trainer == "ppo"
    assert cli.main(["study", name, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{spec.name}: {len(plan(spec))} runs")


# -- tables a student reads (#21 item 4, screenshot review) ----------------------

CLAIMS = pd.DataFrame(
    {
        "claim": ["f-wgm converges faster than wogm", "m-wgm has a shorter test task "
                  "time than u-wgm (a claim longer than pandas' 50 characters)"],
        "a": ["f-wgm", "m-wgm"],
        "b": ["wogm", "u-wgm"],
        "figure": ["converged", "test_task_time_median"],
        "difference": [-1660.83, 0.8312],
        "ci_low": [-2136.6, 0.571],
        "ci_high": [-1178.4, 1.093],
        "p_improvement": [0.8728, 0.2],
        "verdict": ["reproduced", "contradicted"],
    }
)  # fmt: skip


def test_claims_table_has_plain_columns_and_whole_claims():
    styler = results.claims_table(CLAIMS)
    table = styler.data
    assert list(table.columns) == [
        "claim",
        "difference [95 % CI]",
        "P(improvement)",
        "verdict",
    ]
    assert table.claim.tolist()[0] == "F-WGM converges faster than WOGM"
    assert table["difference [95 % CI]"].tolist() == [
        "-1661 [-2137, -1178]",
        "0.83 [0.57, 1.09]",
    ]
    assert table["P(improvement)"].tolist() == ["0.87", "0.20"]
    html = styler.to_html()
    assert "ci_low" not in html and "p_improvement" not in html
    assert "longer than pandas' 50 characters)" in html  # not cut off
    assert "white-space: normal" in html and "max-width: 32em" in html  # wraps


def test_claims_table_of_verdicts_writes_the_claim():
    r = pd.concat(
        [
            rows({"wogm": [1, 2, 3], "m-wgm": [4, 5, 6]}).assign(env_id=e)
            for e in ("ALE/Gopher-v5", "Ant-v5")
        ]
    )
    table = results.claims_table(results.verdicts(r)).data
    assert list(table.columns) == ["claim", "difference [95 % CI]", "verdict"]
    assert table.claim.tolist()[0] == (
        "M-WGM beats WOGM on Gopher-v5, max moving-average return (n\u00a0=\u00a03)"
    )


def test_claims_table_gives_one_seed_no_interval_and_no_verdict():
    r = pd.concat(
        [
            rows({"wogm": [100.0], "m-wgm": [1995.0]}).assign(env_id="ALE/Skiing-v5"),
            rows({"wogm": [1, 2, 3], "m-wgm": [4, 5, 6]}).assign(env_id="Ant-v5"),
        ]
    )
    judged = results.verdicts(r)
    assert judged.n.tolist() == [1, 3]
    table = results.claims_table(judged).data
    one, three = table.to_dict("records")
    assert one["difference [95 % CI]"] == "1895 (one seed: no CI)"  # no "[a, a]"
    assert one["verdict"] == "one seed: no verdict"
    assert three["difference [95 % CI]"].startswith("3.00 [")
    assert three["verdict"] == judged.verdict[1] != "one seed: no verdict"
    assert judged.verdict.tolist()[0] == "inconclusive"  # the data: unchanged


def test_runs_table_names_settings_not_key_hashes():
    runs = pd.DataFrame(
        {
            "key": ["70ad5df7c2c06488", "c0ffee00c0ffee00"],
            "method": ["wogm", "m-wgm"],
            "lam": [0.5, 0.25],
            "seed": [0, 0],
            "test_success_rate": [0.5, 0.125],
        }
    )
    styler = results.runs_table(runs, ["test_success_rate"])
    assert styler.data.setting.tolist() == ["WOGM", "M-WGM λ=0.25"]
    assert list(styler.data.columns) == ["setting", "seed", "test success rate"]
    html = styler.to_html()
    assert "70ad5df7c2c06488" not in html and "key" not in html
    assert "0.12" in html  # two decimals


def test_iqm_table_of_an_aggregate_table():
    agg = pd.DataFrame(
        {"method": ["wogm"], "n": [50], "n_tasks": [4], "iqm": [0.902],
         "iqm_low": [0.75], "iqm_high": [0.96], "optimality_gap": [0.389],
         "optimality_gap_low": [0.312], "optimality_gap_high": [0.481]}
    )  # fmt: skip
    out = results.iqm_table(agg, ["iqm", "optimality_gap"], digits=2)
    assert list(out.columns) == [
        "runs",
        "tasks",
        "IQM [95 % CI]",
        "optimality gap [95 % CI]",
    ]
    assert out.loc["WOGM"].tolist() == [50, 4, "0.90 [0.75, 0.96]", "0.39 [0.31, 0.48]"]


def test_iqm_table_lists_methods_in_the_papers_order():
    agg = pd.DataFrame(
        {
            "method": ["am-wgm", "m-wgm", "wogm"],
            "n": [5, 5, 5],
            "iqm": [0.5, 0.4, 0.3],
            "iqm_low": [0.4, 0.3, 0.2],
            "iqm_high": [0.6, 0.5, 0.4],
        }
    )  # in groupby's alphabetical order, as aggregate_table gives it
    out = results.iqm_table(agg, ["iqm"], digits=1)
    assert out.index.tolist() == ["WOGM", "M-WGM", "AM-WGM"]
    assert out.loc["AM-WGM", "IQM [95 % CI]"] == "0.5 [0.4, 0.6]"


def test_controlled_verdicts_judge_gm_against_wogm_in_gms_settings():
    from gmrl_lite.results import controlled_verdicts

    env, seeds = "HalfCheetah-v5", range(1, 6)

    def runs(method: str, base: float, n=seeds, **extra) -> pd.DataFrame:
        rows = [
            {"env_id": env, "method": method, "seed": s, "max_avg_return": base + s}
            for s in n
        ]
        return pd.DataFrame(rows).assign(**extra)

    ours = pd.concat([runs("wogm", 100), runs("m-wgm", 200), runs("am-wgm", 200)])
    ant = pd.DataFrame(
        [{"env_id": "Ant-v5", "method": m, "seed": s, "max_avg_return": v + s}
         for m, v in (("wogm", 10), ("m-wgm", 0)) for s in seeds]
    )  # fmt: skip
    ours = pd.concat([ours, ant]).assign(total_timesteps=1_000_000)
    ours.loc[ours.env_id == "Ant-v5", "total_timesteps"] = 200_000
    controlled = pd.concat(
        [
            runs("wogm", 300, placement="update"),
            runs("m-wgm", 50, [1], placement="grad"),
        ]
    )
    t = controlled_verdicts(ours, controlled).set_index("claim")
    assert t.map(lambda v: "(n = " not in v).all().all()  # "n = 5" never breaks
    t = t.map(lambda v: v.replace("\u00a0", " "))
    m = t.loc[f"M-WGM beats WOGM on {env}"]
    assert m["paper: GM vs WOGM (mean of 10 seeds)"] == "3744 vs 3600"
    assert m["ours, each method in its own settings"].startswith("100 [")
    assert m["ours, each method in its own settings"].endswith("(n = 5): reproduced")
    assert m["ours, WOGM with GM's settings"].startswith("-100 [")
    assert m["verdict, settings controlled"] == "contradicted"
    grad = t.loc[f"M-WGM (mask on the gradient) beats WOGM on {env}"]
    assert grad["verdict, settings controlled"] == "one seed: no verdict"
    # every claim of the paper has a row; an env without controlled runs says so
    assert len(t.filter(like="beats WOGM on", axis=0)) == 8 + 1
    ant_m = t.loc["M-WGM beats WOGM on Ant-v5"]
    assert ant_m["ours, each method in its own settings"].endswith(
        "(n = 5, 200k steps): contradicted"
    )
    assert ant_m["ours, WOGM with GM's settings"] == "not run"
    assert ant_m["verdict, settings controlled"] == "not controlled"
    assert t.loc["AM-WGM beats WOGM on Ant-v5"].iloc[:2].tolist() == [
        "3183 vs 3151",
        "not run",
    ]
    level = t.loc[f"WOGM's level on {env} (IQM)"]
    assert level["paper: GM vs WOGM (mean of 10 seeds)"] == "3600 ± 1447"
    assert level["ours, WOGM with GM's settings"].startswith("303 [")


def test_the_readme_shows_the_committed_mujoco_reproduction():
    from gmrl_lite.cell_study import md_table
    from gmrl_lite.results import controlled_verdicts

    ours, _ = results.read(DATA / "mujoco-issue")
    controlled, _ = results.read(DATA / "halfcheetah_confounds")
    lines = md_table(controlled_verdicts(ours, controlled))
    readme = (ROOT / "README.md").read_text()
    assert len(lines) >= 4 and all(line in readme for line in lines), lines
