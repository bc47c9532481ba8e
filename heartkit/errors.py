"""The one exception hierarchy of heartkit.

Every error that bad input can cause is a :class:`HeartkitError`, whose message
names the file or argument at fault and what is wrong with it. Subclasses also
derive from the matching built-in (``ValueError``, ``FileNotFoundError`` ...)
so that ``except ValueError`` keeps working for callers who do not know heartkit.
"""

from __future__ import annotations


class HeartkitError(Exception):
    """Base class of every error heartkit raises on purpose."""


class InputError(HeartkitError, ValueError):
    """An argument has a bad value, shape, dtype or combination.

    The message starts with the argument's name, e.g. ``"size: must be >= 32, got 8"``.
    """


class FileFormatError(HeartkitError, ValueError):
    """A file exists but cannot be read as what it should be (truncated, corrupt, wrong kind)."""


class MissingFileError(HeartkitError, FileNotFoundError):
    """A file or folder that is needed does not exist."""


class MeshError(HeartkitError, ValueError):
    """A mesh is unusable for an operation (open, non-manifold, self-intersecting ...)."""


class MismatchError(HeartkitError, ValueError):
    """Two things that must belong together do not (a checkpoint and a space, a space and a template)."""


class OutputExistsError(HeartkitError, FileExistsError):
    """An output location already holds something heartkit will not overwrite."""


def check(cond: bool, name: str, message: str, exc: type[HeartkitError] = InputError) -> None:
    """Raise ``exc(f"{name}: {message}")`` unless ``cond`` holds."""
    if not cond:
        raise exc(f"{name}: {message}")


def as_number(value, name: str, expected: str, cast=float, exc: type[HeartkitError] = InputError):
    """``cast(value)``, or ``exc(f"{name}: expected {expected}, got {value!r}")`` when it is not one.

    ``name`` is the argument (or ``"<file>: <field>"``) the message starts with; ``expected`` says what a good
    value is (``"a number of mm"``, ``"an integer label"``). Range checks stay with the caller.
    """
    try:
        return cast(value)
    except (TypeError, ValueError):
        raise exc(f"{name}: expected {expected}, got {value!r}") from None


def check_choices(values, known, name: str, what: str = "value") -> list:
    """``values`` (one, or a list) as a list, each one of ``known``; else ``InputError`` naming ``name``.

    The message is ``"<name>: unknown <what> <v!r> (known: [...])"``.
    """
    values = [values] if isinstance(values, str) else list(values)
    for v in values:
        if v not in known:
            raise InputError(f"{name}: unknown {what} {v!r} (known: {list(known)})")
    return values
