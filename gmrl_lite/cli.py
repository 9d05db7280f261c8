"""The command line: `python -m gmrl_lite <command> ...`.

Commands are small modules; each exposes `main(argv) -> int`.  `bench NAME`
runs `gmrl_lite.bench.NAME`.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import gmrl_lite.bench


def _benchmarks() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(gmrl_lite.bench.__path__))


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and run one command; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        prog="python -m gmrl_lite",
        description="Gradient Monitored Reinforcement Learning: benchmarks, training, studies.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    bench = sub.add_parser("bench", help="run a benchmark and print its figures")
    bench.add_argument("name", choices=_benchmarks(), help="which benchmark")
    bench.add_argument(
        "rest", nargs=argparse.REMAINDER, help="options of that benchmark"
    )
    args = parser.parse_args(argv)
    if args.command == "bench":
        module = importlib.import_module(f"gmrl_lite.bench.{args.name}")
        return int(module.main(args.rest) or 0)
    parser.error(f"unknown command {args.command!r}")  # pragma: no cover
    return 2
