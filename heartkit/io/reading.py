"""The one way heartkit opens a file it did not write itself: a missing file and an unreadable one each get
a clear error that names the file, never a stack trace from the reader underneath."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, TypeVar

from ..errors import FileFormatError, MissingFileError

T = TypeVar("T")

__all__ = ["read_with", "read_yaml", "existing"]


def read_with(path, reader: Callable[[Path], T], what: str = "file", hint: str = "") -> T:
    """``reader(path)``, with heartkit's errors.

    Args:
        path: the file (str or Path).
        reader: reads the file, e.g. ``lambda p: pv.read(str(p))``; any exception it raises means "unreadable".
        what: what the file should be, for the messages (``"checkpoint"``, ``"mesh"``).
        hint: appended to the unreadable message (``", it may be truncated or corrupt"``).

    Raises:
        MissingFileError: ``"<path>: no such <what>"``.
        FileFormatError: ``"<path>: not a readable <what><hint> (<exception>)"``.
    """
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: no such {what}")
    try:
        return reader(path)
    except (MissingFileError, FileFormatError):
        raise
    except Exception as e:  # truncated, garbage, the wrong format: the reader's own exception types vary
        raise FileFormatError(f"{path}: not a readable {what}{hint} ({type(e).__name__}: {e})") from None


def read_yaml(path, what: str = "YAML file"):
    """The YAML document in ``path`` (``yaml.safe_load``), with :func:`read_with`'s errors."""
    import yaml

    return read_with(path, lambda p: yaml.safe_load(p.read_text()), what)


def existing(path, what: str = "file or folder", folder: bool = False) -> Path:
    """``Path(path)``, or ``MissingFileError("<path>: no such <what>")`` when nothing (with ``folder``: no folder)
    is there."""
    path = Path(path)
    if not (path.is_dir() if folder else path.exists()):
        raise MissingFileError(f"{path}: no such {what}")
    return path
