"""Two reference controllers for the cell, and loops that run episodes.

`RandomController` picks each robot's move uniformly: the floor a learner
must beat.  `RuleBasedController` is a hand-written supervisor that never
locks the cell; from the empty cell it takes 86 steps (the optimum is 83,
`optimal.optimal_task_time`).  Both map an observation (29,) to a joint
action (2,), or a batch (N, 29) to (N, 2).
"""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np

from gmrl_lite.envs.cell_rules import (
    EMPTY,
    LOADS,
    LOCKED_OCCUPANCIES,
    MOVES,
    N_ACTIONS,
    N_OCC,
    WP1,
    WP2,
    decode_occupancy,
    step_occupancy,
)
from gmrl_lite.envs.robot_cell_vector import RobotCellVectorEnv

# What a move that runs is worth: unload > advance > load > wait, home.
_VALUE = [
    0 if p is None else 100 if d == "OUT" else 1 if m in LOADS else 10
    for m, (_, p, _, d) in enumerate(MOVES)
]


class RandomController:
    """Each robot picks one of its 10 moves uniformly at random."""

    def __init__(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.integers(0, N_ACTIONS, size=np.shape(obs)[:-1] + (2,))


def _best_table() -> np.ndarray:
    """best[occ, lagging type, open types (bit 1: WP1 short of its target, bit
    2: WP2)]: the joint action of the highest `_VALUE`, +0.5 for loading the
    lagging type, that neither locks the cell nor loads a finished type."""
    score = np.full((N_OCC, 3, 4, 100), -np.inf)
    for occ, a in itertools.product(range(N_OCC), range(100)):
        nxt, moved, _ = step_occupancy(decode_occupancy(occ), a // 10, a % 10)
        if nxt in LOCKED_OCCUPANCIES:
            continue
        ran = [m for r, m in enumerate((a // 10, a % 10)) if moved[r]]
        loads = [LOADS[m] for m in ran if m in LOADS]
        for lag, open_types in itertools.product((EMPTY, WP1, WP2), range(4)):
            if all(open_types & piece for piece in loads):
                value = sum(_VALUE[m] for m in ran) + 0.5 * loads.count(lag)
                score[occ, lag, open_types, a] = value
    return score.argmax(axis=-1)


class RuleBasedController:
    """Never lock, unload > advance > load, load only open types, lagging first."""

    def __init__(self) -> None:
        self.best = _best_table()  # (27, 3, 4) joint action

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        occ = obs[..., :27].argmax(-1)
        f1, f2 = obs[..., 27], obs[..., 28]
        lag = np.where(f1 < f2, WP1, np.where(f2 < f1, WP2, EMPTY))
        open_types = (f1 < 1).astype(int) * WP1 + (f2 < 1).astype(int) * WP2
        a = self.best[occ, lag, open_types]
        return np.stack([a // 10, a % 10], axis=-1)


def run_episode(
    env: gym.Env, controller: Any, *, seed: int | None = None, render: bool = False
) -> dict[str, Any]:
    """Play one episode; returns its figures (and frames if `render`)."""
    obs, info = env.reset(seed=seed)
    frames = [env.render()] if render else []
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(controller(obs))
        total += reward
        done = terminated or truncated
        if render:
            frames.append(env.render())
    return {
        "task_time": info["steps"],
        "return": total,
        "delivered": [int(x) for x in info["delivered"]],
        "delivered_by_robot": [int(x) for x in info["delivered_by_robot"]],
        "locked": bool(info["locked"]),
        "truncated": bool(truncated),
        "frames": frames,
    }


def evaluate(
    controller: Any, episodes: int, *, seed: int | None = 0, **kwargs: Any
) -> dict[str, np.ndarray]:
    """Run `episodes` episodes in one vector env; per-episode figures as arrays."""
    n = min(episodes, 256)
    envs = RobotCellVectorEnv(n, **kwargs)
    obs, _ = envs.reset(seed=seed)
    returns, target = np.zeros(n), envs.tables.target
    out: dict[str, list] = {"task_time": [], "return": [], "locked": [], "success": []}
    started = n  # episodes started so far
    active = np.ones(n, bool)
    while active.any():
        obs, reward, terminated, truncated, info = envs.step(controller(obs))
        returns += np.where(active, reward, 0.0)
        for k in np.flatnonzero((terminated | truncated) & active):
            out["task_time"].append(int(info["steps"][k]))
            out["return"].append(float(returns[k]))
            out["locked"].append(bool(info["locked"][k]))
            out["success"].append(bool((info["delivered"][k] == target).all()))
            returns[k] = 0.0
            if started < episodes:
                started += 1
            else:
                active[k] = False
    envs.close()
    return {k: np.array(v) for k, v in out.items()}
