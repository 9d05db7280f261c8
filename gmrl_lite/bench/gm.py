"""`python -m gmrl_lite bench gm`: the cost of one GM optimizer step.

(a–c) Times one `step()` of every method against
`torch.optim.Adam(foreach=True)` on the same parameters and gradients, in one
process, one torch thread, for three network sizes: (a) the paper's
robot-cell A2C network, (b) a 2×96 PPO actor-critic, (c) an MLP of about 1M
parameters.  (d) An ensemble: 20 robot-cell networks (10 seeds × 2 robots)
stacked in one `GMAdam(runs=20)` against 20 separate `GMAdam`s, per method.
Timings are medians over interleaved repeats.  The last two lines are
`gm_step_ratio_max=<worst GM/Adam ratio of a–c>` and
`gm_ensemble_speedup=<worst speedup of d>`.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from gmrl_lite.optim import METHODS, GMAdam


def robot_cell_net() -> torch.nn.Module:
    """29 inputs; body 2×10 (Sigmoid); actor and critic heads 2×10 (ReLU)."""
    body = torch.nn.Sequential(
        torch.nn.Linear(29, 10),
        torch.nn.Sigmoid(),
        torch.nn.Linear(10, 10),
        torch.nn.Sigmoid(),
    )

    def head(out: int) -> torch.nn.Module:
        return torch.nn.Sequential(
            torch.nn.Linear(10, 10),
            torch.nn.ReLU(),
            torch.nn.Linear(10, 10),
            torch.nn.ReLU(),
            torch.nn.Linear(10, out),
        )

    return torch.nn.ModuleDict({"body": body, "actor": head(10), "critic": head(1)})


def ppo_net(obs: int = 17, act: int = 6, hidden: int = 96) -> torch.nn.Module:
    """A CleanRL-style continuous actor-critic with two hidden layers each."""

    def mlp(out: int) -> torch.nn.Module:
        return torch.nn.Sequential(
            torch.nn.Linear(obs, hidden),
            torch.nn.Tanh(),
            torch.nn.Linear(hidden, hidden),
            torch.nn.Tanh(),
            torch.nn.Linear(hidden, out),
        )

    net = torch.nn.ModuleDict({"actor": mlp(act), "critic": mlp(1)})
    net.register_parameter("logstd", torch.nn.Parameter(torch.zeros(act)))
    return net


def big_net() -> torch.nn.Module:
    """About 1M parameters."""
    sizes = [256, 1024, 512, 256, 64]
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=False):
        layers += [torch.nn.Linear(a, b), torch.nn.ReLU()]
    return torch.nn.Sequential(*layers[:-1])


NETWORKS = {"robot-cell": robot_cell_net, "ppo-2x96": ppo_net, "mlp-1M": big_net}


def time_steps(
    opt: torch.optim.Optimizer, steps: int, recompute: bool = False
) -> float:
    """Seconds per step, over `steps` steps; RECOMPUTE ends an iteration before
    each step, so that F-/U-WGM (η_repeat = 1) recompute their mask at every
    step: their worst case (in training they hold it between recomputations)."""
    t0 = time.perf_counter()
    for _ in range(steps):
        if recompute:
            opt.end_iteration()
        opt.step()
    return (time.perf_counter() - t0) / steps


def interleaved(
    opts: dict, repeats: int, budget: float, method: str | None = None
) -> dict[str, float]:
    """Median seconds per step of each optimizer (a list of optimizers is
    stepped one after another, as one), over interleaved repeats, so drifts
    of the machine hit all alike; F-/U-WGM recompute at every step."""
    runs = {k: v if isinstance(v, list) else [v] for k, v in opts.items()}

    def chunk(key: str, steps: int) -> float:
        recompute = (method or key) in ("f-wgm", "u-wgm")
        return sum(time_steps(o, steps, recompute) for o in runs[key])

    for key in runs:  # warm up
        chunk(key, 3)
    first = next(iter(runs))
    steps = max(5, int(budget / max(chunk(first, 10), 1e-7) / (repeats * len(runs))))
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):
        for key in runs:
            times[key].append(chunk(key, steps))
    return {k: statistics.median(v) for k, v in times.items()}


def gm_kwargs(method: str) -> dict:
    return dict(lr=1e-5, method=method, lam=0.5, zeta=0.999, eta_start=0, eta_repeat=1)


def bench_network(name: str, repeats: int, budget: float) -> list[dict]:
    """Median step time of Adam and of each GM method on one network."""
    torch.manual_seed(0)
    params = list(NETWORKS[name]().parameters())
    for p in params:
        p.grad = torch.randn_like(p) * 1e-2
    opts = {"adam": torch.optim.Adam(params, lr=1e-5, foreach=True)}
    opts.update({m: GMAdam(params, **gm_kwargs(m)) for m in METHODS})
    t = interleaved(opts, repeats, budget)
    n = sum(p.numel() for p in params)
    return [
        {"case": name, "params": n, "method": k, "us": v * 1e6, "ratio": v / t["adam"]}
        for k, v in t.items()
    ]


def bench_ensemble(repeats: int, budget: float, runs: int = 20) -> list[dict]:
    """One GMAdam(runs=20) over stacked robot-cell networks against 20
    separate GMAdams (ratio: separate time / ensemble time)."""
    torch.manual_seed(0)
    shapes = [p.shape for p in robot_cell_net().parameters()]
    stacked = [torch.nn.Parameter(torch.randn(runs, *s) * 0.3) for s in shapes]
    single = [
        [torch.nn.Parameter(p[k].detach().clone()) for p in stacked]
        for k in range(runs)
    ]
    for p in [*stacked, *(q for ps in single for q in ps)]:
        p.grad = torch.randn_like(p) * 1e-2
    rows = []
    for method in METHODS:
        opts = {
            "ensemble": GMAdam(stacked, runs=runs, **gm_kwargs(method)),
            "separate": [GMAdam(ps, **gm_kwargs(method)) for ps in single],
        }
        t = interleaved(opts, repeats, budget / len(METHODS), method)
        rows.append(
            {
                "case": f"ensemble-{runs}",
                "params": runs * sum(s.numel() for s in shapes),
                "method": method,
                "us": t["ensemble"] * 1e6,
                "ratio": t["separate"] / t["ensemble"],
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite bench gm", description=__doc__
    )
    parser.add_argument(
        "--repeats", type=int, default=7, help="interleaved repeats (median)"
    )
    parser.add_argument(
        "--seconds", type=float, default=6.0, help="time budget per network"
    )
    parser.add_argument(
        "--networks", nargs="+", default=list(NETWORKS), choices=list(NETWORKS)
    )
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.seconds <= 0:
        parser.error("--repeats must be >= 1 and --seconds > 0")
    torch.set_num_threads(1)
    print(
        f"torch {torch.__version__}, 1 thread; median of {args.repeats} interleaved repeats"
    )
    print(f"{'case':<11} {'params':>9} {'method':<7} {'us/step':>10} {'ratio':>8}")
    worst, speedup = 0.0, float("inf")
    rows = [
        r
        for name in args.networks
        for r in bench_network(name, args.repeats, args.seconds)
    ]
    rows += bench_ensemble(args.repeats, args.seconds)
    for row in rows:
        print(
            f"{row['case']:<11} {row['params']:>9} {row['method']:<7} "
            f"{row['us']:>10.1f} {row['ratio']:>8.2f}"
        )
        if row["case"].startswith("ensemble"):
            speedup = min(speedup, row["ratio"])
        elif row["method"] != "adam":
            worst = max(worst, row["ratio"])
    print(
        "(a-c: GM / Adam(foreach) time; ensemble: 20 separate GMAdams / one GMAdam(runs=20))"
    )
    print(f"gm_step_ratio_max={worst:.3f}")
    print(f"gm_ensemble_speedup={speedup:.2f}")
    return 0
