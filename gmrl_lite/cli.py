"""The command line: `python -m gmrl_lite <command> ...`.

Each command is a small module exposing `main(argv) -> int`; this file only
dispatches, so a command's options live beside the code they drive:

    train robot-cell ...   gmrl_lite.a2c           (the two-robot A2C)
    train ENV_ID ...       gmrl_lite.ppo           (PPO on Gymnasium envs)
    study robot-cell ...   gmrl_lite.cell_study    (the paper's robot-cell study)
    study robot-cell-confounds ...  gmrl_lite.cell_study  (the same claims, confounds controlled)
    study NAME ...         gmrl_lite.sweep         (a PPO study: sweeps/STUDIES[NAME])
    sweep SPEC ...         gmrl_lite.sweep         (a hyperparameter sweep)
    bench NAME ...         gmrl_lite.bench.NAME    (a benchmark)
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

SWEEPS = Path(__file__).resolve().parents[1] / "sweeps"
STUDIES = {
    "cartpole": "cartpole_study.toml",
    "mujoco-small": "mujoco_small.toml",
    "mujoco-issue": "mujoco_issue.toml",
    "mujoco-paper": "mujoco_paper.toml",
    "atari-small": "atari_small.toml",
    "atari-paper": "atari_paper.toml",
}
"""`study NAME`: a short name for `sweep sweeps/<spec>` (robot-cell: cell_study)."""


def _modules(package: str) -> list[str]:
    try:
        pkg = importlib.import_module(package)
    except ModuleNotFoundError:
        return []
    return sorted(m.name.replace("_", "-") for m in pkgutil.iter_modules(pkg.__path__))


def _run(module: str, argv: list[str]) -> int:
    return int(importlib.import_module(module).main(argv) or 0)


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run one command; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite",
        description="Gradient Monitored Reinforcement Learning: training, studies, sweeps, benchmarks.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser(
        "train", help="train one run: robot-cell (A2C) or a Gymnasium env id (PPO)"
    )
    train.add_argument("env", help="robot-cell, or a Gymnasium id such as CartPole-v1")
    study = sub.add_parser("study", help="run a full study and store it under data/")
    study.add_argument(
        "name",
        choices=["robot-cell", "robot-cell-confounds", *STUDIES],
        help="which study",
    )
    sub.add_parser("sweep", help="run a hyperparameter sweep from a spec file")
    bench = sub.add_parser("bench", help="run a benchmark and print its figures")
    bench.add_argument(
        "name", choices=_modules("gmrl_lite.bench"), help="which benchmark"
    )
    for p in (train, study, bench):
        p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that command")
    args, rest = parser.parse_known_args(argv)
    if args.command == "train":
        extra = [*args.rest, *rest]
        if args.env == "robot-cell":
            return _run("gmrl_lite.a2c", extra)
        return _run("gmrl_lite.ppo", [args.env, *extra])
    if args.command == "study" and args.name.startswith("robot-cell"):
        return _run("gmrl_lite.cell_study", [args.name, *args.rest, *rest])
    if args.command == "study":
        spec = SWEEPS / STUDIES[args.name]
        return _run("gmrl_lite.sweep", [str(spec), *args.rest, *rest])
    if args.command == "sweep":
        return _run("gmrl_lite.sweep", rest)
    return _run(f"gmrl_lite.bench.{args.name.replace('-', '_')}", [*args.rest, *rest])
