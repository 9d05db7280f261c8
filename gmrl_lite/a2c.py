"""Two-robot A2C with gradient monitoring on the robot cell (SPEC §2, §3),
many seeds at once.

As in the paper, each robot has its own actor-critic network (a 2×10 Sigmoid
body, 2×10 ReLU actor and critic heads) and GM optimizer state; both see the
cell's 29 numbers and act at once.  n-step (10) advantage actor-critic, γ 0.99.

`train` steps the S seeds of `config.block` as one batched network (weights
(2S, out, in), one `GMAdam(runs=2S)`, one vector env of S × `num_envs`
cells), each run with its own random streams.  BLAS's batched backward
rounds differently with the batch size, so `--seed 3` alone may differ in
the last bits from seed 3 in block 0–9, and a chaotic run can then take
another path: the block is part of a run's identity (`config.block`).

Decisions the paper leaves open:
- Gymnasium's next-step autoreset: the reset step is masked out of the loss
  and returns never cross it; the 1000-step cut bootstraps from V.
- η counts training episodes; each robot's optimizer hears of every episode
  (its mean reward per step, its length).  `eta_start="first_success"` is the
  first success of an episode that *started empty* (SPEC's audit note): F-
  and U-WGM start there, AM-WGM at episode 1500, repeating every 1000.
- Entropy bonus 0.01, critic weight 0.5 on 0.5·MSE, no gradient clipping.
- A run stops learning at its last training episode: its rollout is cut
  (bootstrapped) and its weights frozen while the block goes on.
- Chosen from evidence, because with the obvious choices the learners never
  finished the order: rewards × 0.01 for learning, exploring starts
  (`train_start="random"`; tests start empty) and 16 cells per update
  (`num_envs=1` is the paper's single cell).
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
    EpisodeLog,
    RunResult,
    number_episodes,
    save,
)
from gmrl_lite.config import (
    GMConfig,
    add_arguments,
    check_fields,
    check_writable,
    from_arguments,
    is_count,
    parse_seeds,
)
from gmrl_lite.envs.cell_rules import N_ACTIONS, N_OBS
from gmrl_lite.envs.robot_cell_vector import RobotCellVectorEnv
from gmrl_lite.optim import GMAdam
from gmrl_lite.paper import PAPER_ETA_START, PAPER_LR

STREAMS = {"actions": 0, "starts": 1, "test": 2}  # a run's random streams: [seed, k]


@dataclass
class A2CConfig(GMConfig):
    """One two-robot A2C run on the robot cell (GM settings: GMConfig's, with
    the paper's robot-cell schedule)."""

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
    zeta: float = 0.999
    """ζ, the masking momentum of M-WGM and AM-WGM (the paper's robot cell: 0.999)"""
    alpha: float = 0.001
    """α, AM-WGM's change of λ (the paper's robot cell: 0.001)"""
    eta_start: int | str | None = None
    """first schedule point in episodes; or first_success, the first success of an episode
    that started empty (the paper's meaning), or first_any_success, of any start, exploring
    starts included (this project's reading before issue 18); None: 1500 AM-WGM,
    first_success F-/U-WGM"""
    eta_repeat: int = 1000
    """episodes between schedule points"""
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
        self.block = (self.seed,) if self.block is None else tuple(self.block)
        self.body, self.head = tuple(self.body), tuple(self.head)
        block = all(is_count(s) for s in self.block) and self.seed in self.block
        layers = {
            k: (
                bool(getattr(self, k))
                and all(is_count(n, 1) for n in getattr(self, k)),
                "a non-empty tuple of layer sizes >= 1",
            )
            for k in ("body", "head")
        }
        check_fields(
            self,
            {
                "an integer >= 1": "episodes num_envs test_num_envs n_steps"
                " eta_repeat layer_stats_every",
                "an integer >= 0": "test_episodes seed",
                "a number in [0, 1]": "gamma",
                "a number in [0, 1)": "explore",
                "a number > 0 or None": "lr",
                "a finite number > 0": "reward_scale",
                "a finite number >= 0": "value_coef entropy_coef",
            },
            block=(
                block and len(set(self.block)) == len(self.block),
                "distinct seeds >= 0 that include seed",
            ),
            train_start=(self.train_start in ("empty", "random"), "empty or random"),
            **layers,
        )
        super().__post_init__()  # the GM settings: GMAdam's checks

    def optimizer_kwargs(self) -> dict[str, Any]:
        """GMAdam's arguments, with the paper's per-method defaults filled in."""
        start = (
            PAPER_ETA_START.get(self.method, 0)
            if self.eta_start is None
            else self.eta_start
        )
        if (
            start == "first_any_success"
        ):  # which successes count is the trainer's concern
            start = "first_success"
        lr = self.lr if self.lr is not None else PAPER_LR[self.method]
        return {**self.gm_kwargs(), "lr": lr, "eta_start": start}


class BatchedLinear(nn.Module):
    """R linear layers' parameters, features first (weight (R, out, in), bias
    (R, out, 1)): one `baddbmm`, twice as fast as (R, B, in) when small."""

    def __init__(self, runs: int, n_in: int, n_out: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(runs, n_out, n_in))
        self.bias = nn.Parameter(torch.empty(runs, n_out, 1))


class ActorCritic(nn.Module):
    """R actor-critic networks as one: a shared Sigmoid body with a ReLU
    actor head (10 logits) and a ReLU critic head (one value).  Input
    (R, 29, B), output logits (R, 10, B) and values (R, B)."""

    def __init__(self, runs: int, body: tuple[int, ...], head: tuple[int, ...]) -> None:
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

    def forward(self, obs: torch.Tensor, critic: bool = True) -> Any:
        """Logits (R, 10, B) and, if `critic`, values (R, B)."""
        h = self._stack(self.body, obs, torch.sigmoid)
        logits = self._stack(self.actor, h, torch.relu)
        if not critic:
            return logits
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
    returns, following = np.empty(rewards.shape, np.float32), values[-1]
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
    S, n = len(rngs), obs.shape[0] // len(rngs)
    with torch.no_grad():
        x = torch.from_numpy(obs).view(S, 1, n, N_OBS).transpose(2, 3)
        x = x.expand(S, 2, N_OBS, n).reshape(2 * S, N_OBS, n)
        logits = net(x, critic=False).view(S, 2, N_ACTIONS, n).numpy()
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
    config: A2CConfig, progress: bool | str | Callable[[int], None] = True
) -> list[RunResult]:
    """Train (then test) every seed of `config.block` at once; one result per
    seed, in block order.  `progress`: True for a tqdm bar (labelled with the
    method and seeds; a str: that label), False for none, or a callback
    ``progress(n)`` told of every n episodes done (training, then testing,
    S·(episodes + test_episodes) in all), e.g. a live button's bar."""
    from gmrl_lite.envs.optimal import optimal_task_time

    c, seeds = config, list(config.block)
    S, n, T, R = len(seeds), c.num_envs, c.n_steps, 2 * len(seeds)
    torch.set_num_threads(1)
    streams = STREAMS.items()
    rngs = {k: [np.random.default_rng([s, i]) for s in seeds] for k, i in streams}
    net = ActorCritic(R, c.body, c.head)  # both robots of seed s from one generator
    generators = [torch.Generator().manual_seed(s) for s in seeds]
    net.reset_parameters([g for g in generators for _ in range(2)])
    opt = GMAdam(net.named_parameters(), runs=R, **c.optimizer_kwargs())
    env = make_env(c, S * n, c.train_start)
    target = env.tables.target
    obs, _ = env.reset(seed=[int(g.integers(2**63)) for g in rngs["starts"]])
    run_of = np.arange(S * n) // n  # the run of each cell
    name = f"{c.method.upper()}, {S} seed" + "s" * (S > 1)
    name = progress if isinstance(progress, str) else name  # the bar's label
    log = EpisodeLog(S, target, opt, progress, S * (c.episodes + c.test_episodes), name)
    done_eps, final, count = np.zeros(S, np.int64), [None] * S, 0  # final: weights
    live, prev_done = np.ones(S * n, bool), np.zeros(S * n, bool)  # live: training
    ep_reward = np.zeros((S * n, 2))
    ep_start = np.rint(obs[:, 27:29] * target).astype(np.int64)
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
                js, runs, rank, index = number_episodes(js, n, done_eps, c.episodes)
                ok = log.add(
                    "train", info, js, runs, index, ep_reward[js], ep_start[js]
                )
                if c.eta_start != "first_any_success":  # count empty starts only
                    ok = ok & ~ep_start[js].any(1)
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
        bonus = (entropy * w).sum()
        loss = policy_loss + c.value_coef * value_loss - c.entropy_coef * bonus
        # -- the GM step, and what it measured ----------------------------------------
        opt.zero_grad()
        loss.backward()
        opt.step()
        count += 1
        stepped = [s for s in range(S) if final[s] is None]
        log.add_update(count, done_eps, stepped, count % c.layer_stats_every == 0)
        for s in finished:
            final[s] = {
                k: p.detach()[2 * s : 2 * s + 2].clone()
                for k, p in net.named_parameters()
            }
    # -- test: the frozen policies from the empty cell, no learning ---------------------
    with torch.no_grad():
        for k, p in net.named_parameters():
            p.copy_(torch.cat([final[s][k] for s in range(S)]))
    m, tests = c.test_num_envs, np.zeros(S, np.int64)
    env = make_env(c, S * m, "empty")
    obs, _ = env.reset()
    reward, done_prev = np.zeros((S * m, 2)), np.zeros(S * m, bool)
    while (tests < c.test_episodes).any():
        actions = act(net, obs, rngs["test"], c.test_greedy)
        obs, _, term_, trunc_, info = env.step(actions)
        reward += info["reward_per_robot"]
        done = term_ | trunc_
        js = np.flatnonzero(done & ~done_prev)
        js, runs, _, index = number_episodes(js, m, tests, c.test_episodes)
        log.add("test", info, js, runs, index, reward[js], np.zeros((len(js), 2), int))
        reward[done] = 0.0
        done_prev = done
    log.close()
    configs = [dataclasses.replace(c, seed=s) for s in seeds]  # one per run
    return log.results(configs, final, optimal_task_time(env.tables))


def make_env(c: A2CConfig, cells: int, start: str) -> RobotCellVectorEnv:
    """The vector env of `cells` cells with the config's rules."""
    rules = ("step_reward", "shared_reward", "finite_order", "split_loading")
    return RobotCellVectorEnv(cells, start=start, **{k: getattr(c, k) for k in rules})


def main(argv: list[str] | None = None) -> int:
    """`python -m gmrl_lite train robot-cell [--seeds 0-9] [options] --out DIR`."""
    import sys
    import time

    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite train robot-cell", description=__doc__.split("\n")[0]
    )
    add_arguments(parser, A2CConfig, skip=("block",))
    add = parser.add_argument
    add("--seeds", help="train these seeds at once, e.g. 0-9: OUT/seed-K per run")
    add("--out", type=Path, required=True, help="the run folder to write")
    add("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        block = parse_seeds(args.seeds) if args.seeds else (args.seed,)
        config = from_arguments(A2CConfig, args, seed=block[0], block=block)
        outs = [args.out / f"seed-{s}" for s in block] if args.seeds else [args.out]
        check_writable(args.out, outs)
    except (ValueError, OSError) as err:
        parser.error(str(err))
    started = time.perf_counter()
    results = train(config, progress=not args.no_progress)
    seconds = (time.perf_counter() - started) / len(results)
    command = ["python", "-m", "gmrl_lite", *sys.argv[1:]] if argv is None else None
    for result, out in zip(results, outs, strict=True):
        save(result, out, command, seconds)
    shown = [{"seed": r.config.seed, **r.summary} for r in results]
    print(json.dumps(shown[0] if len(shown) == 1 else shown, indent=2))
    return 0


__all__ = ["A2CConfig", "ActorCritic", "RunResult", "main", "train"]
