"""Find a checkpoint's deformation space by its hash: on disk, in the cache, else rebuilt from a default template.

:func:`find_space` is what :meth:`heartkit.prediction.Predictor.from_checkpoint` calls: it tries
:func:`locate_space` (explicit hints, the repository's ``templates/``, the space cache), then
:func:`build_default_space` (a committed default template with the checkpoint's recipe), and
raises one :class:`~heartkit.errors.MissingFileError` naming the checkpoint when neither gives it.
"""

from __future__ import annotations

from pathlib import Path

from .._log import get_logger
from ..errors import FileFormatError, InputError, MissingFileError
from ..template.defaults import TEMPLATES_DIR, default_template_hashes, default_template_path
from . import defaults
from .build import default_cache_dir
from .container import DeformationSpace, file_space_hash

log = get_logger(__name__)

#: the advice every "space not found" error ends with
PASS_SPACE = "pass --space with the space file the model was trained with"

__all__ = ["PASS_SPACE", "build_default_space", "find_space", "locate_space"]


def locate_space(space_hash: str, hints=(), cache=True) -> DeformationSpace:
    """Find the :class:`~heartkit.space.DeformationSpace` with hash ``space_hash``.

    Looks at each path in ``hints`` (files, or folders holding ``*space*.npz``), then
    ``templates/*space*.npz`` of the repository, then (``cache=True``) every ``.npz`` of
    the space cache (:func:`heartkit.space.build.default_cache_dir`). Files are matched by
    the hash of their handle sets, so W is read only from the match.
    Raises MissingFileError when none matches.
    """
    cands, where = [], []
    for h in [*hints, TEMPLATES_DIR]:
        if h is None:
            continue
        h = Path(h)
        where.append(str(h))
        cands += [h] if h.is_file() else sorted(h.glob("*space*.npz"))
    if cache:
        where.append(f"the cache {default_cache_dir()}")
        cands += sorted(default_cache_dir().glob("*.npz"))
    seen = set()
    for c in cands:
        if c in seen or not c.exists():
            continue
        seen.add(c)
        if file_space_hash(c) != space_hash:
            continue
        try:
            sp = DeformationSpace.load(c)
        except FileFormatError:
            continue
        if sp.hash() == space_hash:
            log.info("deformation space %s: %s", space_hash, c)
            return sp
    raise MissingFileError(
        f"deformation space {space_hash}: not found in {', '.join(dict.fromkeys(where))}; {PASS_SPACE}"
    )


def build_default_space(space_hash: str, recipe=None, template_hash=None, counts=None, cache_dir=None):
    """Rebuild the space with hash ``space_hash`` from a committed default template, and cache it.

    Args:
        space_hash: the hash the result must have.
        recipe: a checkpoint's ``space_recipe``
            (``{"template": "wh", "template_hash", "counts", "k"}``, :func:`heartkit.space.defaults.space_recipe`).
        template_hash, counts: without a recipe (older checkpoints), every default template whose
            hash is ``template_hash`` is tried with these handle counts and k = 2.
        cache_dir: where :func:`~heartkit.space.defaults.default_space` caches it (default: the space cache).
    Returns:
        the space, or None when no default template gives ``space_hash``.
    """
    hashes = default_template_hashes()
    try:
        if recipe:
            tries = [(recipe["template"], [int(c) for c in recipe["counts"]], int(recipe["k"]))]
            tries = tries if hashes.get(recipe["template"]) == recipe.get("template_hash") else []
        else:
            tries = [(v, sorted({int(c) for c in counts}), 2) for v, h in hashes.items() if h == template_hash and counts]
    except (KeyError, TypeError, ValueError):  # a malformed recipe: nothing to rebuild from
        tries = []
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    for variant, cs, k in tries:
        log.warning("deformation space %s: building it once from %s (handles %s, k=%d; under a minute on 2 cores), "
                    "cached in %s", space_hash, default_template_path(variant), cs, k, folder)
        try:
            sp = defaults.default_space(variant, cs, k=k, cache_dir=folder)
        except InputError as e:
            log.warning("deformation space %s: cannot build from the %r template (%s)", space_hash, variant, e)
            continue
        if sp.hash() == space_hash:
            return sp
        log.warning("deformation space %s: the %r template with handles %s, k=%d gives %s instead",
                    space_hash, variant, cs, k, sp.hash())
    return None


def find_space(space_hash: str, hints=(), recipe=None, template_hash=None, counts=None,
               name: str = "checkpoint") -> DeformationSpace:
    """The space with hash ``space_hash``: :func:`locate_space` over ``hints``, else :func:`build_default_space`.

    Args:
        space_hash: the hash a checkpoint records. hints: files or folders to look in first.
        recipe, template_hash, counts: what the checkpoint records of how to rebuild it
            (see :func:`build_default_space`).
        name: what asks (the checkpoint's path), for the error.
    Raises:
        MissingFileError: found nowhere and no committed default template rebuilds it
            (one line: ``name``, where it looked, and :data:`PASS_SPACE`).
    """
    try:
        return locate_space(space_hash, hints)
    except MissingFileError as e:
        space = build_default_space(space_hash, recipe, template_hash, counts or [])
        if space is None:
            why = str(e).removesuffix(f"; {PASS_SPACE}")
            raise MissingFileError(f"{name}: {why}, and no committed default template rebuilds it; "
                                   f"{PASS_SPACE}") from None
        return space
