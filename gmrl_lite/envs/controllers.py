"""Two reference controllers for the cell, and a loop that runs an episode.

`RandomController` picks each robot's move uniformly: the floor a learner
must beat.  `RuleBasedController` is a hand-written supervisor: among the
100 joint moves it never takes one that locks the cell, prefers unloading,
then advancing, then loading, loads only types still short of their target
and lets the lagging type go first.  With the routes of `robot_cell` (no
dead ends) that is enough: from the empty cell it delivers the 20 + 20
order in 86 steps (the optimum is 83, `optimal.optimal_task_time`).  Both
map an observation (29,) to a joint action (2,), or a batch (N, 29) to
(N, 2).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from gmrl_lite.envs.cell_rules import (
    EMPTY,
    LOCKED_OCCUPANCIES,
    MOVES,
    N_ACTIONS,
    N_OCC,
    WP1,
    WP2,
    decode_occupancy,
    step_occupancy,
)

# What a move that runs is worth: unloading first, then advancing, then
# loading; waiting and homing are worth nothing.
_VALUE = [
    0 if piece is None else 100 if dst == "OUT" else 1 if src in ("IN1", "IN2") else 10
    for _, piece, src, dst in MOVES
]
_LOADS = {
    m: piece for m, (_, piece, src, _) in enumerate(MOVES) if src in ("IN1", "IN2")
}


class RandomController:
    """Each robot picks one of its 10 moves uniformly at random."""

    def __init__(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        shape = obs.shape[:-1] + (2,)
        return self.rng.integers(0, N_ACTIONS, size=shape)


def _best_table() -> np.ndarray:
    """best[occ, lagging type, open types]: the rule-based joint action.

    `open types` is a 2-bit mask (1: WP1 still short of its target, 2: WP2).
    A joint action scores the `_VALUE` of the moves that run, +0.5 for
    loading the lagging type; moves into a locked state and loads of a
    finished type are never taken.
    """
    score = np.full((N_OCC, 3, 4, 100), -np.inf)
    for occ in range(N_OCC):
        cells = decode_occupancy(occ)
        for a in range(100):
            nxt, moved, _ = step_occupancy(cells, a // 10, a % 10)
            if nxt in LOCKED_OCCUPANCIES:
                continue
            ran = [m for r, m in enumerate((a // 10, a % 10)) if moved[r]]
            loads = [_LOADS[m] for m in ran if m in _LOADS]
            for lag in (EMPTY, WP1, WP2):
                for open_types in range(4):
                    if any(not open_types & piece for piece in loads):
                        continue
                    value = sum(_VALUE[m] for m in ran) + 0.5 * loads.count(lag)
                    score[occ, lag, open_types, a] = value
    return score.argmax(axis=-1)


class RuleBasedController:
    """A hand-written supervisor: never lock, unload > advance > load, keep types level."""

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
    from gmrl_lite.envs import make_robot_cell_vec

    n = min(episodes, 256)
    envs = make_robot_cell_vec(n, seed=seed, **kwargs)
    obs, _ = envs.reset(seed=seed)
    returns = np.zeros(n)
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
            out["success"].append(
                bool((info["delivered"][k] == envs.tables.target).all())
            )
            returns[k] = 0.0
            if started < episodes:
                started += 1
            else:
                active[k] = False
    envs.close()
    return {k: np.array(v) for k, v in out.items()}
