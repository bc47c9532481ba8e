"""The committed default templates in ``templates/`` at the repository root."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from ..errors import HeartkitError, InputError, MissingFileError
from ..labels import VARIANTS
from .core import Template, read_template

#: the repository's ``templates/`` folder (the package is installed editable)
TEMPLATES_DIR = Path(__file__).resolve().parents[2] / "templates"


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
