"""Benchmarks: each module `NAME` here is `python -m gmrl_lite bench NAME`.

Benchmarks print figures measured in one process and end with one
`key=value` line; they are commands, never timed tests.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def rounds(measure: dict[str, Callable[[], Any]], repeats: int) -> dict[str, list]:
    """Each measurement `repeats` times, in interleaved rounds (a, b, a, b,
    ...), so that the drifts of a shared machine hit all of them alike."""
    out: dict[str, list] = {key: [] for key in measure}
    for _ in range(repeats):
        for key, fn in measure.items():
            out[key].append(fn())
    return out
