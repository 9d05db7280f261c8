"""`python -m gmrl_lite bench a2c`: what stepping many seeds at once buys.

For each batch size S: S seeds trained as one batched network (one `train`
call, `block` = the S seeds) against the same S seeds one at a time, in
alternating rounds: training cell-steps per second summed over the runs and
their ratio (median over rounds).  Last line: `a2c_batch_speedup=<first S>`.
"""

from __future__ import annotations

import argparse
import dataclasses
import operator
import statistics
import time
from functools import partial

from gmrl_lite.a2c import A2CConfig, train
from gmrl_lite.bench import rounds
from gmrl_lite.optim import METHODS


def cell_steps_per_second(config: A2CConfig, blocks: list[tuple[int, ...]]) -> float:
    """Training cell-steps per second of `config` over `blocks` trained in turn."""
    started, steps = time.perf_counter(), 0
    for block in blocks:
        runs = train(
            dataclasses.replace(config, seed=block[0], block=block), progress=False
        )
        steps += sum(int(r.episodes.steps.sum()) for r in runs)
    return steps / (time.perf_counter() - started)


def main(argv: list[str] | None = None) -> int:
    """Print the table and the speedup line; returns 0."""
    parser = argparse.ArgumentParser(prog="python -m gmrl_lite bench a2c")
    add = parser.add_argument
    add("--sizes", default="10,50", help="batch sizes S, comma list")
    add("--episodes", type=int, default=200, help="episodes per run")
    add("--repeats", type=int, default=3, help="rounds (median)")
    add("--method", default="m-wgm", choices=METHODS)
    args = parser.parse_args(argv)
    sizes = [int(s) if s.isdigit() else 0 for s in args.sizes.split(",")]
    if min(*sizes, args.episodes, args.repeats) < 1:
        parser.error("--sizes (like 10,50), --episodes and --repeats must be >= 1")
    config = A2CConfig(method=args.method, episodes=args.episodes, test_episodes=0)
    train(config, progress=False)  # warm up
    print(
        f"A2C on the robot cell, {args.method}, {config.num_envs} cells per run, "
        f"{args.episodes} training episodes per run, 1 torch thread; "
        f"median of {args.repeats} alternating rounds"
    )
    print(f"{'S':>4} {'batch steps/s':>14} {'one at a time':>14} {'speedup':>8}")
    speedups = []
    for S in sizes:
        blocks = {"batch": [tuple(range(S))], "single": [(s,) for s in range(S)]}
        speed = partial(cell_steps_per_second, config)
        t = rounds({k: partial(speed, b) for k, b in blocks.items()}, args.repeats)
        speedups.append(statistics.median(map(operator.truediv, *t.values())))
        batch, single = (statistics.median(v) for v in t.values())
        print(f"{S:>4} {batch:>14,.0f} {single:>14,.0f} {speedups[-1]:>8.2f}")
    print(f"one run alone: {single:,.0f} cell-steps/s")
    print(f"a2c_batch_speedup={speedups[0]:.2f}")
    return 0
