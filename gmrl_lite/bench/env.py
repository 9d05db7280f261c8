"""`python -m gmrl_lite bench env`: steps per second of the robot cell.

Measures, in one process, the single env (`gym.make`, as a user gets it)
beside `CartPole-v1`, and the numpy vector env beside Gymnasium's
`CartPoleVectorEnv` at N = 1, 64, 1024: medians of interleaved repeats, with
actions drawn in advance so only stepping is timed.  The last line is
`robot_cell_vs_cartpole=<single-env ratio>`.
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial

import gymnasium as gym

import gmrl_lite.envs  # noqa: F401  (registers gmrl_lite/RobotCell-v0)
from gmrl_lite.bench import rounds

ENVS = ("gmrl_lite/RobotCell-v0", "CartPole-v1")


def steps_per_second(env_id: str, num_envs: int, steps: int) -> float:
    """Steps per second of the single env (`num_envs` 0), or cell-steps per
    second of the vector env of `num_envs` cells (which resets by itself)."""
    if num_envs:
        mode = "vector_entry_point"
        env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode)
    else:
        env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [
        env.action_space.sample() for _ in range(min(steps, 64) if num_envs else steps)
    ]
    start = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[k % len(actions)])
        if not num_envs and (terminated or truncated):
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps * max(num_envs, 1) / elapsed


def main(argv: list[str]) -> int:
    """Print the table and the ratio line; returns 0."""
    parser = argparse.ArgumentParser(prog="python -m gmrl_lite bench env")
    parser.add_argument("--repeats", type=int, default=5, help="runs (median)")
    parser.add_argument("--steps", type=int, default=20000, help="single-env steps")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.steps < 1:
        parser.error("--repeats and --steps must be >= 1")
    print(f"{'':12s} {'N':>5s} {ENVS[0][10:]:>14s} {ENVS[1]:>14s} {'ratio':>7s}")
    ratios = []
    for n in (0, 1, 64, 1024):
        steps = max(50, args.steps // max(1, n // 8)) if n else args.steps
        runs = {e: partial(steps_per_second, e, n, steps) for e in ENVS}
        cell, cart = (statistics.median(v) for v in rounds(runs, args.repeats).values())
        ratios.append(cell / cart)
        name = "vector env" if n else "single env"
        row = f"{max(n, 1):5d} {cell:14,.0f} {cart:14,.0f} {ratios[-1]:7.2f}"
        print(f"{name:12s} {row}")
    print("(environment steps per second; vector env: cell-steps per second)")
    print(f"robot_cell_vs_cartpole={ratios[0]:.2f}")
    return 0
