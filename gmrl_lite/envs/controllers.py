"""Two reference controllers for the cell, and a loop that runs an episode.

`RandomController` picks each robot's move uniformly: the floor a learner
must beat.  `RuleBasedController` is a hand-written supervisor: among the
100 joint moves it takes the one that advances work pieces furthest, never
lets a WP1 stand upstream of (left of) a WP2 - two such pieces face each
other on the line and can never pass, so the cell is bound to lock - and
favours the type that lags behind.  Both map an observation (29,) to a joint
action (2,), or a batch (N, 29) to (N, 2).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from gmrl_lite.envs.robot_cell import (
    EMPTY,
    MOVES,
    N_ACTIONS,
    N_OCC,
    WP1,
    WP2,
    decode_occupancy,
    step_occupancy,
)


def facing(cells: tuple[int, int, int]) -> bool:
    """A WP1 left of a WP2: they can never pass, every path ends locked.

    True for the two locked states and for five dead ends that are not
    locked yet (a move is possible, but none leads out).
    """
    wp1 = [k for k, c in enumerate(cells) if c == WP1]
    wp2 = [k for k, c in enumerate(cells) if c == WP2]
    return bool(wp1 and wp2 and min(wp1) < max(wp2))


# How far a move takes its piece along its route (loads 1 ... unloads 4).
_PROGRESS = {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 1, 6: 2, 7: 3, 8: 4, 9: 0}


class RandomController:
    """Each robot picks one of its 10 moves uniformly at random."""

    def __init__(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        shape = obs.shape[:-1] + (2,)
        return self.rng.integers(0, N_ACTIONS, size=shape)


def _score_table() -> np.ndarray:
    """score[occ, lagging type, joint action]; -inf for moves into a dead end.

    Each move scores 10 per stage its piece advances (load 1 ... unload 4),
    +5 if it moves the lagging type; loading the leading type is vetoed, so
    the types take turns and stay level.
    """
    score = np.zeros((N_OCC, 3, 100))
    for occ in range(N_OCC):
        cells = decode_occupancy(occ)
        for a in range(100):
            nxt, moved, _ = step_occupancy(cells, a // 10, a % 10)
            if facing(nxt):
                score[occ, :, a] = -np.inf
                continue
            for lag in (EMPTY, WP1, WP2):
                value = 0.0
                for robot, move in enumerate((a // 10, a % 10)):
                    if not moved[robot]:
                        continue
                    piece = MOVES[move][1]
                    value += 10 * _PROGRESS[move] + (5 if piece == lag else 0)
                    if _PROGRESS[move] == 1 and lag not in (EMPTY, piece):
                        value -= 1000
                score[occ, lag, a] = value
    return score


class RuleBasedController:
    """A hand-written supervisor: greedy progress, no dead ends, keep types level."""

    def __init__(self) -> None:
        self.score = _score_table()
        self.best = self.score.argmax(axis=-1)  # (27, 3) joint action

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        occ = obs[..., :27].argmax(-1)
        f1, f2 = obs[..., 27], obs[..., 28]
        lag = np.where(f1 < f2, WP1, np.where(f2 < f1, WP2, EMPTY))
        a = self.best[occ, lag]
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
