"""The :class:`DeformationSpace`: template + handle sets + biharmonic weights, saved as one ``.npz``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError, MismatchError
from ..io.reading import read_with
from ..template.core import Template
from ..frames import Cube
from ..io.atomic import atomic_path
from .basis import LinearBasis

FORMAT_VERSION = 1


@dataclass
class DeformationSpace:
    """Everything the network needs to turn handle positions into meshes: ``V = W P``.

    Attributes:
        template: the :class:`~heartkit.template.Template` (grid frame).
        handles: handle count -> ``(c,)`` int64 ids into ``template.vertices``.
        weights: handle count -> ``(n, c)`` float64 W; row i gives vertex i as a
            combination of the handle positions (rows sum to 1, linear precision).
        k: the Laplacian power used (2 biharmonic, 3 triharmonic).
        tet_vertices: ``(t, 3)`` float64 grid frame, the tet mesh W was solved on (may be empty).
        tets: ``(m, 4)`` int64.
        tet_weights: handle count -> ``(t, c)`` float64 W on the tet vertices (for template swaps).
        meta: free-form JSON-able facts (solver, timings, source file).
        handle_points: handle count -> ``(c, 3)`` float64 handle rest positions
            (grid frame). Empty for a space built on its own template, where
            they are ``template.vertices[handles[c]]``. A space moved onto
            another mesh (:func:`heartkit.space.build.swap_template`) keeps the
            *source* template's handle ids (the network reads them from its
            per-vertex prediction on that template) and stores their positions
            here; ``meta["handles_template_hash"]`` names the source template.
    """

    template: Template
    handles: dict[int, np.ndarray]
    weights: dict[int, np.ndarray]
    k: int = 2
    tet_vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tets: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.int64))
    tet_weights: dict[int, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    handle_points: dict[int, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        n = self.template.n_vertices
        self.handles = {int(c): np.asarray(h, dtype=np.int64) for c, h in self.handles.items()}
        self.weights = {int(c): np.asarray(w, dtype=np.float64) for c, w in self.weights.items()}
        for c, h in self.handles.items():
            if h.shape != (c,):
                raise InputError(f"handles[{c}]: expected {c} ids, got shape {h.shape}")
            if c not in self.weights:
                raise InputError(f"weights: missing the W of the {c}-handle set")
            if self.weights[c].shape != (n, c):
                raise InputError(f"weights[{c}]: expected shape ({n}, {c}), got {self.weights[c].shape}")
        self.handle_points = {int(c): np.asarray(p, dtype=np.float64) for c, p in self.handle_points.items()}
        for c, p in self.handle_points.items():
            if p.shape != (c, 3):
                raise InputError(f"handle_points[{c}]: expected shape ({c}, 3), got {p.shape}")

    def control_points(self, count: int) -> np.ndarray:
        """``(c, 3)`` float64 rest positions of the ``count``-handle set (grid frame): ``W @ them`` = the template."""
        c = int(count)
        if c not in self.handles:
            raise InputError(f"count: this space has handle sets {self.counts}, not {c}")
        if c in self.handle_points:
            return self.handle_points[c]
        return self.template.vertices[self.handles[c]]

    def basis(self, count: int):
        """The ``count``-handle set as a :class:`~heartkit.space.basis.LinearBasis` (W, rest positions, handle ids)."""

        c = int(count)
        rest = self.control_points(c)
        ids = None if c in self.handle_points else np.asarray(self.handles[c], np.int64)
        return LinearBasis(self.weights[c], rest, ids, "biharmonic")

    @property
    def counts(self) -> list[int]:
        """Handle counts available, ascending."""
        return sorted(self.handles)

    @property
    def template_hash(self) -> str:
        return self.template.hash()

    def hash(self) -> str:
        """Identifies this space (template + handle sets + k) for checkpoints (:func:`space_hash`)."""
        return space_hash(self.template_hash, self.handles, self.k)

    def deform(self, P, count: int | None = None) -> np.ndarray:
        """Vertex positions ``V = W P`` for handle positions ``P``.

        Args:
            P: ``(c, 3)`` float handle positions, grid frame.
            count: which handle set (default: the one with ``c`` handles).
        Returns:
            ``(n, 3)`` float64, grid frame.
        """
        P = np.asarray(P, dtype=np.float64)
        c = count if count is not None else P.shape[0]
        if c not in self.weights:
            raise InputError(f"count: this space has handle sets {self.counts}, not {c}")
        if P.shape != (c, 3):
            raise InputError(f"P: expected ({c}, 3) handle positions, got {P.shape}")
        return self.weights[c] @ P

    # ------------------------------------------------------------------ files
    def save(self, path, compress: bool = True) -> Path:
        """Write to ``path`` (``.npz``) atomically (``compress=False``: larger, several times faster)."""

        t = self.template
        arrays = {
            "format_version": np.array(FORMAT_VERSION),
            "vertices": t.vertices,
            "faces": t.faces,
            "region": t.region,
            "face_region": t.face_region,
            "cap_id": t.cap_id,
            "wall_id": t.wall_id,
            "template_hash": np.array(t.hash()),
            "template_json": np.array(json.dumps({"name": t.name, "caps": t.caps, "cube": t.cube.to_dict() if t.cube else None})),
            "k": np.array(self.k),
            "counts": np.array(self.counts, dtype=np.int64),
            "tet_vertices": np.asarray(self.tet_vertices, np.float64),
            "tets": np.asarray(self.tets, np.int64),
            "meta": np.array(json.dumps(self.meta, default=str)),
        }
        for c in self.counts:
            arrays[f"handles_{c}"] = self.handles[c]
            arrays[f"W_{c}"] = self.weights[c]
            if c in self.tet_weights:
                arrays[f"tetW_{c}"] = self.tet_weights[c]
            if c in self.handle_points:
                arrays[f"hp_{c}"] = self.handle_points[c]
        with atomic_path(path, suffix=".npz") as tmp:
            (np.savez_compressed if compress else np.savez)(tmp, **arrays)
        return Path(path)

    @classmethod
    def load(cls, path, template: Template | None = None) -> "DeformationSpace":
        """Read a space written by :meth:`save`.

        Args:
            path: the ``.npz`` file.
            template: if given, the space must have been built for it (same hash),
                else :class:`~heartkit.errors.MismatchError`.
        """

        path = Path(path)
        z = read_with(path, lambda p: np.load(p, allow_pickle=False), "deformation-space file")
        try:
            files = set(z.files)
            need = {"vertices", "faces", "region", "counts", "template_hash"}
            if not need <= files:
                raise FileFormatError(f"{path}: not a heartkit deformation space (missing {sorted(need - files)})")
            tj = json.loads(str(z["template_json"])) if "template_json" in files else {}
            cube = Cube.from_dict(tj["cube"]) if tj.get("cube") else None
            t = Template(z["vertices"], z["faces"], z["region"], z["face_region"], z["cap_id"], z["wall_id"], cube, tj.get("caps", []), tj.get("name", "template"))
            counts = [int(c) for c in z["counts"]]
            sp = cls(
                t,
                {c: z[f"handles_{c}"] for c in counts},
                {c: z[f"W_{c}"] for c in counts},
                int(z["k"]),
                z["tet_vertices"],
                z["tets"],
                {c: z[f"tetW_{c}"] for c in counts if f"tetW_{c}" in files},
                json.loads(str(z["meta"])) if "meta" in files else {},
                {c: z[f"hp_{c}"] for c in counts if f"hp_{c}" in files},
            )
        except (FileFormatError, InputError):
            raise
        except Exception as e:
            raise FileFormatError(f"{path}: unreadable deformation space ({type(e).__name__}: {e})") from None
        stored = str(z["template_hash"])
        if t.hash() != stored:
            raise FileFormatError(f"{path}: template arrays do not match the stored hash (file corrupt)")
        if template is not None and template.hash() != stored:
            raise MismatchError(
                f"{path}: this space was built for template {stored}, not for the given template {template.hash()} "
                "(rebuild it with `heartkit space --template ...`)"
            )
        return sp


def space_hash(template_hash: str, handles: dict, k: int) -> str:
    """The 16-hex-digit identity of a space: its template's hash, every handle set (ids, int64) and ``k``."""
    import hashlib

    h = hashlib.sha256(str(template_hash).encode())
    for c in sorted(int(c) for c in handles):
        h.update(np.asarray(handles[c], np.int64).tobytes())
    h.update(str(int(k)).encode())
    return h.hexdigest()[:16]


def file_space_hash(path) -> str | None:
    """:func:`space_hash` of a saved space ``.npz``, read without loading W (``None``: not a readable space)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            counts = [int(c) for c in z["counts"]]
            return space_hash(str(z["template_hash"]), {c: z[f"handles_{c}"] for c in counts}, int(z["k"]))
    except Exception:  # not an npz, not a space, truncated: just not a candidate
        return None

