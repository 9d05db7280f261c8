"""`python -m gmrl_lite bench a2c`: what stepping many seeds at once buys.

For each batch size S: S seeds trained as one batched network (one `train`
call with `block` = the S seeds) against the same S seeds trained one at a
time, in alternating rounds in one process (one torch thread), so a shared
machine's drifts hit both alike.  Speed is training cell-steps per second
summed over the runs; the ratio is batch over one-at-a-time, the median over
rounds.  The last line is `a2c_batch_speedup=<ratio at the first size>`.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from gmrl_lite.a2c import A2CConfig, train
from gmrl_lite.optim import METHODS


def cell_steps_per_second(config: A2CConfig, blocks: list[tuple[int, ...]]) -> float:
    """Training cell-steps per second of `config` over `blocks` trained in turn."""
    started, steps = time.perf_counter(), 0
    for block in blocks:
        results = train(
            dataclasses.replace(config, seed=block[0], block=block),
            progress=False,
        )
        steps += sum(int(r.episodes.steps.sum()) for r in results)
    return steps / (time.perf_counter() - started)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite bench a2c", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--sizes", default="10,50", help="batch sizes S (default 10,50)"
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=200,
        help="training episodes per run (default 200)",
    )
    parser.add_argument(
        "--repeats", type=int, default=3, help="rounds per size (median; default 3)"
    )
    parser.add_argument("--method", default="m-wgm", choices=METHODS)
    args = parser.parse_args(argv)
    try:
        sizes = [int(s) for s in args.sizes.split(",")]
    except ValueError:
        parser.error(f"--sizes must be integers like 10,50, got {args.sizes!r}")
    if min(sizes) < 1 or args.episodes < 1 or args.repeats < 1:
        parser.error("--sizes, --episodes and --repeats must be >= 1")
    config = A2CConfig(method=args.method, episodes=args.episodes, test_episodes=0)
    train(config, progress=False)  # warm up
    print(f"A2C on the robot cell, {args.method}, {config.num_envs} cells per run, "
          f"{args.episodes} training episodes per run, 1 torch thread; "
          f"median of {args.repeats} alternating rounds")  # fmt: skip
    print(f"{'S':>4} {'batch steps/s':>14} {'one at a time':>14} {'speedup':>8}")
    first = None
    for S in sizes:
        seeds = tuple(range(S))
        batch, single, ratio = [], [], []
        for _ in range(args.repeats):
            batch.append(cell_steps_per_second(config, [seeds]))
            single.append(cell_steps_per_second(config, [(s,) for s in seeds]))
            ratio.append(batch[-1] / single[-1])
        speedup = statistics.median(ratio)
        first = speedup if first is None else first
        print(
            f"{S:>4} {statistics.median(batch):>14,.0f} {statistics.median(single):>14,.0f} {speedup:>8.2f}"
        )
    print(f"one run alone: {statistics.median(single):,.0f} cell-steps/s")
    print(f"a2c_batch_speedup={first:.2f}")
    return 0
