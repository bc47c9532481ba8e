"""Template checks: every structure closed, manifold, consistently and outward oriented, of its genus.

The mesh-level checks live in :mod:`heartkit.geometry.connectivity` (:func:`surface_report`,
:func:`check_surface`, re-exported here); :func:`check_template` runs them per structure.
"""

from __future__ import annotations


from ..errors import MeshError
from ..geometry import check_surface, edge_counts, signed_volume, surface_report
from ..labels import STRUCTURES

__all__ = [
    "edge_counts",
    "signed_volume",
    "surface_report",
    "check_surface",
    "check_template",
]


def check_template(template, genus: int | dict | None = 0) -> dict:
    """Check every structure of a :class:`~heartkit.template.Template` with :func:`check_surface`.

    Args:
        template: the template (grid frame; any frame works).
        genus: expected genus for all structures, or a dict ``{label: genus}``
            (missing labels: 0), or ``None`` to skip the genus test.
    Returns:
        ``{label: report}`` per structure.
    Raises:
        MeshError naming the first structure that fails.
    """

    out = {}
    for r in template.structures:
        f = template.faces[template.face_region == r]
        if len(f) == 0:
            raise MeshError(f"structure {r} ({STRUCTURES.get(r, '?')}): has vertices but no faces")
        g = genus.get(r, 0) if isinstance(genus, dict) else genus
        out[r] = check_surface(template.vertices, f, name=f"structure {r} ({STRUCTURES.get(r, '?')})", genus=g)
    return out
