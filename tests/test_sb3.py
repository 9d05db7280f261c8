"""GMAdam driving Stable-Baselines3's PPO, fed by GMCallback."""

from __future__ import annotations

import pytest
import torch

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.logger import Logger  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from gmrl_lite import GMAdam  # noqa: E402
from gmrl_lite.sb3 import GMCallback, gm_policy_kwargs, gm_ppo_kwargs  # noqa: E402

SMALL = dict(n_steps=32, batch_size=32, n_epochs=2, seed=0, device="cpu")


def _ppo(env, **kw):
    model = PPO("MlpPolicy", env, **{**SMALL, **kw})
    model.set_logger(Logger(None, []))  # SB3's default logger makes a /tmp folder
    return model


def test_gmadam_is_the_optimizer_and_am_wgm_adapts():
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0)
    model = _ppo(env, **gm_ppo_kwargs("am-wgm", eta_start=1, eta_repeat=1, alpha=0.1))
    assert isinstance(model.policy.optimizer, GMAdam)
    assert model.max_grad_norm == float("inf")  # GM replaces global clipping
    cb = GMCallback()
    model.learn(4 * 64, callback=cb)
    group = model.policy.optimizer.param_groups[0]
    assert group["method"] == "am-wgm" and group["eps"] == 1e-5
    # one end_iteration per rollout, each with the rollout's mean reward (1 per step)
    assert model.policy.optimizer.run_state()["eta"] == len(cb.history) == 4
    assert [r for _, _, r in cb.history] == [1.0] * 4
    # the first point sets the reference, then R_n >= R_o lowers lambda each time
    assert [lam for _, lam, _ in cb.history] == pytest.approx([0.5, 0.4, 0.3, 0.2])
    m = model.policy.optimizer.measurements()
    assert m["eta"] == 4 and 0 < m["update_abs_sum"]


def test_callback_reads_rewards_before_vecnormalize():
    env = VecNormalize(make_vec_env("CartPole-v1", n_envs=2, seed=0), gamma=0.99)
    model = _ppo(env, **gm_ppo_kwargs("m-wgm"))
    cb = GMCallback()
    model.learn(64, callback=cb)
    assert [r for _, _, r in cb.history] == [1.0]  # raw CartPole reward


def test_wogm_in_sb3_is_bit_for_bit_sb3_adam():
    torch.manual_seed(0)
    ours = _ppo(make_vec_env("CartPole-v1", n_envs=2, seed=0), **gm_ppo_kwargs("wogm"))
    ours.learn(128, callback=GMCallback())
    theirs = _ppo(make_vec_env("CartPole-v1", n_envs=2, seed=0))
    theirs.learn(128)
    assert ours.max_grad_norm == theirs.max_grad_norm == 0.5
    for p, q in zip(ours.policy.parameters(), theirs.policy.parameters(), strict=True):
        assert torch.equal(p, q)


def test_callback_refuses_a_policy_without_gmadam():
    model = _ppo(make_vec_env("CartPole-v1", n_envs=1, seed=0))
    with pytest.raises(TypeError, match="GMCallback needs a policy built with GMAdam"):
        model.learn(32, callback=GMCallback())


def test_policy_kwargs_helper():
    kw = gm_policy_kwargs("m-wgm", zeta=0.9)
    assert kw["optimizer_class"] is GMAdam
    assert kw["optimizer_kwargs"] == {"method": "m-wgm", "eps": 1e-5, "zeta": 0.9}
    merged = gm_ppo_kwargs("wogm", policy_kwargs={"net_arch": [8]})
    assert merged["policy_kwargs"]["net_arch"] == [8]
    assert merged["max_grad_norm"] == 0.5
