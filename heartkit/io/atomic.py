"""Atomic writes: a crash never leaves a half-written file or folder that looks complete.

Files are written to a temporary sibling and moved into place with
:func:`os.replace` (atomic on POSIX within one file system). Folders are built
under a temporary sibling name and renamed when complete.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from .jsonable import json_default, json_safe  # noqa: F401  (json_safe: also heartkit.io.atomic.json_safe)
from ..errors import InputError, OutputExistsError
from ..errors import OutputExistsError


def check_output_file(path, suffix: str, overwrite: bool = False, name: str = "--out") -> Path:
    """Refuse an output file before any work is done: wrong suffix, or already there without ``overwrite``.

    Args:
        path: the output file.
        suffix: the suffix it must have (e.g. ``".vtp"``).
        overwrite: allow replacing an existing file.
        name: how errors name the argument.
    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    Raises:
        InputError: wrong suffix.  OutputExistsError: exists and not ``overwrite``.
    """

    out = Path(path)
    if out.suffix != suffix:
        raise InputError(f"{name}: expected a {suffix} file, got {out}")
    if out.exists() and not overwrite:
        raise OutputExistsError(f"{name}: {out} already exists (pass --overwrite to replace it)")
    return out


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path next to ``path``; on success move it onto ``path``.

    The temporary name keeps ``path``'s suffix (or ``suffix``) so that writers
    which pick a format by extension (nibabel, VTK, numpy) still work. On any
    exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suf = suffix if suffix is not None else "".join(path.suffixes)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + suf, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_json(path, obj, indent: int = 2) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically (numpy scalars and arrays and paths allowed,
    :func:`~heartkit.io.jsonable.json_default`; pass ``json_safe(obj)`` for strict JSON)."""
    return atomic_write_bytes(path, (json.dumps(obj, indent=indent, default=json_default) + "\n").encode())


@contextlib.contextmanager
def atomic_dir(path, overwrite: bool = False):
    """Build a folder under a temporary sibling name; rename it to ``path`` when the block succeeds.

    Args:
        path: the final folder.
        overwrite: replace an existing ``path`` (else :class:`~heartkit.errors.OutputExistsError`).
    """

    path = Path(path)
    if path.exists() and not overwrite:
        raise OutputExistsError(f"{path}: already exists (pass overwrite to replace it)")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        if path.exists():
            old = path.with_name(f".{path.name}.old.tmp")
            if old.exists():
                shutil.rmtree(old)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
