"""Two-robot A2C with gradient monitoring on the robot cell (SPEC §2, §3).

Two independent learners that communicate through the shared state, as in
the paper: each robot has its own actor-critic network (a shared body, 2×10
Sigmoid, with an actor head and a critic head, 2×10 ReLU each) and its own
optimizer (`GMAdam` with the chosen method); both see the same 29-number
observation and act at once.  n-step (10) advantage actor-critic, γ = 0.99.

Reading order: `A2CConfig`, `ActorCritic`, `Trainer.rollout` (collect n
steps), `Trainer.update` (the A2C loss and the GM step), `train` (training,
then testing with the trained policy), `run` (a run folder on disk), `main`
(`python -m gmrl_lite train robot-cell ...`).

Decisions the paper leaves open, made here:
- The actions are sampled from the softmax policy; the forward pass that
  picks them runs in numpy on views of the torch weights (the same numbers,
  without torch's per-call overhead at every step); the update recomputes it
  in torch.
- Gymnasium 1.x next-step autoreset: the step after an episode ends only
  resets that cell; its transition is masked out of the loss, and the
  returns never cross it.  The 1000-step cut is a truncation: its return is
  bootstrapped from V(final state).
- η counts training episodes; each robot's optimizer hears of every episode
  with that robot's mean reward per step and the episode length (its AM-WGM
  window is a mean per step); success = both targets reached.
- F-WGM and U-WGM start at the first successful episode (`eta_start=None`
  resolves to "first_success", the paper's suggestion), AM-WGM at episode
  1500, all repeating every 1000 episodes (the paper's AM-WGM table).
- An entropy bonus of 0.01 and a value-loss weight of 0.5 (A2C's usual
  values; the paper does not give them); no gradient clipping.

Three defaults were chosen from evidence, because with the obvious ones the
learners never finished the order (they converged to delivering one work
piece type, 20 pieces and a reward of about 770, in every configuration
tried): rewards are scaled by 0.01 for learning (returns of thousands made
the critic's loss swamp the shared body); training episodes start at random
progress of the order (`train_start="random"`, exploring starts, so the
robots practise every stage of it; testing always starts empty, as in the
paper); and 16 cells are stepped together (`num_envs=16`; one 5000-episode
run then takes about a minute on one core; `num_envs=1` is the paper's
single cell).  With them, M-WGM's learners reach 96 % training success by
episode 3000 and 99 % test success (`python -m gmrl_lite bench a2c` and the
study in data/robot_cell/ give the figures).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from scipy.special import expit
from torch import nn

import gmrl_lite
from gmrl_lite.config import (
    add_arguments,
    from_arguments,
    write_atomic,
    write_json,
    write_table,
)
from gmrl_lite.envs.robot_cell import N_ACTIONS, N_OBS
from gmrl_lite.envs.robot_cell_vector import RobotCellVectorEnv
from gmrl_lite.optim import METHODS, GMAdam

ROBOTS = ("scara", "six_axis")
PAPER_LR = {"wogm": 1e-3, "f-wgm": 2e-3, "u-wgm": 2e-3, "m-wgm": 2e-3, "am-wgm": 2e-3}
PAPER_ETA_START = {"f-wgm": "first_success", "u-wgm": "first_success", "am-wgm": 1500}


@dataclass
class A2CConfig:
    """One two-robot A2C run on the robot cell."""

    method: str = "wogm"
    """gradient monitoring: wogm, f-wgm, u-wgm, m-wgm or am-wgm"""
    seed: int = 0
    """seeds the networks' initialisation and the action sampling"""
    episodes: int = 5000
    """training episodes (the paper: 5000)"""
    test_episodes: int = 4000
    """episodes with the trained policy after training, without learning (the paper: 4000)"""
    num_envs: int = 16
    """cells stepped together while training (1: the paper's single cell; more: faster, each update sees more cells)"""
    test_num_envs: int = 64
    """cells stepped together while testing (no learning, so only speed changes)"""
    n_steps: int = 10
    """steps per cell between updates: the n of n-step returns (the paper's batch size 10)"""
    gamma: float = 0.99
    """discount factor"""
    lr: float | None = None
    """Adam learning rate; None: the paper's, 1e-3 for WOGM and 2e-3 for GM"""
    body: tuple[int, ...] = (10, 10)
    """hidden sizes of the shared body, Sigmoid (the paper: 2×10; robustness study 3×20)"""
    head: tuple[int, ...] = (10, 10)
    """hidden sizes of the actor and of the critic head, ReLU (the paper: 2×10)"""
    lam: float = 0.5
    """λ, the learning factor of the mask threshold"""
    zeta: float = 0.999
    """ζ, the masking momentum of M-WGM and AM-WGM"""
    alpha: float = 0.001
    """α, AM-WGM's change of λ"""
    eta_start: int | str | None = None
    """first schedule point in episodes, or first_success; None: 1500 AM-WGM, first_success F-/U-WGM"""
    eta_repeat: int = 1000
    """episodes between schedule points"""
    mask_init: float = 1.0
    """initial value of the momentum matrix M_ζ"""
    rule: str = "improvement"
    """AM-WGM rule for λ: improvement (sign-safe) or paper (the pseudo-code)"""
    placement: str = "update"
    """what the mask multiplies: update (Adam's u, the paper) or grad"""
    reward_scale: float = 0.01
    """rewards are multiplied by this for learning (the records keep the cell's rewards)"""
    explore: float = 0.0
    """while training, each robot acts uniformly at random with this probability (a floor under every action's probability)"""
    value_coef: float = 0.5
    """weight of the critic's loss"""
    entropy_coef: float = 0.01
    """weight of the entropy bonus"""
    step_reward: float = -0.1
    """reward of each step (the paper's prose -0.1; its table -1)"""
    shared_reward: bool = True
    """both robots get the team reward (False: each its own deliveries)"""
    finite_order: bool = False
    """the input buffers hold the work order (20 + 20), so no surplus piece is ever loaded"""
    split_loading: bool = False
    """the SCARA loads only WP1 and the 6-axis only WP2 (default: both robots reach both buffers)"""
    train_start: str = "random"
    """training episodes start empty, or at random progress of the order (exploring starts); testing always starts empty"""
    test_greedy: bool = False
    """test with the most probable action instead of sampling"""
    layer_stats_every: int = 10
    """record the per-layer GM measurements every this many updates"""
    checkpoint_every: int = 1000
    """write a resumable checkpoint every this many training episodes (0: never)"""

    def __post_init__(self) -> None:
        def bad(name: str, allowed: str) -> None:
            raise ValueError(f"{name} must be {allowed}, got {getattr(self, name)!r}")

        if self.method not in METHODS:
            bad("method", f"one of {METHODS}")
        for name in (
            "episodes",
            "num_envs",
            "test_num_envs",
            "n_steps",
            "eta_repeat",
            "layer_stats_every",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                bad(name, "an integer >= 1")
        for name in ("test_episodes", "checkpoint_every", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                bad(name, "an integer >= 0")
        if not 0 <= self.gamma <= 1:
            bad("gamma", "in [0, 1]")
        if self.lr is not None and not self.lr > 0:
            bad("lr", "a number > 0 or None")
        for name in ("body", "head"):
            sizes = getattr(self, name)
            if not sizes or not all(isinstance(n, int) and n >= 1 for n in sizes):
                bad(name, "a non-empty tuple of layer sizes >= 1")
        self.body, self.head = tuple(self.body), tuple(self.head)
        if self.train_start not in ("empty", "random"):
            bad("train_start", "'empty' or 'random'")
        if not 0 <= self.explore < 1:
            bad("explore", "in [0, 1)")
        if not self.reward_scale > 0:
            bad("reward_scale", "a number > 0")
        if self.value_coef < 0 or self.entropy_coef < 0:
            raise ValueError("value_coef and entropy_coef must be >= 0")

    def optimizer_kwargs(self) -> dict[str, Any]:
        """GMAdam's arguments, with the paper's per-method defaults filled in."""
        eta_start = self.eta_start
        if eta_start is None:
            eta_start = PAPER_ETA_START.get(self.method, 0)
        return dict(
            lr=self.lr if self.lr is not None else PAPER_LR[self.method],
            method=self.method,
            lam=self.lam,
            zeta=self.zeta,
            alpha=self.alpha,
            eta_start=eta_start,
            eta_repeat=self.eta_repeat,
            mask_init=self.mask_init,
            rule=self.rule,
            placement=self.placement,
        )


class ActorCritic(nn.Module):
    """A shared Sigmoid body with a ReLU actor head (10 logits) and a ReLU
    critic head (one value)."""

    def __init__(
        self, body: tuple[int, ...] = (10, 10), head: tuple[int, ...] = (10, 10)
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = N_OBS
        for n in body:
            layers += [nn.Linear(width, n), nn.Sigmoid()]
            width = n

        def make_head(out: int) -> nn.Sequential:
            parts: list[nn.Module] = []
            w = width
            for n in head:
                parts += [nn.Linear(w, n), nn.ReLU()]
                w = n
            return nn.Sequential(*parts, nn.Linear(w, out))

        self.body = nn.Sequential(*layers)
        self.actor = make_head(N_ACTIONS)
        self.critic = make_head(1)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.body(obs)
        return self.actor(h), self.critic(h).squeeze(-1)


class NumpyActor:
    """The actor's forward pass in numpy, on views of the network's weights
    (they follow every in-place optimizer step): fast action selection."""

    def __init__(self, net: ActorCritic) -> None:
        def linears(
            seq: nn.Sequential, act: str
        ) -> list[tuple[np.ndarray, np.ndarray, str]]:
            mods = [m for m in seq if isinstance(m, nn.Linear)]
            return [
                (
                    m.weight.detach().numpy(),
                    m.bias.detach().numpy(),
                    act if i < len(mods) - 1 or seq is net.body else "",
                )
                for i, m in enumerate(mods)
            ]

        self.layers = linears(net.body, "sigmoid") + linears(net.actor, "relu")

    def logits(self, obs: np.ndarray) -> np.ndarray:
        h = obs
        for w, b, act in self.layers:
            h = h @ w.T + b
            if act == "sigmoid":
                h = expit(h)
            elif act == "relu":
                np.maximum(h, 0, out=h)
        return h


def nstep_returns(
    rewards: np.ndarray,
    values: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    gamma: float,
) -> np.ndarray:
    """n-step returns (T, N) of a rollout, bootstrapped by the critic.

    `values` (T+1, N) are V(obs_t); obs_{t+1} is what step t returned, so a
    truncated step bootstraps from V(its final state) and a terminated one
    from nothing; neither reaches past the end of its episode.  The step
    after an episode end (a reset step) gets a return too, but is masked out
    of the loss.
    """
    T = rewards.shape[0]
    returns = np.empty(rewards.shape, np.float32)
    following = values[T]
    for t in range(T - 1, -1, -1):
        boot = np.where(truncated[t], values[t + 1], following)
        returns[t] = rewards[t] + gamma * np.where(terminated[t], 0.0, boot)
        following = returns[t]
    return returns


class Trainer:
    """The state of one run (networks, optimizers, cells, random streams,
    records), advanced one rollout-and-update at a time."""

    def __init__(self, config: A2CConfig) -> None:
        self.config = c = config
        torch.manual_seed(c.seed)
        self.nets = [ActorCritic(c.body, c.head) for _ in ROBOTS]
        self.opts = [
            GMAdam(net.named_parameters(), **c.optimizer_kwargs()) for net in self.nets
        ]
        self.actors = [NumpyActor(net) for net in self.nets]
        self.rng = np.random.default_rng(c.seed)
        self.env = self._make_env(c.num_envs, c.train_start)
        self.target = self.env.tables.target
        self.obs, _ = self.env.reset(seed=c.seed)
        self.prev_done = np.zeros(c.num_envs, bool)
        self.ep_reward = np.zeros((c.num_envs, 2), np.float64)
        self.ep_start = self._counts(
            self.obs
        )  # pieces delivered when each episode began
        self.episodes_done = 0
        self.updates = 0
        self.episodes: dict[str, list] = {k: [] for k in EPISODE_COLUMNS}
        self.update_abs: list[torch.Tensor] = []  # per update: (2,) Σ|M∘u| per robot
        self.update_episode: list[int] = []  # per update: training episodes done
        self.layer_rows: list[tuple[int, int, int, dict[str, torch.Tensor]]] = []
        self.layer_names = [[n for n, _ in net.named_parameters()] for net in self.nets]

    def _make_env(self, n: int, start: str = "empty") -> RobotCellVectorEnv:
        c = self.config
        return RobotCellVectorEnv(
            n,
            step_reward=c.step_reward,
            shared_reward=c.shared_reward,
            finite_order=c.finite_order,
            split_loading=c.split_loading,
            start=start,
        )

    # -- acting -------------------------------------------------------------
    def act(
        self,
        obs: np.ndarray,
        rng: np.random.Generator,
        greedy: bool = False,
        explore: float = 0.0,
    ) -> np.ndarray:
        """Joint actions (N, 2): each robot samples from its policy, the softmax
        mixed with `explore` of the uniform distribution."""
        n = obs.shape[0]
        actions = np.empty((n, len(ROBOTS)), np.int64)
        for i, actor in enumerate(self.actors):
            logits = actor.logits(obs)
            if not greedy:  # Gumbel-max: argmax(logits + G) ~ softmax(logits)
                logits = logits - np.log(-np.log(rng.random(logits.shape)))
            actions[:, i] = logits.argmax(axis=1)
            if explore > 0:
                uniform = rng.random(n) < explore
                actions[uniform, i] = rng.integers(0, N_ACTIONS, int(uniform.sum()))
        return actions

    def _counts(self, obs: np.ndarray) -> np.ndarray:
        """Pieces (WP1, WP2) delivered, read off the observations' fractions."""
        return np.rint(obs[:, 27:29] * self.target).astype(np.int64)

    def _record_episode(
        self,
        phase: str,
        index: int,
        reward: np.ndarray,
        info: dict,
        j: int,
        start: np.ndarray,
    ) -> None:
        rec = self.episodes
        rec["start_wp1"].append(int(start[0]))
        rec["start_wp2"].append(int(start[1]))
        delivered = info["delivered"][j]
        steps = int(info["steps"][j])
        rec["phase"].append(phase)
        rec["episode"].append(index)
        rec["steps"].append(steps)
        rec["reward_scara"].append(float(reward[0]))
        rec["reward_six_axis"].append(float(reward[1]))
        rec["wp1"].append(int(delivered[0]))
        rec["wp2"].append(int(delivered[1]))
        rec["wp_scara"].append(int(info["delivered_by_robot"][j][0]))
        rec["wp_six_axis"].append(int(info["delivered_by_robot"][j][1]))
        rec["locked"].append(bool(info["locked"][j]))
        rec["success"].append(
            bool(delivered[0] >= self.target and delivered[1] >= self.target)
        )
        rec["lam_scara"].append(self.opts[0].run_state()["lam"])
        rec["lam_six_axis"].append(self.opts[1].run_state()["lam"])

    # -- training ------------------------------------------------------------
    def rollout(self) -> dict[str, np.ndarray]:
        """Step every cell n times (fewer if the last training episode ends)."""
        c = self.config
        n, T = c.num_envs, c.n_steps
        obs = np.empty((T + 1, n, N_OBS), np.float32)
        actions = np.empty((T, n, 2), np.int64)
        rewards = np.empty((T, n, 2), np.float32)
        terminated = np.empty((T, n), bool)
        truncated = np.empty((T, n), bool)
        valid = np.empty((T, n), bool)
        t = 0
        while t < T:
            obs[t] = self.obs
            actions[t] = self.act(self.obs, self.rng, explore=c.explore)
            self.obs, _, term, trunc, info = self.env.step(actions[t])
            rewards[t] = info["reward_per_robot"]
            terminated[t], truncated[t] = term, trunc
            valid[t] = ~self.prev_done  # a reset step is not a transition
            self.ep_reward += rewards[t]
            done = term | trunc
            t += 1
            for j in np.flatnonzero(done):
                if self.episodes_done < c.episodes:
                    self.episodes_done += 1
                    self._record_episode(
                        "train",
                        self.episodes_done,
                        self.ep_reward[j],
                        info,
                        j,
                        self.ep_start[j],
                    )
                    steps = int(info["steps"][j])
                    success = self.episodes["success"][-1]
                    for i, opt in enumerate(self.opts):
                        opt.end_iteration(
                            mean_reward=self.ep_reward[j, i] / steps,
                            success=success,
                            steps=steps,
                        )
                self.ep_reward[j] = 0.0
            reset_now = self.prev_done  # these cells just began a new episode
            if reset_now.any():
                self.ep_start[reset_now] = self._counts(self.obs[reset_now])
            self.prev_done = done
            if self.episodes_done >= c.episodes:
                break
        obs[t] = self.obs
        return dict(
            obs=obs[: t + 1],
            actions=actions[:t],
            rewards=rewards[:t],
            terminated=terminated[:t],
            truncated=truncated[:t],
            valid=valid[:t],
        )

    def update(self, batch: dict[str, np.ndarray]) -> None:
        """One A2C step per robot on the batch: n-step returns bootstrapped by
        the critic, policy-gradient + value + entropy loss, then the GM step."""
        c = self.config
        T, n = batch["actions"].shape[:2]
        valid = torch.from_numpy(batch["valid"]).float()
        count = valid.sum()
        if count == 0:
            return
        weight = valid / count
        obs = torch.from_numpy(batch["obs"].reshape(-1, N_OBS))
        for i, (net, opt) in enumerate(zip(self.nets, self.opts, strict=True)):
            logits, values = net(obs)
            values = values.view(T + 1, n)
            returns = nstep_returns(
                batch["rewards"][:, :, i] * c.reward_scale,
                values.detach().numpy(),
                batch["terminated"],
                batch["truncated"],
                c.gamma,
            )
            ret = torch.from_numpy(returns)
            logp_all = torch.log_softmax(logits[: T * n].view(T, n, N_ACTIONS), dim=-1)
            if c.explore > 0:  # the policy that acted: (1 − ε)·softmax + ε·uniform
                logp_all = torch.log(
                    (1 - c.explore) * logp_all.exp() + c.explore / N_ACTIONS
                )
            act = torch.from_numpy(batch["actions"][:, :, i]).unsqueeze(-1)
            logp = logp_all.gather(-1, act).squeeze(-1)
            entropy = -(logp_all.exp() * logp_all).sum(-1)
            advantage = ret - values[:T]
            policy_loss = -(logp * advantage.detach() * weight).sum()
            value_loss = 0.5 * (advantage.pow(2) * weight).sum()
            loss = (
                policy_loss
                + c.value_coef * value_loss
                - c.entropy_coef * (entropy * weight).sum()
            )
            opt.zero_grad()
            loss.backward()
            opt.step()
        self.updates += 1
        self.update_episode.append(self.episodes_done)
        self.update_abs.append(
            torch.stack([opt.update_abs_sum().sum() for opt in self.opts])
        )
        if self.updates % c.layer_stats_every == 0:
            for i, opt in enumerate(self.opts):
                self.layer_rows.append(
                    (
                        self.updates,
                        self.episodes_done,
                        i,
                        {k: v[0] for k, v in opt.layer_stats().items()},
                    )
                )

    # -- testing ---------------------------------------------------------------
    def test(self, progress: Any = None) -> None:
        """`test_episodes` episodes with the trained policy, no learning."""
        c = self.config
        if c.test_episodes == 0:
            return
        env = self._make_env(c.test_num_envs)
        rng = np.random.default_rng((c.seed, 1))
        obs, _ = env.reset(seed=c.seed)
        reward = np.zeros((c.test_num_envs, 2))
        done_prev = np.zeros(c.test_num_envs, bool)
        index = 0
        while index < c.test_episodes:
            obs, _, term, trunc, info = env.step(
                self.act(obs, rng, greedy=c.test_greedy)
            )
            reward += info["reward_per_robot"]
            done = term | trunc
            for j in np.flatnonzero(done & ~done_prev):
                if index < c.test_episodes:
                    index += 1
                    self._record_episode(
                        "test", index, reward[j], info, j, np.zeros(2, np.int64)
                    )
                    if progress is not None:
                        progress.update(1)
                reward[j] = 0.0
            done_prev = done

    # -- checkpoints -------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit for bit (loads with weights_only=True)."""
        env = self.env
        return {
            "config": dataclasses.asdict(self.config),
            "nets": [net.state_dict() for net in self.nets],
            "opts": [opt.state_dict() for opt in self.opts],
            "rng": self.rng.bit_generator.state,
            "env_rng": self.env.np_random.bit_generator.state,
            "env": {k: torch.from_numpy(np.array(getattr(env, k))) for k in ENV_STATE},
            "obs": torch.from_numpy(self.obs.copy()),
            "prev_done": torch.from_numpy(self.prev_done.copy()),
            "ep_reward": torch.from_numpy(self.ep_reward.copy()),
            "ep_start": torch.from_numpy(self.ep_start.copy()),
            "episodes_done": self.episodes_done,
            "updates": self.updates,
            "episodes": self.episodes,
            "update_abs": torch.stack(self.update_abs)
            if self.update_abs
            else torch.zeros(0, 2),
            "layer_rows": [(u, e, i, dict(s)) for u, e, i, s in self.layer_rows],
            "update_episode": list(self.update_episode),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for net, sd in zip(self.nets, state["nets"], strict=True):
            net.load_state_dict(sd)
        for opt, sd in zip(self.opts, state["opts"], strict=True):
            opt.load_state_dict(sd)
        self.rng.bit_generator.state = state["rng"]
        self.env.np_random.bit_generator.state = state["env_rng"]
        for k in ENV_STATE:
            setattr(self.env, k, state["env"][k].numpy().copy())
        self.obs = state["obs"].numpy().copy()
        self.prev_done = state["prev_done"].numpy().copy()
        self.ep_reward = state["ep_reward"].numpy().copy()
        self.ep_start = state["ep_start"].numpy().copy()
        self.episodes_done = state["episodes_done"]
        self.updates = state["updates"]
        self.episodes = {k: list(v) for k, v in state["episodes"].items()}
        self.update_abs = list(state["update_abs"].unbind(0))
        self.layer_rows = [tuple(row) for row in state["layer_rows"]]
        self.update_episode = list(state["update_episode"])


EPISODE_COLUMNS = (
    "phase",
    "episode",
    "start_wp1",
    "start_wp2",
    "steps",
    "reward_scara",
    "reward_six_axis",
    "wp1",
    "wp2",
    "wp_scara",
    "wp_six_axis",
    "locked",
    "success",
    "lam_scara",
    "lam_six_axis",
)
ENV_STATE = ("_state", "_steps", "_by_robot", "_prev_done")


@dataclass
class RunResult:
    """What a run recorded, as tidy tables, and its summary."""

    config: A2CConfig
    episodes: pd.DataFrame
    """one row per episode: phase (train/test), pieces delivered at its start, reward per robot, task time (steps), pieces delivered per type (at the end) and per robot (in it), locked, success, λ"""
    updates: pd.DataFrame
    """one row per update and robot: training episodes done, Σ|M∘u| of the applied update"""
    layers: pd.DataFrame
    """every layer_stats_every updates, per robot and layer: Σ|M∘u|, active weights, active neurons"""
    summary: dict[str, Any]
    """headline figures of training and testing"""


def _tables(tr: Trainer) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    episodes = pd.DataFrame(tr.episodes, columns=list(EPISODE_COLUMNS))
    abs_sums = torch.stack(tr.update_abs).numpy() if tr.update_abs else np.zeros((0, 2))
    updates = pd.DataFrame(
        {
            "update": np.repeat(np.arange(1, len(abs_sums) + 1), 2),
            "episode": np.repeat(np.asarray(tr.update_episode, np.int64), 2),
            "robot": np.tile(np.array(ROBOTS), len(abs_sums)),
            "update_abs_sum": abs_sums.reshape(-1),
        }
    )
    rows = []
    for update, episode, i, stats in tr.layer_rows:
        values = {k: v.tolist() for k, v in stats.items()}
        for li, name in enumerate(tr.layer_names[i]):
            rows.append(
                {
                    "update": update,
                    "episode": episode,
                    "robot": ROBOTS[i],
                    "layer": name,
                    "update_abs_sum": values["update_abs_sum"][li],
                    "active_mask": values["active_mask"][li],
                    "mean_momentum": values["mean_momentum"][li],
                    "active_neurons": int(values["active_neurons"][li]),
                    "neurons": int(values["neurons"][li]),
                }
            )
    layers = pd.DataFrame(
        rows,
        columns=[
            "update",
            "episode",
            "robot",
            "layer",
            "update_abs_sum",
            "active_mask",
            "mean_momentum",
            "active_neurons",
            "neurons",
        ],
    )
    return episodes, updates, layers


def summarize(episodes: pd.DataFrame, optimum: int | None = None) -> dict[str, Any]:
    """Headline figures: first success, convergence, and the test results."""
    out: dict[str, Any] = {}
    train = episodes[episodes.phase == "train"]
    test = episodes[episodes.phase == "test"]
    if len(train):
        wins = train.success.to_numpy()
        first = int(train.episode.to_numpy()[wins.argmax()]) if wins.any() else None
        rate = (
            pd.Series(wins.astype(float))
            .rolling(100, min_periods=100)
            .mean()
            .to_numpy()
        )
        hit = np.flatnonzero(rate >= 0.9)
        out["train"] = {
            "episodes": int(len(train)),
            "first_success_episode": first,
            "converged_episode": int(train.episode.to_numpy()[hit[0]])
            if len(hit)
            else None,
            "success_rate_last_500": float(wins[-500:].mean()),
            "reward_last_500": float(train.reward_scara.to_numpy()[-500:].mean()),
        }
    if len(test):
        ok = test[test.success]
        out["test"] = {
            "episodes": int(len(test)),
            "success_rate": float(test.success.mean()),
            "locked_rate": float(test.locked.mean()),
            "reward_scara": float(test.reward_scara.mean()),
            "reward_six_axis": float(test.reward_six_axis.mean()),
            "task_time_mean": float(ok.steps.mean()) if len(ok) else None,
            "task_time_median": float(ok.steps.median()) if len(ok) else None,
            "wp_per_episode": float((test.wp1 + test.wp2).mean()),
        }
    if optimum is not None:
        out["optimal_task_time"] = optimum
    return out


def train(
    config: A2CConfig,
    progress: bool | Callable[[int], None] = True,
    checkpoint: Path | None = None,
    resume: dict[str, Any] | None = None,
    stop_after: int | None = None,
) -> RunResult:
    """Train (then test) one run; returns its tables.

    `checkpoint`: where to write a resumable checkpoint every
    `config.checkpoint_every` training episodes; `resume`: a checkpoint to
    continue from; `stop_after`: stop (for tests) once that many training
    episodes are done, right after writing a checkpoint.  `progress`: True
    for a tqdm bar, False for none, or a callback ``progress(n)`` told of
    every n episodes done (training, then testing; in all
    ``config.episodes + config.test_episodes``), e.g. a live button's bar.
    """
    from tqdm.auto import tqdm

    torch.set_num_threads(1)
    tr = Trainer(config)
    if resume is not None:
        tr.load_state_dict(resume)
    report = progress if callable(progress) else None
    bar = _Progress(
        tqdm(
            total=config.episodes + config.test_episodes,
            disable=not progress or report is not None,
            desc=config.method,
            unit="ep",
        ),
        report,
    )
    bar.update(tr.episodes_done)
    mark = tr.episodes_done // config.checkpoint_every if config.checkpoint_every else 0
    while tr.episodes_done < config.episodes:
        before = tr.episodes_done
        tr.update(tr.rollout())
        bar.update(tr.episodes_done - before)
        if config.checkpoint_every and checkpoint is not None:
            now = tr.episodes_done // config.checkpoint_every
            if now > mark and tr.episodes_done < config.episodes:
                mark = now
                buf = _to_bytes(tr.state_dict())
                write_atomic(checkpoint, buf)
                if stop_after is not None and tr.episodes_done >= stop_after:
                    bar.close()
                    raise StopTraining(tr.episodes_done)
    tr.test(bar)
    bar.close()
    episodes, updates, layers = _tables(tr)
    from gmrl_lite.envs.optimal import optimal_task_time

    summary = summarize(episodes, optimal_task_time(tr.env.tables))
    result = RunResult(config, episodes, updates, layers, summary)
    result.trainer = tr  # type: ignore[attr-defined]  # the final networks, for callers that want them
    return result


class _Progress:
    """A tqdm bar that also tells a callback of every update."""

    def __init__(self, bar: Any, report: Callable[[int], None] | None) -> None:
        self.bar, self.report = bar, report

    def update(self, n: int = 1) -> None:
        self.bar.update(n)
        if self.report is not None and n:
            self.report(n)

    def close(self) -> None:
        self.bar.close()


class StopTraining(Exception):
    """Raised by `train(stop_after=...)` after the checkpoint is written."""


def _to_bytes(obj: Any) -> bytes:
    import io

    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def provenance(command: list[str] | None = None) -> dict[str, Any]:
    """Who made a result: the command, package version, git commit, date."""
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            check=False,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            check=False,
        ).stdout.strip()
    except OSError:
        commit, dirty = "", ""
    return {
        "command": " ".join(
            command
            if command is not None
            else ["python", "-m", "gmrl_lite", *sys.argv[1:]]
        ),
        "gmrl_lite": gmrl_lite.__version__,
        "torch": torch.__version__,
        "git_commit": commit or None,
        "git_dirty": bool(dirty),
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def run(
    config: A2CConfig,
    out: Path,
    progress: bool = True,
    resume: bool = False,
    command: list[str] | None = None,
) -> RunResult:
    """Train and test one run into the folder `out`: config.json, episodes,
    updates and layers (Parquet), summary.json and checkpoint.pt (the final
    networks and optimizers).  A folder without summary.json is unfinished:
    `resume=True` continues it from its last checkpoint."""
    out = Path(out)
    ckpt = out / "checkpoint.pt"
    state = None
    if (out / "summary.json").exists():
        raise FileExistsError(
            f"{out} already holds a finished run; choose another --out"
        )
    if out.exists() and any(out.iterdir()):
        if not resume:
            raise FileExistsError(
                f"{out} is not empty; pass --resume to continue the run in it, or choose another --out"
            )
        saved = json.loads((out / "config.json").read_text())
        if saved != json.loads(json.dumps(dataclasses.asdict(config))):
            raise ValueError(
                f"{out}/config.json differs from the given options; resume with the same ones"
            )
        if ckpt.exists():
            state = torch.load(ckpt, weights_only=True)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "config.json", dataclasses.asdict(config))
    except OSError as err:
        raise PermissionError(
            f"cannot write the run folder {out}: {err.strerror or err}"
        ) from err
    try:
        started = time.perf_counter()
        result = train(config, progress=progress, checkpoint=ckpt, resume=state)
        seconds = time.perf_counter() - started
    except StopTraining:
        raise
    except BaseException:
        if created and not ckpt.exists():
            shutil.rmtree(out, ignore_errors=True)
        raise
    write_table(out / "episodes.parquet", result.episodes)
    write_table(out / "updates.parquet", result.updates)
    write_table(out / "layers.parquet", result.layers)
    tr = result.trainer  # type: ignore[attr-defined]
    write_atomic(
        ckpt,
        _to_bytes(
            {
                "nets": [n.state_dict() for n in tr.nets],
                "opts": [o.state_dict() for o in tr.opts],
                "config": dataclasses.asdict(config),
            }
        ),
    )
    write_json(
        out / "summary.json",
        {**result.summary, "seconds": seconds, "provenance": provenance(command)},
    )
    return result


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite train robot-cell [options]`."""
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite train robot-cell", description=__doc__.split("\n")[0]
    )
    add_arguments(parser, A2CConfig)
    parser.add_argument(
        "--out", type=Path, required=True, help="the run folder to write"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the unfinished run in --out"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        config = from_arguments(A2CConfig, args)
        run(config, args.out, progress=not args.no_progress, resume=args.resume)
    except (ValueError, FileExistsError, PermissionError) as err:
        parser.error(str(err))
    summary = json.loads((args.out / "summary.json").read_text())
    print(
        json.dumps(
            {
                k: summary[k]
                for k in ("train", "test", "optimal_task_time", "seconds")
                if k in summary
            },
            indent=2,
        )
    )
    return 0


__all__ = [
    "A2CConfig",
    "ActorCritic",
    "RunResult",
    "Trainer",
    "main",
    "run",
    "summarize",
    "train",
]
