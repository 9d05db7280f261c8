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
