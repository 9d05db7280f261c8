"""ipywidgets the notebooks share.

`slider_explorer(render, sliders)` shows `render(**values)` as an inline PNG
under its sliders, redrawn (and cached) when a slider is released;
`live_button(run, total)` runs a short training with a progress bar and shows
its figure.

An explorer is displayed once and shows one figure: its display carries the
widget view and, beside it, the first figure as a plain PNG.  JupyterLab
draws the widget (the richer type); the static site (`gmrl_lite.course`)
leaves the widget state out, so its pages show the PNG, offline.  So no
plain copy of the default view is needed.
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

COMPUTING = "<i>computing…</i>"
"""What a SliderExplorer's status label shows while it renders a new position."""


def _slider(**options: Any) -> widgets.FloatSlider:
    """A float slider that sends its value when released."""
    return widgets.FloatSlider(continuous_update=False, **options)


def lam_slider(value: float = 0.5, **kwargs: Any) -> widgets.FloatSlider:
    """The λ slider every notebook uses (label exactly "λ")."""
    options = dict(min=0.0, max=2.0, step=0.05, readout_format=".2f")
    return _slider(value=value, description="λ", **{**options, **kwargs})


def zeta_slider(value: float = 0.99, **kwargs: Any) -> widgets.FloatSlider:
    """The ζ slider every notebook uses (label exactly "ζ")."""
    options = dict(min=0.9, max=0.999, step=0.001, readout_format=".3f")
    return _slider(value=value, description="ζ", **{**options, **kwargs})


def figure_png(fig: Figure, dpi: int = 100) -> bytes:
    """The figure as PNG bytes, at the inline backend's 100 dpi by default (so
    a widget's figure reads like a plain one)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def png_output(png: bytes) -> dict:
    """A Jupyter display_data output holding the PNG (what an Output shows)."""
    encoded = base64.b64encode(png).decode("ascii")
    data = {"image/png": encoded, "text/plain": "<Figure>"}
    return {"output_type": "display_data", "data": data, "metadata": {}}


class SliderExplorer(widgets.VBox):
    """Sliders over an Output that shows `render(**values)` for their values.

    While `render` computes a new position, the `status` label beside the
    sliders says COMPUTING; revisited positions come from the cache at once.
    `renders` counts the figures `render` has made (cache misses):

        >>> def render(lam):
        ...     fig, ax = plt.subplots()
        ...     ax.plot([0, 1], [0, lam])
        ...     return fig
        >>> box = SliderExplorer(render, {"lam": lam_slider(0.5)})
        >>> box.sliders["lam"].value = 1.0
        >>> box.sliders["lam"].value = 0.5  # revisited: from the cache
        >>> box.renders
        2
    """

    def __init__(
        self,
        render: Callable[..., Figure],
        sliders: Mapping[str, widgets.ValueWidget],
        *,
        cache_size: int = 256,
    ) -> None:
        self.render, self.sliders, self.output = render, dict(sliders), widgets.Output()
        self.cache_size, self.renders = cache_size, 0
        self._cache: OrderedDict[tuple, tuple[Figure, bytes]] = OrderedDict()
        for slider in self.sliders.values():
            slider.observe(lambda _: self.redraw(), names="value")
        self.status = widgets.HTML(layout=widgets.Layout(min_width="8em"))
        self.status.add_class("gm-explorer-status")
        controls = widgets.HBox(  # a row that wraps, so no control is squeezed
            [*self.sliders.values(), self.status],
            layout=widgets.Layout(flex_flow="row wrap"),
        )
        super().__init__([controls, self.output])
        self.add_class("gm-explorer")
        self.redraw()

    def key(self, **values: Any) -> tuple:
        """The cache key of slider values (missing ones: the current values),
        each rounded to its slider's step (0.30000000000000004 is 0.3)."""
        key = []
        for name, slider in self.sliders.items():
            value, step = values.get(name, slider.value), getattr(slider, "step", None)
            if isinstance(value, float) and step:
                value = round(round(value / step) * step, 10)
            key.append((name, value))
        return tuple(key)

    def _entry(self, key: tuple) -> tuple[Figure, bytes]:
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        fig = self.render(**dict(key))
        self.renders += 1
        entry = self._cache[key] = (fig, figure_png(fig))
        plt.close(fig)
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return entry

    def figure(self, **values: Any) -> Figure:
        """The (cached) figure for these slider values."""
        return self._entry(self.key(**values))[0]

    def png(self, **values: Any) -> bytes:
        """The (cached) PNG for these slider values."""
        return self._entry(self.key(**values))[1]

    def _repr_mimebundle_(self, **kwargs: Any) -> dict:
        """The widget view and, for a viewer without widgets, the figure shown
        now as a plain PNG (one display: JupyterLab shows the widget)."""
        bundle = super()._repr_mimebundle_(**kwargs)
        encoded = base64.b64encode(self.png()).decode("ascii")
        return {**bundle, "image/png": encoded}

    def redraw(self) -> None:
        """Show the image for the sliders' current values (replacing the
        outputs in one assignment: no flicker, no kernel needed)."""
        if self.key() not in self._cache:
            self.status.value = COMPUTING
        try:
            self.output.outputs = (png_output(self.png()),)
        finally:
            self.status.value = ""


slider_explorer = SliderExplorer
"""`slider_explorer(render, {name: slider, ...})`: the notebooks' name for it."""


def live_button(
    run: Callable[[Callable[[int], None]], Figure],
    total: int,
    *,
    description: str = "train live",
) -> widgets.VBox:
    """A button that calls ``run(advance)`` with a tqdm progress bar of `total`
    steps (``advance(n)`` moves it by n: pass it to the trainer's progress
    callback) and shows the returned figure below; disabled while it runs.

    The bar is a widget in the box and the figure replaces the Output's
    outputs in one assignment, from the kernel (capturing with ``with
    output:`` in a click handler let the front end overwrite the figure).
    A `run` that raises NameError (a cell above has not run yet) is answered
    in one line; any other error with its traceback.
    """
    from tqdm.notebook import tqdm

    button = widgets.Button(description=description, icon="play")
    progress, output = widgets.Box(), widgets.Output()
    box = widgets.VBox([button, progress, output])

    def on_click(_: widgets.Button) -> None:
        button.disabled, output.outputs = True, ()
        box.bar = bar = tqdm(total=total, desc=description, display=False, leave=True)
        progress.children = (bar.container,)
        try:
            try:
                fig = run(lambda n=1: bar.update(max(0, min(n, total - bar.n))))
            finally:
                bar.close()
            output.outputs = (png_output(figure_png(fig)),)
            plt.close(fig)
        except NameError as err:
            progress.children = ()
            text = f"{description}: not ready, run the cells above first ({err})\n"
            stream = dict(output_type="stream", name="stdout", text=text)
            output.outputs = (stream,)
        except Exception as err:  # shown where the student looks
            trace = traceback.format_exception(type(err), err, err.__traceback__)
            error = dict(ename=type(err).__name__, evalue=str(err), traceback=trace)
            output.outputs = ({"output_type": "error", **error},)
        finally:
            button.disabled = False

    button.on_click(on_click)
    box.button, box.progress, box.output, box.bar = button, progress, output, None
    return box
