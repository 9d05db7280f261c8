"""PPO with gradient monitoring in one file, after CleanRL's ``ppo.py`` and
``ppo_continuous_action.py``: config, presets, environments, network,
rollout, advantage, update, evaluation, run folder, command line.

    python -m gmrl_lite train CartPole-v1 --method m-wgm --seed 1 --steps 100000

* Gymnasium 1.x resets a sub-env on the step *after* its episode ended; that
  step ignores the action and is no transition, so it is marked invalid and
  kept out of the advantage recursion and the loss.  The observation stored
  there is the episode's final one: a truncation bootstraps from V(final obs).
* GM replaces global clipping: the optimizer is always `GMAdam`; wogm is bit
  for bit Adam plus `clip_grad_norm_`, M-/AM-WGM step without it (the paper).
  η counts rollouts; `end_iteration` hears each one's mean raw reward per
  valid step.
* Observations: Gymnasium's `NormalizeObservation` (float64 statistics), then
  clipped.  Rewards: divided by the running std of the discounted return, as
  SB3's `VecNormalize` (Gymnasium's `NormalizeReward` resets that return only
  at a termination, before adding its reward: not the same, so not used).
* The value loss is SB3's `mean((V - R)^2)`: `vf_coef` means what it does there.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.wrappers import vector as wrappers
from gymnasium.wrappers.utils import RunningMeanStd
from torch import nn
from torch.distributions import Categorical, Distribution, Independent, Normal
from torch.nn import functional as F

from gmrl_lite import config
from gmrl_lite.envs import check_env_id
from gmrl_lite.optim import GMAdam, GMConfig

MUJOCO_ENVS = ("InvertedDoublePendulum-v5", "HalfCheetah-v5", "Ant-v5", "Humanoid-v5")
ATARI_ENVS = tuple(f"ALE/{g}-v5" for g in ("BattleZone", "Frostbite", "Gopher",
    "Kangaroo", "TimePilot", "Zaxxon", "MontezumaRevenge", "Pitfall", "Skiing", "Solaris"))  # fmt: skip
"""The paper's ten Atari games: six random ones, then four hard-exploration ones."""
COURSE_ENVS = ("CartPole-v1", *MUJOCO_ENVS, *ATARI_ENVS)
GM_METHODS = ("wogm", "m-wgm", "am-wgm")
"""The methods the paper runs with PPO (any of `gmrl_lite.METHODS` works)."""


@dataclasses.dataclass
class Config(GMConfig):
    """One PPO run: CleanRL's defaults (GM's: GMConfig's); `make_config` puts
    a preset over them."""

    env_id: str = "CartPole-v1"
    """Gymnasium id: CartPole-v1, a MuJoCo v5 id, or ALE/<Game>-v5 (read from RAM)"""
    seed: int = 1
    """seed of torch and of the environments (sub-env i gets seed + i)"""
    total_timesteps: int = 100_000
    """environment steps to train for (all sub-envs together)"""
    preset: str = "auto"
    """named hyperparameter set (PRESETS); auto: by environment; none: these defaults"""
    num_envs: int = 8
    """parallel sub-environments of the vector env"""
    num_steps: int = 128
    """steps per sub-env per rollout: an iteration is num_envs * num_steps steps"""
    gamma: float = 0.99
    """discount factor"""
    gae: bool = True
    """generalised advantage estimation; off: λ = 1 (bootstrapped discounted returns)"""
    gae_lambda: float = 0.95
    """GAE's λ (not GM's λ, which is `lam`)"""
    norm_obs: bool = False
    """normalise observations by a running mean and variance (MuJoCo)"""
    clip_obs: float = 10.0
    """clip normalised observations to [-clip_obs, clip_obs]"""
    obs_scale: float = 1.0
    """multiply raw observations by this (1/255 for Atari RAM bytes)"""
    norm_reward: bool = False
    """scale rewards by the running std of the discounted return (MuJoCo)"""
    clip_reward: float = 10.0
    """clip normalised rewards to [-clip_reward, clip_reward]"""
    sign_reward: bool = False
    """train on sign(reward), Atari's reward clipping (reported returns stay raw)"""
    clip_actions: bool = True
    """clip continuous actions to the action space (log-probabilities stay the sample's)"""
    hidden: int = 64
    """units per hidden layer of the actor and of the critic"""
    layers: int = 2
    """hidden layers of the actor and of the critic (separate networks, tanh)"""
    ortho_init: bool = True
    """orthogonal init: gain sqrt(2) hidden, 0.01 policy head, 1 value head"""
    log_std_init: float = 0.0
    """initial log standard deviation of the Gaussian policy (continuous actions)"""
    learning_rate: float = 2.5e-4
    """Adam's learning rate (at the start, when annealed)"""
    anneal_lr: bool = True
    """decay the learning rate linearly to 0 over training"""
    update_epochs: int = 4
    """passes over each rollout (PPO's K epochs)"""
    minibatch_size: int = 256
    """samples per minibatch (the last minibatch of an epoch may be smaller)"""
    norm_adv: bool = True
    """normalise advantages per minibatch"""
    clip_surrogate: bool = True
    """PPO's clipped surrogate; off: the unclipped ratio objective"""
    clip_coef: float = 0.2
    """surrogate clipping ε"""
    anneal_clip: bool = False
    """decay ε linearly to 0 over training (rl-zoo's lin_0.2)"""
    clip_vloss: bool = True
    """clip the value update to ±ε around the rollout's values"""
    ent_coef: float = 0.0
    """entropy bonus coefficient"""
    vf_coef: float = 0.5
    """value loss coefficient (the loss is SB3's mean squared error)"""
    global_clip: str = "auto"
    """global gradient-norm clipping: auto (on for wogm, off for GM, as the paper), on, off"""
    max_grad_norm: float = 0.5
    """global gradient-norm threshold when global clipping is on"""
    target_kl: float | None = None
    """stop an update's epochs once their approximate KL exceeds this (None: never)"""
    adam_eps: float = 1e-5
    """Adam's epsilon (CleanRL's and SB3's 1e-5)"""
    frameskip: int = 1
    """ALE frame skip (1: none, as the paper)"""
    repeat_action_probability: float = 0.0
    """ALE sticky actions (0: as the NoFrameskip-v4 games of the paper's time)"""
    eval_every: int = 0
    """evaluate every this many steps (0: only at the end)"""
    eval_episodes: int = 10
    """episodes per evaluation (greedy policy, frozen normalisation)"""
    max_episode_steps: int | None = None
    """override the env's time limit (None: the registered one)"""

    def __post_init__(self) -> None:
        v, presets = self.__dict__, ["auto", "none", *PRESETS]
        counts = dict(total_timesteps=1, num_envs=1, num_steps=1, update_epochs=1,
                      minibatch_size=1, hidden=1, layers=1, eval_episodes=1,
                      frameskip=1, eval_every=0, eta_start=0, seed=0)  # fmt: skip
        positive = ("learning_rate", "clip_coef", "max_grad_norm", "clip_obs",
                    "clip_reward", "obs_scale", "adam_eps")  # fmt: skip
        unit = ("gamma", "gae_lambda", "repeat_action_probability")
        config.require(self, {
            "preset": (self.preset in presets, f"one of {presets}"),
            "global_clip": (self.global_clip in ("auto", "on", "off"), "one of [auto, on, off]"),
            **{k: (config.is_count(v[k], lo), f"an integer >= {lo}") for k, lo in counts.items()},
            **{k: (config.is_number(v[k], 0, 1), "a number in [0, 1]") for k in unit},
            **{k: (config.is_number(v[k], 0) and v[k] > 0, "a finite number > 0") for k in positive},
            **{k: (config.is_number(v[k], 0), "a finite number >= 0") for k in ("ent_coef", "vf_coef")},
            "target_kl": (v["target_kl"] is None or config.is_number(v["target_kl"], 1e-300), "> 0 or None"),
            "max_episode_steps": (v["max_episode_steps"] is None
                                  or config.is_count(v["max_episode_steps"], 1), ">= 1 or None"),
        })  # fmt: skip
        super().__post_init__()  # the GM settings: GMAdam's checks
        check_env_id(self.env_id, COURSE_ENVS)

    def optimizer_kwargs(self) -> dict[str, Any]:
        """GMAdam's arguments: the GM settings, the learning rate, Adam's eps."""
        return {**self.gm_kwargs(), "lr": self.learning_rate, "eps": self.adam_eps}

    @property
    def num_iterations(self) -> int:
        return max(1, self.total_timesteps // (self.num_envs * self.num_steps))

    @property
    def uses_global_clip(self) -> bool:
        auto = self.global_clip == "auto"
        return self.method == "wogm" if auto else self.global_clip == "on"


# fmt: off
_MUJOCO = {  # Schulman et al. 2017's MuJoCo setup with CleanRL's details; SPEC §2
    "all": dict(num_envs=1, num_steps=2048, minibatch_size=64, norm_obs=True, norm_reward=True),
    "wogm": dict(learning_rate=2.5e-4, hidden=64, update_epochs=4),
    "gm": dict(learning_rate=3e-4, hidden=96, update_epochs=5, zeta=0.99, lam=0.5,
               mask_init=1.0, alpha=0.05, eta_start=150, eta_repeat=50),
}
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "mujoco-paper": _MUJOCO,
    "mujoco-paper-zeta9995": {**_MUJOCO, "gm": {**_MUJOCO["gm"], "zeta": 0.9995}},
    "atari-paper": {  # Schulman et al. 2017's Atari setup, from RAM, no frame skip; SPEC §2
        "all": dict(num_envs=8, num_steps=128, minibatch_size=256, update_epochs=3,
                    clip_coef=0.1, anneal_clip=True, ent_coef=0.01, obs_scale=1 / 255,
                    sign_reward=True, frameskip=1, repeat_action_probability=0.0,
                    eval_episodes=3),
        "wogm": dict(learning_rate=2.5e-4, hidden=64),
        "gm": dict(learning_rate=4e-4, hidden=96, zeta=0.999, lam=0.5, mask_init=0.0,
                   alpha=0.1, eta_start=2000, eta_repeat=1000),
    },
    "cartpole": {  # rl-zoo's hyperparams/ppo.yml CartPole-v1, for every method
        "all": dict(num_envs=8, num_steps=32, minibatch_size=256, gae_lambda=0.8,
                    gamma=0.98, update_epochs=20, learning_rate=1e-3, anneal_clip=True,
                    clip_vloss=False, eval_every=10_000),
    },
    "sb3-mujoco": {  # rl-zoo's MuJoCo defaults (normalize: true; SB3's PPO defaults)
        "all": dict(num_envs=1, num_steps=2048, minibatch_size=64, update_epochs=10,
                    learning_rate=3e-4, anneal_lr=False, clip_vloss=False,
                    norm_obs=True, norm_reward=True),
    },
}
PRESETS["sb3-cartpole"] = PRESETS["cartpole"]
"""Hyperparameter sets: settings for "all" methods, then "wogm" or "gm" (any GM method)."""
AUTO_PRESETS = {"ale_py": "atari-paper", "cartpole": "cartpole", "mujoco": "mujoco-paper"}
"""preset="auto": the preset of an env whose entry point contains the key (else none)."""
# fmt: on


def make_config(**overrides: Any) -> Config:
    """A validated Config: defaults, then the preset of (env, method), then
    `overrides` (explicit values always win)."""
    names = {f.name for f in dataclasses.fields(Config)}
    if unknown := sorted(set(overrides) - names):
        raise ValueError(
            f"unknown setting {unknown[0]!r}; settings are {sorted(names)}"
        )
    preset = overrides.get("preset", "auto")
    if preset == "auto":
        check_env_id(env_id := overrides.get("env_id", Config.env_id), COURSE_ENVS)
        entry = str(gym.spec(env_id).entry_point)
        preset = next((p for k, p in AUTO_PRESETS.items() if k in entry), "none")
    parts = PRESETS.get(preset, {})
    method = "wogm" if overrides.get("method", Config.method) == "wogm" else "gm"
    return Config(**{**parts.get("all", {}), **parts.get(method, {}), **overrides,
                     "preset": preset})  # fmt: skip


class RMS(RunningMeanStd):
    """Gymnasium's float64 running mean and variance, without np.mean and
    np.var for a single row (a single env): the same numbers, faster."""

    def update(self, x: np.ndarray) -> None:
        if len(x) == 1:
            return self.update_from_moments(x[0], 0.0, 1)
        return super().update(x)


# -- environments ---------------------------------------------------------------------
def make_env_kwargs(cfg: Config, **kwargs: Any) -> dict[str, Any]:
    """gym.make's arguments for the run's env (Atari: RAM, the ALE settings)."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless MuJoCo, set before its import
    if cfg.env_id.startswith("ALE/"):
        check_env_id(cfg.env_id)  # registers the ALE ids
        kwargs.update(obs_type="ram", frameskip=cfg.frameskip,
                      repeat_action_probability=cfg.repeat_action_probability)  # fmt: skip
    if cfg.max_episode_steps is not None:
        kwargs["max_episode_steps"] = cfg.max_episode_steps
    return kwargs


def make_envs(cfg: Config, num_envs: int, obs_rms: RunningMeanStd | None = None,
              **kwargs: Any) -> tuple[VectorEnv, RunningMeanStd | None]:  # fmt: skip
    """The run's vector env (next-step autoreset; CartPole: Gymnasium's numpy
    one), its observations float32 × obs_scale and with norm_obs normalised and
    clipped.  Returns it and its statistics: new ones that it updates, or
    `obs_rms`, frozen (evaluation)."""
    kwargs = make_env_kwargs(cfg, **kwargs)
    if cfg.env_id.startswith("CartPole"):
        envs = gym.make_vec(cfg.env_id, num_envs, "vector_entry_point", **kwargs)
    else:
        mode = {"autoreset_mode": AutoresetMode.NEXT_STEP}
        envs = gym.make_vec(cfg.env_id, num_envs, "sync", vector_kwargs=mode, **kwargs)
    if envs.metadata.get("autoreset_mode") != AutoresetMode.NEXT_STEP:
        raise ValueError(
            f"{cfg.env_id}: the vector env must autoreset on the next step"
        )
    if isinstance(envs.single_action_space, gym.spaces.Box) and cfg.clip_actions:
        low, high = envs.single_action_space.low, envs.single_action_space.high
        envs = wrappers.TransformAction(envs, lambda a: np.clip(a, low, high),
                                        single_action_space=gym.spaces.Box(-np.inf, np.inf, low.shape))  # fmt: skip
    space, scale = envs.single_observation_space, np.float32(cfg.obs_scale)
    if space.dtype != np.float32 or scale != 1:
        box = gym.spaces.Box(-np.inf, np.inf, space.shape)
        envs = wrappers.TransformObservation(
            envs, lambda o: o.astype(np.float32) * scale, single_observation_space=box
        )
    if cfg.norm_obs:
        envs = wrappers.NormalizeObservation(envs)
        envs.update_running_mean = obs_rms is None
        envs.obs_rms = obs_rms = obs_rms or RMS(shape=space.shape)
        c = cfg.clip_obs
        envs = wrappers.TransformObservation(envs, lambda o: np.clip(o, -c, c))
    return envs, obs_rms


# -- network --------------------------------------------------------------------------
class MLP(nn.Sequential):
    """Linear layers with tanh between (all made, then initialised: the RNG
    order of the results so far), run in one call instead of one per layer."""

    def __init__(self, sizes: list[int], head_gain: float, ortho: bool) -> None:
        mods = [m for a, b in zip(sizes, sizes[1:], strict=False) for m in (nn.Linear(a, b), nn.Tanh())]  # fmt: skip
        super().__init__(*mods[:-1])
        self.linears = mods[:-1:2]
        for m in self.linears if ortho else []:
            gain = head_gain if m is self.linears[-1] else math.sqrt(2)
            nn.init.orthogonal_(m.weight, gain)
            nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for m in self.linears[:-1]:
            x = torch.tanh(F.linear(x, m.weight, m.bias))
        return F.linear(x, self.linears[-1].weight, self.linears[-1].bias)


class Agent(nn.Module):
    """Separate actor and critic MLPs; a Categorical or diagonal Gaussian policy."""

    def __init__(self, obs_dim: int, act_dim: int, continuous: bool, hidden: int = 64,
                 layers: int = 2, ortho_init: bool = True, log_std_init: float = 0.0) -> None:  # fmt: skip
        super().__init__()
        self.continuous, body = continuous, [obs_dim] + [hidden] * layers
        self.critic = MLP([*body, 1], 1.0, ortho_init)
        self.actor = MLP([*body, act_dim], 0.01, ortho_init)
        if continuous:
            self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def get_dist(self, x: torch.Tensor) -> Distribution:
        """The policy at observations `x`: Categorical, or a diagonal Gaussian."""
        if not self.continuous:
            return Categorical(logits=self.actor(x), validate_args=False)
        normal = Normal(self.actor(x), self.log_std.exp(), validate_args=False)
        return Independent(normal, 1, validate_args=False)

    def get_action_and_value(
        self, x: torch.Tensor, action: torch.Tensor | None = None, greedy: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(action, its log-probability, entropy, value); without `action`, a
        sampled one (greedy: the most probable)."""
        dist = self.get_dist(x)
        if action is None:
            action = dist.mode if greedy else dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.get_value(x)


def make_agent(cfg: Config, envs: VectorEnv) -> Agent:
    """The config's Agent for the spaces of `envs` (Box or Discrete actions)."""
    space, box = envs.single_action_space, gym.spaces.Box
    if not isinstance(space, box | gym.spaces.Discrete):
        raise ValueError(f"{cfg.env_id}: PPO here needs Box or Discrete actions")
    act_dim = int(np.prod(space.shape)) if isinstance(space, box) else int(space.n)
    obs_dim = int(np.prod(envs.single_observation_space.shape))
    return Agent(obs_dim, act_dim, isinstance(space, box), cfg.hidden, cfg.layers,
                 cfg.ortho_init, cfg.log_std_init)  # fmt: skip


# -- advantage ------------------------------------------------------------------------
def compute_gae(rewards: np.ndarray, values: np.ndarray, next_value: np.ndarray,
                terminated: np.ndarray, done: np.ndarray, valid: np.ndarray,
                gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """GAE of a (T, N) rollout with next-step autoreset: (advantages, returns).
    Step t bootstraps from the value of the observation stored at t+1 (when t
    ended an episode, its final observation: kept for a truncation, cut by
    `terminated`); the recursion stops at every end, and invalid steps (the
    reset step after an end) get advantage 0 and pass nothing on."""
    adv, last = np.zeros_like(rewards), np.zeros_like(next_value)
    for t in range(len(rewards) - 1, -1, -1):
        nv = next_value if t == len(rewards) - 1 else values[t + 1]
        delta = rewards[t] + gamma * nv * (1.0 - terminated[t]) - values[t]
        last = adv[t] = (delta + gamma * lam * (1.0 - done[t]) * last) * valid[t]
    return adv, adv + values


# -- training -------------------------------------------------------------------------
class Trainer:
    """One PPO run: `train()` returns its summary and fills `metrics` (a row
    per iteration), `evals`, `episodes` (step, return, length), `last_rollout`."""

    def __init__(self, cfg: Config, progress: Callable[[dict], Any] | None = None) -> None:  # fmt: skip
        self.cfg, self.progress = cfg, progress
        torch.set_num_threads(1)  # small networks gain nothing from more threads
        torch.manual_seed(cfg.seed)
        self.envs, self.obs_rms = make_envs(cfg, cfg.num_envs)
        self.agent = make_agent(cfg, self.envs)
        self.optimizer = GMAdam(list(self.agent.named_parameters()), **cfg.optimizer_kwargs())  # fmt: skip
        self.metrics: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.episodes: list[tuple[int, float, int]] = []
        self.last_rollout: dict[str, np.ndarray] = {}
        self.eval_seconds = 0.0

    def train(self) -> dict[str, Any]:
        cfg, envs, agent, opt = self.cfg, self.envs, self.agent, self.optimizer
        T, N, params = cfg.num_steps, cfg.num_envs, list(agent.parameters())
        obs = torch.zeros((T, N, *envs.single_observation_space.shape))
        actions = torch.zeros((T, N, *envs.single_action_space.shape))
        logps, values = torch.zeros((T, N)), torch.zeros((T, N))
        rew, term, done, valid = (np.zeros((T, N), np.float32) for _ in range(4))
        next_obs = torch.from_numpy(envs.reset(seed=cfg.seed)[0])
        next_valid, ep_ret, ep_len = np.ones(N, bool), np.zeros(N), np.zeros(N, int)
        ret, ret_rms, window = np.zeros(N), RMS(shape=()), deque(maxlen=100)
        best, step, start, next_eval = -math.inf, 0, time.perf_counter(), cfg.eval_every
        for iteration in range(1, cfg.num_iterations + 1):
            frac = 1.0 - (iteration - 1) / cfg.num_iterations
            lr = cfg.learning_rate * (frac if cfg.anneal_lr else 1.0)
            for group in opt.param_groups:
                group["lr"] = lr
            clip = cfg.clip_coef * (frac if cfg.anneal_clip else 1.0)
            raw_reward, finished = 0.0, []
            for t in range(T):  # -- rollout
                obs[t], valid[t] = next_obs, next_valid
                with torch.inference_mode():
                    dist, values[t] = (
                        agent.get_dist(next_obs),
                        agent.get_value(next_obs),
                    )
                    actions[t] = action = dist.sample()
                    logps[t] = dist.log_prob(action)
                o, r, te, tr, _ = envs.step(action.numpy())
                d, r = te | tr, np.asarray(r, np.float64)
                raw_reward += float(r[next_valid].sum())
                ep_ret, ep_len = ep_ret + r, ep_len + next_valid
                for i in np.flatnonzero(d & next_valid):
                    finished.append(float(ep_ret[i]))
                    self.episodes.append((step + (t + 1) * N, finished[-1], int(ep_len[i])))  # fmt: skip
                ep_ret[d], ep_len[d] = 0.0, 0
                r = np.sign(r) if cfg.sign_reward else r
                if cfg.norm_reward:  # as SB3's VecNormalize, without the reset steps
                    ret = np.where(next_valid, ret * cfg.gamma + r, 0.0)
                    if next_valid.any():
                        ret_rms.update(ret[next_valid])
                    ret[d] = 0.0
                    r = np.clip(r / np.sqrt(ret_rms.var + 1e-8), -cfg.clip_reward, cfg.clip_reward)  # fmt: skip
                rew[t], term[t], done[t], next_valid = r, te, d, ~d
                next_obs = torch.from_numpy(o)
            step += T * N
            with torch.no_grad():  # -- advantage
                next_value = agent.get_value(next_obs).numpy()
            lam = cfg.gae_lambda if cfg.gae else 1.0
            adv, returns = compute_gae(rew, values.numpy(), next_value, term, done, valid, cfg.gamma, lam)  # fmt: skip
            self.last_rollout = dict(valid=valid, done=done, adv=adv, ret=returns)
            idx = np.flatnonzero(valid.reshape(-1))
            batch = [x.flatten(0, 1)[idx] for x in (obs, actions, logps, values)]
            batch += [torch.from_numpy(x.reshape(-1)[idx]) for x in (adv, returns)]
            clipfracs, grad_norm, updates = torch.zeros(()), torch.zeros(()), 0
            for _epoch in range(cfg.update_epochs):  # -- update
                perm, kl_sum, kl_n = torch.randperm(len(idx)), torch.zeros(()), 0
                minibatches = [x[perm].split(cfg.minibatch_size) for x in batch]
                for b_obs, b_act, b_logp, b_val, adv_j, b_ret in zip(*minibatches, strict=True):  # fmt: skip
                    dist, value = agent.get_dist(b_obs), agent.get_value(b_obs)
                    log_ratio = dist.log_prob(b_act) - b_logp
                    ratio = log_ratio.exp()
                    if cfg.norm_adv and len(adv_j) > 1:
                        adv_j = (adv_j - adv_j.mean()) / (adv_j.std() + 1e-8)
                    pg_loss = -adv_j * ratio
                    if cfg.clip_surrogate:
                        pg_loss = torch.max(pg_loss, -adv_j * ratio.clamp(1 - clip, 1 + clip))  # fmt: skip
                    v_loss = (value - b_ret).square()
                    if cfg.clip_vloss:
                        v_clipped = b_val + (value - b_val).clamp(-clip, clip)
                        v_loss = torch.max(v_loss, (v_clipped - b_ret).square())
                    pg_loss, v_loss = pg_loss.mean(), v_loss.mean()
                    bonus = (
                        cfg.ent_coef * dist.entropy().mean() if cfg.ent_coef else 0.0
                    )
                    loss = (
                        pg_loss - bonus + cfg.vf_coef * v_loss
                    )  # (entropy: logged once)
                    opt.zero_grad(set_to_none=True)
                    loss.backward()
                    if cfg.uses_global_clip:
                        grad_norm = nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)  # fmt: skip
                    opt.step()
                    with torch.no_grad():
                        kl_sum += ((ratio - 1) - log_ratio).mean()
                        clipfracs += ((ratio - 1).abs() > clip).float().mean()
                    kl_n, updates = kl_n + 1, updates + 1
                kl = float(kl_sum) / max(kl_n, 1)  # one sync per epoch
                if cfg.target_kl is not None and kl > cfg.target_kl:
                    break
            n = max(len(idx), 1)
            opt.end_iteration(mean_reward=raw_reward / n, steps=n)
            window.extend(finished)  # -- logging
            avg = float(np.mean(window)) if window else math.nan
            best = max(best, avg) if window else best
            seconds = time.perf_counter() - start - self.eval_seconds
            self.metrics.append({
                "iteration": iteration, "global_step": step, "time": seconds,
                "sps": step / seconds, "episodes": len(finished),
                "episode_return": float(np.mean(finished)) if finished else math.nan,
                "avg_return": avg, "mean_reward": raw_reward / n,
                "valid_fraction": len(idx) / (T * N), "lr": lr, "clip_coef": clip,
                "pg_loss": pg_loss.item(), "v_loss": v_loss.item(), "entropy": dist.entropy().mean().item(),
                "approx_kl": kl, "clipfrac": float(clipfracs) / max(updates, 1),
                "grad_norm": float(grad_norm), "updates": updates, **self.gm_measurements()})  # fmt: skip
            if cfg.eval_every and step >= next_eval:
                self.evaluate(step)
                while next_eval <= step:
                    next_eval += cfg.eval_every
            if self.progress is not None:
                self.progress(self.metrics[-1])
        train_seconds = time.perf_counter() - start - self.eval_seconds
        final = self.evaluate(step)
        envs.close()
        return {"env_id": cfg.env_id, "method": cfg.method, "seed": cfg.seed,
                "preset": cfg.preset, "steps": step, "iterations": cfg.num_iterations,
                "wall_seconds": time.perf_counter() - start, "train_seconds": train_seconds,
                "sps": step / train_seconds, "max_avg_return": best if self.episodes else None,
                "final_avg_return": float(np.mean(window)) if window else None,
                "final_eval_return": final["eval_return"], "final_eval_std": final["eval_std"],
                "best_eval_return": max(e["eval_return"] for e in self.evals),
                "training_episodes": len(self.episodes), "final_lam": opt.run_state()["lam"]}  # fmt: skip

    def gm_measurements(self) -> dict[str, float]:
        """GM methods: λ, the shares of M_ζ (by weight) and Σ|update| of the last step."""
        if self.cfg.method == "wogm":
            return {}
        m = self.optimizer.measurements()
        total = sum(layer["numel"] for layer in m["layers"])
        share = {k: sum(la[k] * la["numel"] for la in m["layers"]) / total
                 for k in ("active_momentum", "mean_momentum")}  # fmt: skip
        return {"lam": m["lam"], **share, "update_abs_sum": m["update_abs_sum"]}

    def evaluate(self, step: int) -> dict[str, Any]:
        """Evaluate now, into `evals` (its time is kept out of steps per second)."""
        t0, cfg = time.perf_counter(), self.cfg
        r = evaluate(
            self.agent, cfg, self.obs_rms, cfg.eval_episodes, 10_000 + cfg.seed
        )
        self.evals.append({"global_step": step, "eval_return": float(np.mean(r)),
                           "eval_std": float(np.std(r)), "episodes": len(r)})  # fmt: skip
        self.eval_seconds += time.perf_counter() - t0
        return self.evals[-1]


def evaluate(agent: Agent, cfg: Config, obs_rms: RunningMeanStd | None, episodes: int,
             seed: int = 10_000, frames: list | None = None, max_steps: int = 10**9) -> list[float]:  # fmt: skip
    """Returns of `episodes` greedy episodes, one per sub-env (raw rewards,
    statistics `obs_rms` frozen); into `frames`, sub-env 0's RGB frames."""
    envs, _ = make_envs(cfg, episodes, obs_rms, **_render_kwargs(cfg, frames))
    obs, _ = envs.reset(seed=seed)
    total, running = np.zeros(episodes), np.ones(episodes, bool)
    for _ in range(max_steps):
        if frames is not None:
            frames.append(envs.render()[0])
        if not running.any():
            break
        with torch.no_grad():
            action = agent.get_action_and_value(torch.from_numpy(obs), greedy=True)[0]
        obs, r, te, tr, _ = envs.step(action.numpy())
        total += np.where(running, r, 0.0)
        running &= ~(te | tr)
    envs.close()
    return total.tolist()


def _render_kwargs(cfg: Config, frames: list | None) -> dict[str, Any]:
    if frames is None:
        return {}
    mujoco = "mujoco" in str(gym.spec(cfg.env_id).entry_point)
    return dict(
        render_mode="rgb_array", **(dict(width=320, height=240) if mujoco else {})
    )


def render_episode(agent: Agent, cfg: Config, obs_rms: RunningMeanStd | None,
                   max_steps: int = 300, seed: int = 0) -> list[np.ndarray]:  # fmt: skip
    """RGB frames of one greedy episode, at most `max_steps` + 1 (MuJoCo
    renders headless with MUJOCO_GL=egl, or osmesa where EGL is missing)."""
    frames: list[np.ndarray] = []
    evaluate(agent, cfg, obs_rms, 1, seed, frames=frames, max_steps=max_steps + 1)
    return frames


# -- run folder and command line ------------------------------------------------------
def run(cfg: Config, out: str | Path | None = None,
        progress: Callable[[dict], Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """Train one run; with `out`, write its folder (config.json, metrics.csv,
    evals.csv, episodes.csv, model.pt, summary.json), built as `<out>.partial`
    and renamed when complete."""
    trainer = Trainer(cfg, progress=progress)
    summary = trainer.train()
    if out is not None:
        with config.new_folder(out) as folder:
            rms, names = trainer.obs_rms, ("global_step", "return", "length")
            config.write_json(folder / "config.json", dataclasses.asdict(cfg))
            config.write_rows(folder / "metrics.csv", trainer.metrics)
            config.write_rows(folder / "evals.csv", trainer.evals)
            episodes = [dict(zip(names, e, strict=True)) for e in trainer.episodes]
            config.write_rows(folder / "episodes.csv", episodes)
            stats = rms and {"mean": torch.from_numpy(rms.mean), "var": torch.from_numpy(rms.var), "count": rms.count}  # fmt: skip
            torch.save({"model": trainer.agent.state_dict(), "obs_rms": stats,
                        "config": dataclasses.asdict(cfg)}, folder / "model.pt")  # fmt: skip
            config.write_json(folder / "summary.json", {**summary, "provenance": config.provenance()})  # fmt: skip
    return {**summary, "metrics": trainer.metrics, "evals": trainer.evals}


def load_agent(run_dir: str | Path) -> tuple[Agent, Config, RunningMeanStd | None]:
    """The trained agent of a run folder, its config and observation statistics."""
    ckpt = torch.load(Path(run_dir) / "model.pt", weights_only=True)
    names = {f.name for f in dataclasses.fields(Config)}
    cfg = Config(**{k: v for k, v in ckpt["config"].items() if k in names})
    envs, _ = make_envs(cfg, 1)
    agent = make_agent(cfg, envs)
    agent.load_state_dict(ckpt["model"])
    envs.close()
    if not cfg.norm_obs:
        return agent, cfg, None
    s, obs_rms = ckpt["obs_rms"], RMS(shape=envs.single_observation_space.shape)  # fmt: skip
    obs_rms.mean, obs_rms.var, obs_rms.count = s["mean"].numpy(), s["var"].numpy(), s["count"]  # fmt: skip
    return agent, cfg, obs_rms


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite train ENV_ID ...`: train one run into a run folder."""
    parser = argparse.ArgumentParser(prog="python -m gmrl_lite train",
                                     description="Train PPO, with or without GM, on a Gymnasium env.")  # fmt: skip
    parser.add_argument("env_id", help=f"a Gymnasium id such as {', '.join(COURSE_ENVS[:3])}")  # fmt: skip
    config.add_arguments(
        parser, Config, skip=("env_id",), unset=True
    )  # unset: preset's
    add = parser.add_argument
    add("--steps", dest="total_timesteps", type=int, default=argparse.SUPPRESS)
    add(
        "--out", type=Path, help="the run folder (default: runs/<env>/<method>-s<seed>)"
    )
    add("--force", action="store_true", help="overwrite a finished run folder")
    add("--quiet", action="store_true", help="print only the summary")
    args, fields = parser.parse_args(argv), [f.name for f in dataclasses.fields(Config)]
    try:
        cfg = make_config(**{k: v for k, v in vars(args).items() if k in fields})
    except ValueError as err:
        parser.error(str(err))
    out = args.out or Path("runs", cfg.env_id.replace("/", "_"), f"{cfg.method}-s{cfg.seed}")  # fmt: skip
    if (out / "summary.json").exists() and not args.force:
        parser.error(f"{out} holds a finished run; pass --force to overwrite it")

    def progress(row: dict[str, Any]) -> None:
        if not args.quiet and (row["iteration"] % 10 == 0 or row["iteration"] == cfg.num_iterations):  # fmt: skip
            lam = f"  λ {row['lam']:.3f}" if "lam" in row else ""
            print(f"step {row['global_step']:>9}  avg return {row['avg_return']:9.2f}  "
                  f"sps {row['sps']:7.0f}{lam}", flush=True)  # fmt: skip

    summary = run(cfg, out, progress=progress)
    keys = ("env_id", "method", "seed", "steps", "sps", "max_avg_return", "final_eval_return")  # fmt: skip
    print(json.dumps({k: summary[k] for k in keys}))
    print(f"wrote {out}")
    return 0
