"""The committed default templates in ``templates/`` at the repository root."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from ..errors import HeartkitError, InputError, MissingFileError
from .core import Template, read_template

#: the repository's ``templates/`` folder (the package is installed editable)
TEMPLATES_DIR = Path(__file__).resolve().parents[2] / "templates"
VARIANTS = ("wh", "mmwhs")


def default_template_path(variant: str = "wh") -> Path:
    """Path of the committed ``templates/<variant>_template.vtp`` (``variant`` ``"wh"`` or ``"mmwhs"``)."""
    if variant not in VARIANTS:
        raise InputError(f"variant: expected one of {VARIANTS}, got {variant!r}")
    return TEMPLATES_DIR / f"{variant}_template.vtp"


def default_template(variant: str = "wh") -> Template:
    """The committed default template (grid frame, with its cube and caps).

    ``"wh"``: whole heart with pulmonary-vein and vena-cava inlets and caps;
    ``"mmwhs"``: the seven MMWHS structures without vein stubs. Both are built
    from the phantom's reference subject; ``templates/README.md`` gives the commands.
    """
    p = default_template_path(variant)
    if not p.exists():
        raise MissingFileError(f"{p}: default {variant!r} template not found; rebuild it with the command in templates/README.md")
    return read_template(p)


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
    from ..space import load_or_build_space

    return load_or_build_space(default_template(variant), counts, k=k, cache_dir=cache_dir)


@lru_cache(maxsize=8)
def _file_template_hash(path: str, mtime_ns: int, size: int) -> str:
    return read_template(path).hash()


def default_template_hashes() -> dict[str, str]:
    """``{variant: Template.hash()}`` of the committed default templates that are present and readable."""
    out = {}
    for v in VARIANTS:
        p = default_template_path(v)
        try:
            st = p.stat()
            out[v] = _file_template_hash(str(p), st.st_mtime_ns, st.st_size)
        except (OSError, HeartkitError):
            continue
    return out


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
