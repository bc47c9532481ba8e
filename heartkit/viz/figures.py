"""One way to show a matplotlib figure in a notebook: :func:`show_figure`.

Every notebook shows its plots through this helper, so a figure looks the same whatever the
matplotlib backend (inline, Agg, a GUI) and is closed afterwards (no figure is shown twice and
none piles up in memory).
"""

from __future__ import annotations

from .report import DPI, figure_bytes

__all__ = ["show_figure", "figure_png", "interactive_figure", "image_figure"]


def show_figure(fig=None, dpi: int = DPI):
    """Display a matplotlib figure inline as a PNG picture and close it.

    Args:
        fig: the ``matplotlib.figure.Figure`` to show (default: the current figure, ``plt.gcf()``).
        dpi: resolution of the picture.
    Returns:
        ``None`` inside IPython (the picture is displayed); outside IPython the PNG bytes.
    """
    import matplotlib.pyplot as plt

    data = figure_bytes(plt.gcf() if fig is None else fig, dpi=dpi, tight=True)
    try:
        from IPython import get_ipython
        from IPython.display import Image, display
    except ImportError:  # plain Python without IPython
        return data
    if get_ipython() is None:
        return data
    display(Image(data=data))
    return None


def figure_png(fig, dpi: int = DPI) -> bytes:
    """A matplotlib figure as PNG bytes (tight bounding box), then closed (:func:`heartkit.viz.report.figure_bytes`)."""
    return figure_bytes(fig, dpi=dpi, tight=True)


def interactive_figure(draw, dpi: int = DPI, **controls):
    """Widgets that redraw one picture: ``draw(**values)`` returns a matplotlib figure for the controls' values.

    The picture is an ``ipywidgets.Image`` whose PNG is replaced at every change (no ``Output`` area:
    the figure does not pile up below the controls, and a notebook runner never has to answer widget
    messages while a cell runs). Its first picture is drawn at once, so a saved notebook keeps it.

    Args:
        draw: ``(**values) -> matplotlib.figure.Figure``.
        dpi: the picture's resolution.
        **controls: ``name=ipywidgets`` value widget (a slider, a dropdown ...), passed to ``draw`` by name.
    Returns:
        an ``ipywidgets.VBox`` (the controls in a row, the picture under them); display it.
    """
    import ipywidgets as widgets

    picture = widgets.Image(format="png")

    def redraw(_change=None):
        picture.value = figure_png(draw(**{k: c.value for k, c in controls.items()}), dpi)

    for c in controls.values():
        c.observe(redraw, names="value")
    redraw()
    return widgets.VBox([widgets.HBox(list(controls.values())), picture])


def image_figure(img, title: str | None = None, legend: dict | None = None, width: float = 10.0, ncol: int = 6):
    """A rendered picture (``(h, w, 3)`` uint8, e.g. from :func:`heartkit.viz.render_meshes`) as a matplotlib figure.

    Args:
        img: the picture. title: above it. legend: ``{text: colour}`` patches under it. width: inches.
        ncol: legend columns at most.
    Returns:
        the ``matplotlib.figure.Figure`` (show it with :func:`show_figure`).
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    h, w = img.shape[:2]
    fig, ax = plt.subplots(figsize=(width, width * h / w + (0.5 if legend else 0.1)))
    ax.imshow(img)
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(handles=[Patch(color=c, label=t) for t, c in legend.items()], loc="upper center",
                  bbox_to_anchor=(0.5, 0.0), ncol=min(ncol, len(legend)), fontsize=8, frameon=False)
    return fig
