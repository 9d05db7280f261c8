"""PPO with gradient monitoring, in one file: config, network, rollout,
advantage, update, evaluation, logging, command line.

    python -m gmrl_lite train CartPole-v1 --method m-wgm --seed 1 --steps 100000

The model is CleanRL's ``ppo.py`` and ``ppo_continuous_action.py``, made
right for Gymnasium 1.x and with GM as the optimizer:

* **Next-step autoreset.**  A Gymnasium 1.x vector env that finishes an
  episode at step t returns the episode's *final* observation at t; at step
  t+1 it resets that sub-env, ignores the action, and returns the first
  observation of the new episode with reward 0 and no done flag.  The step
  t+1 is therefore not a transition of the MDP.  The rollout marks each step
  ``valid`` (its observation is not a final observation waiting for reset,
  i.e. the previous step was not done); invalid steps take part in neither
  the advantage recursion nor the loss, so no transition ever crosses a
  reset.  A bonus of next-step autoreset: the observation stored at t+1 *is*
  the final observation of the episode that ended at t, so a truncated
  episode bootstraps from V(final observation) with no extra forward pass.
* **GM replaces global clipping.**  The optimizer is always
  :class:`gmrl_lite.GMAdam`; with ``method="wogm"`` it is bit for bit Adam
  and PPO's global ``clip_grad_norm_`` is applied before the step.  For
  M-WGM and AM-WGM global clipping is off (``global_clip="auto"``), as in
  the paper.  η counts rollout iterations: after each update the trainer
  calls ``optimizer.end_iteration(mean_reward=..., steps=...)`` with that
  rollout's mean *raw* (unnormalised) reward per valid step.
* **Presets** (:data:`PRESETS`) hold the published hyperparameters: the
  paper's MuJoCo and Atari-RAM tables (SPEC §2) per method, rl-zoo's
  ``CartPole-v1`` set, and rl-zoo's MuJoCo defaults for the side-by-side
  with Stable-Baselines3.  ``preset="auto"`` picks by environment id.

The value loss is Stable-Baselines3's: ``mean((V - R)^2)`` (no factor 1/2),
so ``vf_coef`` means what it means in SB3.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import shutil
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from gmrl_lite.config import write_atomic
from gmrl_lite.optim import METHODS, GMAdam

MUJOCO_ENVS = (
    "InvertedDoublePendulum-v5",
    "HalfCheetah-v5",
    "Ant-v5",
    "Humanoid-v5",
)
ATARI_GAMES = (
    "BattleZone",
    "Frostbite",
    "Gopher",
    "Kangaroo",
    "TimePilot",
    "Zaxxon",
    "MontezumaRevenge",
    "Pitfall",
    "Skiing",
    "Solaris",
)
"""The paper's ten Atari games: six random ones, then four hard-exploration ones."""
ATARI_ENVS = tuple(f"ALE/{g}-v5" for g in ATARI_GAMES)
COURSE_ENVS = ("CartPole-v1", *MUJOCO_ENVS, *ATARI_ENVS)
GM_METHODS = ("wogm", "m-wgm", "am-wgm")
"""The methods the paper runs with PPO (any of :data:`gmrl_lite.METHODS` works)."""


@dataclass
class Config:
    """Every setting of one PPO run.  Defaults are CleanRL's; presets override."""

    env_id: str = "CartPole-v1"
    """Gymnasium id: CartPole-v1, a MuJoCo v5 id, or ALE/<Game>-v5 (read from RAM)."""
    method: str = "wogm"
    """Gradient monitoring: wogm (Adam + global clipping), m-wgm, am-wgm, f-wgm, u-wgm."""
    seed: int = 1
    """Seed of torch, numpy and the environments (sub-env i gets seed + i)."""
    total_timesteps: int = 100_000
    """Environment steps to train for (all sub-envs together)."""
    preset: str = "auto"
    """Named hyperparameter set (PRESETS); auto: by env id; none: these defaults."""

    # -- rollout ------------------------------------------------------------
    num_envs: int = 8
    """Parallel sub-environments of the vector env."""
    num_steps: int = 128
    """Steps per sub-env per rollout; a rollout iteration is num_envs * num_steps steps."""
    vectorization: str = "auto"
    """Vector env: auto (native numpy for CartPole, else sync), sync, async, vector_entry_point."""
    gamma: float = 0.99
    """Discount factor."""
    gae: bool = True
    """Generalised advantage estimation; off: λ = 1 (bootstrapped discounted returns)."""
    gae_lambda: float = 0.95
    """GAE's λ (not GM's λ, which is `lam`)."""

    # -- normalisation and actions --------------------------------------------
    norm_obs: bool = False
    """Normalise observations by a running mean and variance (MuJoCo)."""
    clip_obs: float = 10.0
    """Clip normalised observations to [-clip_obs, clip_obs]."""
    obs_scale: float = 1.0
    """Multiply raw observations by this (1/255 for Atari RAM bytes)."""
    norm_reward: bool = False
    """Scale rewards by the running std of the discounted return (MuJoCo)."""
    clip_reward: float = 10.0
    """Clip normalised rewards to [-clip_reward, clip_reward]."""
    sign_reward: bool = False
    """Train on sign(reward), Atari's reward clipping (reported returns stay raw)."""
    clip_actions: bool = True
    """Clip sampled continuous actions to the action space before env.step (the
    log-probability is of the unclipped sample)."""

    # -- network -------------------------------------------------------------
    hidden: int = 64
    """Units per hidden layer of the actor and of the critic."""
    layers: int = 2
    """Hidden layers of the actor and of the critic (separate networks, tanh)."""
    ortho_init: bool = True
    """Orthogonal init: gain sqrt(2) hidden, 0.01 policy head, 1 value head."""
    log_std_init: float = 0.0
    """Initial log standard deviation of the Gaussian policy (continuous actions)."""

    # -- update ----------------------------------------------------------------
    learning_rate: float = 2.5e-4
    """Adam's learning rate (at the start, when annealed)."""
    anneal_lr: bool = True
    """Decay the learning rate linearly to 0 over training."""
    update_epochs: int = 4
    """Passes over each rollout (PPO's K epochs)."""
    minibatch_size: int = 256
    """Samples per minibatch (the last minibatch of an epoch may be smaller)."""
    norm_adv: bool = True
    """Normalise advantages per minibatch."""
    clip_surrogate: bool = True
    """PPO's clipped surrogate; off: the unclipped ratio objective."""
    clip_coef: float = 0.2
    """Surrogate clipping ε."""
    anneal_clip: bool = False
    """Decay ε linearly to 0 over training (rl-zoo's lin_0.2)."""
    clip_vloss: bool = True
    """Clip the value update to ±clip_coef around the rollout's values."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient (0: no bonus)."""
    vf_coef: float = 0.5
    """Value loss coefficient (the loss is SB3's mean squared error)."""
    global_clip: str = "auto"
    """Global gradient-norm clipping: auto (on for wogm, off for GM, as the paper), on, off."""
    max_grad_norm: float = 0.5
    """Global gradient-norm threshold when global clipping is on."""
    target_kl: float | None = None
    """Stop the epochs of an update once the approximate KL exceeds this (None: never)."""
    adam_eps: float = 1e-5
    """Adam's epsilon (CleanRL and SB3 use 1e-5)."""

    # -- gradient monitoring ---------------------------------------------------
    lam: float = 0.5
    """GM's λ, the threshold factor."""
    zeta: float = 0.99
    """GM's ζ, the masking momentum (M-/AM-WGM)."""
    alpha: float = 0.05
    """AM-WGM's change of λ at each adaptation."""
    eta_start: int = 150
    """First AM-WGM adaptation (or F/U-WGM mask), in rollout iterations."""
    eta_repeat: int = 50
    """Rollout iterations between adaptations."""
    mask_init: float = 1.0
    """Initial value of the momentum matrix M_ζ."""
    rule: str = "improvement"
    """AM-WGM's λ rule: improvement (sign-safe, default) or paper."""
    placement: str = "update"
    """Mask Adam's update direction (update, the paper) or the gradient (grad)."""

    # -- Atari -------------------------------------------------------------------
    frameskip: int = 1
    """ALE frame skip (1: none, as the paper)."""
    repeat_action_probability: float = 0.0
    """ALE sticky actions (0: as the NoFrameskip-v4 games of the paper's time)."""

    # -- evaluation, logging, compute -----------------------------------------------
    eval_every: int = 0
    """Evaluate every this many steps (0: only at the end)."""
    eval_episodes: int = 10
    """Episodes per evaluation (deterministic policy, frozen normalisation)."""
    return_window: int = 100
    """Training episodes in the moving average behind max_avg_return (the paper's metric)."""
    measure_gm: bool = True
    """Record λ and active-weight fractions of GM each iteration."""
    threads: int = 1
    """torch threads (1: leave the other core free; small nets gain nothing from more)."""
    max_episode_steps: int | None = None
    """Override the env's time limit (None: the registered one)."""

    # derived, filled by resolve()
    env_kind: str = field(default="", repr=False)
    """classic, mujoco or atari (set from env_id)."""

    # -- helpers ------------------------------------------------------------------
    @property
    def batch_size(self) -> int:
        return self.num_envs * self.num_steps

    @property
    def num_iterations(self) -> int:
        return max(1, self.total_timesteps // self.batch_size)

    @property
    def uses_global_clip(self) -> bool:
        if self.global_clip == "auto":
            return self.method == "wogm"
        return self.global_clip == "on"


# -- presets -----------------------------------------------------------------------
_PAPER_GM_MUJOCO = dict(
    learning_rate=3e-4,
    hidden=96,
    update_epochs=5,
    zeta=0.99,
    lam=0.5,
    mask_init=1.0,
    alpha=0.05,
    eta_start=150,
    eta_repeat=50,
)
_MUJOCO_BASE = dict(  # Schulman et al. 2017's MuJoCo setup, CleanRL's details
    num_envs=1,
    num_steps=2048,
    minibatch_size=64,
    gamma=0.99,
    gae_lambda=0.95,
    clip_coef=0.2,
    ent_coef=0.0,
    vf_coef=0.5,
    norm_obs=True,
    norm_reward=True,
    clip_actions=True,
    anneal_lr=True,
    clip_vloss=True,
    max_grad_norm=0.5,
    eval_episodes=10,
)
_ATARI_BASE = (
    dict(  # Schulman et al. 2017's Atari setup, inputs from RAM, no frame skip
        num_envs=8,
        num_steps=128,
        minibatch_size=256,
        update_epochs=3,
        gamma=0.99,
        gae_lambda=0.95,
        clip_coef=0.1,
        anneal_clip=True,
        ent_coef=0.01,
        vf_coef=0.5,
        obs_scale=1 / 255,
        sign_reward=True,
        anneal_lr=True,
        clip_vloss=True,
        max_grad_norm=0.5,
        frameskip=1,
        repeat_action_probability=0.0,
        eval_episodes=3,
    )
)
_RL_ZOO_CARTPOLE = (
    dict(  # rl-zoo hyperparams/ppo.yml, CartPole-v1 (SB3 defaults elsewhere)
        num_envs=8,
        num_steps=32,
        minibatch_size=256,
        gae_lambda=0.8,
        gamma=0.98,
        update_epochs=20,
        ent_coef=0.0,
        learning_rate=1e-3,
        anneal_lr=True,
        clip_coef=0.2,
        anneal_clip=True,
        clip_vloss=False,
        vf_coef=0.5,
        max_grad_norm=0.5,
        hidden=64,
        eval_every=10_000,
    )
)
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "cartpole": {
        # rl-zoo's set for every method: GM changes only the optimizer and drops
        # global clipping; its own settings follow the paper's MuJoCo table.
        "wogm": dict(_RL_ZOO_CARTPOLE),
        "gm": {
            **_RL_ZOO_CARTPOLE,
            "zeta": 0.99,
            "lam": 0.5,
            "mask_init": 1.0,
            "alpha": 0.05,
            "eta_start": 150,
            "eta_repeat": 50,
        },
    },
    "mujoco-paper": {
        "wogm": {
            **_MUJOCO_BASE,
            "learning_rate": 2.5e-4,
            "hidden": 64,
            "update_epochs": 4,
        },
        "gm": {**_MUJOCO_BASE, **_PAPER_GM_MUJOCO},
    },
    "mujoco-paper-zeta9995": {
        "wogm": {
            **_MUJOCO_BASE,
            "learning_rate": 2.5e-4,
            "hidden": 64,
            "update_epochs": 4,
        },
        "gm": {**_MUJOCO_BASE, **_PAPER_GM_MUJOCO, "zeta": 0.9995},
    },
    "atari-paper": {
        "wogm": {**_ATARI_BASE, "learning_rate": 2.5e-4, "hidden": 64},
        "gm": {
            **_ATARI_BASE,
            "learning_rate": 4e-4,
            "hidden": 96,
            "zeta": 0.999,
            "lam": 0.5,
            "mask_init": 0.0,
            "alpha": 0.1,
            "eta_start": 2000,
            "eta_repeat": 1000,
        },
    },
    "sb3-mujoco": {
        # rl-zoo's MuJoCo defaults (`normalize: true`, SB3 PPO defaults), for the
        # side-by-side with Stable-Baselines3: the same numbers for both libraries.
        "wogm": dict(
            num_envs=1,
            num_steps=2048,
            minibatch_size=64,
            update_epochs=10,
            learning_rate=3e-4,
            anneal_lr=False,
            gamma=0.99,
            gae_lambda=0.95,
            clip_coef=0.2,
            clip_vloss=False,
            ent_coef=0.0,
            vf_coef=0.5,
            max_grad_norm=0.5,
            norm_obs=True,
            norm_reward=True,
            hidden=64,
        ),
    },
}
"""Named hyperparameter sets, per method ('gm' covers every GM method)."""
PRESETS["sb3-mujoco"]["gm"] = dict(PRESETS["sb3-mujoco"]["wogm"])
PRESETS["sb3-cartpole"] = PRESETS["cartpole"]


def env_kind(env_id: str) -> str:
    """classic, mujoco or atari."""
    if env_id.startswith("ALE/"):
        return "atari"
    if env_id.split("-")[0] in {e.split("-")[0] for e in MUJOCO_ENVS} or env_id.split(
        "-"
    )[0] in ("Hopper", "Walker2d", "Swimmer", "InvertedPendulum", "Reacher"):
        return "mujoco"
    return "classic"


def auto_preset(env_id: str) -> str:
    kind = env_kind(env_id)
    return {"atari": "atari-paper", "mujoco": "mujoco-paper"}.get(
        kind, "cartpole" if env_id.startswith("CartPole") else "none"
    )


_CHOICES = {
    "method": METHODS,
    "vectorization": ("auto", "sync", "async", "vector_entry_point"),
    "global_clip": ("auto", "on", "off"),
    "rule": ("improvement", "paper"),
    "placement": ("update", "grad"),
}


def _fail(name: str, allowed: str, value: Any) -> None:
    raise ValueError(f"{name} must be {allowed}, got {value!r}")


def make_config(**overrides: Any) -> Config:
    """A validated Config: defaults, then the preset for (env, method), then
    `overrides` (explicit values always win)."""
    names = {f.name for f in dataclasses.fields(Config)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ValueError(
            f"unknown setting {unknown[0]!r}; settings are {sorted(names - {'env_kind'})}"
        )
    env_id = overrides.get("env_id", Config.env_id)
    method = overrides.get("method", Config.method)
    preset = overrides.get("preset", "auto")
    allowed = ("auto", "none", *PRESETS)
    if preset not in allowed:
        _fail("preset", f"one of {list(allowed)}", preset)
    if method not in METHODS:
        _fail("method", f"one of {list(METHODS)}", method)
    name = auto_preset(env_id) if preset == "auto" else preset
    values: dict[str, Any] = {}
    if name != "none":
        values.update(PRESETS[name]["wogm" if method == "wogm" else "gm"])
    values.update(overrides)
    values["preset"] = name
    values["env_kind"] = env_kind(env_id)
    cfg = Config(**values)
    validate(cfg)
    return cfg


def validate(cfg: Config) -> None:
    """Raise ValueError naming the first bad setting and what is allowed."""
    for key, allowed in _CHOICES.items():
        if getattr(cfg, key) not in allowed:
            _fail(key, f"one of {list(allowed)}", getattr(cfg, key))
    _check_env_id(cfg.env_id)
    ints = {
        "total_timesteps": 1,
        "num_envs": 1,
        "num_steps": 1,
        "update_epochs": 1,
        "minibatch_size": 1,
        "hidden": 1,
        "layers": 1,
        "eval_episodes": 1,
        "return_window": 1,
        "threads": 1,
        "frameskip": 1,
        "eta_repeat": 1,
        "eval_every": 0,
        "eta_start": 0,
        "seed": 0,
    }
    for key, low in ints.items():
        v = getattr(cfg, key)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            _fail(key, f"an integer >= {low}", v)
    unit = {
        "gamma": (0, 1),
        "gae_lambda": (0, 1),
        "mask_init": (0, 1),
        "alpha": (0, 1),
        "repeat_action_probability": (0, 1),
    }
    for key, (lo, hi) in unit.items():
        v = getattr(cfg, key)
        if not isinstance(v, int | float) or isinstance(v, bool) or not lo <= v <= hi:
            _fail(key, f"a number in [{lo}, {hi}]", v)
    if not 0 <= cfg.zeta < 1:
        _fail("zeta", "a number in [0, 1)", cfg.zeta)
    positive = (
        "learning_rate",
        "clip_coef",
        "max_grad_norm",
        "clip_obs",
        "clip_reward",
        "obs_scale",
        "adam_eps",
    )
    for key in positive:
        v = getattr(cfg, key)
        if (
            not isinstance(v, int | float)
            or isinstance(v, bool)
            or not 0 < v < math.inf
        ):
            _fail(key, "a finite number > 0", v)
    for key in ("ent_coef", "vf_coef", "lam"):
        v = getattr(cfg, key)
        if (
            not isinstance(v, int | float)
            or isinstance(v, bool)
            or not 0 <= v < math.inf
        ):
            _fail(key, "a finite number >= 0", v)
    if cfg.method == "am-wgm" and cfg.lam > 1:
        _fail("lam", "in [0, 1] for am-wgm", cfg.lam)
    if cfg.target_kl is not None and not cfg.target_kl > 0:
        _fail("target_kl", "a number > 0 or None", cfg.target_kl)
    if cfg.max_episode_steps is not None and cfg.max_episode_steps < 1:
        _fail("max_episode_steps", "an integer >= 1 or None", cfg.max_episode_steps)
    if cfg.vectorization == "vector_entry_point" and not cfg.env_id.startswith(
        "CartPole"
    ):
        _fail("vectorization", "auto, sync or async for this env", cfg.vectorization)


def _register_atari() -> bool:
    try:
        import ale_py
    except ImportError:
        return False
    import gymnasium as gym

    gym.register_envs(ale_py)
    return True


def _check_env_id(env_id: str) -> None:
    import gymnasium as gym

    if env_id.startswith("ALE/") and not _register_atari():
        raise ValueError(
            f"env_id {env_id!r} needs ale-py: pip install ale-py (pinned in environment.txt)"
        )
    if env_id not in gym.registry:
        raise ValueError(
            f"env_id must be a registered Gymnasium id such as one of "
            f"{list(COURSE_ENVS)}, got {env_id!r}"
        )


# -- environments --------------------------------------------------------------------
def make_env_kwargs(cfg: Config, render_mode: str | None = None) -> dict[str, Any]:
    kwargs: dict[str, Any] = {}
    if cfg.env_kind == "atari":
        kwargs.update(
            obs_type="ram",
            frameskip=cfg.frameskip,
            repeat_action_probability=cfg.repeat_action_probability,
        )
    if cfg.max_episode_steps is not None:
        kwargs["max_episode_steps"] = cfg.max_episode_steps
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    return kwargs


def make_vec_env(cfg: Config, num_envs: int | None = None):
    """The vector env of a run; always next-step autoreset (checked)."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    if cfg.env_kind == "mujoco":
        os.environ.setdefault("MUJOCO_GL", "egl")
    if cfg.env_kind == "atari":
        _register_atari()
    n = cfg.num_envs if num_envs is None else num_envs
    mode = cfg.vectorization
    if mode == "auto":
        mode = "vector_entry_point" if cfg.env_id.startswith("CartPole") else "sync"
    kwargs = make_env_kwargs(cfg)
    if mode == "vector_entry_point":
        envs = gym.make_vec(cfg.env_id, num_envs=n, vectorization_mode=mode, **kwargs)
    else:
        envs = gym.make_vec(
            cfg.env_id,
            num_envs=n,
            vectorization_mode=mode,
            vector_kwargs={"autoreset_mode": AutoresetMode.NEXT_STEP},
            **kwargs,
        )
    autoreset = envs.metadata.get("autoreset_mode")
    if autoreset != AutoresetMode.NEXT_STEP:
        raise ValueError(
            f"the vector env of {cfg.env_id} autoresets in {autoreset}; "
            "this trainer needs AutoresetMode.NEXT_STEP"
        )
    return envs


class RunningMeanStd:
    """Running mean and variance (parallel algorithm of Chan et al.), float64."""

    def __init__(self, shape: tuple[int, ...] = ()) -> None:
        self.mean = np.zeros(shape, np.float64)
        self.var = np.ones(shape, np.float64)
        self.count = 1e-4

    def update(self, x: np.ndarray) -> None:
        n = x.shape[0]
        if n == 0:
            return
        if n == 1:  # one row (a single env): the same formula, without np.var's cost
            batch_mean, batch_var = x[0], 0.0
        else:
            batch_mean, batch_var = x.mean(axis=0), x.var(axis=0)
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + batch_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def state(self) -> dict[str, Any]:
        return {
            "mean": torch.from_numpy(np.asarray(self.mean, np.float64)),
            "var": torch.from_numpy(np.asarray(self.var, np.float64)),
            "count": float(self.count),
        }

    def load(self, state: dict[str, Any]) -> None:
        self.mean = state["mean"].numpy().astype(np.float64)
        self.var = state["var"].numpy().astype(np.float64)
        self.count = float(state["count"])


class ObsNormalizer:
    """obs_scale, then (optional) running normalisation and clipping."""

    def __init__(self, cfg: Config, shape: tuple[int, ...]) -> None:
        self.scale, self.clip, self.on = cfg.obs_scale, cfg.clip_obs, cfg.norm_obs
        self.rms = RunningMeanStd(shape)

    def __call__(self, obs: np.ndarray, update: bool) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if self.scale != 1.0:
            obs = obs * np.float32(self.scale)
        if not self.on:
            return obs
        if update:
            self.rms.update(obs)
        out = (obs - self.rms.mean) / np.sqrt(self.rms.var + 1e-8)
        return np.minimum(np.maximum(out, -self.clip), self.clip).astype(np.float32)


class RewardScaler:
    """Divide rewards by the running std of the discounted return (as SB3's
    VecNormalize and Gymnasium's NormalizeReward), reset at every episode end."""

    def __init__(self, cfg: Config, num_envs: int) -> None:
        self.on, self.clip, self.gamma = cfg.norm_reward, cfg.clip_reward, cfg.gamma
        self.sign = cfg.sign_reward
        self.rms = RunningMeanStd(())
        self.ret = np.zeros(num_envs, np.float64)

    def __call__(self, reward: np.ndarray, done: np.ndarray, valid: np.ndarray):
        r = np.sign(reward) if self.sign else reward
        if not self.on:
            return r
        self.ret = np.where(valid, self.ret * self.gamma + r, 0.0)
        self.rms.update(self.ret[valid])
        self.ret[done] = 0.0
        scaled = r / np.sqrt(self.rms.var + 1e-8)
        return np.minimum(np.maximum(scaled, -self.clip), self.clip)


# -- network ---------------------------------------------------------------------------
def _mlp(
    n_in: int, hidden: int, layers: int, n_out: int, head_gain: float, ortho: bool
):
    mods: list[nn.Module] = []
    size = n_in
    for _ in range(layers):
        mods += [nn.Linear(size, hidden), nn.Tanh()]
        size = hidden
    mods.append(nn.Linear(size, n_out))
    if ortho:
        for m in mods:
            if isinstance(m, nn.Linear):
                gain = head_gain if m is mods[-1] else math.sqrt(2)
                nn.init.orthogonal_(m.weight, gain)
                nn.init.zeros_(m.bias)
    return nn.Sequential(*mods)


def _sample_categorical(probs: torch.Tensor) -> torch.Tensor:
    """One draw per row by inverting the CDF (cheaper than torch.multinomial
    on small batches)."""
    u = torch.rand(probs.shape[0], 1)
    index = (probs.cumsum(-1) < u).sum(-1)
    return index.clamp_(max=probs.shape[-1] - 1)


class Agent(nn.Module):
    """Separate actor and critic MLPs; Categorical or diagonal Gaussian policy."""

    LOG_2PI = math.log(2 * math.pi)

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        continuous: bool,
        hidden: int = 64,
        layers: int = 2,
        ortho_init: bool = True,
        log_std_init: float = 0.0,
    ) -> None:
        super().__init__()
        self.continuous = continuous
        self.critic = _mlp(obs_dim, hidden, layers, 1, 1.0, ortho_init)
        self.actor = _mlp(obs_dim, hidden, layers, act_dim, 0.01, ortho_init)
        if continuous:
            self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    @staticmethod
    def _forward(net: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
        """net(x) for Linear/Tanh stacks, without nn.Module's per-call overhead."""
        layers = [m for m in net if isinstance(m, nn.Linear)]
        for lin in layers[:-1]:
            x = torch.tanh(F.linear(x, lin.weight, lin.bias))
        last = layers[-1]
        return F.linear(x, last.weight, last.bias)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self._forward(self.critic, obs).squeeze(-1)

    def act(self, obs: torch.Tensor, deterministic: bool = False):
        """(action, log-probability, value) for a batch of observations."""
        out = self._forward(self.actor, obs)
        if self.continuous:
            noise = torch.zeros_like(out) if deterministic else torch.randn_like(out)
            action = out + self.log_std.exp() * noise
            # log N(action; out, std) with (action - out) / std = noise
            logp = (-0.5 * noise.square() - self.log_std).sum(-1) - (
                0.5 * self.LOG_2PI * out.shape[-1]
            )
        else:
            logp_all = out.log_softmax(-1)
            action = (
                out.argmax(-1) if deterministic else _sample_categorical(logp_all.exp())
            )
            logp = logp_all.gather(-1, action.unsqueeze(-1)).squeeze(-1)
        return action, logp, self.value(obs)

    def _normal_logp(self, action: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        z = (action - mean) / self.log_std.exp()
        return (-0.5 * z.square() - self.log_std - 0.5 * self.LOG_2PI).sum(-1)

    def evaluate(self, obs: torch.Tensor, action: torch.Tensor):
        """(log-probability of `action`, entropy, value) under the current policy."""
        out = self._forward(self.actor, obs)
        if self.continuous:
            logp = self._normal_logp(action, out)
            entropy = (0.5 + 0.5 * self.LOG_2PI + self.log_std).sum().expand(len(obs))
        else:
            logp_all = out.log_softmax(-1)
            logp = logp_all.gather(-1, action.long().unsqueeze(-1)).squeeze(-1)
            entropy = -(logp_all.exp() * logp_all).sum(-1)
        return logp, entropy, self.value(obs)


def make_agent(cfg: Config, envs) -> Agent:
    import gymnasium as gym

    obs_space, act_space = envs.single_observation_space, envs.single_action_space
    continuous = isinstance(act_space, gym.spaces.Box)
    if not (continuous or isinstance(act_space, gym.spaces.Discrete)):
        raise ValueError(f"{cfg.env_id}: PPO here needs Box or Discrete actions")
    act_dim = int(np.prod(act_space.shape)) if continuous else int(act_space.n)
    return Agent(
        int(np.prod(obs_space.shape)),
        act_dim,
        continuous,
        cfg.hidden,
        cfg.layers,
        cfg.ortho_init,
        cfg.log_std_init,
    )


def make_optimizer(cfg: Config, agent: Agent) -> GMAdam:
    """GMAdam for every method (wogm is exactly Adam), with the config's GM settings."""
    return GMAdam(
        list(agent.named_parameters()),
        lr=cfg.learning_rate,
        method=cfg.method,
        lam=cfg.lam,
        zeta=cfg.zeta,
        alpha=cfg.alpha,
        eta_start=cfg.eta_start,
        eta_repeat=cfg.eta_repeat,
        mask_init=cfg.mask_init,
        placement=cfg.placement,
        rule=cfg.rule,
        eps=cfg.adam_eps,
    )


@torch.no_grad()
def clip_grad_norm(params: list[torch.Tensor], max_norm: float) -> torch.Tensor:
    """PPO's global gradient clipping, as ``torch.nn.utils.clip_grad_norm_``
    computes it (scale by min(1, max_norm / (‖g‖₂ + 1e-6))), without its
    per-call dispatch overhead; returns the norm before clipping."""
    grads = [p.grad for p in params if p.grad is not None]
    norm = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(grads)))
    torch._foreach_mul_(grads, (max_norm / (norm + 1e-6)).clamp_(max=1.0))
    return norm


# -- advantage ---------------------------------------------------------------------------
def compute_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    next_value: np.ndarray,
    terminated: np.ndarray,
    done: np.ndarray,
    valid: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """GAE over a (T, N) rollout with next-step autoreset; returns (advantages, returns).

    Step t bootstraps from the value of the observation stored at t+1 (the
    final observation when t ended an episode: kept for truncation, cut by
    `terminated`); the recursion is cut at every episode end, and invalid
    steps (the reset step after an end) get advantage 0 and pass nothing on.
    """
    T = rewards.shape[0]
    adv = np.zeros_like(rewards)
    last = np.zeros_like(next_value)
    for t in range(T - 1, -1, -1):
        nv = next_value if t == T - 1 else values[t + 1]
        delta = rewards[t] + gamma * nv * (1.0 - terminated[t]) - values[t]
        last = (delta + gamma * lam * (1.0 - done[t]) * last) * valid[t]
        adv[t] = last
    return adv, adv + values


# -- training ------------------------------------------------------------------------------
class Trainer:
    """One PPO run; `train()` returns its summary.  Used by `main` and the notebooks."""

    def __init__(self, cfg: Config, progress: Any = None) -> None:
        self.cfg = cfg
        self.progress = progress
        torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.envs = make_vec_env(cfg)
        self.agent = make_agent(cfg, self.envs)
        self.optimizer = make_optimizer(cfg, self.agent)
        obs_shape = self.envs.single_observation_space.shape
        self.obs_norm = ObsNormalizer(cfg, obs_shape)
        self.reward_scaler = RewardScaler(cfg, cfg.num_envs)
        self.metrics: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.episodes: list[tuple[int, float, int]] = []  # (step, return, length)
        self.eval_seconds = 0.0
        self.last_rollout: dict[str, np.ndarray] = {}  # the last rollout's arrays

    def train(self) -> dict[str, Any]:
        cfg, envs, agent, opt = self.cfg, self.envs, self.agent, self.optimizer
        import gymnasium as gym

        T, N = cfg.num_steps, cfg.num_envs
        continuous = agent.continuous
        act_space = envs.single_action_space
        obs_dim = int(np.prod(envs.single_observation_space.shape))
        act_shape = (int(np.prod(act_space.shape)),) if continuous else ()
        low = high = None
        if continuous and cfg.clip_actions:
            assert isinstance(act_space, gym.spaces.Box)
            low, high = act_space.low, act_space.high
        obs_buf = torch.zeros((T, N, obs_dim))
        act_buf = torch.zeros((T, N, *act_shape))
        logp_buf = torch.zeros((T, N))
        val_buf = torch.zeros((T, N))
        rew = np.zeros((T, N), np.float32)
        term = np.zeros((T, N), np.float32)
        done = np.zeros((T, N), np.float32)
        valid = np.zeros((T, N), np.float32)

        raw, _ = envs.reset(seed=cfg.seed)
        next_obs = torch.from_numpy(self.obs_norm(raw.reshape(N, -1), update=True))
        next_valid = np.ones(N, bool)
        ep_ret = np.zeros(N, np.float64)
        ep_len = np.zeros(N, np.int64)
        window: deque[float] = deque(maxlen=cfg.return_window)
        best_avg = -math.inf
        global_step = 0
        start = time.perf_counter()
        next_eval = cfg.eval_every if cfg.eval_every else None
        use_clip = cfg.uses_global_clip
        params = list(agent.parameters())

        for iteration in range(1, cfg.num_iterations + 1):
            frac = 1.0 - (iteration - 1) / cfg.num_iterations
            lr = cfg.learning_rate * (frac if cfg.anneal_lr else 1.0)
            for group in opt.param_groups:
                group["lr"] = lr
            clip = cfg.clip_coef * (frac if cfg.anneal_clip else 1.0)
            raw_reward_sum, finished = 0.0, []

            # ---- rollout ------------------------------------------------------
            for t in range(T):
                obs_buf[t] = next_obs
                valid[t] = next_valid
                with torch.inference_mode():
                    action, logp, value = agent.act(next_obs)
                act_buf[t] = action
                logp_buf[t] = logp
                val_buf[t] = value
                a = action.numpy()
                if low is not None:
                    a = np.clip(a, low, high)
                raw, r, te, tr, _ = envs.step(a)
                d = te | tr
                r = np.asarray(r, np.float64)
                raw_reward_sum += float(r[next_valid].sum())
                ep_ret += r
                ep_len += next_valid
                for i in np.flatnonzero(d & next_valid):
                    finished.append(float(ep_ret[i]))
                    self.episodes.append(
                        (global_step + (t + 1) * N, float(ep_ret[i]), int(ep_len[i]))
                    )
                ep_ret[d] = 0.0
                ep_len[d] = 0
                rew[t] = self.reward_scaler(r, d, next_valid)
                term[t] = te
                done[t] = d
                next_valid = ~d
                next_obs = torch.from_numpy(
                    self.obs_norm(raw.reshape(N, -1), update=True)
                )
            global_step += T * N
            with torch.no_grad():
                next_value = agent.value(next_obs).numpy()

            # ---- advantage ------------------------------------------------------
            lam = cfg.gae_lambda if cfg.gae else 1.0
            adv, ret = compute_gae(
                rew,
                val_buf.numpy(),
                next_value,
                term,
                done,
                valid,
                cfg.gamma,
                lam,
            )
            idx = np.flatnonzero(valid.reshape(-1))
            b_obs = obs_buf.reshape(T * N, obs_dim)[idx]
            b_act = act_buf.reshape(T * N, *act_shape)[idx]
            b_logp = logp_buf.reshape(-1)[idx]
            b_val = val_buf.reshape(-1)[idx]
            b_adv = torch.from_numpy(adv.reshape(-1)[idx])
            b_ret = torch.from_numpy(ret.reshape(-1)[idx])
            n = len(idx)
            self.last_rollout = {"valid": valid, "done": done, "adv": adv, "ret": ret}

            # ---- update -----------------------------------------------------------
            stats = self._update(
                b_obs, b_act, b_logp, b_val, b_adv, b_ret, n, clip, use_clip, params
            )
            mean_reward = raw_reward_sum / max(n, 1)
            opt.end_iteration(mean_reward=mean_reward, steps=max(n, 1))

            # ---- bookkeeping ------------------------------------------------------
            window.extend(finished)
            avg = float(np.mean(window)) if window else float("nan")
            if window:
                best_avg = max(best_avg, avg)
            row = {
                "iteration": iteration,
                "global_step": global_step,
                "time": time.perf_counter() - start - self.eval_seconds,
                "sps": global_step / (time.perf_counter() - start - self.eval_seconds),
                "episodes": len(finished),
                "episode_return": float(np.mean(finished))
                if finished
                else float("nan"),
                "avg_return": avg,
                "mean_reward": mean_reward,
                "valid_fraction": n / (T * N),
                "lr": lr,
                "clip_coef": clip,
                **stats,
            }
            if cfg.measure_gm and cfg.method != "wogm":
                m = opt.measurements()
                total = sum(la["numel"] for la in m["layers"])
                row["lam"] = m["lam"]
                row["active_momentum"] = (
                    sum(la["active_momentum"] * la["numel"] for la in m["layers"])
                    / total
                )
                row["mean_momentum"] = (
                    sum(la["mean_momentum"] * la["numel"] for la in m["layers"]) / total
                )
                row["update_abs_sum"] = m["update_abs_sum"]
            self.metrics.append(row)
            if next_eval is not None and global_step >= next_eval:
                self._evaluate(global_step)
                while next_eval <= global_step:
                    next_eval += cfg.eval_every
            if self.progress is not None:
                self.progress(row)

        train_seconds = time.perf_counter() - start - self.eval_seconds
        final = self._evaluate(global_step)
        wall = time.perf_counter() - start
        envs.close()
        returns = [e[1] for e in self.episodes]
        return {
            "env_id": cfg.env_id,
            "method": cfg.method,
            "seed": cfg.seed,
            "preset": cfg.preset,
            "steps": global_step,
            "iterations": cfg.num_iterations,
            "wall_seconds": wall,
            "train_seconds": train_seconds,
            "sps": global_step / train_seconds,
            "max_avg_return": best_avg if returns else None,
            "final_avg_return": float(np.mean(window)) if window else None,
            "final_eval_return": final["eval_return"],
            "final_eval_std": final["eval_std"],
            "best_eval_return": max(e["eval_return"] for e in self.evals),
            "training_episodes": len(returns),
            "final_lam": opt.run_state()["lam"],
        }

    def _update(
        self, b_obs, b_act, b_logp, b_val, b_adv, b_ret, n, clip, use_clip, params
    ):
        """K epochs of minibatch steps on one rollout; returns loss statistics.

        Statistics stay tensors until the end of each epoch (one sync per
        epoch, not per minibatch)."""
        cfg, agent, opt = self.cfg, self.agent, self.optimizer
        mb = cfg.minibatch_size
        kl_v = 0.0
        last: tuple = ()
        clipfrac_sum, steps = torch.zeros(()), 0
        grad_norm = torch.zeros(())
        for _epoch in range(cfg.update_epochs):
            perm = torch.randperm(n)
            kl_sum = torch.zeros(())
            kl_n = 0
            for s in range(0, n, mb):
                j = perm[s : s + mb]
                logp, entropy, value = agent.evaluate(b_obs[j], b_act[j])
                log_ratio = logp - b_logp[j]
                ratio = log_ratio.exp()
                adv = b_adv[j]
                if cfg.norm_adv and len(j) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                if cfg.clip_surrogate:
                    pg_loss = torch.max(
                        -adv * ratio, -adv * ratio.clamp(1 - clip, 1 + clip)
                    ).mean()
                else:
                    pg_loss = (-adv * ratio).mean()
                ret = b_ret[j]
                if cfg.clip_vloss:
                    old = b_val[j]
                    v_clipped = old + (value - old).clamp(-clip, clip)
                    v_loss = torch.max(
                        (value - ret).square(), (v_clipped - ret).square()
                    ).mean()
                else:
                    v_loss = (value - ret).square().mean()
                ent = entropy.mean()
                loss = pg_loss - cfg.ent_coef * ent + cfg.vf_coef * v_loss
                opt.zero_grad(set_to_none=True)
                loss.backward()
                if use_clip:
                    grad_norm = clip_grad_norm(params, cfg.max_grad_norm)
                opt.step()
                with torch.no_grad():
                    kl_sum += ((ratio - 1) - log_ratio).mean()
                    clipfrac_sum += ((ratio - 1).abs() > clip).float().mean()
                kl_n += 1
                steps += 1
                last = (pg_loss, v_loss, ent)
            kl_v = float(kl_sum) / max(kl_n, 1)
            if cfg.target_kl is not None and kl_v > cfg.target_kl:
                break
        pg_l, v_l, ent_l = (float(x.detach()) for x in last)
        return {
            "pg_loss": pg_l,
            "v_loss": v_l,
            "entropy": ent_l,
            "approx_kl": kl_v,
            "clipfrac": float(clipfrac_sum) / max(steps, 1),
            "grad_norm": float(grad_norm),
            "updates": steps,
        }

    def _evaluate(self, step: int) -> dict[str, Any]:
        """Evaluate now; its time is kept out of steps per second."""
        t0 = time.perf_counter()
        returns = evaluate(
            self.agent,
            self.cfg,
            self.obs_norm,
            self.cfg.eval_episodes,
            seed=10_000 + self.cfg.seed,
        )
        row = {
            "global_step": step,
            "eval_return": float(np.mean(returns)),
            "eval_std": float(np.std(returns)),
            "episodes": len(returns),
        }
        self.evals.append(row)
        self.eval_seconds += time.perf_counter() - t0
        return row

    def checkpoint(self) -> dict[str, Any]:
        """Everything needed to act again; loadable with torch.load(weights_only=True)."""
        return {
            "model": self.agent.state_dict(),
            "obs_rms": self.obs_norm.rms.state(),
            "config": _jsonable(dataclasses.asdict(self.cfg)),
        }


def evaluate(
    agent: Agent,
    cfg: Config,
    obs_norm: ObsNormalizer,
    episodes: int,
    seed: int = 10_000,
    deterministic: bool = True,
) -> list[float]:
    """Returns of `episodes` evaluation episodes (one per sub-env, raw rewards,
    normalisation statistics frozen)."""
    envs = make_vec_env(cfg, num_envs=episodes)
    import gymnasium as gym

    box = isinstance(envs.single_action_space, gym.spaces.Box)
    raw, _ = envs.reset(seed=seed)
    total = np.zeros(episodes)
    running = np.ones(episodes, bool)
    while running.any():
        obs = torch.from_numpy(obs_norm(raw.reshape(episodes, -1), update=False))
        with torch.no_grad():
            action, _, _ = agent.act(obs, deterministic=deterministic)
        a = action.numpy()
        if box:
            a = np.clip(a, envs.single_action_space.low, envs.single_action_space.high)
        raw, r, te, tr, _ = envs.step(a)
        total += np.where(running, r, 0.0)
        running &= ~(te | tr)
    envs.close()
    return total.tolist()


def load_agent(run_dir: str | Path) -> tuple[Agent, Config, ObsNormalizer]:
    """The trained agent of a run folder, its config and its observation normaliser."""
    ckpt = torch.load(Path(run_dir) / "model.pt", weights_only=True)
    values = {
        k: v
        for k, v in ckpt["config"].items()
        if k in {f.name for f in dataclasses.fields(Config)}
    }
    cfg = Config(**values)
    import gymnasium as gym

    if cfg.env_kind == "atari":
        _register_atari()
    probe = gym.make(cfg.env_id, **make_env_kwargs(cfg))
    obs_dim = int(np.prod(probe.observation_space.shape))
    space = probe.action_space
    probe.close()
    continuous = isinstance(space, gym.spaces.Box)
    act_dim = int(np.prod(space.shape)) if continuous else int(space.n)
    agent = Agent(obs_dim, act_dim, continuous, cfg.hidden, cfg.layers, cfg.ortho_init)
    agent.load_state_dict(ckpt["model"])
    norm = ObsNormalizer(cfg, probe.observation_space.shape)
    norm.rms.load(ckpt["obs_rms"])
    return agent, cfg, norm


def render_episode(
    agent: Agent,
    cfg: Config,
    obs_norm: ObsNormalizer,
    max_steps: int = 300,
    seed: int = 0,
    width: int = 320,
    height: int = 240,
) -> list[np.ndarray]:
    """RGB frames of one deterministic episode (MuJoCo renders headless through
    MUJOCO_GL=egl, or osmesa where EGL is missing)."""
    import gymnasium as gym

    if cfg.env_kind == "mujoco":
        os.environ.setdefault("MUJOCO_GL", "egl")
    kwargs = make_env_kwargs(cfg, render_mode="rgb_array")
    if cfg.env_kind == "mujoco":
        kwargs.update(width=width, height=height)
    env = gym.make(cfg.env_id, **kwargs)
    raw, _ = env.reset(seed=seed)
    frames = [env.render()]
    box = isinstance(env.action_space, gym.spaces.Box)
    for _ in range(max_steps):
        obs = torch.from_numpy(obs_norm(np.asarray(raw).reshape(1, -1), update=False))
        with torch.no_grad():
            action, _, _ = agent.act(obs, deterministic=True)
        a = action.numpy()[0]
        if box:
            a = np.clip(a, env.action_space.low, env.action_space.high)
        raw, _, te, tr, _ = env.step(a)
        frames.append(env.render())
        if te or tr:
            break
    env.close()
    return frames


# -- run folder -------------------------------------------------------------------------
def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def _write_text(path: Path, text: str) -> None:
    write_atomic(path, text)


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


def run(
    cfg: Config, out: str | Path | None = None, progress: Any = None
) -> dict[str, Any]:
    """Train one run; with `out`, write the run folder (config.json, metrics.csv,
    evals.csv, episodes.csv, summary.json, model.pt).  The folder is built as
    `<out>.partial` and renamed when complete, so `<out>` is never half-written."""
    trainer = Trainer(cfg, progress=progress)
    summary = trainer.train()
    if out is not None:
        out = Path(out)
        partial = out.with_name(out.name + ".partial")
        if partial.exists():
            shutil.rmtree(partial)
        partial.mkdir(parents=True)
        _write_text(
            partial / "config.json",
            json.dumps(_jsonable(dataclasses.asdict(cfg)), indent=1),
        )
        _write_csv(partial / "metrics.csv", trainer.metrics)
        _write_csv(partial / "evals.csv", trainer.evals)
        _write_csv(
            partial / "episodes.csv",
            [
                {"global_step": s, "return": r, "length": n}
                for s, r, n in trainer.episodes
            ],
        )
        torch.save(trainer.checkpoint(), partial / "model.pt")
        _write_text(partial / "summary.json", json.dumps(summary, indent=1))
        if out.exists():
            shutil.rmtree(out)
        os.replace(partial, out)
    summary["metrics"] = trainer.metrics
    summary["evals"] = trainer.evals
    return summary


# -- command line -------------------------------------------------------------------------
def _parse_value(field_type: Any, text: str) -> Any:
    t = str(field_type)
    if "None" in t and text.lower() in ("none", "null"):
        return None
    if "bool" in t:
        if text.lower() in ("1", "true", "yes", "on"):
            return True
        if text.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"expected true or false, got {text!r}")
    if "int" in t and "float" not in t:
        return int(float(text)) if float(text).is_integer() else int(text)
    if "float" in t:
        return float(text)
    return text


def field_docs() -> dict[str, str]:
    """The docstring under each Config field, from the source."""
    from gmrl_lite.config import field_docs as docs_of

    return docs_of(Config)


def build_parser() -> argparse.ArgumentParser:
    docs = field_docs()
    p = argparse.ArgumentParser(
        prog="python -m gmrl_lite train",
        description="Train PPO (with or without gradient monitoring) on a Gymnasium env.",
    )
    p.add_argument(
        "env_id",
        help=f"Gymnasium id, e.g. {', '.join(COURSE_ENVS[:3])}, ALE/Solaris-v5",
    )
    p.add_argument("--method", default="wogm", help=f"one of {', '.join(METHODS)}")
    p.add_argument("--seed", default="1", help="integer seed")
    p.add_argument("--steps", default=None, help="total environment steps")
    p.add_argument(
        "--out",
        default=None,
        help="run folder to write (default: runs/<env>/<method>-s<seed>)",
    )
    p.add_argument(
        "--force", action="store_true", help="overwrite a finished run folder"
    )
    p.add_argument("--quiet", action="store_true", help="print only the summary")
    for f in dataclasses.fields(Config):
        if f.name in ("env_id", "method", "seed", "total_timesteps", "env_kind"):
            continue
        p.add_argument(
            f"--{f.name.replace('_', '-')}",
            dest=f.name,
            default=None,
            help=f"{docs.get(f.name, '')} [{f.default}]",
        )
    return p


def config_from_args(args: argparse.Namespace) -> Config:
    types = {f.name: f.type for f in dataclasses.fields(Config)}
    overrides: dict[str, Any] = {"env_id": args.env_id, "method": args.method}
    try:
        overrides["seed"] = int(args.seed)
    except ValueError:
        raise ValueError(f"seed must be an integer >= 0, got {args.seed!r}") from None
    if args.steps is not None:
        try:
            overrides["total_timesteps"] = int(float(args.steps))
        except ValueError:
            raise ValueError(
                f"steps must be an integer >= 1, got {args.steps!r}"
            ) from None
    for name, ftype in types.items():
        text = getattr(args, name, None)
        if text is None or name in overrides:
            continue
        try:
            overrides[name] = _parse_value(ftype, text)
        except ValueError as e:
            raise ValueError(f"--{name.replace('_', '-')}: {e}") from None
    return make_config(**overrides)


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite train ENV_ID ...`: train one run into a run folder."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        cfg = config_from_args(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = Path(
        args.out
        or Path("runs") / cfg.env_id.replace("/", "_") / f"{cfg.method}-s{cfg.seed}"
    )
    if (out / "summary.json").exists() and not args.force:
        print(
            f"error: {out} holds a finished run; pass --force to overwrite",
            file=sys.stderr,
        )
        return 2

    def progress(row: dict[str, Any]) -> None:
        if not args.quiet and (
            row["iteration"] % 10 == 0 or row["iteration"] == cfg.num_iterations
        ):
            print(
                f"step {row['global_step']:>9}  avg return {row['avg_return']:9.2f}  "
                f"sps {row['sps']:7.0f}"
                + (f"  λ {row['lam']:.3f}" if "lam" in row else ""),
                flush=True,
            )

    summary = run(cfg, out, progress=progress)
    keys = (
        "env_id",
        "method",
        "seed",
        "steps",
        "sps",
        "max_avg_return",
        "final_eval_return",
    )
    print(json.dumps({k: summary[k] for k in keys}))
    print(f"wrote {out}")
    return 0
