"""Logging and progress helpers: library code logs, it never prints."""

from __future__ import annotations

import logging
import os
import sys

logger = logging.getLogger("heartkit")


class _CellOutput(logging.StreamHandler):
    """Writes each record to whatever ``sys.stdout`` is when it is emitted: in a Jupyter kernel, the output
    area of the cell that is running."""

    def __init__(self):
        super().__init__(sys.stdout)

    @property
    def stream(self):
        return sys.stdout

    @stream.setter
    def stream(self, value):  # logging.StreamHandler sets it in __init__; the live sys.stdout is used instead
        pass


def notebook_logging() -> bool:
    """In a Jupyter kernel, show heartkit's log messages (warnings and up) as plain text in the cell's output.

    Without a handler, Python writes a library's warnings to stderr, which a notebook shows as a red error
    box, although they are information (a cap too close to another, a study's progress). Does nothing
    outside a kernel, or when the ``heartkit`` logger already has a handler (an application configured it).
    Returns True when the handler was added.
    """
    if logger.handlers or "ipykernel" not in sys.modules:
        return False
    try:
        from IPython import get_ipython

        ip = get_ipython()
    except ImportError:
        return False
    if ip is None or type(ip).__name__ != "ZMQInteractiveShell":
        return False
    h = _CellOutput()
    h.setLevel(logging.WARNING)
    h.setFormatter(logging.Formatter("heartkit: %(message)s"))
    logger.addHandler(h)
    return True


def get_logger(name: str) -> logging.Logger:
    """Return the heartkit child logger for module ``name``."""
    return logging.getLogger(name if name.startswith("heartkit") else f"heartkit.{name}")


def progress(iterable=None, **kwargs):
    """A tqdm progress bar (``tqdm.auto``, so notebooks get a widget).

    Disabled when ``HEARTKIT_NO_PROGRESS=1`` or ``disable=True`` is passed.
    """
    from tqdm.auto import tqdm

    kwargs.setdefault("disable", os.environ.get("HEARTKIT_NO_PROGRESS") == "1")
    kwargs.setdefault("dynamic_ncols", True)
    return tqdm(iterable, **kwargs)


def fast_mode() -> bool:
    """True when ``HEARTKIT_FAST=1``: notebooks and tests shrink sizes and iteration counts."""
    return os.environ.get("HEARTKIT_FAST", "0") not in ("", "0", "false", "False")
