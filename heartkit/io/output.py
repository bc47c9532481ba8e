"""One policy for an existing output, shared by every ``heartkit`` subcommand.

An existing ``--out`` (file or folder) is refused with :class:`~heartkit.errors.OutputExistsError`
unless ``--overwrite`` (replace it) is given; a stage that can continue where it stopped (``train``,
``demo``, ``study``) also takes ``--resume``. ``--fresh``, the older name of ``--overwrite`` of
``demo`` and ``study``, still works (hidden from ``--help``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError, OutputExistsError

__all__ = ["POLICY", "add_output_flags", "refuse_existing"]

#: the policy in one line, for help texts
POLICY = "an existing --out is refused unless --overwrite"


def add_output_flags(parser: argparse.ArgumentParser, resume: str | None = None, fresh_alias: bool = False) -> None:
    """Add ``--overwrite`` (and ``--resume`` when the stage can resume) to a subcommand's parser.

    Args:
        parser: the subcommand's parser.
        resume: the help of ``--resume`` (what continuing means for this stage); ``None`` = no ``--resume``.
        fresh_alias: also accept ``--fresh`` as a hidden alias of ``--overwrite``.
    """
    tail = "; --resume continues it instead" if resume else ""
    parser.add_argument("--overwrite", action="store_true",
                        help=f"replace an existing --out ({POLICY}{tail})")
    if fresh_alias:
        parser.add_argument("--fresh", dest="overwrite", action="store_true", help=argparse.SUPPRESS)
    if resume:
        parser.add_argument("--resume", action="store_true", help=resume)


def refuse_existing(path, overwrite: bool = False, resume: bool | None = None, name: str = "--out",
                    allow_empty: bool = False) -> Path:
    """Refuse an existing output before any work is done.

    Args:
        path: the output file or folder.
        overwrite: ``--overwrite`` was given (the caller replaces ``path``).
        resume: ``--resume`` was given (``None``: the stage cannot resume).
        name: how errors name the argument.
        allow_empty: an existing empty folder counts as not there.
    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    Raises:
        InputError: both ``overwrite`` and ``resume``.
        OutputExistsError: ``path`` exists (with ``allow_empty``: and is not an empty folder) and neither
        flag is given.
    """
    out = Path(path)
    if overwrite and resume:
        raise InputError(f"{name}: --overwrite and --resume exclude each other (replace {out}, or continue it)")
    exists = out.exists() and not (allow_empty and out.is_dir() and not any(out.iterdir()))
    if exists and not overwrite and not resume:
        how = "--overwrite to replace it" + (", or --resume to continue it" if resume is not None else "")
        raise OutputExistsError(f"{name}: {out} already exists (pass {how})")
    return out
