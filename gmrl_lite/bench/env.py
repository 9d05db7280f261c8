"""`python -m gmrl_lite bench env`: steps per second of the robot cell beside
`CartPole-v1` in one process: the single env (`gym.make`, as a user gets it)
and the numpy vector envs at N = 1, 64, 1024 (cell-steps per second), medians
of interleaved repeats, 64 actions drawn in advance so that only stepping is
timed.  Last line: `robot_cell_vs_cartpole=<single env>`.
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import gymnasium as gym

import gmrl_lite.envs  # noqa: F401  (registers gmrl_lite/RobotCell-v0)
from gmrl_lite.bench import medians

ENVS = ("gmrl_lite/RobotCell-v0", "CartPole-v1")


def steps_per_second(env_id: str, num_envs: int, steps: int) -> float:
    """Steps per second of the single env (`num_envs` 0) or cell-steps per
    second of a vector env (which resets its cells itself)."""
    vec = dict(num_envs=num_envs, vectorization_mode="vector_entry_point")
    env = gym.make_vec(env_id, **vec) if num_envs else gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(64)]
    start = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[k % 64])
        if not num_envs and (terminated or truncated):
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps * max(num_envs, 1) / elapsed


def main(argv: list[str]) -> int:
    """Print the table and the ratio line; returns 0."""
    parser = argparse.ArgumentParser(prog="python -m gmrl_lite bench env")
    parser.add_argument("--repeats", type=int, default=5, help="runs (median)")
    parser.add_argument("--steps", type=int, default=20000, help="env steps")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.steps < 1:
        parser.error("--repeats and --steps must be >= 1")
    print(f"{'':12s} {'N':>5s} {ENVS[0][10:]:>14s} {ENVS[1]:>14s} {'ratio':>7s}")
    ratios = []
    for n in (0, 1, 64, 1024):
        steps = max(50, args.steps // max(1, n // 8)) if n else args.steps
        runs = {e: partial(steps_per_second, e, n, steps) for e in ENVS}
        cell, cart = medians(runs, args.repeats).values()
        ratios.append(cell / cart)
        name = "vector env" if n else "single env"
        print(
            f"{name:12s} {max(n, 1):5d} {cell:14,.0f} {cart:14,.0f} {ratios[-1]:7.2f}"
        )
    print("(environment steps per second; vector env: cell-steps per second)")
    print(f"robot_cell_vs_cartpole={ratios[0]:.2f}")
    return 0
