"""What a student would find hard to read in a figure: the tests' check that
every figure is readable at JupyterLab's default width (issue 21)."""

from __future__ import annotations

from typing import Any

from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.text import Text

from gmrl_lite.plots import DPI, MIN_FONT


def _drawn_texts(fig: Figure) -> list[Text]:
    """The visible, non-empty texts of a drawn figure (of the tick labels,
    only those of the ticks drawn)."""
    ticks: set[int] = set()
    drawn: list[Text] = []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ticks |= {id(tick.label1), id(tick.label2)}
            if ax.get_visible() and axis.get_visible():
                for tick in axis._update_ticks():
                    drawn += [tick.label1, tick.label2]
    drawn += [t for t in fig.findobj(Text) if id(t) not in ticks]
    return [
        t
        for t in drawn
        if t.get_visible()
        and t.get_text().strip()
        and (t.axes is None or t.axes.get_visible())
    ]


def _overlap(a: Any, b: Any, tolerance: float = 1.0) -> bool:
    width = min(a.x1, b.x1) - max(a.x0, b.x0)
    height = min(a.y1, b.y1) - max(a.y0, b.y0)
    return width > tolerance and height > tolerance


def layout_problems(
    fig: Figure, *, width: float = 900, min_font: float = MIN_FONT
) -> list[str]:
    """What a student would find hard to read in `fig` drawn as JupyterLab
    shows it (at `DPI`, tight bounding box, shrunk to `width` px when wider):
    text under `min_font` points there, text outside the figure (clipped in
    a widget's PNG), a panel's annotation beyond its sides, texts that
    overlap, a legend over bars or points."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)
    dpi = fig.dpi
    fig.set_dpi(DPI)
    try:
        return _problems(fig, width, min_font)
    finally:
        fig.set_dpi(dpi)


def _problems(fig: Figure, width: float, min_font: float) -> list[str]:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    shown = (fig.get_tightbbox(renderer).width + 0.2) * DPI  # inches + padding
    scale = min(1.0, width / shown)
    problems = []
    texts = [(t, t.get_window_extent(renderer)) for t in _drawn_texts(fig)]
    box = fig.bbox
    for t, bb in texts:
        name = repr(t.get_text()[:40])
        if t.get_fontsize() * scale < min_font - 1e-6:
            size = t.get_fontsize() * scale
            problems.append(f"{name}: {size:.1f} pt as shown (under {min_font:g})")
        if bb.x0 < box.x0 - 1 or bb.y0 < box.y0 - 1:
            problems.append(f"{name}: outside the figure (clipped)")
        elif bb.x1 > box.x1 + 1 or bb.y1 > box.y1 + 1:
            problems.append(f"{name}: outside the figure (clipped)")
    for i, (t, bb) in enumerate(texts):
        for u, cc in texts[i + 1 :]:
            tilted = t.get_rotation() % 90 and u.get_rotation() % 90
            if not tilted and _overlap(bb, cc):
                problems.append(f"{t.get_text()[:30]!r} overlaps {u.get_text()[:30]!r}")
    for ax in fig.axes:
        for t in ax.texts:
            bb = t.get_window_extent(renderer)
            inside = ax.bbox.x0 - 1 <= bb.x0 and bb.x1 <= ax.bbox.x1 + 1
            if t.get_visible() and t.get_text() and not inside:
                problems.append(f"{t.get_text()[:40]!r}: outside its panel")
        legend = ax.get_legend()
        if legend is None or not legend.get_visible():
            continue
        lb = legend.get_window_extent(renderer)
        bars = [p.get_window_extent(renderer) for p in ax.patches if p.get_visible()]
        points = [
            xy
            for c in ax.collections
            if isinstance(c, PathCollection) and len(c.get_offsets())
            for xy in c.get_offset_transform().transform(c.get_offsets())
        ]
        if any(b.width > 1 and b.height > 1 and _overlap(lb, b) for b in bars) or any(
            lb.contains(x, y) for x, y in points
        ):
            problems.append(f"the legend of {ax.get_title()[:30]!r} covers the data")
    return problems
