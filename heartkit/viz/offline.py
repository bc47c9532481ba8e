"""Trame views in a notebook: whether a live front end can show them (:func:`live_frontend`), and never
reaching the network (:func:`offline_trame`).

pyvista's trame backend (``pyvista[jupyter]``) pulls in ``trame-pyvista``, which depends on
``trame-vtklocal``. When trame-pyvista launches its Jupyter server it tries ``from trame.widgets import
vtklocal`` and, if that import works, registers VTK's WebAssembly viewer, whose files are fetched from
``gitlab.kitware.com`` the first time: offline, or behind a firewall, that prints a DNS traceback into the
notebook. heartkit's views use trame-vtk's vtk.js client and server-side rendering (the ``"trame"`` jupyter
backend), whose JavaScript ships inside the ``trame-vtk`` and ``trame-client`` wheels, so the WebAssembly
viewer is never needed. :func:`offline_trame` makes ``trame_vtklocal`` unimportable in this process, which
trame-pyvista treats exactly as a missing optional package.
"""

from __future__ import annotations

import logging
import os
import sys

from .._log import fast_mode

log = logging.getLogger(__name__)

__all__ = ["BLOCKED_MODULES", "live_frontend", "offline_trame"]

#: the modules kept out of the process (``None`` in ``sys.modules`` makes ``import`` raise ImportError)
BLOCKED_MODULES = ("trame_vtklocal", "trame.widgets.vtklocal", "trame.modules.vtklocal")


def offline_trame() -> bool:
    """Keep trame-vtklocal (and so its WebAssembly download) out of this process; call before any trame view.

    Returns:
        True when every module is blocked; False (with a warning logged) when one was imported earlier,
        in which case a trame server started by that code may already have tried the download.
    """
    ok = True
    for name in BLOCKED_MODULES:
        if sys.modules.get(name, None) is not None:
            log.warning("%s was imported before heartkit's views: trame may try to download VTK's "
                        "WebAssembly build (restart the kernel to avoid it)", name)
            ok = False
        else:
            sys.modules[name] = None
    return ok


def live_frontend() -> bool:
    """True when a live JupyterLab front end can show a trame view.

    False in fast mode (``HEARTKIT_FAST=1``: CI, tests), when ``HEARTKIT_STATIC=1``,
    outside a Jupyter kernel, or when trame / ipywidgets are not importable.
    """
    if fast_mode() or os.environ.get("HEARTKIT_STATIC", "0") not in ("", "0"):
        return False
    try:
        from IPython import get_ipython

        ip = get_ipython()
        if ip is None or type(ip).__name__ != "ZMQInteractiveShell":
            return False
        import ipywidgets  # noqa: F401
        import trame  # noqa: F401
    except Exception:
        return False
    return True
