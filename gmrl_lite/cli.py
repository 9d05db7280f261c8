"""The command line: `python -m gmrl_lite <command> ...`.

Each command is a module exposing `main(argv) -> int`, so its options live
beside the code they drive; this file only dispatches (`_target` says where).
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
"""`study NAME`: a short name for `sweep sweeps/<spec>`."""
CELL_STUDIES = ("robot-cell", "robot-cell-confounds")
"""`study NAME`: the robot-cell studies (gmrl_lite.cell_study)."""


def _target(command: str, name: str | None) -> tuple[str, list[str]]:
    """The module (under gmrl_lite) that runs `command name`, and the
    arguments it starts with."""
    if command == "train":
        return ("a2c", []) if name == "robot-cell" else ("ppo", [name])
    if command == "bench":
        return "bench." + name.replace("-", "_"), []
    if name in CELL_STUDIES:
        return "cell_study", [name]
    return "sweep", [str(SWEEPS / STUDIES[name])] if name else []


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run one command; returns the exit code."""
    bench_path = importlib.import_module("gmrl_lite.bench").__path__
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite",
        description="Gradient Monitored Reinforcement Learning: training, studies, sweeps, benchmarks.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser(
        "train", help="train one run: robot-cell (A2C) or a Gymnasium env id (PPO)"
    )
    train.add_argument(
        "name", metavar="env", help="robot-cell, or a Gymnasium id such as CartPole-v1"
    )
    study = sub.add_parser("study", help="run a full study and store it under data/")
    study.add_argument("name", choices=[*CELL_STUDIES, *STUDIES], help="which study")
    sub.add_parser("sweep", help="run a hyperparameter sweep from a spec file")
    bench = sub.add_parser("bench", help="run a benchmark and print its figures")
    benches = sorted(m.name.replace("_", "-") for m in pkgutil.iter_modules(bench_path))
    bench.add_argument("name", choices=benches, help="which benchmark")
    for p in (train, study, bench):
        p.add_argument("rest", nargs=argparse.REMAINDER, help="options of that command")
    args, rest = parser.parse_known_args(sys.argv[1:] if argv is None else argv)
    module, first = _target(args.command, getattr(args, "name", None))
    extra = [*first, *getattr(args, "rest", []), *rest]
    return int(importlib.import_module(f"gmrl_lite.{module}").main(extra) or 0)
