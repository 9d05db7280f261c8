"""The two-robot A2C trainer: returns, autoreset, GM wiring, records,
reproducibility, checkpoints and the command line."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch

from gmrl_lite.a2c import (
    EPISODE_COLUMNS,
    A2CConfig,
    ActorCritic,
    NumpyActor,
    StopTraining,
    Trainer,
    nstep_returns,
    run,
    train,
)

TINY = dict(
    episodes=24, test_episodes=8, num_envs=4, test_num_envs=4, checkpoint_every=0
)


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
    trunc = np.array([[False], [True], [False]])
    r = nstep_returns(rewards, values, no, trunc, g)
    assert r[1, 0] == 2 + g * 30 and r[0, 0] == 1 + g * (2 + g * 30)


def test_numpy_actor_matches_the_network():
    torch.manual_seed(0)
    net = ActorCritic((10, 10), (10, 10))
    obs = np.random.default_rng(0).random((7, 29), dtype=np.float32)
    logits, _ = net(torch.from_numpy(obs))
    np.testing.assert_allclose(
        NumpyActor(net).logits(obs), logits.detach().numpy(), rtol=1e-5, atol=1e-6
    )
    # views of the weights: an in-place step is seen at once
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.1)
    logits, _ = net(torch.from_numpy(obs))
    np.testing.assert_allclose(
        NumpyActor(net).logits(obs), logits.detach().numpy(), rtol=1e-5, atol=1e-6
    )


def test_reset_steps_are_masked_out():
    tr = Trainer(A2CConfig(**{**TINY, "episodes": 10**6}))
    seen_done = False
    for _ in range(40):
        batch = tr.rollout()
        done = batch["terminated"] | batch["truncated"]
        # the step after a done is a reset step: never a transition
        assert not batch["valid"][1:][done[:-1]].any()
        seen_done |= done.any()
        tr.update(batch)
    assert seen_done


def test_network_sizes():
    net = ActorCritic((20, 20, 20), (20, 20, 20))
    assert [m.out_features for m in net.body if isinstance(m, torch.nn.Linear)] == [
        20,
        20,
        20,
    ]
    assert net.actor[-1].out_features == 10 and net.critic[-1].out_features == 1


@pytest.mark.parametrize("method", ["wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm"])
def test_a_run_records_its_tables(method):
    result = train(
        A2CConfig(method=method, seed=1, layer_stats_every=2, **TINY), progress=False
    )
    ep = result.episodes
    assert list(ep.columns) == list(EPISODE_COLUMNS)
    assert (ep.phase == "train").sum() == TINY["episodes"]
    assert (ep.phase == "test").sum() == TINY["test_episodes"]
    assert ep[ep.phase == "train"].episode.tolist() == list(
        range(1, TINY["episodes"] + 1)
    )
    assert (ep.steps >= 1).all() and (ep.wp1 >= 0).all()
    here = (ep.wp1 - ep.start_wp1) + (ep.wp2 - ep.start_wp2)
    assert ((ep.wp_scara + ep.wp_six_axis) >= here).all()  # surplus counts per robot
    assert (ep[ep.phase == "test"][["start_wp1", "start_wp2"]] == 0).all().all()
    assert (ep.start_wp1 <= ep.wp1).all() and ep[
        ep.phase == "train"
    ].start_wp1.max() > 0
    assert ((ep.lam_scara >= 0) & (ep.lam_scara <= 1)).all()
    up = result.updates
    assert set(up.robot) == {"scara", "six_axis"} and (up.update_abs_sum > 0).all()
    layers = result.layers
    assert len(layers) and (layers.active_neurons <= layers.neurons).all()
    assert layers.active_mask.between(0, 1).all()
    if method == "wogm":
        assert (layers.active_mask == 1).all()
    # η counts training episodes, in both robots' optimizers
    tr = result.trainer
    assert all(o.run_state()["eta"] == TINY["episodes"] for o in tr.opts)
    assert result.summary["optimal_task_time"] > 0


def test_paper_defaults_per_method():
    assert A2CConfig(method="wogm").optimizer_kwargs()["lr"] == 1e-3
    am = A2CConfig(method="am-wgm").optimizer_kwargs()
    assert (am["lr"], am["eta_start"], am["eta_repeat"], am["alpha"], am["zeta"]) == (
        2e-3,
        1500,
        1000,
        0.001,
        0.999,
    )
    assert A2CConfig(method="f-wgm").optimizer_kwargs()["eta_start"] == "first_success"
    assert A2CConfig(method="m-wgm", lr=5e-3).optimizer_kwargs()["lr"] == 5e-3


def test_am_wgm_hears_each_episodes_mean_reward():
    result = train(
        A2CConfig(method="am-wgm", eta_start=4, eta_repeat=4, alpha=0.1, **TINY),
        progress=False,
    )
    lam = result.episodes[result.episodes.phase == "train"].lam_scara.to_numpy()
    assert len(set(np.round(lam, 6))) > 1  # λ moved with the rewards
    assert result.trainer.opts[0].run_state()["lam_updates"] >= 2


def test_same_seed_same_tables():
    a = train(A2CConfig(method="m-wgm", seed=3, **TINY), progress=False)
    b = train(A2CConfig(method="m-wgm", seed=3, **TINY), progress=False)
    c = train(A2CConfig(method="m-wgm", seed=4, **TINY), progress=False)
    pd.testing.assert_frame_equal(a.episodes, b.episodes)
    pd.testing.assert_frame_equal(a.updates, b.updates)
    pd.testing.assert_frame_equal(a.layers, b.layers)
    assert not a.episodes.equals(c.episodes)


@pytest.mark.parametrize("method", ["u-wgm", "am-wgm"])
def test_resume_from_checkpoint_is_identical(tmp_path, method):
    config = A2CConfig(
        method=method,
        seed=2,
        eta_start=3,
        eta_repeat=5,
        **{**TINY, "checkpoint_every": 10},
    )
    full = train(config, progress=False)
    ckpt = tmp_path / "checkpoint.pt"
    with pytest.raises(StopTraining):
        train(config, progress=False, checkpoint=ckpt, stop_after=10)
    state = torch.load(ckpt, weights_only=True)
    assert 10 <= state["episodes_done"] < config.episodes
    resumed = train(config, progress=False, resume=state)
    pd.testing.assert_frame_equal(full.episodes, resumed.episodes)
    pd.testing.assert_frame_equal(full.updates, resumed.updates)
    pd.testing.assert_frame_equal(full.layers, resumed.layers)
    for a, b in zip(full.trainer.nets, resumed.trainer.nets, strict=True):
        assert all(
            torch.equal(p, q)
            for p, q in zip(a.parameters(), b.parameters(), strict=True)
        )


def test_run_folder(tmp_path):
    out = tmp_path / "run"
    config = A2CConfig(method="f-wgm", **TINY)
    run(config, out, progress=False, command=["test"])
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "checkpoint.pt",
        "config.json",
        "episodes.parquet",
        "layers.parquet",
        "summary.json",
        "updates.parquet",
    ]
    assert json.loads((out / "config.json").read_text()) == json.loads(
        json.dumps(dataclasses.asdict(config))
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["provenance"]["command"] == "test" and summary["seconds"] > 0
    ckpt = torch.load(out / "checkpoint.pt", weights_only=True)
    assert len(ckpt["nets"]) == 2
    assert (
        len(pd.read_parquet(out / "episodes.parquet"))
        == TINY["episodes"] + TINY["test_episodes"]
    )
    with pytest.raises(FileExistsError, match="finished run"):
        run(config, out, progress=False)


def test_interrupted_run_folder_resumes(tmp_path):
    out = tmp_path / "run"
    config = A2CConfig(method="m-wgm", seed=5, **{**TINY, "checkpoint_every": 8})
    import gmrl_lite.a2c as a2c

    original = a2c.train

    def stop_early(*args, **kwargs):
        return original(*args, **kwargs, stop_after=8)

    a2c.train = stop_early
    try:
        with pytest.raises(StopTraining):
            run(config, out, progress=False)
    finally:
        a2c.train = original
    assert (out / "checkpoint.pt").exists() and not (out / "summary.json").exists()
    with pytest.raises(FileExistsError, match="--resume"):
        run(config, out, progress=False)
    resumed = run(config, out, progress=False, resume=True)
    fresh = train(config, progress=False)
    pd.testing.assert_frame_equal(resumed.episodes, fresh.episodes)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("method", "sgd", "method must be one of"),
        ("episodes", 0, "episodes must be an integer >= 1"),
        ("num_envs", 0, "num_envs must be"),
        ("gamma", 1.5, "gamma must be"),
        ("body", (), "body must be"),
        ("lr", -1.0, "lr must be"),
    ],
)
def test_bad_config(field, value, match):
    with pytest.raises(ValueError, match=match):
        A2CConfig(**{field: value})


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
        (["robot-cell", "--method", "sgd"], "method must be one of"),
        (["robot-cell", "--episodes", "0"], "episodes must be an integer >= 1"),
        (["robot-cell", "--episodes", "-3"], "episodes must be"),
    ],
)
def test_cli_rejects_bad_arguments_and_writes_nothing(tmp_path, args, match):
    out = tmp_path / "run"
    done = cli(*args, "--out", str(out), "--no-progress")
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


def test_cli_trains(tmp_path):
    out = tmp_path / "run"
    done = cli(
        "robot-cell", "--method", "m-wgm", "--seed", "0", "--episodes", "6", "--test-episodes", "2",
        "--num-envs", "2", "--test-num-envs", "2", "--out", str(out), "--no-progress",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["train"]["episodes"] == 6
    assert (out / "summary.json").exists()


# -- bench -------------------------------------------------------------------------
def test_bench_a2c_prints_every_method_and_the_worst_ratio_last(capsys):
    from gmrl_lite.bench import a2c as bench
    from gmrl_lite.optim import METHODS

    args = ["--updates", "1", "--repeats", "2", "--episodes", "2", "--num-envs", "2"]
    assert bench.main(args) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    rows = {
        line.split()[0]: line.split() for line in lines if line.split()[0] in METHODS
    }
    assert list(rows) == list(METHODS)
    assert rows["wogm"][2:] == ["1.000", "1.000"]  # WOGM against itself
    worst = max(float(rows[m][3]) for m in METHODS if m != "wogm")
    assert lines[-2].startswith("a2c_full_run_seconds=")
    assert lines[-1] == f"a2c_gm_overhead_max={worst:.3f}"


def test_bench_a2c_rejects_bad_arguments():
    from gmrl_lite.bench import a2c as bench

    with pytest.raises(SystemExit) as exit_:
        bench.main(["--repeats", "0"])
    assert exit_.value.code == 2
