"""Helpers the notebooks share: values recorded for the tests, checks of the
`parameters` cell that stop a bad value with a clear message, frames as a GIF.

`record(name, value)` displays the value under a private MIME type only, so
JupyterLab shows nothing; papermill keeps it in the executed notebook, and
`read_records` gets it back for the tests to assert on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

RECORD_MIME = "application/x-gmrl-record+json"


def record(name: str, value: Any) -> Any:
    """Record a JSON-serialisable `value` under `name` in the notebook's output,
    invisibly (only the private MIME type is displayed)."""
    from IPython.display import display

    json.dumps(value)  # fail here, clearly, if the value cannot be stored
    display({RECORD_MIME: {name: value}}, raw=True)
    return value


def without_records(nb: dict) -> dict:
    """The notebook (a dict, changed in place) without its record outputs, e.g.
    before exporting it to HTML, where they would have no representation."""
    for cell in nb.get("cells", []):
        if "outputs" in cell:
            kept = [o for o in cell["outputs"] if RECORD_MIME not in o.get("data", {})]
            cell["outputs"] = kept
    return nb


def read_records(notebook: str | Path | dict) -> dict[str, Any]:
    """All values a notebook recorded, from an executed `.ipynb` (path or dict)."""
    if not isinstance(notebook, dict):
        notebook = json.loads(Path(notebook).read_text())
    found: dict[str, Any] = {}
    for cell in notebook.get("cells", []):
        for out in cell.get("outputs", []):
            value = out.get("data", {}).get(RECORD_MIME)
            if value is not None:
                found.update(json.loads(value) if isinstance(value, str) else value)
    return found


def check_number(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    high_open: bool = False,
    integer: bool = False,
) -> None:
    """Raise ValueError naming `name` unless `value` is a number in [low, high]
    (`high_open`: [low, high); `integer`: a whole number)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"parameter {name} must be a number, got {value!r}")
    if integer and int(value) != value:
        raise ValueError(f"parameter {name} must be a whole number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"parameter {name} must be finite, got {value!r}")
    lo = -math.inf if low is None else low
    hi = math.inf if high is None else high
    if value < lo or value > hi or (high_open and value == hi):
        left = "(" if low is None else "["
        right = ")" if high_open or high is None else "]"
        interval = f"{left}{lo}, {hi}{right}"
        raise ValueError(f"parameter {name} must be in {interval}, got {value!r}")


def check_choice(name: str, value: Any, allowed: Iterable[Any]) -> None:
    """Raise ValueError naming `name` unless `value` is one of `allowed`."""
    if value not in (allowed := list(allowed)):
        raise ValueError(f"parameter {name} must be one of {allowed}, got {value!r}")


def show(fig: Any) -> None:
    """Display a matplotlib figure once and close it (the inline backend
    would otherwise draw every figure still open a second time)."""
    import matplotlib.pyplot as plt
    from IPython.display import display

    display(fig)
    plt.close(fig)


def frames_to_gif(frames: Sequence[Any], fps: int = 20) -> bytes:
    """Frames (H×W×3 uint8 arrays) as an animated GIF, for inline display
    (no ffmpeg needed)."""
    import imageio.v3 as iio
    import numpy as np

    frames = [np.asarray(f, np.uint8) for f in frames]
    gif = dict(extension=".gif", duration=1000 // fps, loop=0)
    return iio.imwrite("<bytes>", frames, **gif)
