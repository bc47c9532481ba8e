"""The report toolkit shared by the demo and the study, and the one way heartkit writes a PNG.

* numbers: :func:`fmt_num`, :func:`fmt_int`, :func:`fmt_p`, :func:`fmt_ptext` (a missing value is ``MISSING``).
* markdown: :func:`md_row`, :func:`md_table`, :func:`md_image`, :func:`md_bullets`.
* figures: :data:`DPI` (the one resolution policy), :func:`new_figure` (a bare matplotlib ``Figure``, no
  pyplot, so it never touches the session's backend), :data:`LINE_COLORS` (one colour per structure for
  line and bar plots), :func:`figure_bytes` / :func:`save_figure` (PNG bytes / an atomic PNG file through
  :mod:`heartkit.io`, the figure closed afterwards), and for pictures that are already pixels (VTK
  screenshots) :func:`image_bytes` / :func:`save_screenshot`.

Every PNG file heartkit writes goes through :func:`save_figure` or :func:`save_screenshot`.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_write_bytes

__all__ = ["DPI", "MISSING", "LINE_COLORS", "fmt_num", "fmt_int", "fmt_p", "fmt_ptext", "md_row", "md_table",
           "md_image", "md_bullets", "new_figure", "close_figure", "figure_bytes", "save_figure", "image_bytes",
           "save_screenshot"]

#: dots per inch of every PNG written from a matplotlib figure (callers may pass another, e.g. small test figures)
DPI = 100
#: how a missing (None) number is printed in a report table
MISSING = "–"
#: one matplotlib colour per structure (and ``"WH"``) for line and bar plots
LINE_COLORS = {"Myo": "tab:brown", "LA": "tab:orange", "LV": "tab:red", "RA": "tab:cyan", "RV": "tab:blue",
               "Ao": "tab:purple", "PA": "tab:green", "WH": "black"}


# --------------------------------------------------------------------------------------------- numbers
def fmt_num(x, nd: int = 1, scale: float = 1.0, missing: str = MISSING) -> str:
    """``x * scale`` with ``nd`` decimals (``fmt_num(0.843, 1, 100) == "84.3"``); ``missing`` for None."""
    return missing if x is None else f"{x * scale:.{nd}f}"


def fmt_int(x, missing: str = MISSING) -> str:
    """An integer with thousands separators (``"1,234"``); ``missing`` for None."""
    return missing if x is None else f"{int(x):,}"


def fmt_p(p) -> str:
    """A p-value for a table cell: ``"0.012"``, ``"<0.001"`` or ``"n/a"``."""
    if p is None:
        return "n/a"
    return "<0.001" if p < 0.001 else f"{p:.3f}"


def fmt_ptext(p) -> str:
    """A p-value in running text: ``"p=0.012"``, ``"p<0.001"`` or ``"p n/a"``."""
    return "p n/a" if p is None else "p<0.001" if p < 0.001 else f"p={p:.3f}"


# --------------------------------------------------------------------------------------------- markdown
def md_row(cells) -> str:
    """One markdown table row, ``| a | b |``: each cell's text between ``"| "`` and ``" |"``."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def md_table(header, rows=()) -> list[str]:
    """A markdown table as lines: the header row, the ``|---|`` rule, then one line per row of cells."""
    header = list(header)
    if not header:
        raise InputError("header: a table needs at least one column")
    return [md_row(header), "|" + "---|" * len(header)] + [md_row(r) for r in rows]


def md_image(alt: str, path) -> str:
    """A markdown picture, ``![alt](path)`` (``path`` relative to the markdown file, as given)."""
    return f"![{alt}]({path})"


def md_bullets(lines) -> list[str]:
    """``- line`` for each line."""
    return [f"- {x}" for x in lines]


# --------------------------------------------------------------------------------------------- figures
def new_figure(figsize: tuple[float, float], layout: str | None = "constrained", **kwargs):
    """A bare ``matplotlib.figure.Figure`` (no pyplot, no backend) of ``figsize`` inches at :data:`DPI`."""
    from matplotlib.figure import Figure

    kwargs.setdefault("dpi", DPI)
    return Figure(figsize=figsize, layout=layout, **kwargs)


def close_figure(fig) -> None:
    """Close ``fig`` in pyplot when pyplot made it (a bare ``Figure`` has nothing to close)."""
    if getattr(fig.canvas, "manager", None) is not None:
        import matplotlib.pyplot as plt

        plt.close(fig)


def figure_bytes(fig, dpi: int = DPI, tight: bool = False) -> bytes:
    """A matplotlib figure as PNG bytes (``tight``: cropped to its drawn content); the figure is closed."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
    finally:
        close_figure(fig)
    return buf.getvalue()


def save_figure(fig, path, dpi: int = DPI, tight: bool = False) -> Path:
    """Write a matplotlib figure (pyplot's or a bare ``Figure``) as a PNG file atomically; the figure is closed.

    Args:
        fig: the ``matplotlib.figure.Figure``.
        path: the PNG file (its folder must exist).
        dpi: resolution (default :data:`DPI`). tight: crop to the drawn content.
    Returns:
        ``Path(path)``.
    """
    return atomic_write_bytes(Path(path), figure_bytes(fig, dpi=dpi, tight=tight))


def image_bytes(img) -> bytes:
    """An ``(h, w, 3|4)`` uint8 RGB(A) picture (e.g. a VTK screenshot) as PNG bytes."""
    from PIL import Image

    a = np.asarray(img)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise InputError(f"img: expected an (h, w, 3|4) picture, got shape {a.shape}")
    buf = io.BytesIO()
    Image.fromarray(a.astype(np.uint8, copy=False)).save(buf, format="PNG")
    return buf.getvalue()


def save_screenshot(img, path) -> Path:
    """Write an ``(h, w, 3|4)`` uint8 picture (a VTK screenshot) as a PNG file atomically; returns ``Path(path)``."""
    return atomic_write_bytes(Path(path), image_bytes(img))
