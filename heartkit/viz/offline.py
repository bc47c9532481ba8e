"""Trame views that never reach the network.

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
import sys

log = logging.getLogger(__name__)

__all__ = ["BLOCKED_MODULES", "offline_trame"]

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
