"""PPO with gradient monitoring in one file, after CleanRL's ``ppo.py`` and
``ppo_continuous_action.py`` (evaluation and run folders: `ppo_records`).

    python -m gmrl_lite train CartPole-v1 --method m-wgm --seed 1 --steps 100000

Gymnasium 1.x resets a sub-env on the step after its episode ended: that step
is no transition, so it is marked invalid and kept out of the advantage and
the loss.  GM replaces global clipping: wogm is Adam (GMAdam, bit for bit) and
`clip_grad_norm_`, M-/AM-WGM step without it (the paper); η counts rollouts.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import time
import tomllib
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
from gmrl_lite.optim import GMAdam
from gmrl_lite.ppo_records import (  # noqa: F401
    evaluate,
    load_agent,
    progress_bar,
    render_episode,
    save_run,
)

MUJOCO_ENVS = ("InvertedDoublePendulum-v5", "HalfCheetah-v5", "Ant-v5", "Humanoid-v5")
ATARI_GAMES = "BattleZone Frostbite Gopher Kangaroo TimePilot Zaxxon"
HARD_GAMES = "MontezumaRevenge Pitfall Skiing Solaris"
ATARI_ENVS = tuple(f"ALE/{g}-v5" for g in f"{ATARI_GAMES} {HARD_GAMES}".split())
"""The paper's ten Atari games: six random ones, then four hard-exploration ones."""
COURSE_ENVS = ("CartPole-v1", *MUJOCO_ENVS, *ATARI_ENVS)
PRESETS = tomllib.loads(Path(__file__).with_name("ppo_presets.toml").read_text())
"""The published hyperparameter sets, per name (the data: ppo_presets.toml)."""
AUTO_PRESETS: dict[str, str] = PRESETS.pop("auto")
"""preset="auto": the preset of an env whose entry point contains the key."""
PRESET_NAMES = ["auto", "none", *PRESETS]
CLIP_MODES = ["auto", "on", "off"]


@dataclasses.dataclass
class Config(config.GMConfig):
    """One PPO run: CleanRL's defaults (GM: GMConfig's); `make_config` adds a preset."""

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
    """divide rewards by the running std of the discounted return, reset at every episode end, as SB3's VecNormalize (Gymnasium's NormalizeReward resets it at terminations only)"""
    sign_reward: bool = False
    """train on sign(reward), Atari's reward clipping (reported returns stay raw)"""
    clip_actions: bool = True
    """clip continuous actions to the action space (log-probabilities: the sample's)"""
    hidden: int = 64
    """units per hidden layer of the actor and of the critic"""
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
    """global gradient-norm clipping: auto (on for WOGM, off for GM, as the paper), on, off"""
    max_grad_norm: float = 0.5
    """global gradient-norm threshold when global clipping is on"""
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
        config.check_fields(
            self,
            {
                "an integer >= 1": "total_timesteps num_envs num_steps update_epochs"
                " minibatch_size hidden eval_episodes frameskip",
                "an integer >= 0": "eval_every eta_start seed",
                "a finite number > 0": "learning_rate clip_coef max_grad_norm clip_obs"
                " obs_scale adam_eps",
                "a number in [0, 1]": "gamma gae_lambda repeat_action_probability",
                "a finite number >= 0": "ent_coef vf_coef",
                "an integer >= 1 or None": "max_episode_steps",
            },
            preset=(self.preset in PRESET_NAMES, f"one of {PRESET_NAMES}"),
            global_clip=(self.global_clip in CLIP_MODES, f"one of {CLIP_MODES}"),
        )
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
        """global gradient-norm clipping, as it applies (auto: WOGM only)"""
        auto = self.global_clip == "auto"
        return self.method == "wogm" if auto else self.global_clip == "on"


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
    sets, method = PRESETS.get(preset, {}), overrides.get("method", Config.method)
    chosen = sets.get("wogm" if method == "wogm" else "gm", {})
    return Config(**{**sets.get("all", {}), **chosen, **overrides, "preset": preset})


class RMS(RunningMeanStd):
    """Gymnasium's running mean and variance (float64), faster for one row."""

    def update(self, x: np.ndarray) -> None:
        if len(x) != 1:
            return super().update(x)
        return self.update_from_moments(x[0], 0.0, 1)


def make_envs(
    cfg: Config, num_envs: int, obs_rms: RunningMeanStd | None = None, **kwargs: Any
) -> tuple[VectorEnv, RunningMeanStd | None]:
    """The run's vector env (next-step autoreset; CartPole: the numpy one):
    actions clipped, observations float32 × obs_scale, with norm_obs
    normalised and clipped.  Also its statistics: new ones that it updates, or
    `obs_rms`, frozen (evaluation)."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless MuJoCo, set before its import
    if cfg.env_id.startswith("ALE/"):  # the RAM, frame skip and sticky actions
        kwargs.update(
            obs_type="ram",
            frameskip=cfg.frameskip,
            repeat_action_probability=cfg.repeat_action_probability,
        )
    if cfg.max_episode_steps is not None:
        kwargs["max_episode_steps"] = cfg.max_episode_steps
    if cfg.env_id.startswith("CartPole"):
        envs = gym.make_vec(cfg.env_id, num_envs, "vector_entry_point", **kwargs)
    else:
        reset = {"autoreset_mode": AutoresetMode.NEXT_STEP}
        envs = gym.make_vec(cfg.env_id, num_envs, "sync", vector_kwargs=reset, **kwargs)
    if envs.metadata.get("autoreset_mode") != AutoresetMode.NEXT_STEP:
        raise ValueError(f"{cfg.env_id}'s vector env must autoreset on the next step")
    envs = wrappers.RecordEpisodeStatistics(envs)  # info["episode"]: return, length
    unbounded = lambda space: gym.spaces.Box(-np.inf, np.inf, space.shape)  # noqa: E731
    act = envs.single_action_space
    if isinstance(act, gym.spaces.Box) and cfg.clip_actions:  # batched: not ClipAction
        clip = lambda a: np.clip(a, act.low, act.high)  # noqa: E731
        envs = wrappers.TransformAction(envs, clip, single_action_space=unbounded(act))
    space, scale = envs.single_observation_space, np.float32(cfg.obs_scale)
    if space.dtype != np.float32 or scale != 1:
        to_float, box = lambda o: o.astype(np.float32) * scale, unbounded(space)
        envs = wrappers.TransformObservation(
            envs, to_float, single_observation_space=box
        )
    if cfg.norm_obs:
        envs = wrappers.NormalizeObservation(envs)
        envs.update_running_mean = obs_rms is None
        envs.obs_rms = obs_rms = obs_rms or RMS(shape=space.shape)  # float64
        envs = wrappers.TransformObservation(
            envs, lambda o: np.clip(o, -cfg.clip_obs, cfg.clip_obs)
        )
    return envs, obs_rms


class MLP(nn.Sequential):
    """Linear layers with tanh between, all made, then initialised (orthogonal:
    gain √2, the head `head_gain`); one call runs them all."""

    def __init__(self, sizes: list[int], head_gain: float) -> None:
        linears = [nn.Linear(a, b) for a, b in itertools.pairwise(sizes)]
        super().__init__(*[m for lin in linears for m in (lin, nn.Tanh())][:-1])
        self.linears = linears
        for lin in linears:
            gain = head_gain if lin is linears[-1] else 2**0.5
            nn.init.orthogonal_(lin.weight, gain)
            nn.init.zeros_(lin.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for m in self.linears[:-1]:
            x = torch.tanh(F.linear(x, m.weight, m.bias))
        return F.linear(x, self.linears[-1].weight, self.linears[-1].bias)


class Agent(nn.Module):
    """Separate actor and critic MLPs of two tanh layers of `hidden` units (as
    CleanRL's: orthogonal init, gain √2, policy head 0.01, value head 1); a
    Categorical or diagonal Gaussian policy (log σ starts at `log_std_init`)."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        continuous: bool,
        hidden: int = 64,
        log_std_init: float = 0.0,
    ) -> None:
        super().__init__()
        self.continuous, body = continuous, [obs_dim, hidden, hidden]
        self.critic = MLP([*body, 1], 1.0)
        self.actor = MLP([*body, act_dim], 0.01)
        if continuous:
            self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def get_dist(self, x: torch.Tensor) -> Distribution:
        """The policy at observations `x`."""
        if not self.continuous:
            return Categorical(logits=self.actor(x), validate_args=False)
        normal = Normal(self.actor(x), self.log_std.exp(), validate_args=False)
        return Independent(normal, 1, validate_args=False)

    def get_action_and_value(
        self, x: torch.Tensor, action: torch.Tensor | None = None, greedy: bool = False
    ) -> tuple[torch.Tensor, ...]:
        """(action, log-probability, entropy, value); a sampled (greedy: the
        likeliest) action unless one is given."""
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
    return Agent(obs_dim, act_dim, isinstance(space, box), cfg.hidden)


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
    """GAE of a (T, N) rollout with next-step autoreset: (advantages, returns).
    Step t bootstraps from V(obs stored at t+1): an ended episode's final obs,
    kept for a truncation, cut by `terminated`.  The recursion stops at every
    end; invalid (reset) steps get advantage 0 and pass nothing on."""
    adv, last = np.zeros_like(rewards), np.zeros_like(next_value)
    for t in range(len(rewards) - 1, -1, -1):
        nv = next_value if t == len(rewards) - 1 else values[t + 1]
        delta = rewards[t] + gamma * nv * (1.0 - terminated[t]) - values[t]
        last = adv[t] = (delta + gamma * lam * (1.0 - done[t]) * last) * valid[t]
    return adv, adv + values


class Trainer:
    """One PPO run: `train()` returns its summary and fills `metrics` (a row
    per iteration), `evals`, `episodes` (step, return, length), `last_rollout`."""

    def __init__(self, cfg: Config, progress: Callable[[dict], Any] | None = None):
        self.cfg, self.progress, self.eval_seconds = cfg, progress, 0.0
        torch.set_num_threads(1)  # small networks gain nothing from more threads
        torch.manual_seed(cfg.seed)
        self.envs, self.obs_rms = make_envs(cfg, cfg.num_envs)
        self.agent = make_agent(cfg, self.envs)
        params = list(self.agent.named_parameters())
        self.optimizer = GMAdam(params, **cfg.optimizer_kwargs())
        self.metrics, self.evals = [], []  # dicts: a row per iteration, per evaluation
        self.episodes: list[tuple[int, float, int]] = []  # (step, return, length)
        self.last_rollout: dict[str, np.ndarray] = {}

    def train(self) -> dict[str, Any]:
        """Rollout, advantage, update, logging, `num_iterations` times; evaluate."""
        cfg, envs, agent, opt = self.cfg, self.envs, self.agent, self.optimizer
        T, N, params = cfg.num_steps, cfg.num_envs, list(agent.parameters())
        obs = torch.zeros((T, N, *envs.single_observation_space.shape))
        actions = torch.zeros((T, N, *envs.single_action_space.shape))
        logps, values = torch.zeros((T, N)), torch.zeros((T, N))
        rew, term, done, valid = (np.zeros((T, N), np.float32) for _ in range(4))
        next_obs = torch.from_numpy(envs.reset(seed=cfg.seed)[0])
        next_valid, ret, ret_rms = np.ones(N, bool), np.zeros(N), RMS(shape=())
        best, step = -math.inf, 0
        start, next_eval = time.perf_counter(), cfg.eval_every
        mean = lambda x: float(np.mean(x)) if x else math.nan  # noqa: E731
        for iteration in range(1, cfg.num_iterations + 1):
            frac = 1.0 - (iteration - 1) / cfg.num_iterations
            lr = cfg.learning_rate * (frac if cfg.anneal_lr else 1.0)
            opt.param_groups[0]["lr"] = lr
            clip = cfg.clip_coef * (frac if cfg.anneal_clip else 1.0)
            raw_reward, finished = 0.0, []
            for t in range(T):  # -- rollout
                obs[t], valid[t] = next_obs, next_valid
                with torch.inference_mode():
                    dist = agent.get_dist(next_obs)
                    values[t] = agent.get_value(next_obs)
                    actions[t] = action = dist.sample()
                    logps[t] = dist.log_prob(action)
                o, r, te, tr, info = envs.step(action.numpy())
                d, r = te | tr, np.asarray(r, np.float64)
                raw_reward += float(r[next_valid].sum())
                ended, at = info.get("episode"), step + (t + 1) * N
                for i in np.flatnonzero(d):  # RecordEpisodeStatistics' return, length
                    finished.append(float(ended["r"][i]))
                    self.episodes.append((at, finished[-1], int(ended["l"][i])))
                r = np.sign(r) if cfg.sign_reward else r
                if cfg.norm_reward:  # as SB3's VecNormalize, without the reset steps
                    ret = np.where(next_valid, ret * cfg.gamma + r, 0.0)
                    if next_valid.any():
                        ret_rms.update(ret[next_valid])
                    ret[d] = 0.0
                    r = r / np.sqrt(ret_rms.var + 1e-8)
                    r = np.clip(r, -10.0, 10.0)  # SB3's clip_reward
                rew[t], term[t], done[t], next_valid = r, te, d, ~d
                next_obs = torch.from_numpy(o)
            step += T * N
            with torch.no_grad():  # -- advantage
                next_value = agent.get_value(next_obs).numpy()
            lam = cfg.gae_lambda if cfg.gae else 1.0
            adv, ret_ = compute_gae(
                rew, values.numpy(), next_value, term, done, valid, cfg.gamma, lam
            )
            self.last_rollout = dict(valid=valid, done=done, adv=adv, ret=ret_)
            idx = np.flatnonzero(valid.reshape(-1))
            batch = [x.flatten(0, 1)[idx] for x in (obs, actions, logps, values)]
            batch += [torch.from_numpy(x.reshape(-1)[idx]) for x in (adv, ret_)]
            clipfracs, grad_norm, updates = torch.zeros(()), torch.zeros(()), 0
            for _epoch in range(cfg.update_epochs):  # -- update
                perm, kl_sum, kl_n = torch.randperm(len(idx)), torch.zeros(()), 0
                minibatches = [x[perm].split(cfg.minibatch_size) for x in batch]
                for minibatch in zip(*minibatches, strict=True):
                    b_obs, b_act, b_logp, b_val, b_adv, b_ret = minibatch
                    dist, value = agent.get_dist(b_obs), agent.get_value(b_obs)
                    log_ratio = dist.log_prob(b_act) - b_logp
                    ratio = log_ratio.exp()
                    if cfg.norm_adv and len(b_adv) > 1:
                        b_adv = (b_adv - b_adv.mean()) / (b_adv.std() + 1e-8)
                    pg_loss = -b_adv * ratio
                    if cfg.clip_surrogate:
                        clipped = -b_adv * ratio.clamp(1 - clip, 1 + clip)
                        pg_loss = torch.max(pg_loss, clipped)
                    v_loss = (value - b_ret).square()
                    if cfg.clip_vloss:
                        v_clipped = b_val + (value - b_val).clamp(-clip, clip)
                        v_loss = torch.max(v_loss, (v_clipped - b_ret).square())
                    pg_loss, v_loss = pg_loss.mean(), v_loss.mean()
                    entropy = dist.entropy().mean() if cfg.ent_coef else 0.0
                    loss = pg_loss - cfg.ent_coef * entropy + cfg.vf_coef * v_loss
                    opt.zero_grad(set_to_none=True)
                    loss.backward()
                    if cfg.uses_global_clip:
                        grad_norm = nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                    opt.step()
                    with torch.no_grad():
                        kl_sum += ((ratio - 1) - log_ratio).mean()
                        clipfracs += ((ratio - 1).abs() > clip).float().mean()
                    kl_n, updates = kl_n + 1, updates + 1
            kl = float(kl_sum) / max(kl_n, 1)  # the last epoch's
            n = max(len(idx), 1)
            opt.end_iteration(mean_reward=raw_reward / n, steps=n)
            window = [e[1] for e in self.episodes[-100:]]  # -- logging: the paper's
            best = max(best, float(np.mean(window))) if window else best
            seconds = time.perf_counter() - start - self.eval_seconds
            self.metrics.append(
                {
                    "iteration": iteration,
                    "global_step": step,
                    "time": seconds,
                    "sps": step / seconds,
                    "episodes": len(finished),
                    "episode_return": mean(finished),
                    "avg_return": mean(window),
                    "mean_reward": raw_reward / n,
                    "valid_fraction": len(idx) / (T * N),
                    "lr": lr,
                    "clip_coef": clip,
                    "pg_loss": pg_loss.item(),
                    "v_loss": v_loss.item(),
                    "entropy": dist.entropy().mean().item(),
                    "approx_kl": kl,
                    "clipfrac": float(clipfracs) / max(updates, 1),
                    "grad_norm": float(grad_norm),
                    "updates": updates,
                }
            )
            if cfg.method != "wogm":  # λ, the shares of M_ζ (by size), Σ|update|
                m, row = opt.measurements(), self.metrics[-1]
                row["lam"] = m["lam"]
                size = sum(la["numel"] for la in m["layers"])
                for k in ("active_momentum", "mean_momentum"):
                    row[k] = sum(la[k] * la["numel"] for la in m["layers"]) / size
                row["update_abs_sum"] = m["update_abs_sum"]
            if cfg.eval_every and step >= next_eval:
                self.evaluate(step)
                next_eval += cfg.eval_every * (1 + (step - next_eval) // cfg.eval_every)
            if self.progress is not None:
                self.progress(self.metrics[-1])
        train_seconds = time.perf_counter() - start - self.eval_seconds
        final = self.evaluate(step)
        envs.close()
        names = {k: getattr(cfg, k) for k in ("env_id", "method", "seed", "preset")}
        return {
            **names,
            "steps": step,
            "iterations": cfg.num_iterations,
            "wall_seconds": time.perf_counter() - start,
            "train_seconds": train_seconds,
            "sps": step / train_seconds,
            "max_avg_return": best if self.episodes else None,
            "final_avg_return": float(np.mean(window)) if window else None,
            "final_eval_return": final["eval_return"],
            "final_eval_std": final["eval_std"],
            "best_eval_return": max(e["eval_return"] for e in self.evals),
            "training_episodes": len(self.episodes),
            "final_lam": opt.run_state()["lam"],
        }

    def evaluate(self, step: int) -> dict[str, Any]:
        """Evaluate now, into `evals` (its time is kept out of steps per second)."""
        t0, cfg = time.perf_counter(), self.cfg
        seed = 10_000 + cfg.seed  # other episodes than training's
        r = evaluate(self.agent, cfg, self.obs_rms, cfg.eval_episodes, seed)
        row = {"global_step": step, "eval_return": float(np.mean(r))}
        self.evals.append({**row, "eval_std": float(np.std(r)), "episodes": len(r)})
        self.eval_seconds += time.perf_counter() - t0
        return self.evals[-1]


def run(
    cfg: Config,
    out: str | Path | None = None,
    progress: bool | Callable[[dict], Any] | None = None,
) -> dict[str, Any]:
    """Train one run; with `out`, write its run folder (`ppo_records`).  The
    summary is returned with the iterations' `metrics` and the `evals`.
    `progress`: a callable called with each iteration's row, or True for a
    tqdm bar over the iterations."""
    if progress is True:
        progress = progress_bar(cfg)
    trainer = Trainer(cfg, progress=progress or None)
    summary = trainer.train()
    if out is not None:
        save_run(trainer, summary, out)
    return {**summary, "metrics": trainer.metrics, "evals": trainer.evals}


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite train ENV_ID ...`: train one run into a run folder."""
    parser = argparse.ArgumentParser(
        "python -m gmrl_lite train", description="Train PPO, with or without GM."
    )
    parser.add_argument("env_id", help=f"a Gymnasium id such as {COURSE_ENVS[1]}")
    config.add_arguments(parser, Config, skip=("env_id",), unset=True)  # else: preset's
    add = parser.add_argument
    add("--steps", dest="total_timesteps", type=int, default=argparse.SUPPRESS)
    add("--out", type=Path, help="run folder (default: runs/<env>/<method>-s<seed>)")
    add("--force", action="store_true", help="overwrite a finished run folder")
    add("--quiet", action="store_true", help="no progress bar, only the summary")
    args, fields = parser.parse_args(argv), [f.name for f in dataclasses.fields(Config)]
    try:
        cfg = make_config(**{k: v for k, v in vars(args).items() if k in fields})
    except ValueError as err:
        parser.error(str(err))
    name = f"{cfg.method}-s{cfg.seed}"
    out = args.out or Path("runs", cfg.env_id.replace("/", "_"), name)
    if (out / "summary.json").exists() and not args.force:
        parser.error(f"{out} holds a finished run; pass --force to overwrite it")

    summary = run(cfg, out, progress=not args.quiet)
    keys = "env_id method seed steps sps max_avg_return final_eval_return".split()
    print(json.dumps({k: summary[k] for k in keys}), f"wrote {out}", sep="\n")
    return 0
