"""The deformation spaces of the committed default templates: built on first use, cached by hash.

:func:`default_space` builds (or loads) the space of ``templates/<variant>_template.vtp``;
:func:`space_recipe` records how, so a checkpoint finds its space on a fresh clone.
"""

from __future__ import annotations

from ..template.defaults import default_template, default_template_hashes
from .build import load_or_build_space

__all__ = ["default_space", "space_recipe"]


def default_space(variant: str = "wh", counts=(75, 600), k: int = 2, cache_dir=None):
    """The deformation space of the committed default template, built on first use and cached.

    The two default spaces (handles 75 and 600, k = 2) are too large to commit
    (dense float64 W: about 30 MB each for ~5,600 vertices x 675 columns, and
    it hardly compresses), so they are computed by
    :func:`heartkit.space.load_or_build_space` (cached by template hash under
    ``$HEARTKIT_CACHE/spaces`` or ``~/.cache/heartkit/spaces``).

    Args:
        variant: ``"wh"`` or ``"mmwhs"``. counts: handle counts. k: Laplacian power.
        cache_dir: cache folder (default: the space package's).
    Returns:
        a :class:`~heartkit.space.DeformationSpace`.
    """
    return load_or_build_space(default_template(variant), counts, k=k, cache_dir=cache_dir)


def space_recipe(space) -> dict | None:
    """How :func:`default_space` rebuilds ``space``, as JSON-able ``{"template", "template_hash", "counts", "k"}``.

    ``template`` is the variant (``"wh"`` / ``"mmwhs"``) whose committed template has the space's
    template hash. None when there is none, or the space was moved onto another mesh (it has
    ``handle_points``). Checkpoints record it, so a model finds its space on a fresh clone.
    """
    if space.handle_points:
        return None
    th = space.template_hash
    for v, h in default_template_hashes().items():
        if h == th:
            return {"template": v, "template_hash": th, "counts": [int(c) for c in space.counts], "k": int(space.k)}
    return None
