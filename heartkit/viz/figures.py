"""One way to show a matplotlib figure in a notebook: :func:`show_figure`.

Every notebook shows its plots through this helper, so a figure looks the same whatever the
matplotlib backend (inline, Agg, a GUI) and is closed afterwards (no figure is shown twice and
none piles up in memory).
"""

from __future__ import annotations

import io

__all__ = ["show_figure"]


def show_figure(fig=None, dpi: int = 100):
    """Display a matplotlib figure inline as a PNG picture and close it.

    Args:
        fig: the ``matplotlib.figure.Figure`` to show (default: the current figure, ``plt.gcf()``).
        dpi: resolution of the picture.
    Returns:
        ``None`` inside IPython (the picture is displayed); outside IPython the PNG bytes.
    """
    import matplotlib.pyplot as plt

    fig = plt.gcf() if fig is None else fig
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    data = buf.getvalue()
    try:
        from IPython import get_ipython
        from IPython.display import Image, display
    except ImportError:  # plain Python without IPython
        return data
    if get_ipython() is None:
        return data
    display(Image(data=data))
    return None
