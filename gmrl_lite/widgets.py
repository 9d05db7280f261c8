"""ipywidgets helpers the notebooks share.

`slider_explorer(render, sliders)` redraws a figure when a slider is
released (the sliders should have ``continuous_update=False``).  Each figure
is made once per slider position: positions are rounded to the slider's
step and cached, so a revisited position answers at once.  The figure is
shown as an inline PNG (image/png) in an `ipywidgets.Output` (the browser test looks for
a slider labelled exactly ``λ`` and checks that the image changes with it).

`live_button(run, total)` is a button that runs a short training with a
tqdm progress bar (`run` gets ``advance(n)``, for the trainer's progress
callback) and shows the figure it returns; a `run` whose inputs are not
ready yet (a NameError, or `NotReady`) is answered in one line.

A saved notebook does not keep widget output: draw the default result as a
plain figure as well.
"""

from __future__ import annotations

import base64
import io
import traceback
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import Any

import ipywidgets as widgets
import matplotlib.pyplot as plt
from matplotlib.figure import Figure


def lam_slider(value: float = 0.5, **kwargs: Any) -> widgets.FloatSlider:
    """The λ slider every notebook uses (label exactly "λ")."""
    options = dict(min=0.0, max=2.0, step=0.05, readout_format=".2f")
    options.update(kwargs)
    return widgets.FloatSlider(
        value=value, description="λ", continuous_update=False, **options
    )


def zeta_slider(value: float = 0.99, **kwargs: Any) -> widgets.FloatSlider:
    """The ζ slider every notebook uses (label exactly "ζ")."""
    options = dict(min=0.9, max=0.999, step=0.001, readout_format=".3f")
    options.update(kwargs)
    return widgets.FloatSlider(
        value=value, description="ζ", continuous_update=False, **options
    )


def figure_png(fig: Figure, dpi: int = 100) -> bytes:
    """The figure as PNG bytes, at the inline backend's 100 dpi by default (so
    a widget's figure reads like a plain one)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def png_output(png: bytes) -> dict:
    """A Jupyter display_data output holding the PNG (what an Output shows)."""
    return {
        "output_type": "display_data",
        "data": {
            "image/png": base64.b64encode(png).decode("ascii"),
            "text/plain": "<Figure>",
        },
        "metadata": {},
    }


def _rounded(widget: widgets.Widget, value: Any) -> Any:
    """A slider value rounded to the slider's step (so 0.30000000000000004
    and 0.3 are one position); other values unchanged."""
    step = getattr(widget, "step", None)
    if isinstance(value, float) and step:
        return round(round(value / step) * step, 10)
    return value


COMPUTING = "<i>computing…</i>"
"""What a SliderExplorer's status label shows while it renders a new position."""


class SliderExplorer(widgets.VBox):
    """Sliders over an Output that shows `render(**values)` for their values.

    While `render` computes a new position, a label beside the sliders says
    "computing…" (a slow render, e.g. a short training run, shows that it is
    working); revisited positions come from the cache at once.

    Attributes:
        sliders: the sliders, by the keyword of `render` they set.
        output: the Output holding the current image.
        status: the label that says "computing…" while a new figure is made.
        renders: how many figures `render` has made (cache misses).
    """

    def __init__(
        self,
        render: Callable[..., Figure],
        sliders: Mapping[str, widgets.ValueWidget],
        *,
        cache_size: int = 256,
        dpi: int = 100,
    ) -> None:
        self.render = render
        self.sliders = dict(sliders)
        self.output = widgets.Output()
        self.cache_size = cache_size
        self.dpi = dpi
        self.renders = 0
        self._cache: OrderedDict[tuple, tuple[Figure, bytes]] = OrderedDict()
        for slider in self.sliders.values():
            slider.observe(self._on_change, names="value")
        self.status = widgets.HTML(layout=widgets.Layout(min_width="8em"))
        self.status.add_class("gm-explorer-status")
        controls = widgets.HBox([*self.sliders.values(), self.status])
        super().__init__([controls, self.output])
        self.add_class("gm-explorer")
        self.redraw()

    def key(self, **values: Any) -> tuple:
        """The cache key of slider values (missing ones: the current values)."""
        merged = {name: s.value for name, s in self.sliders.items()}
        merged.update(values)
        return tuple(
            (name, _rounded(self.sliders[name], merged[name])) for name in self.sliders
        )

    def _entry(self, key: tuple) -> tuple[Figure, bytes]:
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        fig = self.render(**dict(key))
        self.renders += 1
        entry = (fig, figure_png(fig, self.dpi))
        plt.close(fig)
        self._cache[key] = entry
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return entry

    def figure(self, **values: Any) -> Figure:
        """The (cached) figure for these slider values."""
        return self._entry(self.key(**values))[0]

    def png(self, **values: Any) -> bytes:
        """The (cached) PNG for these slider values."""
        return self._entry(self.key(**values))[1]

    def redraw(self) -> None:
        """Show the image for the sliders' current values."""
        # replacing the outputs in one assignment: no flicker, no kernel needed
        if self.key() not in self._cache:
            self.status.value = COMPUTING
        try:
            self.output.outputs = (png_output(self.png()),)
        finally:
            self.status.value = ""

    def _on_change(self, change: dict) -> None:
        self.redraw()


def slider_explorer(
    render: Callable[..., Figure],
    sliders: Mapping[str, widgets.ValueWidget],
    **kwargs: Any,
) -> SliderExplorer:
    """A cached explorer: `render(**{name: slider.value})` under the sliders.

    Example:
        >>> import matplotlib.pyplot as plt
        >>> def render(lam):
        ...     fig, ax = plt.subplots()
        ...     ax.plot([0, 1], [0, lam])
        ...     return fig
        >>> box = slider_explorer(render, {"lam": lam_slider(0.5)})
        >>> box.sliders["lam"].value = 1.0
        >>> box.sliders["lam"].value = 0.5  # revisited: from the cache
        >>> box.renders
        2
    """
    return SliderExplorer(render, sliders, **kwargs)


class NotReady(Exception):
    """Raised by a live button's `run` when its inputs are not there yet; the
    button shows the message in one line instead of a traceback."""


def _stream(text: str) -> dict:
    return {"output_type": "stream", "name": "stdout", "text": text + "\n"}


def _error(err: BaseException) -> dict:
    return {
        "output_type": "error",
        "ename": type(err).__name__,
        "evalue": str(err),
        "traceback": traceback.format_exception(type(err), err, err.__traceback__),
    }


def live_button(
    run: Callable[[Callable[[int], None]], Figure],
    total: int,
    *,
    description: str = "train live",
    dpi: int = 100,
) -> widgets.VBox:
    """A button that calls ``run(advance)`` with a tqdm progress bar of
    `total` steps (``advance(n)`` moves it by n; pass it to the trainer's
    progress callback) and shows the returned figure below.  The button is
    disabled while the run lasts.

    Everything is set from the kernel: the bar is a widget in the box (not
    displayed into the Output) and the figure replaces the Output's outputs
    in one assignment.  (Capturing with ``with output:`` in a click handler
    lets the front end sync its captured outputs back after the handler
    returns, which overwrote the figure.)

    A `run` that raises NameError (a cell above it has not run yet) or
    `NotReady` is answered with one line; any other error with its traceback
    in the Output.
    """
    from tqdm.notebook import tqdm

    button = widgets.Button(description=description, icon="play")
    progress = widgets.Box()
    output = widgets.Output()
    box = widgets.VBox([button, progress, output])

    def on_click(_: widgets.Button) -> None:
        button.disabled = True
        output.outputs = ()
        bar = tqdm(total=total, desc=description, display=False, leave=True)
        box.bar = bar
        progress.children = (bar.container,)

        def advance(n: int = 1) -> None:
            bar.update(max(0, min(n, total - bar.n)))

        try:
            try:
                fig = run(advance)
            finally:
                bar.close()
            output.outputs = (png_output(figure_png(fig, dpi)),)
            plt.close(fig)
        except (NameError, NotReady) as err:
            progress.children = ()
            output.outputs = (
                _stream(f"{description}: not ready, run the cells above first ({err})"),
            )
        except Exception as err:  # shown where the student looks
            output.outputs = (_error(err),)
        finally:
            button.disabled = False

    button.on_click(on_click)
    box.button, box.progress, box.output, box.bar = button, progress, output, None
    return box
