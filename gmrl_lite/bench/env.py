"""`python -m gmrl_lite bench env`: steps per second of the robot cell.

Measures, in one process, the single env (`gym.make`, as a user gets it)
beside `CartPole-v1`, and the numpy vector env beside Gymnasium's
`CartPoleVectorEnv` at N = 1, 64, 1024.  Each figure is the median of
several repeats; actions are drawn in advance so only stepping is timed.
The last line is `robot_cell_vs_cartpole=<single-env ratio>`.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym

import gmrl_lite.envs  # noqa: F401  (registers gmrl_lite/RobotCell-v0)

CELL = "gmrl_lite/RobotCell-v0"


def _single(env_id: str, steps: int) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def _vector(env_id: str, num_envs: int, steps: int) -> float:
    envs = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point"
    )
    envs.reset(seed=0)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(min(steps, 64))]
    start = time.perf_counter()
    for k in range(steps):
        envs.step(actions[k % len(actions)])
    elapsed = time.perf_counter() - start
    envs.close()
    return steps * num_envs / elapsed


def main(argv: list[str]) -> int:
    """Print the table and the ratio line; returns 0."""
    parser = argparse.ArgumentParser(prog="python -m gmrl_lite bench env")
    parser.add_argument(
        "--repeats", type=int, default=5, help="median of this many runs"
    )
    parser.add_argument(
        "--steps", type=int, default=20000, help="single-env steps per run"
    )
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.steps < 1:
        parser.error("--repeats and --steps must be >= 1")

    def median(fn, *a) -> float:
        return statistics.median(fn(*a) for _ in range(args.repeats))

    rows = []
    cell = median(_single, CELL, args.steps)
    cart = median(_single, "CartPole-v1", args.steps)
    rows.append(("single env", 1, cell, cart))
    for n in (1, 64, 1024):
        vsteps = max(50, args.steps // max(1, n // 8))
        rows.append(
            (
                "vector env",
                n,
                median(_vector, CELL, n, vsteps),
                median(_vector, "CartPole-v1", n, vsteps),
            )
        )
    print(
        f"{'':12s} {'N':>5s} {'RobotCell-v0':>14s} {'CartPole-v1':>14s} {'ratio':>7s}"
    )
    for name, n, a, b in rows:
        print(f"{name:12s} {n:5d} {a:14,.0f} {b:14,.0f} {a / b:7.2f}")
    print("(environment steps per second; vector env: cell-steps per second)")
    print(f"robot_cell_vs_cartpole={cell / cart:.2f}")
    return 0
