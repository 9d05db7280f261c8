"""Two-robot A2C with gradient monitoring on the robot cell (SPEC §2, §3),
many seeds at once.

Two independent learners that communicate through the shared state, as in
the paper: each robot has its own actor-critic network (a shared body, 2×10
Sigmoid, with an actor head and a critic head, 2×10 ReLU each) and its own
GM optimizer state; both see the same 29-number observation and act at once.
n-step (10) advantage actor-critic, γ = 0.99.

Many runs at once: `train` steps every seed of `config.block` together.  S
seeds × 2 robots are one batched network (every weight has a leading run
dimension of 2S, a layer is one `torch.baddbmm`), stepped by one `GMAdam`
with `runs=2S`, over one vector env of S × `num_envs` cells.  Each run has
its own random streams (initialisation, actions, exploring starts, test
actions), so a run's numbers do not depend on the other seeds of its block
except through rounding: BLAS's batched backward pass rounds differently
with the batch size, so seed 3 alone (`--seed 3`, a block of one) may differ
in the last bits from seed 3 in the block 0–9, and a chaotic run can then
take another path.  The block is therefore part of a run's identity (its
config's `block`).

Decisions the paper leaves open, made here:
- Gymnasium 1.x next-step autoreset: the step after an episode ends only
  resets that cell; it is masked out of the loss, and returns never cross it.
  The 1000-step cut is a truncation: its return bootstraps from V(final state).
- η counts training episodes; each robot's optimizer state hears of every
  episode with that robot's mean reward per step and the episode length (its
  AM-WGM window is a mean per step).  `eta_start="first_success"` fires at
  the first successful episode *that started empty* (SPEC's audit note: a
  success from a nearly finished exploring start does not count).
- F-WGM and U-WGM start at that first success (`eta_start=None`), AM-WGM at
  episode 1500, all repeating every 1000 episodes (the paper's AM-WGM table).
- An entropy bonus of 0.01 and a critic weight of 0.5 on 0.5·MSE (0.25 in
  effect; A2C's usual values, the paper gives none); no gradient clipping.
- A run stops learning at its last training episode: the rollout is cut
  there (bootstrapped from V of the next state) and its weights are frozen
  while the other runs of the block go on.

Three defaults were chosen from evidence, because with the obvious ones the
learners never finished the order (they delivered one work piece type, 20
pieces, in every configuration tried): rewards × 0.01 for learning (returns
of thousands swamped the shared body with the critic's loss); training
episodes start at random progress of the order (`train_start="random"`,
exploring starts; testing always starts empty, as in the paper); and 16
cells per update (`num_envs=16`; `num_envs=1` is the paper's single cell).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from gmrl_lite.cell_records import (
    EPISODE_COLUMNS,
    LAYER_STATS,
    ROBOTS,
    EpisodeLog,
    RunResult,
    layer_table,
    save,
    summarize,
    update_table,
)
from gmrl_lite.config import add_arguments, from_arguments
from gmrl_lite.envs.robot_cell import N_ACTIONS, N_OBS
from gmrl_lite.envs.robot_cell_vector import RobotCellVectorEnv
from gmrl_lite.optim import METHODS, GMAdam

PAPER_LR = {"wogm": 1e-3, "f-wgm": 2e-3, "u-wgm": 2e-3, "m-wgm": 2e-3, "am-wgm": 2e-3}
PAPER_ETA_START = {"f-wgm": "first_success", "u-wgm": "first_success", "am-wgm": 1500}
STREAMS = {"actions": 0, "starts": 1, "test": 2}  # a run's random streams: [seed, k]


@dataclass
class A2CConfig:
    """One two-robot A2C run on the robot cell."""

    method: str = "wogm"
    """gradient monitoring: wogm, f-wgm, u-wgm, m-wgm or am-wgm"""
    seed: int = 0
    """seeds the run's initialisation, actions and exploring starts"""
    block: tuple[int, ...] | None = None
    """the seeds trained together with this one as one batched network (None: this seed alone)"""
    episodes: int = 5000
    """training episodes (the paper: 5000)"""
    test_episodes: int = 4000
    """episodes with the trained policy after training, without learning (the paper: 4000)"""
    num_envs: int = 16
    """cells per run stepped together while training (1: the paper's single cell)"""
    test_num_envs: int = 64
    """cells per run stepped together while testing (no learning, so only speed changes)"""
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
    """while training, each robot acts uniformly at random with this probability"""
    value_coef: float = 0.5
    """weight of the critic's loss 0.5·MSE"""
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
    """training episodes start empty, or at random progress of the order (exploring starts)"""
    test_greedy: bool = False
    """test with the most probable action instead of sampling"""
    layer_stats_every: int = 10
    """record the per-layer GM measurements every this many updates"""

    def __post_init__(self) -> None:
        def check(ok: bool, name: str, allowed: str) -> None:
            if not ok:
                raise ValueError(
                    f"{name} must be {allowed}, got {getattr(self, name)!r}"
                )

        def count(v: Any, low: int) -> bool:
            return isinstance(v, int) and not isinstance(v, bool) and v >= low

        check(self.method in METHODS, "method", f"one of {METHODS}")
        for name in ("episodes", "num_envs", "test_num_envs", "n_steps", "eta_repeat"):
            check(count(getattr(self, name), 1), name, "an integer >= 1")
        check(count(self.layer_stats_every, 1), "layer_stats_every", "an integer >= 1")
        for name in ("test_episodes", "seed"):
            check(count(getattr(self, name), 0), name, "an integer >= 0")
        self.block = (self.seed,) if self.block is None else tuple(self.block)
        ok = all(count(s, 0) for s in self.block) and self.seed in self.block
        check(ok and len(set(self.block)) == len(self.block), "block",
              "distinct seeds >= 0 that include seed")  # fmt: skip
        check(0 <= self.gamma <= 1, "gamma", "in [0, 1]")
        check(self.lr is None or self.lr > 0, "lr", "a number > 0 or None")
        self.body, self.head = tuple(self.body), tuple(self.head)
        for name in ("body", "head"):
            sizes = getattr(self, name)
            check(bool(sizes) and all(count(n, 1) for n in sizes), name,
                  "a non-empty tuple of layer sizes >= 1")  # fmt: skip
        check(self.train_start in ("empty", "random"), "train_start", "empty or random")
        check(0 <= self.explore < 1, "explore", "in [0, 1)")
        check(self.reward_scale > 0, "reward_scale", "a number > 0")
        check(self.value_coef >= 0, "value_coef", "a number >= 0")
        check(self.entropy_coef >= 0, "entropy_coef", "a number >= 0")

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


class BatchedLinear(nn.Module):
    """R independent linear layers, features first: weight (R, out, in),
    bias (R, out, 1); (R, in, B) → (R, out, B) in one `torch.baddbmm` (this
    layout is about twice as fast as (R, B, in) for small layers)."""

    def __init__(self, runs: int, n_in: int, n_out: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(runs, n_out, n_in))
        self.bias = nn.Parameter(torch.empty(runs, n_out, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, self.weight, x)


class ActorCritic(nn.Module):
    """R actor-critic networks as one: a shared Sigmoid body with a ReLU
    actor head (10 logits) and a ReLU critic head (one value).  Input
    (R, 29, B), output logits (R, 10, B) and values (R, B)."""

    def __init__(
        self,
        runs: int = 1,
        body: tuple[int, ...] = (10, 10),
        head: tuple[int, ...] = (10, 10),
    ) -> None:
        super().__init__()

        def layers(sizes: tuple[int, ...]) -> nn.ModuleList:
            pairs = zip(sizes, sizes[1:], strict=False)
            return nn.ModuleList(BatchedLinear(runs, a, b) for a, b in pairs)

        self.body = layers((N_OBS, *body))
        self.actor = layers((body[-1], *head, N_ACTIONS))
        self.critic = layers((body[-1], *head, 1))

    def reset_parameters(self, generators: list[torch.Generator]) -> None:
        """nn.Linear's initialisation, U(±1/√fan_in), network r from generators[r]."""
        linears = [m for m in self.modules() if isinstance(m, BatchedLinear)]
        with torch.no_grad():
            for r, g in enumerate(generators):
                for m in linears:
                    bound = m.weight.shape[2] ** -0.5
                    m.weight[r].uniform_(-bound, bound, generator=g)
                    m.bias[r].uniform_(-bound, bound, generator=g)

    @staticmethod
    def _stack(layers: nn.ModuleList, h: torch.Tensor, act) -> torch.Tensor:
        for i, m in enumerate(layers):  # plain calls: no module hooks per layer
            h = torch.baddbmm(m.bias, m.weight, h)
            h = act(h) if act is torch.sigmoid or i < len(layers) - 1 else h
        return h

    def features(self, obs: torch.Tensor) -> torch.Tensor:
        return self._stack(self.body, obs, torch.sigmoid)

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        return self._stack(self.actor, self.features(obs), torch.relu)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.features(obs)
        logits = self._stack(self.actor, h, torch.relu)
        return logits, self._stack(self.critic, h, torch.relu).squeeze(1)


def nstep_returns(
    rewards: np.ndarray,
    values: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    gamma: float,
) -> np.ndarray:
    """n-step returns (T, ...) of a rollout, bootstrapped by the critic.

    `values` (T+1, ...) are V(obs_t); obs_{t+1} is what step t returned, so a
    truncated step bootstraps from V(its final state) and a terminated one
    from nothing; neither reaches past the end of its episode.
    """
    returns = np.empty(rewards.shape, np.float32)
    following = values[-1]
    for t in range(rewards.shape[0] - 1, -1, -1):
        boot = np.where(truncated[t], values[t + 1], following)
        returns[t] = rewards[t] + gamma * np.where(terminated[t], 0.0, boot)
        following = returns[t]
    return returns


def act(
    net: ActorCritic,
    obs: np.ndarray,
    rngs: list[np.random.Generator],
    greedy: bool = False,
    explore: float = 0.0,
) -> np.ndarray:
    """Joint actions (S·n, 2) of S runs' n cells each: each robot samples
    from its softmax policy (Gumbel-max), mixed with `explore` of uniform."""
    S = len(rngs)
    n = obs.shape[0] // S
    with torch.no_grad():
        x = torch.from_numpy(obs).view(S, 1, n, N_OBS).transpose(2, 3)
        x = x.expand(S, 2, N_OBS, n).reshape(2 * S, N_OBS, n)
        logits = net.logits(x).view(S, 2, N_ACTIONS, n).numpy()
    if not greedy:  # Gumbel-max: argmax(logits − log E), E ~ Exp(1), ~ softmax
        noise = np.empty((S, 2, N_ACTIONS, n))
        for g, out in zip(rngs, noise, strict=True):
            g.standard_exponential(out=out)
        logits = logits - np.log(noise)
    actions = logits.argmax(2)  # (S, 2, n)
    if explore > 0:
        for a, g in zip(actions, rngs, strict=True):
            uniform = g.random((2, n)) < explore
            a[uniform] = g.integers(0, N_ACTIONS, int(uniform.sum()))
    return actions.transpose(0, 2, 1).reshape(S * n, 2)


def by_run(x: np.ndarray, S: int) -> torch.Tensor:
    """(T, S·n, 2) per cell and robot → (2S, T, n) per network (run-major)."""
    T, cells = x.shape[:2]
    x = torch.from_numpy(np.ascontiguousarray(x)).view(T, S, cells // S, 2)
    return x.permute(1, 3, 0, 2).reshape(2 * S, T, cells // S)


def train(
    config: A2CConfig, progress: bool | Callable[[int], None] = True
) -> list[RunResult]:
    """Train (then test) every seed of `config.block` at once; one result per
    seed, in block order.  `progress`: True for a tqdm bar, False for none, or
    a callback ``progress(n)`` told of every n episodes done (training, then
    testing, S·(episodes + test_episodes) in all), e.g. a live button's bar."""
    from gmrl_lite.envs.optimal import optimal_task_time

    c, seeds = config, list(config.block)
    S, n, T, R = len(seeds), c.num_envs, c.n_steps, 2 * len(seeds)
    torch.set_num_threads(1)
    rngs = {
        k: [np.random.default_rng([s, i]) for s in seeds] for k, i in STREAMS.items()
    }
    net = ActorCritic(R, c.body, c.head)
    net.reset_parameters(
        [g for s in seeds for g in [torch.Generator().manual_seed(s)] * 2]
    )
    opt = GMAdam(net.named_parameters(), runs=R, **c.optimizer_kwargs())
    env = make_env(c, S * n, c.train_start)
    target = env.tables.target
    obs, _ = env.reset(seed=[int(g.integers(2**63)) for g in rngs["starts"]])
    run_of = np.arange(S * n) // n  # the run of each cell
    log = EpisodeLog(S, target, opt, progress, S * (c.episodes + c.test_episodes))
    updates: list[tuple] = []  # (update, episodes done, run, Σ|M∘u| per robot)
    layer_rows: list[tuple] = []  # (update, episodes done, run, stats per layer)
    done_eps, final = np.zeros(S, np.int64), [None] * S  # final: the frozen weights
    live = np.ones(S * n, bool)  # the cells of runs still training
    prev_done = np.zeros(S * n, bool)
    ep_reward = np.zeros((S * n, 2))
    ep_start = np.rint(obs[:, 27:29] * target).astype(np.int64)
    count = 0  # updates done
    while live.any():
        # -- rollout: n steps of every cell -------------------------------------------
        buf_obs = np.empty((T + 1, S * n, N_OBS), np.float32)
        buf_act = np.empty((T, S * n, 2), np.int64)
        buf_rew = np.empty((T, S * n, 2), np.float32)
        term, cut, valid = (np.zeros((T, S * n), bool) for _ in range(3))
        finished = []  # the runs whose last training episode ended in this rollout
        for t in range(T):
            buf_obs[t] = obs
            buf_act[t] = act(net, obs, rngs["actions"], explore=c.explore)
            obs, _, term[t], cut[t], info = env.step(buf_act[t])
            buf_rew[t] = info["reward_per_robot"]
            valid[t] = ~prev_done & live  # a reset step is not a transition
            ep_reward += buf_rew[t]
            done = term[t] | cut[t]
            js = np.flatnonzero(done & live)
            if len(js):  # episodes ended: record them, tell the optimizer
                runs = run_of[js]
                # the k-th episode of its run that ended at this step
                rank = np.arange(len(js)) - np.searchsorted(runs, runs)
                index = done_eps[runs] + rank + 1
                keep = index <= c.episodes
                js, runs, rank, index = js[keep], runs[keep], rank[keep], index[keep]
                ok = log.add(
                    "train", info, js, runs, index, ep_reward[js], ep_start[js]
                )
                ok = ok & ~ep_start[js].any(1)  # first_success counts empty starts only
                steps = info["steps"][js]
                mean_reward = ep_reward[js] / steps[:, None]
                for k in range(rank.max() + 1):  # a run's episodes in order
                    at = rank == k
                    opt.end_iteration(
                        mean_reward=mean_reward[at].ravel(),
                        success=np.repeat(ok[at], 2),
                        steps=np.repeat(steps[at], 2),
                        runs=np.stack([2 * runs[at], 2 * runs[at] + 1], 1).ravel(),
                    )
                done_eps += np.bincount(runs, minlength=S)
                for s in runs[index == c.episodes]:  # their rollout ends here
                    live[run_of == s] = False
                    cut[t, run_of == s] = True  # bootstrap from V(next state)
                    finished.append(s)
            ep_reward[done] = 0.0
            ep_start[prev_done] = np.rint(obs[prev_done, 27:29] * target)
            prev_done = done
            if not live.any():
                break
        T1 = t + 1
        buf_obs[T1] = obs
        # -- loss: n-step returns, policy gradient, critic, entropy ------------------
        x = torch.from_numpy(buf_obs[: T1 + 1]).view(T1 + 1, S, 1, n, N_OBS)
        x = x.expand(-1, -1, 2, -1, -1).permute(1, 2, 4, 0, 3)
        logits, values = net(x.reshape(R, N_OBS, (T1 + 1) * n))
        values = values.view(R, T1 + 1, n)
        v = values.detach().view(S, 2, T1 + 1, n).permute(2, 0, 3, 1)
        ret = nstep_returns(
            buf_rew[:T1] * c.reward_scale,
            v.reshape(T1 + 1, S * n, 2).numpy(),
            term[:T1, :, None],
            cut[:T1, :, None],
            c.gamma,
        )
        w = torch.from_numpy(valid[:T1]).float().view(T1, S, 1, n).expand(-1, -1, 2, -1)
        w = w.permute(1, 2, 0, 3).reshape(R, T1, n)
        w = w / w.sum((1, 2), keepdim=True).clamp(min=1)  # a mean per run
        logits = logits.view(R, N_ACTIONS, T1 + 1, n)[:, :, :T1]
        logp_all = torch.log_softmax(logits, 1)
        if c.explore > 0:  # the policy that acted: (1 − ε)·softmax + ε·uniform
            logp_all = torch.log(
                (1 - c.explore) * logp_all.exp() + c.explore / N_ACTIONS
            )
        logp = logp_all.gather(1, by_run(buf_act[:T1], S).unsqueeze(1)).squeeze(1)
        entropy = -(logp_all.exp() * logp_all).sum(1)
        advantage = by_run(ret, S) - values[:, :T1]
        policy_loss = -(logp * advantage.detach() * w).sum()
        value_loss = 0.5 * (advantage.pow(2) * w).sum()
        loss = (
            policy_loss
            + c.value_coef * value_loss
            - c.entropy_coef * (entropy * w).sum()
        )
        # -- the GM step, and what it measured ----------------------------------------
        opt.zero_grad()
        loss.backward()
        opt.step()
        count += 1
        stepped = [s for s in range(S) if final[s] is None]
        sums = opt.update_abs_sum().sum(1).view(S, 2)
        updates += [(count, int(done_eps[s]), s, *sums[s].tolist()) for s in stepped]
        if count % c.layer_stats_every == 0:
            stats = opt.layer_stats()
            stats = torch.stack([stats[k] for k in LAYER_STATS], -1)
            layer_rows += [
                (count, int(done_eps[s]), s, stats[2 * s : 2 * s + 2]) for s in stepped
            ]
        for s in finished:
            final[s] = {
                k: p.detach()[2 * s : 2 * s + 2].clone()
                for k, p in net.named_parameters()
            }
    # -- test: the frozen policies from the empty cell, no learning ---------------------
    with torch.no_grad():
        for k, p in net.named_parameters():
            p.copy_(torch.cat([final[s][k] for s in range(S)]))
    m = c.test_num_envs
    env = make_env(c, S * m, "empty")
    obs, _ = env.reset()
    run_of, tests = np.arange(S * m) // m, np.zeros(S, np.int64)
    reward, done_prev = np.zeros((S * m, 2)), np.zeros(S * m, bool)
    while (tests < c.test_episodes).any():
        obs, _, term_, trunc_, info = env.step(
            act(net, obs, rngs["test"], c.test_greedy)
        )
        reward += info["reward_per_robot"]
        done = term_ | trunc_
        js = np.flatnonzero(done & ~done_prev)
        runs = run_of[js]
        index = tests[runs] + np.arange(len(js)) - np.searchsorted(runs, runs) + 1
        js, runs, index = (x[index <= c.test_episodes] for x in (js, runs, index))
        log.add("test", info, js, runs, index, reward[js], np.zeros((len(js), 2), int))
        tests += np.bincount(runs, minlength=S)
        reward[done] = 0.0
        done_prev = done
    log.close()
    names = [name for name, _ in net.named_parameters()]
    optimum = optimal_task_time(env.tables)
    results = []
    for s, episodes in enumerate(log.tables()):
        results.append(RunResult(
            dataclasses.replace(c, seed=seeds[s]),
            episodes,
            update_table([u for u in updates if u[2] == s]),
            layer_table([row for row in layer_rows if row[2] == s], names),
            summarize(episodes, optimum),
            dict(opt.run_state(2 * s)),
            {robot: {k: w[i] for k, w in final[s].items()} for i, robot in enumerate(ROBOTS)},
        ))  # fmt: skip
    return results


def make_env(c: A2CConfig, cells: int, start: str) -> RobotCellVectorEnv:
    """The vector env of `cells` cells with the config's rules."""
    return RobotCellVectorEnv(
        cells,
        start=start,
        step_reward=c.step_reward,
        shared_reward=c.shared_reward,
        finite_order=c.finite_order,
        split_loading=c.split_loading,
    )


def parse_seeds(text: str) -> tuple[int, ...]:
    """ "0-9", "3" or "0,2,5-7" → the seeds, in order; ValueError if empty or repeated."""
    seeds: list[int] = []
    try:
        for part in filter(None, text.replace(" ", "").split(",")):
            lo, _, hi = part.partition("-")
            seeds += range(int(lo), int(hi or lo) + 1)
    except ValueError:
        raise ValueError(
            f"--seeds must look like 0-9 or 0,2,5-7, got {text!r}"
        ) from None
    if not seeds:
        raise ValueError(
            f"--seeds {text!r} names no seed (a range lo-hi needs lo <= hi)"
        )
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {text!r} names a seed twice")
    return tuple(seeds)


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite train robot-cell [--seeds 0-9] [options] --out DIR`."""
    import sys
    import time

    parser = argparse.ArgumentParser(prog="python -m gmrl_lite train robot-cell",
                                     description=__doc__.split("\n")[0])  # fmt: skip
    add_arguments(parser, A2CConfig, skip=("block",))
    parser.add_argument(
        "--seeds", help="train these seeds at once, e.g. 0-9: OUT/seed-K per run"
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="the run folder to write"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        block = parse_seeds(args.seeds) if args.seeds else (args.seed,)
        config = from_arguments(A2CConfig, args, seed=block[0], block=block)
        outs = [args.out / f"seed-{s}" for s in block] if args.seeds else [args.out]
        for out in outs:
            if out.exists() and any(out.iterdir()):
                raise FileExistsError(f"{out} is not empty; choose another --out")
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / ".written").touch()
        (args.out / ".written").unlink()
    except (ValueError, FileExistsError) as err:
        parser.error(str(err))
    except OSError as err:
        parser.error(f"cannot write the run folder {args.out}: {err.strerror or err}")
    started = time.perf_counter()
    results = train(config, progress=not args.no_progress)
    seconds = (time.perf_counter() - started) / len(results)
    command = ["python", "-m", "gmrl_lite", *sys.argv[1:]] if argv is None else None
    for result, out in zip(results, outs, strict=True):
        save(result, out, command, seconds)
    keys = ("train", "test", "optimal_task_time")
    shown = [{"seed": r.config.seed, **{k: r.summary[k] for k in keys if k in r.summary}}
             for r in results]  # fmt: skip
    print(json.dumps(shown[0] if len(shown) == 1 else shown, indent=2))
    return 0


__all__ = [
    "EPISODE_COLUMNS",
    "A2CConfig",
    "ActorCritic",
    "RunResult",
    "main",
    "save",
    "summarize",
    "train",
]
