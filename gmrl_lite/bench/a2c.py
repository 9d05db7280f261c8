"""`python -m gmrl_lite bench a2c`: what gradient monitoring costs the A2C trainer.

(1) Per method, from the same networks: the time of a rollout (n steps of
every cell) and of an update (both robots' A2C steps) replayed on one
recorded rollout.  Short chunks of each method alternate, in a rotating
order, for many rounds in one process (one torch thread), so a shared
machine's drifts hit every method alike; the medians' ratios to WOGM isolate
what gradient monitoring costs.  (2) One full training run (default 5000
episodes, WOGM) is timed end to end.  The last line is
`a2c_gm_overhead_max=<worst GM/WOGM ratio of rollout + update>`.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from gmrl_lite.a2c import A2CConfig, Trainer, train
from gmrl_lite.optim import METHODS


def replaying_trainer(method: str, num_envs: int) -> tuple[Trainer, dict]:
    """A trainer of METHOD and the rollout it replays: every method starts
    from the same networks and replays the same recorded rollout, so the
    update's cost differs only by the gradient monitoring."""
    trainer = Trainer(
        A2CConfig(
            method=method, num_envs=num_envs, episodes=10**9, eta_start=0, eta_repeat=1
        )
    )
    batch = trainer.rollout()
    for _ in range(10):  # warm up: buckets, caches, compiled kernels
        trainer.update(batch)
    return trainer, batch


def time_chunk(trainer: Trainer, batch: dict, updates: int) -> tuple[float, float]:
    """(seconds per rollout, seconds per update) over UPDATES of each."""
    t0 = time.perf_counter()
    for _ in range(updates):
        trainer.rollout()
    t1 = time.perf_counter()
    for _ in range(updates):
        trainer.update(batch)
    t2 = time.perf_counter()
    return (t1 - t0) / updates, (t2 - t1) / updates


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite bench a2c", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--updates", type=int, default=20, help="updates per chunk (default 20)"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=40,
        help="rounds of one chunk per method (median; default 40)",
    )
    parser.add_argument(
        "--num-envs", type=int, default=A2CConfig.num_envs, help="cells per update"
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=5000,
        help="episodes of the full run (0: skip it)",
    )
    parser.add_argument(
        "--full-method", default="wogm", choices=METHODS, help="method of the full run"
    )
    args = parser.parse_args(argv)
    if args.updates < 1 or args.repeats < 1 or args.episodes < 0:
        parser.error("--updates and --repeats must be >= 1, --episodes >= 0")
    torch.set_num_threads(1)
    rollout: list[float] = []
    update: dict[str, list[float]] = {m: [] for m in METHODS}
    trainers = {m: replaying_trainer(m, args.num_envs) for m in METHODS}
    for r in range(args.repeats):  # rotating order: drifts of the machine hit all alike
        for m in METHODS[r % len(METHODS) :] + METHODS[: r % len(METHODS)]:
            roll_s, update_s = time_chunk(*trainers[m], args.updates)
            rollout.append(roll_s)
            update[m].append(update_s)
    roll = statistics.median(rollout)
    base = statistics.median(update["wogm"])
    print(
        f"A2C on the robot cell, {args.num_envs} cells, 1 torch thread; median of "
        f"{args.repeats} rounds of {args.updates} updates per method, interleaved"
    )
    print(
        f"rollout ({A2CConfig.n_steps} steps of every cell, both robots acting): {roll * 1e3:.3f} ms"
    )
    print(
        f"{'method':<7} {'update ms':>10} {'update vs WOGM':>15} {'rollout+update vs WOGM':>23}"
    )
    worst = 0.0
    for m in METHODS:
        t = statistics.median(update[m])
        total = (roll + t) / (roll + base)
        if m != "wogm":
            worst = max(worst, total)
        print(f"{m:<7} {t * 1e3:>10.3f} {t / base:>15.3f} {total:>23.3f}")
    if args.episodes:
        t0 = time.perf_counter()
        result = train(
            A2CConfig(
                method=args.full_method,
                episodes=args.episodes,
                test_episodes=0,
                num_envs=args.num_envs,
            ),
            progress=False,
        )
        seconds = time.perf_counter() - t0
        steps = int(result.episodes.steps.sum())
        print(
            f"full run: {args.full_method}, {args.episodes} training episodes, {steps} cell-steps, "
            f"{seconds:.1f} s ({steps / seconds:,.0f} cell-steps/s)"
        )
        print(f"a2c_full_run_seconds={seconds:.1f}")
    print(f"a2c_gm_overhead_max={worst:.3f}")
    return 0
