"""Pictures of the robot cell: text (`ansi`), an RGB drawing, and an animation.

The drawing shows the two input buffers (IN1 above S1, where WP1 enters;
IN2 above S2, where WP2 enters), the three stations, the output buffer, the
two robots, the work pieces (WP1 blue, WP2 orange) and the delivered
counters; a locked cell gets a red frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from gmrl_lite.envs.cell_rules import LOCKED_OCCUPANCIES, WP1, WP2, decode_occupancy

COLORS = {WP1: "#1f77b4", WP2: "#ff7f0e"}
_SYMBOL = {0: " . ", WP1: "WP1", WP2: "WP2"}
# The drawing's layout on a 16 x 9 grid (30 px a unit): the lower-left corner
# of each 1 x 1 box, the robots' x and the counters' bars.  Every text is
# 13 pt at 80 dpi, so >= 9 pt where notebook 02 shows the frame.
_BOXES = {"IN1": (5, 6.7), "IN2": (7.5, 6.7), "S1": (5, 4.2), "S2": (7.5, 4.2)}
_BOXES.update({"S3": (10, 4.2), "OUT": (7.5, 1.4)})
_ROBOTS = ((1.3, "SCARA"), (13.3, "6-axis"))
_BAR_X, _BAR_W, _BAR_Y = 12.0, 3.7, (1.9, 1.0)
_TEXT = dict(ha="center", va="top", fontsize=13)


def frame(mode: str, tables: Any, state: int, steps: int) -> str | np.ndarray:
    """The `mode` ("ansi" or "rgb_array") picture of `state`, a row of `tables`."""
    d = tables.delivered[state]
    args = (decode_occupancy(int(tables.occupancy[state])), (int(d[0]), int(d[1])))
    draw = render_ansi if mode == "ansi" else render_rgb
    return draw(*args, tables.target, int(steps))


def render_ansi(
    occupancy: Sequence[int], delivered: Sequence[int], target: int, steps: int
) -> str:
    """The cell as three lines of text, with the two routes."""
    s1, s2, s3 = (_SYMBOL[int(c)] for c in occupancy)
    lock = "  LOCKED" if tuple(occupancy) in LOCKED_OCCUPANCIES else ""
    return (
        f"step {steps:4d}   WP1 {delivered[0]:3d}/{target}   "
        f"WP2 {delivered[1]:3d}/{target}{lock}\n"
        f"IN1(WP1) -> [S1 {s1}] -> [S2 {s2}] -> [S3 {s3}]   IN2(WP2) -> S2\n"
        f"SCARA   WP1: S1 S2 S3 OUT   WP2: S2 S3 S1 OUT   6-axis\n"
    )


def render_rgb(
    occupancy: Sequence[int], delivered: Sequence[int], target: int, steps: int
) -> np.ndarray:
    """The cell as an RGB image, uint8 (270, 480, 3)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, FancyBboxPatch, Rectangle

    fig = Figure(figsize=(6, 3.375), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1), xlim=(0, 16), ylim=(0, 9))
    ax.set_axis_off()
    locked = tuple(int(c) for c in occupancy) in LOCKED_OCCUPANCIES
    shared = dict(color="#dddddd", hatch="//", fill=False, lw=0)
    ax.add_patch(Rectangle((4.4, 3.9), 7.2, 1.6, **shared))  # the shared area
    pieces = dict(zip(("S1", "S2", "S3"), occupancy, strict=True), IN1=WP1, IN2=WP2)
    for name, (x, y) in _BOXES.items():
        edge = "red" if locked and name.startswith("S") else "black"
        style = dict(boxstyle="round,pad=0.1", fc="white", ec=edge, lw=2)
        ax.add_patch(FancyBboxPatch((x, y), 1.0, 1.0, **style))
        ax.text(x + 0.5, y - 0.2, name, **_TEXT)
        if piece := int(pieces.get(name, 0)):
            waiting = name.startswith("IN")  # the next piece to load: paler
            size, alpha = (0.3, 0.6) if waiting else (0.38, 1.0)
            ax.add_patch(
                Circle((x + 0.5, y + 0.5), size, color=COLORS[piece], alpha=alpha)
            )
            if not waiting:
                digit = dict(ha="center", va="center", color="white", fontsize=13)
                ax.text(x + 0.5, y + 0.5, str(piece), weight="bold", **digit)
    for x, label in _ROBOTS:
        ax.add_patch(Rectangle((x, 4.0), 1.4, 1.8, fc="#888888", ec="black"))
        ax.add_patch(Circle((x + 0.7, 6.3), 0.45, fc="#555555", ec="black"))
        ax.text(x + 0.7, 3.8, label, **_TEXT)
    for piece, d, y in zip((WP1, WP2), delivered, _BAR_Y, strict=True):
        ax.add_patch(Rectangle((_BAR_X, y), _BAR_W, 0.55, fc="white", ec="black"))
        width = _BAR_W * min(d / target, 1.0)
        ax.add_patch(Rectangle((_BAR_X, y), width, 0.55, color=COLORS[piece]))
        text = f"WP{piece} {d}/{target}"
        ax.text(_BAR_X - 0.2, y + 0.27, text, ha="right", va="center", fontsize=13)
    title = f"step {steps}" + ("   LOCKED" if locked else "")
    color = "red" if locked else "black"
    ax.text(0.3, 8.7, title, ha="left", va="top", fontsize=14, color=color)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def animate_episode(frames: Sequence[np.ndarray], fps: int = 4):
    """An inline (IPython HTML) animation of RGB frames, e.g. from `render()`."""
    from IPython.display import HTML
    from matplotlib import animation
    from matplotlib.figure import Figure

    if not len(frames):
        raise ValueError("frames must hold at least one image")
    h, w = frames[0].shape[:2]
    fig = Figure(figsize=(w / 80, h / 80), dpi=80)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    image = ax.imshow(frames[0])

    def show(k: int):
        image.set_data(frames[k])
        return (image,)

    anim = animation.FuncAnimation(
        fig, show, frames=len(frames), interval=1000 / fps, blit=True
    )
    return HTML(anim.to_jshtml(fps=fps, default_mode="once"))
