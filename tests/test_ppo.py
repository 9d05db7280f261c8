"""PPO: next-step autoreset, advantages, GM wiring, presets, run folder, CLI."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from gmrl_lite import ppo

CHAIN = "GmrlTest/Chain-v0"


class ChainEnv(gym.Env):
    """Reward 1 per step; terminates after `length` steps; obs = steps taken."""

    def __init__(self, length: int = 3, truncate: bool = False):
        self.length, self.truncate = length, truncate
        self.observation_space = gym.spaces.Box(0, 100, (1,), np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0], np.float32), {}

    def step(self, action):
        self.t += 1
        end = self.t >= self.length
        obs = np.array([float(self.t)], np.float32)
        return obs, 1.0, end and not self.truncate, end and self.truncate, {}


if CHAIN not in gym.registry:
    gym.register(CHAIN, entry_point=ChainEnv)


def tiny(**kw):
    base = dict(
        env_id=CHAIN,
        preset="none",
        num_envs=2,
        num_steps=8,
        minibatch_size=8,
        update_epochs=2,
        total_timesteps=32,
        eval_episodes=2,
        hidden=8,
    )
    return ppo.make_config(**{**base, **kw})


# -- advantages -------------------------------------------------------------------
def brute_force_gae(rewards, values, next_value, term, done, valid, gamma, lam):
    """Per-env, per-episode GAE written the slow way: split the rollout into
    transitions, drop invalid steps, and sum the discounted TD errors."""
    T, N = rewards.shape
    adv = np.zeros_like(rewards)
    for i in range(N):
        for t in range(T):
            if not valid[t, i]:
                continue
            total, k = 0.0, t
            while True:
                nv = next_value[i] if k == T - 1 else values[k + 1, i]
                delta = rewards[k, i] + gamma * nv * (1 - term[k, i]) - values[k, i]
                total += (gamma * lam) ** (k - t) * delta
                if done[k, i] or k == T - 1:
                    break
                k += 1
            adv[t, i] = total
    return adv


def test_gae_matches_brute_force_with_resets_and_truncation():
    rng = np.random.default_rng(0)
    T, N = 12, 3
    rewards = rng.normal(size=(T, N)).astype(np.float32)
    values = rng.normal(size=(T, N)).astype(np.float32)
    next_value = rng.normal(size=N).astype(np.float32)
    done = np.zeros((T, N), np.float32)
    term = np.zeros((T, N), np.float32)
    done[[2, 7], 0] = 1
    term[2, 0] = 1  # env 0: a termination at 2, a truncation at 7
    done[[4, 11], 1] = term[[4, 11], 1] = 1  # env 1: ends on the last step too
    valid = np.ones((T, N), np.float32)
    valid[1:][done[:-1] > 0] = 0  # the step after each end is the reset step
    rewards[valid == 0] = 0.0
    adv, ret = ppo.compute_gae(
        rewards, values, next_value, term, done, valid, 0.99, 0.95
    )
    expected = brute_force_gae(
        rewards, values, next_value, term, done, valid, 0.99, 0.95
    )
    np.testing.assert_allclose(adv, expected, rtol=1e-5, atol=1e-6)
    assert np.all(adv[valid == 0] == 0)
    np.testing.assert_allclose(ret, adv + values)


def test_truncation_bootstraps_from_the_final_observation():
    # one env, episode truncated at t=0; the obs stored at t=1 is the final obs
    rewards = np.array([[1.0], [0.0]], np.float32)
    values = np.array([[0.0], [5.0]], np.float32)  # V(final obs) = 5
    done = np.array([[1.0], [0.0]], np.float32)
    valid = np.array([[1.0], [0.0]], np.float32)
    for term, target in ((0.0, 1.0 + 0.5 * 5.0), (1.0, 1.0)):
        t = np.array([[term], [0.0]], np.float32)
        adv, _ = ppo.compute_gae(
            rewards, values, np.zeros(1, np.float32), t, done, valid, 0.5, 0.9
        )
        assert adv[0, 0] == pytest.approx(target)
        assert adv[1, 0] == 0


# -- the rollout on a real Gymnasium 1.x vector env ------------------------------------
@pytest.mark.parametrize("truncate", [False, True])
def test_no_transition_crosses_a_reset(truncate):
    gym.registry[CHAIN].kwargs = {"truncate": truncate}
    try:
        cfg = tiny(total_timesteps=16)
        trainer = ppo.Trainer(cfg)
        summary = trainer.train()
    finally:
        gym.registry[CHAIN].kwargs = {}
    roll = trainer.last_rollout
    # episodes of 3 steps, then one reset step: valid = 1,1,1,0,1,1,1,0
    expected = np.array([1, 1, 1, 0, 1, 1, 1, 0], np.float32)
    np.testing.assert_array_equal(roll["valid"][:, 0], expected)
    np.testing.assert_array_equal(roll["valid"][:, 1], expected)
    assert np.all(roll["adv"][roll["valid"] == 0] == 0)
    # every episode the trainer saw had 3 steps and return 3: none was cut
    assert trainer.episodes and all(r == 3.0 and n == 3 for _, r, n in trainer.episodes)
    # the mean reward per step AM-WGM would receive excludes the reset steps
    assert all(row["mean_reward"] == 1.0 for row in trainer.metrics)
    assert trainer.metrics[-1]["valid_fraction"] == 0.75
    assert summary["final_eval_return"] == 3.0


def test_am_wgm_gets_each_iterations_mean_reward():
    cfg = tiny(method="am-wgm", eta_start=1, eta_repeat=1, alpha=0.1, lam=0.5)
    trainer = ppo.Trainer(cfg)
    trainer.train()
    st = trainer.optimizer.run_state()
    assert st["eta"] == cfg.num_iterations == 2
    # first point sets the reference; the second: reward 1.0 >= 1.0 -> lam - alpha
    assert st["lam_updates"] == 1
    assert st["lam"] == pytest.approx(0.4)
    assert [row["lam"] for row in trainer.metrics] == pytest.approx([0.5, 0.4])


def _learning(metrics):
    """The training record without its clock."""
    return [{k: v for k, v in r.items() if k not in ("sps", "time")} for r in metrics]


@pytest.mark.parametrize("eta_start, same", [(4, True), (1, False)])
def test_am_wgm_is_m_wgm_until_its_lambda_first_moves(eta_start, same):
    """A run shorter than η_start iterations: AM-WGM is M-WGM bit for bit
    (why the issue study runs Ant and Humanoid at 200k steps without it)."""
    gm = dict(lam=0.5, zeta=0.9, alpha=0.1, eta_start=eta_start, eta_repeat=1)
    runs = {}
    for method in ("m-wgm", "am-wgm"):
        trainer = ppo.Trainer(tiny(method=method, total_timesteps=48, **gm))
        trainer.train()
        runs[method] = (trainer, _learning(trainer.metrics))
    (m, m_rows), (am, am_rows) = runs["m-wgm"], runs["am-wgm"]
    assert len(m_rows) == 3  # three iterations: with η_start 1, λ moves before the last
    assert (m_rows == am_rows) is same
    weights_equal = all(
        torch.equal(a, b)
        for a, b in zip(m.agent.parameters(), am.agent.parameters(), strict=True)
    )
    assert weights_equal is same


# -- GM wiring -------------------------------------------------------------------------
def test_global_clipping_only_for_wogm_by_default():
    assert tiny(method="wogm").uses_global_clip
    assert not tiny(method="m-wgm").uses_global_clip
    assert not tiny(method="am-wgm").uses_global_clip
    assert tiny(method="m-wgm", global_clip="on").uses_global_clip
    assert not tiny(method="wogm", global_clip="off").uses_global_clip
    # the trainer reports the norm it clipped, and no norm when it did not clip
    for method, clipped in (("wogm", True), ("m-wgm", False)):
        trainer = ppo.Trainer(tiny(method=method))
        trainer.train()
        assert all((row["grad_norm"] > 0) is clipped for row in trainer.metrics)


def test_wogm_trainer_is_plain_adam_with_clipping():
    """The wogm trainer's optimizer steps exactly as torch.optim.Adam(eps=adam_eps)."""
    cfg = tiny(method="wogm")
    trainer = ppo.Trainer(cfg)
    agent, gm = trainer.agent, trainer.optimizer
    twin = copy.deepcopy(agent)
    adam = torch.optim.Adam(twin.parameters(), lr=cfg.learning_rate, eps=cfg.adam_eps)
    x = torch.randn(16, 1)
    for _ in range(3):
        for net, opt in ((agent, gm), (twin, adam)):
            opt.zero_grad()
            _, logp, _, v = net.get_action_and_value(x, torch.zeros(16))
            (v.square().mean() - logp.mean()).backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 0.5)
            opt.step()
    for p, q in zip(agent.parameters(), twin.parameters(), strict=True):
        assert torch.equal(p, q)


def test_gaussian_policy_scores_its_own_samples():
    """The log-probability of a sampled action is that of the same action
    scored again (rollout and update agree); greedy is the mean."""
    torch.manual_seed(0)
    agent = ppo.Agent(4, 2, True, 8, log_std_init=-0.5)
    obs = torch.randn(6, 4)
    action, logp, entropy, value = agent.get_action_and_value(obs)
    _, logp2, entropy2, value2 = agent.get_action_and_value(obs, action)
    assert action.shape == (6, 2) and logp.shape == entropy.shape == value.shape == (6,)
    assert torch.equal(logp, logp2) and torch.equal(value, value2)
    expected = 2 * (0.5 + 0.5 * math.log(2 * math.pi) - 0.5)  # 2 dims, log σ = -0.5
    assert torch.allclose(entropy2, torch.full((6,), expected))
    greedy = agent.get_action_and_value(obs, greedy=True)[0]
    assert torch.equal(greedy, agent.actor(obs))


def test_categorical_policy_samples_its_softmax():
    torch.manual_seed(0)
    agent = ppo.Agent(3, 3, False, 8)
    with torch.no_grad():  # logits log p whatever the observation
        for p in agent.actor.parameters():
            p.zero_()
        agent.actor[-1].bias.copy_(torch.tensor([0.1, 0.6, 0.3]).log())
    obs = torch.randn(20_000, 3)
    action, logp, _, _ = agent.get_action_and_value(obs)
    counts = torch.bincount(action, minlength=3) / 20_000
    assert torch.allclose(counts, torch.tensor([0.1, 0.6, 0.3]), atol=0.015)
    assert torch.allclose(logp.exp(), torch.tensor([0.1, 0.6, 0.3])[action])
    assert torch.equal(
        agent.get_action_and_value(obs, greedy=True)[0],
        torch.ones(20_000, dtype=torch.long),
    )


def test_running_mean_std_single_rows_equal_batch():
    rng = np.random.default_rng(1)
    x = rng.normal(3, 2, size=(50, 4))
    a, b = ppo.RMS(shape=(4,)), ppo.RMS(shape=(4,))
    a.update(x)
    for row in x:
        b.update(row[None])
    np.testing.assert_allclose(a.mean, b.mean, rtol=1e-10)
    np.testing.assert_allclose(a.var, b.var, rtol=1e-10)


def test_observations_are_normalised_clipped_and_frozen_for_evaluation():
    cfg = tiny(norm_obs=True, clip_obs=0.5)
    envs, rms = ppo.make_envs(cfg, 2)
    obs, _ = envs.reset(seed=0)
    for _ in range(6):
        obs, *_ = envs.step(np.zeros(2, np.int64))
        assert obs.dtype == np.float32 and np.abs(obs).max() <= 0.5
    assert rms.count == pytest.approx(7 * 2 + 1e-4)  # the reset and six steps
    frozen, same = ppo.make_envs(cfg, 2, obs_rms=rms)
    assert same is rms
    frozen.reset(seed=0)
    frozen.step(np.zeros(2, np.int64))
    assert rms.count == pytest.approx(7 * 2 + 1e-4)


def test_one_gm_setting_reaches_both_trainers_and_their_command_lines(capsys):
    from gmrl_lite.a2c import A2CConfig
    from gmrl_lite.a2c import main as a2c_main
    from gmrl_lite.config import GMConfig

    gm = [f.name for f in dataclasses.fields(GMConfig)]
    for config in (ppo.Config, A2CConfig):
        assert set(gm) <= {f.name for f in dataclasses.fields(config)}
    for main in (ppo.main, a2c_main):
        with pytest.raises(SystemExit):
            main(["CartPole-v1", "--help"] if main is ppo.main else ["--help"])
        text = capsys.readouterr().out
        assert all(f"--{name.replace('_', '-')}" in text for name in gm)
    assert (
        ppo.make_config(method="m-wgm", rule="paper").optimizer_kwargs()["rule"]
        == "paper"
    )


# -- presets ----------------------------------------------------------------------------
def test_paper_presets():
    w = ppo.make_config(env_id="HalfCheetah-v5", method="wogm")
    g = ppo.make_config(env_id="HalfCheetah-v5", method="am-wgm")
    assert (w.learning_rate, w.hidden, w.update_epochs) == (2.5e-4, 64, 4)
    assert (g.learning_rate, g.hidden, g.update_epochs) == (3e-4, 96, 5)
    assert (g.zeta, g.lam, g.mask_init, g.alpha, g.eta_start, g.eta_repeat) == (
        0.99,
        0.5,
        1.0,
        0.05,
        150,
        50,
    )
    assert w.norm_obs and w.norm_reward and w.clip_actions
    assert w.uses_global_clip and not g.uses_global_clip
    a = ppo.make_config(env_id="ALE/Solaris-v5", method="m-wgm")
    assert (a.learning_rate, a.hidden, a.zeta, a.mask_init) == (4e-4, 96, 0.999, 0.0)
    assert (a.alpha, a.eta_start, a.eta_repeat, a.frameskip) == (0.1, 2000, 1000, 1)
    aw = ppo.make_config(env_id="ALE/Solaris-v5", method="wogm")
    assert (aw.learning_rate, aw.hidden) == (2.5e-4, 64)
    z = ppo.make_config(env_id="Ant-v5", method="m-wgm", preset="mujoco-paper-zeta9995")
    assert z.zeta == 0.9995
    c = ppo.make_config(env_id="CartPole-v1")
    assert (c.num_envs, c.num_steps, c.update_epochs, c.gamma) == (8, 32, 20, 0.98)
    # explicit values win over the preset
    assert ppo.make_config(env_id="Ant-v5", method="m-wgm", zeta=0.5).zeta == 0.5


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"method": "sgd"}, "method must be one of"),
        ({"env_id": "NoSuchEnv-v0"}, "env_id must be a registered Gymnasium id"),
        ({"preset": "fast"}, "preset must be one of"),
        ({"gamma": 1.5}, "gamma must be a number in [0, 1]"),
        ({"num_envs": 0}, "num_envs must be an integer >= 1"),
        ({"zeta": 1.0}, "zeta must be a number in [0, 1)"),
        ({"global_clip": "yes"}, "global_clip must be one of"),
        ({"eta_start": "first_success"}, "eta_start must be an integer >= 0"),
        ({"colour": 1}, "unknown setting 'colour'"),
    ],
)
def test_bad_settings_fail_naming_what_is_allowed(bad, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        ppo.make_config(**{"env_id": "CartPole-v1", **bad})


# -- run folder and CLI -------------------------------------------------------------------
def test_cli_writes_a_complete_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    code = ppo.main(
        ["CartPole-v1", "--method", "m-wgm", "--seed", "3", "--steps", "512"]
        + ["--out", str(out), "--eval-episodes", "2", "--quiet"]
    )
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert names == {
        "config.json",
        "metrics.csv",
        "evals.csv",
        "episodes.csv",
        "summary.json",
        "model.pt",
    }
    assert not (tmp_path / "run.partial").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "m-wgm" and summary["seed"] == 3
    assert summary["steps"] == 512
    config = json.loads((out / "config.json").read_text())
    assert config["preset"] == "cartpole" and config["eval_episodes"] == 2
    ckpt = torch.load(out / "model.pt", weights_only=True)
    assert "actor.0.weight" in ckpt["model"]
    agent, cfg, norm = ppo.load_agent(out)
    assert cfg.method == "m-wgm"
    returns = ppo.evaluate(agent, cfg, norm, 2, seed=10_003)
    # the saved agent and statistics reproduce the trainer's final evaluation
    assert np.mean(returns) == pytest.approx(summary["final_eval_return"])
    # a finished run is kept unless --force
    with pytest.raises(SystemExit) as exit_:
        ppo.main(["CartPole-v1", "--steps", "512", "--out", str(out)])
    assert exit_.value.code == 2 and "finished run" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["CartPole-v1", "--method", "adamw"], "method must be one of"),
        (["CartPole-v1", "--seed", "x"], "--seed: invalid int value: 'x'"),
        (["CartPole-v1", "--steps", "many"], "--steps: invalid int value"),
        (["CartPole-v1", "--norm-obs", "maybe"], "--norm-obs: expected true or false"),
        (["Nope-v9"], "env_id must be a registered Gymnasium id"),
    ],
)
def test_cli_bad_arguments_fail_at_once_and_write_nothing(
    argv, message, tmp_path, capsys
):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_:
        ppo.main([*argv, "--out", str(out)])
    assert exit_.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_mujoco_continuous_run(tmp_path):
    cfg = ppo.make_config(
        env_id="InvertedDoublePendulum-v5",
        method="am-wgm",
        total_timesteps=256,
        num_steps=128,
        minibatch_size=64,
        eval_episodes=2,
        eta_start=0,
        eta_repeat=1,
    )
    s = ppo.run(cfg, tmp_path / "idp")
    assert s["steps"] == 256 and s["iterations"] == 2
    assert np.isfinite(s["final_eval_return"]) and s["final_eval_return"] > 0
    agent, cfg2, norm = ppo.load_agent(tmp_path / "idp")
    assert agent.continuous and cfg2.norm_obs
    assert norm.count > 256  # the statistics were saved with the model
    assert s["metrics"][-1]["lam"] <= 0.5


def test_atari_ram_run():
    pytest.importorskip("ale_py")
    cfg = ppo.make_config(
        env_id="ALE/Solaris-v5",
        method="m-wgm",
        num_envs=2,
        num_steps=16,
        minibatch_size=16,
        total_timesteps=64,
        eval_episodes=1,
        max_episode_steps=50,
    )
    assert cfg.frameskip == 1 and cfg.obs_scale == pytest.approx(1 / 255)
    s = ppo.run(cfg)
    assert s["steps"] == 64
    assert "active_momentum" in s["metrics"][-1]
    assert 0 <= s["metrics"][-1]["mean_momentum"] <= 1
