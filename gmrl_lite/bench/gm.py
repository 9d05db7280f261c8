"""`python -m gmrl_lite bench gm`: the cost of one GM optimizer step, one torch
thread.  (a–c) Every method against `torch.optim.Adam(foreach=True)` on the
same parameters and gradients: the robot-cell A2C network, a 2×96 PPO
actor-critic, a 1M-parameter MLP.  (d) 20 robot-cell networks (10 seeds × 2
robots) in one `GMAdam(runs=20)` against 20 `GMAdam`s.  Medians of
interleaved repeats; last lines: `gm_step_ratio_max=<worst of a–c>` and
`gm_ensemble_speedup=<worst of d>`.
"""

from __future__ import annotations

import argparse
import itertools
import time
from functools import partial

import torch

from gmrl_lite.bench import medians
from gmrl_lite.optim import METHODS, GMAdam


def linear(*sizes: int) -> list[tuple[int, ...]]:
    """The weight and bias shapes of a stack of `torch.nn.Linear` layers."""
    return [s for a, b in itertools.pairwise(sizes) for s in ((b, a), (b,))]


NETWORKS = {  # parameter shapes: all an optimizer step sees
    # the paper's A2C: body 29→10→10; actor and critic heads 10→10→10→out
    "robot-cell": linear(29, 10, 10) + linear(10, 10, 10, 10) + linear(10, 10, 10, 1),
    # a CleanRL-style continuous actor-critic and its log-std
    "ppo-2x96": [(6,)] + linear(17, 96, 96, 6) + linear(17, 96, 96, 1),
    "mlp-1M": linear(256, 1024, 512, 256, 64),
}
GM = dict(lr=1e-5, lam=0.5, zeta=0.999, eta_start=0, eta_repeat=1)


def parameters(shapes: list[tuple[int, ...]]) -> list[torch.nn.Parameter]:
    """Random parameters of these shapes, with random gradients."""
    params = [torch.nn.Parameter(torch.randn(s) * 0.3) for s in shapes]
    for p in params:
        p.grad = torch.randn_like(p) * 1e-2
    return params


def seconds_per_step(opts: list[torch.optim.Optimizer], steps: int) -> float:
    """Seconds per step of `opts` stepped in turn, as one.  F-/U-WGM end an
    iteration before each step, so that (η_repeat = 1) they recompute their
    mask at every step: their worst case (in training they hold it)."""
    t0 = time.perf_counter()
    for opt in opts:
        recompute = opt.param_groups[0].get("method") in ("f-wgm", "u-wgm")
        for _ in range(steps):
            if recompute:
                opt.end_iteration()
            opt.step()
    return (time.perf_counter() - t0) / steps


def median_seconds(opts: dict[str, list], repeats: int, budget: float) -> dict:
    """Median seconds per step of each entry, repeats filling ~`budget` s."""
    for o in opts.values():  # warm up
        seconds_per_step(o, 3)
    first = seconds_per_step(next(iter(opts.values())), 10)
    steps = max(5, int(budget / max(first, 1e-7) / (repeats * len(opts))))
    return medians(
        {k: partial(seconds_per_step, o, steps) for k, o in opts.items()}, repeats
    )


def bench_network(name: str, repeats: int, budget: float) -> list[tuple]:
    """Rows (case, params, method, seconds, GM / Adam time) of one network."""
    torch.manual_seed(0)
    params = parameters(NETWORKS[name])
    opts = {"adam": [torch.optim.Adam(params, lr=1e-5, foreach=True)]}
    opts.update({m: [GMAdam(params, method=m, **GM)] for m in METHODS})
    t = median_seconds(opts, repeats, budget)
    n = sum(p.numel() for p in params)
    return [(name, n, k, v, v / t["adam"]) for k, v in t.items()]


def bench_ensemble(repeats: int, budget: float, runs: int = 20) -> list[tuple]:
    """Rows (case, params, method, seconds, 20 separate GMAdams' time / one
    GMAdam(runs=20)'s) over stacked robot-cell networks."""
    torch.manual_seed(0)
    stacked = parameters([(runs, *s) for s in NETWORKS["robot-cell"]])
    single = [parameters([p.shape[1:] for p in stacked]) for _ in range(runs)]
    n, rows = sum(p.numel() for p in stacked), []
    for m in METHODS:
        opts = {"one": [GMAdam(stacked, runs=runs, method=m, **GM)]}
        opts["separate"] = [GMAdam(ps, method=m, **GM) for ps in single]
        t = median_seconds(opts, repeats, budget / len(METHODS))
        rows.append((f"ensemble-{runs}", n, m, t["one"], t["separate"] / t["one"]))
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print the table and the two ratio lines; returns 0."""
    parser = argparse.ArgumentParser(prog="python -m gmrl_lite bench gm")
    add = parser.add_argument
    add("--repeats", type=int, default=7, help="repeats (median)")
    add("--seconds", type=float, default=6.0, help="budget per network")
    add("--networks", nargs="+", default=[*NETWORKS], choices=NETWORKS)
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.seconds <= 0:
        parser.error("--repeats must be >= 1 and --seconds > 0")
    torch.set_num_threads(1)
    reps, budget = args.repeats, args.seconds
    print(f"torch {torch.__version__}, 1 thread; median of {reps} interleaved repeats")
    print(f"{'case':<11} {'params':>9} {'method':<7} {'us/step':>10} {'ratio':>8}")
    nets = [r for name in args.networks for r in bench_network(name, reps, budget)]
    ensemble = bench_ensemble(reps, budget)
    for case, n, method, seconds, ratio in nets + ensemble:
        print(f"{case:<11} {n:>9} {method:<7} {seconds * 1e6:>10.1f} {ratio:>8.2f}")
    print("(a-c: GM / Adam(foreach) time; ensemble: 20 GMAdams / one GMAdam(runs=20))")
    print(f"gm_step_ratio_max={max(r[4] for r in nets if r[2] != 'adam'):.3f}")
    print(f"gm_ensemble_speedup={min(r[4] for r in ensemble):.2f}")
    return 0
