"""The two-robot A2C trainer: returns, the batched network, per-run random
streams, GM wiring, records, reproducibility, run folders and the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch
from scipy import stats

from gmrl_lite.a2c import A2CConfig, ActorCritic, nstep_returns, train
from gmrl_lite.cell_records import (
    EPISODE_COLUMNS,
    episode_updates,
    first_empty_start_success,
    read_table,
    save,
    spike_ratio,
)
from gmrl_lite.config import parse_seeds
from gmrl_lite.envs.robot_cell_vector import RobotCellVectorEnv

TINY = dict(episodes=24, test_episodes=8, num_envs=4, test_num_envs=4)


def test_nstep_returns_by_hand():
    g = 0.5
    rewards = np.array([[1.0], [2.0], [4.0]])
    values = np.array([[10.0], [20.0], [30.0], [40.0]])
    no = np.zeros((3, 1), bool)
    # no episode end: bootstrap from V(obs_3) = 40
    r = nstep_returns(rewards, values, no, no, g)
    assert r[:, 0].tolist() == [
        1 + g * (2 + g * (4 + g * 40)),
        2 + g * (4 + g * 40),
        4 + g * 40,
    ]
    # terminated at t=1: nothing after it counts
    term = np.array([[False], [True], [False]])
    r = nstep_returns(rewards, values, term, no, g)
    assert r[0, 0] == 1 + g * 2 and r[1, 0] == 2
    # truncated at t=1: bootstrap from V(obs_2), the episode's final state, not from t=2
    r = nstep_returns(rewards, values, no, term, g)
    assert r[1, 0] == 2 + g * 30 and r[0, 0] == 1 + g * (2 + g * 30)


def test_each_network_of_the_batch_is_an_ordinary_mlp():
    R, body, head = 3, (20, 20, 20), (10, 10)
    net = ActorCritic(R, body, head)
    net.reset_parameters([torch.Generator().manual_seed(r) for r in range(R)])
    obs = torch.rand(R, 29, 7)
    logits, values = net(obs)
    assert logits.shape == (R, 10, 7) and values.shape == (R, 7)

    def mlp(layers, h, act, r):
        for i, m in enumerate(layers):
            h = torch.nn.functional.linear(h, m.weight[r], m.bias[r, :, 0])
            h = act(h) if act is torch.sigmoid or i < len(layers) - 1 else h
        return h

    for r in range(R):
        h = mlp(net.body, obs[r].T, torch.sigmoid, r)
        torch.testing.assert_close(logits[r].T, mlp(net.actor, h, torch.relu, r))
        torch.testing.assert_close(values[r], mlp(net.critic, h, torch.relu, r)[:, 0])
    sizes = [m.weight.shape[1] for m in net.body]
    assert sizes == [20, 20, 20] and net.actor[-1].weight.shape[1] == 10


def test_initialisation_is_per_run_and_like_nn_linear():
    def weights(seeds):
        net = ActorCritic(2 * len(seeds), (10, 10), (10, 10))
        gens = [g for s in seeds for g in [torch.Generator().manual_seed(s)] * 2]
        net.reset_parameters(gens)
        return net

    alone, block = weights([3]), weights([1, 3])
    for a, b in zip(alone.parameters(), block.parameters(), strict=True):
        assert torch.equal(a, b[2:])  # seed 3's two networks, wherever it sits
        assert not torch.equal(b[0], b[2])
    w = alone.body[0].weight
    assert w.abs().max() <= 29**-0.5 and w.std() > 0.5 * 29**-0.5 / 3**0.5


def test_a_group_of_cells_draws_its_starts_as_it_would_alone():
    pair = RobotCellVectorEnv(4, start="random")
    one = RobotCellVectorEnv(2, start="random")
    obs_pair, _ = pair.reset(seed=[7, 11])
    obs_one, _ = one.reset(seed=[11])
    assert np.array_equal(obs_pair[2:], obs_one)
    rng = np.random.default_rng(0)
    for _ in range(400):  # episodes end and reset in both
        a = rng.integers(0, 10, (2, 2))
        obs_pair, *_ = pair.step(np.concatenate([rng.integers(0, 10, (2, 2)), a]))
        obs_one, *_ = one.step(a)
        assert np.array_equal(obs_pair[2:], obs_one)
    with pytest.raises(ValueError, match="equal groups"):
        pair.reset(seed=[1, 2, 3])


@pytest.mark.parametrize("method", ["wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm"])
def test_a_batch_records_every_runs_tables(method):
    results = train(
        A2CConfig(method=method, seed=5, block=(5, 1), layer_stats_every=2, **TINY),
        progress=False,
    )
    assert [r.config.seed for r in results] == [5, 1]
    for result in results:
        ep = result.episodes
        assert list(ep.columns) == list(EPISODE_COLUMNS)
        train_ = ep[ep.phase == "train"]
        assert train_.episode.tolist() == list(range(1, TINY["episodes"] + 1))
        test = ep[ep.phase == "test"]
        assert test.episode.tolist() == list(range(1, TINY["test_episodes"] + 1))
        assert (test[["start_wp1", "start_wp2"]] == 0).all().all()
        assert (ep.steps >= 1).all() and (ep.start_wp1 <= ep.wp1).all()
        assert train_.start_wp1.max() > 0  # exploring starts
        here = (ep.wp1 - ep.start_wp1) + (ep.wp2 - ep.start_wp2)
        assert ((ep.wp_scara + ep.wp_six_axis) >= here).all()
        assert ((ep.lam_scara >= 0) & (ep.lam_scara <= 1)).all()
        up = result.updates
        assert set(up.robot) == {"scara", "six_axis"} and (up.update_abs_sum > 0).all()
        assert up.episode.is_monotonic_increasing and up.episode.max() <= 24
        layers = result.layers
        assert len(layers) and (layers.active_neurons <= layers.neurons).all()
        assert layers.active_mask.between(0, 1).all()
        if method == "wogm":
            assert (layers.active_mask == 1).all()
        assert result.schedule["eta"] == TINY["episodes"]  # η counts training episodes
        assert result.summary["optimal_task_time"] > 0
        assert set(result.networks) == {"scara", "six_axis"}
    # the runs' records differ: their own streams
    assert not results[0].episodes.equals(results[1].episodes)


def test_first_success_counts_only_episodes_that_start_empty(monkeypatch):
    import gmrl_lite.a2c as a2c

    def small_cell(c, cells, start):  # an order of 2 + 2: successes come early
        return RobotCellVectorEnv(cells, start=start, target=2)

    monkeypatch.setattr(a2c, "make_env", small_cell)
    config = A2CConfig(method="f-wgm", block=tuple(range(4)), **TINY)
    results = train(config, progress=False)
    lucky = 0
    for r in results:
        ep = r.episodes[r.episodes.phase == "train"].reset_index(drop=True)
        empty = (ep.start_wp1 == 0) & (ep.start_wp2 == 0)
        first = ep.index[ep.success & empty]
        start = r.schedule["start"]
        assert start == (int(ep.episode[first[0]]) if len(first) else None)
        lucky += int((ep.success & ~empty).any())
    assert lucky  # a success from an exploring start, which did not count

    # first_any_success: the first success of any start counts (the old reading)
    config = A2CConfig(method="f-wgm", block=tuple(range(4)), eta_start="first_any_success", **TINY)  # fmt: skip
    assert config.optimizer_kwargs()["eta_start"] == "first_success"
    earlier = 0
    for r in train(config, progress=False):
        ep = r.episodes[r.episodes.phase == "train"].reset_index(drop=True)
        first = ep.episode[ep.success]
        assert r.schedule["start"] == (int(first.iloc[0]) if len(first) else None)
        empty = (ep.start_wp1 == 0) & (ep.start_wp2 == 0)
        earlier += int(len(first) > 0 and not empty[first.index[0]])
    assert earlier  # some run started its schedule at a success from an exploring start


def test_frozen_weights_are_tested_and_saved():
    results = train(A2CConfig(method="m-wgm", block=(0, 1), **TINY), progress=False)
    for r in results:
        assert r.updates.episode.max() == TINY["episodes"]
        w = r.networks["scara"]["body.0.weight"]
        assert w.shape == (10, 29) and torch.isfinite(w).all()


def test_paper_defaults_per_method():
    assert A2CConfig(method="wogm").optimizer_kwargs()["lr"] == 1e-3
    am = A2CConfig(method="am-wgm").optimizer_kwargs()
    assert (am["lr"], am["eta_start"], am["eta_repeat"], am["alpha"]) == (
        2e-3,
        1500,
        1000,
        0.001,
    )
    assert A2CConfig(method="f-wgm").optimizer_kwargs()["eta_start"] == "first_success"
    assert A2CConfig(method="m-wgm", lr=5e-3).optimizer_kwargs()["lr"] == 5e-3


def test_am_wgm_hears_each_episodes_mean_reward():
    (result,) = train(
        A2CConfig(method="am-wgm", eta_start=4, eta_repeat=4, alpha=0.1, **TINY),
        progress=False,
    )
    lam = result.episodes[result.episodes.phase == "train"].lam_scara.to_numpy()
    assert len(set(np.round(lam, 6))) > 1  # λ moved with the rewards
    assert result.schedule["lam_updates"] >= 2


def test_the_same_block_twice_gives_identical_tables():
    config = A2CConfig(method="m-wgm", seed=3, block=(3, 4), **TINY)
    a, b = train(config, progress=False), train(config, progress=False)
    for x, y in zip(a, b, strict=True):
        pd.testing.assert_frame_equal(x.episodes, y.episodes)
        pd.testing.assert_frame_equal(x.updates, y.updates)
        pd.testing.assert_frame_equal(x.layers, y.layers)
        for robot in x.networks:
            for k, w in x.networks[robot].items():
                assert torch.equal(w, y.networks[robot][k])


def test_a_batch_is_no_different_in_distribution_from_single_runs():
    kw = dict(method="m-wgm", episodes=30, test_episodes=0, num_envs=2)
    seeds = tuple(range(20))
    batch = train(A2CConfig(block=seeds, **kw), progress=False)
    single = [train(A2CConfig(seed=s, **kw), progress=False)[0] for s in seeds]
    for column in ("steps", "reward_scara"):
        x = [r.episodes[column].mean() for r in batch]
        y = [r.episodes[column].mean() for r in single]
        assert stats.mannwhitneyu(x, y).pvalue > 0.01, column


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("method", "sgd", "method must be one of"),
        ("episodes", 0, "episodes must be an integer >= 1"),
        ("num_envs", 0, "num_envs must be"),
        ("gamma", 1.5, "gamma must be"),
        ("body", (), "body must be"),
        ("lr", -1.0, "lr must be"),
        ("block", (1, 1), "block must be distinct seeds"),
        ("block", (2, 3), "block must be distinct seeds >= 0 that include seed"),
    ],
)
def test_bad_config(field, value, match):
    with pytest.raises(ValueError, match=match):
        A2CConfig(**{field: value})


def test_parse_seeds():
    assert parse_seeds("0-3") == (0, 1, 2, 3)
    assert parse_seeds("5, 0-1,9") == (5, 0, 1, 9)
    for bad, match in [
        ("3-1", "names no seed"),
        ("0-2,2", "twice"),
        ("a", "look like"),
    ]:
        with pytest.raises(ValueError, match=match):
            parse_seeds(bad)


def test_run_folder(tmp_path):
    (result,) = train(A2CConfig(method="f-wgm", **TINY), progress=False)
    out = tmp_path / "run"
    save(result, out, command=["test"], seconds=1.5)
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "config.json",
        "episodes.parquet",
        "layers.parquet",
        "networks.pt",
        "summary.json",
        "updates.parquet",
    ]
    config = json.loads((out / "config.json").read_text())
    assert config["block"] == [0] and config["method"] == "f-wgm"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["provenance"]["command"] == "test" and summary["seconds"] == 1.5
    nets = torch.load(out / "networks.pt", weights_only=True)
    assert torch.equal(
        nets["scara"]["body.0.weight"], result.networks["scara"]["body.0.weight"]
    )
    # a shared reward: stored once, restored as a copy by read_table
    assert "reward_six_axis" not in pd.read_parquet(out / "episodes.parquet")
    episodes = read_table(out, "episodes")
    pd.testing.assert_frame_equal(episodes, result.episodes, check_dtype=False)
    assert read_table(out, "episodes", ["reward_six_axis"]).columns.tolist() == [
        "reward_six_axis"
    ]
    # the schedule figures, from the full tables, in the summary
    start = first_empty_start_success(result.episodes)
    assert summary["first_empty_start_success"] == start
    assert summary["spike_ratio"] == spike_ratio(
        episode_updates(result.updates), start, result.config.eta_repeat, 24
    )
    updates = read_table(out, "updates")  # per 5 training episodes
    assert (updates.episode % 5 == 0).all()
    size = sum(p.stat().st_size for p in out.iterdir())
    assert size < 100_000


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "gmrl_lite", "train", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        check=False,
    )


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--method", "sgd"], "method must be one of"),
        (["--episodes", "0"], "episodes must be an integer >= 1"),
        (["--seeds", "4-2"], "names no seed"),
        (["--seeds", "0-3,1"], "names a seed twice"),
    ],
)
def test_cli_rejects_bad_arguments_and_writes_nothing(tmp_path, args, match):
    out = tmp_path / "run"
    done = cli("robot-cell", *args, "--out", str(out), "--no-progress")
    assert done.returncode == 2 and match in done.stderr
    assert not out.exists()


def test_cli_rejects_an_unwritable_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = cli(
        "robot-cell", "--episodes", "2", "--out", str(blocker / "run"), "--no-progress"
    )
    assert done.returncode == 2 and "cannot write the run folder" in done.stderr
    assert blocker.read_text() == "not a folder"


def test_cli_trains_a_block_into_one_folder_per_seed(tmp_path):
    out = tmp_path / "runs"
    small = [
        "--episodes",
        "6",
        "--test-episodes",
        "2",
        "--num-envs",
        "2",
        "--test-num-envs",
        "2",
    ]
    done = cli("robot-cell", "--method", "m-wgm", "--seeds", "0-1", *small, "--out", str(out), "--no-progress")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert [r["seed"] for r in json.loads(done.stdout)] == [0, 1]
    for seed in (0, 1):
        config = json.loads((out / f"seed-{seed}" / "config.json").read_text())
        assert config["seed"] == seed and config["block"] == [0, 1]
        assert (out / f"seed-{seed}" / "summary.json").exists()
    again = cli(
        "robot-cell", "--seeds", "0-1", *small, "--out", str(out), "--no-progress"
    )
    assert again.returncode == 2 and "is not empty" in again.stderr
    one = tmp_path / "one"
    done = cli("robot-cell", "--seed", "3", *small, "--out", str(one), "--no-progress")
    assert done.returncode == 0, done.stderr
    assert json.loads((one / "config.json").read_text())["block"] == [3]


# -- bench -------------------------------------------------------------------------
def test_bench_a2c_prints_the_speedup_last(capsys):
    from gmrl_lite.bench import a2c as bench

    assert bench.main(["--sizes", "2,3", "--episodes", "2", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    rows = [line.split() for line in lines if line.split()[0] in ("2", "3")]
    assert [r[0] for r in rows] == ["2", "3"]
    assert lines[-1] == f"a2c_batch_speedup={float(rows[0][3]):.2f}"


def test_bench_a2c_rejects_bad_arguments():
    from gmrl_lite.bench import a2c as bench

    with pytest.raises(SystemExit) as exit_:
        bench.main(["--repeats", "0"])
    assert exit_.value.code == 2


def test_a_training_bar_keeps_its_label_on_one_line():
    from gmrl_lite.cell_records import EpisodeLog

    log = EpisodeLog(1, 20, None, True, 10, "M-WGM ζ=0.9")
    assert log.bar.desc.startswith("M\u2011WGM\u00a0ζ=0.9")  # no break at - or space
    log.bar.close()
