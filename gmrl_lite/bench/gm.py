"""`python -m gmrl_lite bench gm`: the cost of one GM optimizer step.

Times one `step()` of every method against `torch.optim.Adam(foreach=True)`
on the same parameters and gradients, in one process, one torch thread,
for three network sizes: (a) the paper's robot-cell A2C network, (b) a
2×96 PPO actor-critic, (c) an MLP of about 1M parameters.  Timings are
medians over interleaved repeats; the ratio is GM time / Adam time.  The
last line is `gm_step_ratio_max=<worst ratio>`.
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


def bench_network(name: str, repeats: int, budget: float) -> list[dict]:
    """Median step time of Adam and of each GM method on one network."""
    torch.manual_seed(0)
    net = NETWORKS[name]()
    params = list(net.parameters())
    for p in params:
        p.grad = torch.randn_like(p) * 1e-2
    n_params = sum(p.numel() for p in params)
    opts = {"adam": torch.optim.Adam(params, lr=1e-5, foreach=True)}
    for method in METHODS:
        kw = dict(lam=0.5, zeta=0.999, eta_start=0, eta_repeat=1)
        opts[method] = GMAdam(params, lr=1e-5, method=method, **kw)
    for opt in opts.values():  # warm up, and size the batches of steps
        time_steps(opt, 5)
    per_step = time_steps(opts["adam"], 20)
    steps = max(5, int(budget / max(per_step, 1e-7) / (repeats * len(opts))))
    times: dict[str, list[float]] = {k: [] for k in opts}
    for _ in range(repeats):  # interleaved, so drifts of the machine hit all alike
        for key, opt in opts.items():
            times[key].append(time_steps(opt, steps, key in ("f-wgm", "u-wgm")))
    adam = statistics.median(times["adam"])
    rows = []
    for key in opts:
        t = statistics.median(times[key])
        rows.append(
            {
                "network": name,
                "params": n_params,
                "method": key,
                "us_per_step": t * 1e6,
                "ratio": t / adam,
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
    print(f"{'network':<11} {'params':>9} {'method':<7} {'us/step':>10} {'vs Adam':>8}")
    worst = 0.0
    for name in args.networks:
        for row in bench_network(name, args.repeats, args.seconds):
            print(
                f"{row['network']:<11} {row['params']:>9} {row['method']:<7} "
                f"{row['us_per_step']:>10.1f} {row['ratio']:>8.2f}"
            )
            if row["method"] != "adam":
                worst = max(worst, row["ratio"])
    print(f"gm_step_ratio_max={worst:.3f}")
    return 0
