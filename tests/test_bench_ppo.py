"""The SB3 bench's contract (`python -m gmrl_lite bench ppo`)."""

from __future__ import annotations

import pytest


def test_bench_ppo_quick_prints_the_ratio_last(capsys):
    pytest.importorskip("stable_baselines3")
    from gmrl_lite.bench import ppo as bench

    code = bench.main(["--quick", "--sets", "cartpole", "--seeds", "1"])
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("ppo_sps_vs_sb3=")
    assert float(lines[-1].split("=")[1]) > 0
    assert any("gm_overhead" in line for line in lines)


def test_bench_sb3_kwargs_mirror_the_config():
    pytest.importorskip("stable_baselines3")
    from gmrl_lite import ppo
    from gmrl_lite.bench.ppo import sb3_kwargs

    cfg = ppo.make_config(env_id="CartPole-v1", preset="sb3-cartpole")
    kw = sb3_kwargs(cfg)
    assert (kw["n_steps"], kw["batch_size"], kw["n_epochs"]) == (32, 256, 20)
    assert (kw["gamma"], kw["gae_lambda"], kw["clip_range_vf"]) == (0.98, 0.8, None)
    assert kw["learning_rate"](0.5) == pytest.approx(5e-4)  # lin_1e-3
    assert kw["clip_range"](0.5) == pytest.approx(0.1)  # lin_0.2
    assert kw["policy_kwargs"]["net_arch"] == {"pi": [64, 64], "vf": [64, 64]}


def test_bench_ppo_out_keeps_each_seed_and_a_rerun_skips_it(
    tmp_path, monkeypatch, capsys
):
    pytest.importorskip("stable_baselines3")
    import json

    import pandas as pd

    from gmrl_lite.bench import ppo as bench

    args = ["--quick", "--sets", "cartpole", "--seeds", "1", "--out", str(tmp_path)]
    assert bench.main(args) == 0
    first = capsys.readouterr().out.strip().splitlines()
    rows = pd.read_csv(tmp_path / "results.csv")
    assert sorted(rows.implementation) == sorted(bench.IMPLEMENTATIONS)
    assert set(rows.seed) == {1} and set(rows.steps) == {4096}
    assert "command" in json.loads((tmp_path / "PROVENANCE.json").read_text())

    def no_training(cfg):
        raise AssertionError("a kept seed was trained again")

    monkeypatch.setattr(bench, "run_ours", no_training)
    monkeypatch.setattr(bench, "run_sb3", no_training)
    assert bench.main(args) == 0
    assert capsys.readouterr().out.strip().splitlines() == first


def _bench_rows(returns: dict[str, list[float]]) -> list[dict]:
    """`--out` rows of HalfCheetah, seeds 1.., one per implementation and seed."""
    return [
        dict(set="halfcheetah", seed=s + 1, implementation=k, final_eval_return=v)
        for k, values in returns.items()
        for s, v in enumerate(values)
    ]


def test_the_level_table_places_our_ppo_beside_sb3s():
    import pandas as pd

    from gmrl_lite.bench.ppo import level_table

    rows = _bench_rows(
        {
            "ours": [1700, 1800, 1900],
            "sb3": [2900, 3000, 3100],
            "ours m-wgm": [2950, 3000, 3050],
        }
    )
    t = level_table(pd.DataFrame(rows)).set_index("implementation")
    assert t.index.tolist() == ["our PPO", "SB3's PPO", "our PPO, M-WGM"]
    t.index = ["ours", "sb3", "ours m-wgm"]
    assert t.loc["ours", "seeds"] == 3
    assert t.loc["ours", "final evaluation return"].startswith("1800 [")
    assert t.loc["ours", "− SB3's"].startswith("-1200 [")
    assert t.loc["ours", "side"] == "lower than SB3's"
    assert t.loc["ours m-wgm", "side"] == "no difference shown"
    assert t.loc["sb3", "side"] == "–"

    two = {"ours": [1700, 1800], "sb3": [3000, 3100]}
    two = level_table(pd.DataFrame(_bench_rows(two))).iloc[0]
    assert two["− SB3's"] == "-1300 [-1400, -1200]"
    assert two["side"] == "under 3 seeds: no verdict"

    one = level_table(pd.DataFrame(_bench_rows({"ours": [1784.1], "sb3": [1918.4]})))
    assert one.iloc[0]["final evaluation return"] == "1784 (one seed: no CI)"
    assert one.iloc[0]["− SB3's"] == "-134 (one seed: no CI)"
    assert one.iloc[0]["side"] == "one seed: no verdict"
