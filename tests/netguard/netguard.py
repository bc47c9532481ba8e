"""A socket guard for tests: any connection to a host that is not this machine fails, naming host and caller.

The kit promises that nothing reaches the network at run time (the notebooks and the explorer included).
:func:`install` patches ``socket.getaddrinfo``, ``socket.create_connection`` and ``socket.socket.connect`` /
``connect_ex`` so that a name or address outside the loopback range raises :class:`NetworkBlocked`, an
``OSError`` whose message names the host and the package that asked, e.g.::

    NetworkBlocked: network access blocked by the heartkit test guard: gitlab.kitware.com:443 (asked by trame_vtklocal)

Each attempt is also appended to the file named by ``HEARTKIT_NETGUARD_LOG`` when it is set, so a test can
fail on an attempt that the calling code caught and swallowed. Unix sockets and loopback TCP (the Jupyter
kernel's ZeroMQ channels, JupyterLab's own server) are untouched.

The guard reaches a Jupyter kernel through ``sitecustomize.py`` beside this file (put this folder on the
kernel's ``PYTHONPATH`` and set ``HEARTKIT_NETGUARD=1``), and the pytest process through ``conftest.py``.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import sys

__all__ = ["NetworkBlocked", "install", "is_local"]

_LOCAL_NAMES = {"", "localhost", "localhost.localdomain", "ip6-localhost", "ip6-loopback"}
_ORIG = {}


class NetworkBlocked(OSError):
    """Raised for a connection to a host that is not this machine."""


def is_local(host) -> bool:
    """True for loopback names and addresses (127.0.0.0/8, ::1), the unspecified address and ``None``."""
    if host is None:
        return True
    if isinstance(host, bytes):
        host = host.decode("ascii", "replace")
    host = str(host).strip("[]").lower()
    if host in _LOCAL_NAMES or host.endswith(".localhost"):
        return True
    try:
        ip = ipaddress.ip_address(host.split("%")[0])
    except ValueError:
        return False
    return ip.is_loopback or ip.is_unspecified


def _caller() -> str:
    """The top-level package of the first frame outside the socket, asyncio, concurrency and ssl machinery."""
    skip = {"socket", "ssl", "asyncio", "concurrent", "threading", "selectors", "netguard", "sitecustomize",
            "urllib3", "http", "aiohttp", "aiohappyeyeballs", "requests", "httpx", "httpcore", "anyio", "_socket"}
    f = sys._getframe(2)
    first = None
    while f is not None:
        name = f.f_globals.get("__name__", "") or ""
        top = name.split(".")[0]
        if first is None and top not in ("netguard", "sitecustomize", "socket"):
            first = top
        if top and top not in skip:
            return top
        f = f.f_back
    return first or "?"


def _block(host, port):
    msg = (f"network access blocked by the heartkit test guard: {host}:{port} (asked by {_caller()}); "
           "the kit, its notebooks and its explorer must not reach the network")
    log = os.environ.get("HEARTKIT_NETGUARD_LOG")
    if log:
        try:
            with open(log, "a", encoding="utf-8") as fh:
                fh.write(msg + "\n")
        except OSError:
            pass
    raise NetworkBlocked(msg)


def _address(address):
    if isinstance(address, tuple) and len(address) >= 2:
        return address[0], address[1]
    return None, None  # a Unix socket path: local by construction


def install() -> None:
    """Patch the socket module (idempotent)."""
    if _ORIG:
        return
    _ORIG.update(getaddrinfo=socket.getaddrinfo, create_connection=socket.create_connection,
                 connect=socket.socket.connect, connect_ex=socket.socket.connect_ex)

    def getaddrinfo(host, port, *args, **kwargs):
        if not is_local(host):
            _block(host, port)
        return _ORIG["getaddrinfo"](host, port, *args, **kwargs)

    def create_connection(address, *args, **kwargs):
        host, port = _address(address)
        if not is_local(host):
            _block(host, port)
        return _ORIG["create_connection"](address, *args, **kwargs)

    def connect(self, address):
        host, port = _address(address) if self.family in (socket.AF_INET, socket.AF_INET6) else (None, None)
        if not is_local(host):
            _block(host, port)
        return _ORIG["connect"](self, address)

    def connect_ex(self, address):
        host, port = _address(address) if self.family in (socket.AF_INET, socket.AF_INET6) else (None, None)
        if not is_local(host):
            _block(host, port)
        return _ORIG["connect_ex"](self, address)

    socket.getaddrinfo = getaddrinfo
    socket.create_connection = create_connection
    socket.socket.connect = connect
    socket.socket.connect_ex = connect_ex
