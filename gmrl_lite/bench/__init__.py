"""Benchmarks: each module `NAME` here is `python -m gmrl_lite bench NAME`.
They print figures measured side by side in one process and end with
`key=value` lines; they are commands, never timed tests."""

from __future__ import annotations

import statistics
from collections.abc import Callable


def rounds(measure: dict[str, Callable[[], float]], repeats: int) -> dict[str, list]:
    """Each measurement `repeats` times in interleaved rounds (a, b, a, b,
    ...), so that a shared machine's drifts hit all alike."""
    out: dict[str, list] = {key: [] for key in measure}
    for _ in range(repeats):
        for key, fn in measure.items():
            out[key].append(fn())
    return out


def medians(measure: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """The median of each measurement over interleaved `rounds`."""
    return {k: statistics.median(v) for k, v in rounds(measure, repeats).items()}
