"""Vessel caps: the flat ends of vessel stubs, grown from a centre point per cap.

A cap centre picks the face of its region nearest to it; the cap is the
connected set of faces of that region, grown from that seed face, whose
normals stay within ``max_angle`` (60 degrees) of the cap normal and whose
centroids stay within a mean edge length of the cap plane (normal and plane
start at the seed, or at the given vessel direction, and are refined once to
the grown cap's). Cap faces get the cap's id ``k`` (1-based, the ``Face_ID``
cell array; 0 = not a cap); the next ``wall_rings`` (4) rings of faces around
it get the wall id ``k`` (``Side_ID``): the wall faces the cap losses weight.

Centres come three ways:

* a list of dicts (a phantom's ``Subject.caps``, world mm);
* a caps file (:func:`read_cap_centers`) that names its frame: ``world``
  (mm, RAS, as picked in 3D Slicer or ParaView; the default), ``original01``
  (the original HeartDeformNets' ``[0, 1]`` frame of the image the labels
  came from, see :func:`heartkit.frames.original01_to_world`) or ``grid``;
  the original's own ``vessel_centers.yaml`` (no ``frame`` key) is read as
  ``original01``;
* ``"auto"``: found on the label volume where a vessel ends in a flat cut
  (:mod:`heartkit.template.autocaps`; :func:`heartkit.template.build_template`).

Planarity of a cap: mean distance of its vertices to their least-squares
plane (mm when the template's cube is known, else grid units).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._log import get_logger
from ..errors import FileFormatError, InputError, as_number
from ..io.reading import read_yaml
from ..frames import original01_to_world, world_to_grid
from ..geometry import face_adjacency, face_normals, face_rings, plane_distance
from ..labels import LABELS, STRUCTURES
from .core import Template

log = get_logger(__name__)

__all__ = ["CAP_FRAMES", "read_cap_centers", "grow_caps", "apply_caps", "cap_report", "planarity"]

#: frames a caps file may name (``frame:``); ``world`` is the default of a file in heartkit's layout
CAP_FRAMES = ("world", "original01", "grid")


def _region(value, where: str) -> int:
    """A region given as a label (``6``) or a structure name (``"Ao"``, any case)."""
    if isinstance(value, str) and not value.strip().lstrip("-").isdigit():
        by_name = {k.lower(): v for k, v in LABELS.items()}
        if value.strip().lower() not in by_name:
            raise FileFormatError(f"{where}: region {value!r} is not a structure name ({', '.join(LABELS)}) or label 1..7")
        return by_name[value.strip().lower()]
    r = as_number(value, f"{where}: region", "an integer label", int, FileFormatError)
    if r not in STRUCTURES:
        raise FileFormatError(f"{where}: region {r} is not a structure label (1..7)")
    return r


def _vector(value, where: str) -> list:
    try:
        x = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        x = np.zeros(0)
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise FileFormatError(f"{where}: expected 3 finite numbers, got {value!r}")
    return x.tolist()


def read_cap_centers(path) -> list[dict]:
    """Read a caps file: cap centres (and optional names and vessel directions) in a named frame.

    Two layouts, both YAML::

        frame: world                # world (mm, RAS; the default) | original01 | grid
        caps:
          - {region: Ao, name: aorta, center: [7.4, -27.6, 51.9]}
          - {region: 4, name: svc, center: [45.4, -16.6, 39.3], normal: [0.1, 0.2, 0.97]}

    and the original HeartDeformNets' ``vessel_centers.yaml``: region label ->
    list of ``[x, y, z]`` or ``null``. That layout may carry a ``frame:`` key
    too; without one it is read as ``original01`` (with a log line saying so),
    and its caps are named ``<structure>_<i>`` (``LA_1``). ``region`` is a label
    (1..7) or a structure name (``Myo LA LV RA RV Ao PA``); ``normal`` points out
    of the vessel.

    Returns:
        list of ``{"region": int, "name": str, "center": [3], "frame": str[, "normal": [3]]}``
        in file order, centres as written (converted by :func:`apply_caps`).
    Raises:
        MissingFileError, FileFormatError naming the file and the entry (not YAML, wrong layout,
        unknown frame or region, non-finite numbers, a name used twice).
    """
    path = Path(path)
    data = read_yaml(path, "caps file (YAML)")
    if not isinstance(data, dict):
        raise FileFormatError(f"{path}: expected a mapping ('frame' and 'caps', or region -> list of [x, y, z] centres)")
    data = dict(data)
    frame = data.pop("frame", None)
    out = []
    if "caps" in data:
        frame = "world" if frame is None else frame
        extra = sorted(str(k) for k in data if k != "caps")
        if extra:
            raise FileFormatError(f"{path}: unknown keys {extra} (expected 'frame' and 'caps')")
        caps = data["caps"]
        if not isinstance(caps, list):
            raise FileFormatError(f"{path}: 'caps' should be a list of {{region, center[, name][, normal]}}")
        for i, c in enumerate(caps):
            where = f"{path}: caps[{i}]"
            if not isinstance(c, dict) or "region" not in c or "center" not in c:
                raise FileFormatError(f"{where}: expected a mapping with 'region' and 'center', got {c!r}")
            unknown = sorted(set(c) - {"region", "center", "name", "normal"})
            if unknown:
                raise FileFormatError(f"{where}: unknown keys {unknown}")
            r = _region(c["region"], where)
            spec = {"region": r, "name": str(c.get("name") or f"{STRUCTURES[r]}_{i + 1}"),
                    "center": _vector(c["center"], f"{where} center")}
            if c.get("normal") is not None:
                spec["normal"] = _vector(c["normal"], f"{where} normal")
            out.append(spec)
    else:
        if frame is None:
            frame = "original01"
            log.info("%s: no 'frame' key: read as the original HeartDeformNets' [0, 1] frame (original01)", path)
        for key, val in data.items():
            r = _region(key, str(path))
            if val is None:
                continue
            if not isinstance(val, list):
                raise FileFormatError(f"{path}: region {r}: expected a list of [x, y, z] centres or null")
            for i, c in enumerate(val):
                out.append({"region": r, "name": f"{STRUCTURES[r]}_{i + 1}",
                            "center": _vector(c, f"{path}: region {r} centre {i + 1}")})
    if frame not in CAP_FRAMES:
        raise FileFormatError(f"{path}: frame {frame!r} is not one of {', '.join(CAP_FRAMES)}")
    names = [c["name"] for c in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise FileFormatError(f"{path}: cap names used more than once: {dup}")
    for c in out:
        c["frame"] = frame
    return out


def planarity(points) -> float:
    """Mean distance of ``points`` (``(m, 3)``, any frame) to their least-squares plane (same units); 0 below 3 points."""
    return plane_distance(points) if len(np.asarray(points)) >= 3 else 0.0


def grow_caps(vertices, faces, face_region, caps, max_angle: float = 60.0, wall_rings: int = 4,
              max_distance: float | None = None, refine: int = 1, plane_tolerance: float | None = 1.0):
    """Grow caps and their wall rings on a mesh.

    Args:
        vertices: ``(n, 3)`` float, one frame (world mm or grid).
        faces: ``(f, 3)`` int, outward oriented.
        face_region: ``(f,)`` int structure label per face.
        caps: list of ``{"region", "name", "center"[, "normal"]}``, ``center``
            ``(3,)`` in the frame of ``vertices``; an optional ``normal`` (out of
            the vessel, e.g. the phantom's) replaces the seed face's normal as
            the starting cap normal, and picks the seed among the nearest faces
            when the nearest one faces away.
        max_angle: degrees; a cap face's normal is within this of the seed normal.
        wall_rings: rings of faces (sharing a vertex) around a cap that become its wall.
        max_distance: a centre farther than this from every vertex of its region
            is an error (default: 3 mean edge lengths of that region).
        refine: times the seed normal is replaced by the grown cap's mean normal
            and the cap regrown (0: the seed normal only). Coarse meshes need it:
            the face nearest the centre may lean on the rounded rim.
        plane_tolerance: cap face centroids also stay within this many mean edge
            lengths (of the region) of the cap plane (through the grown cap's
            centroid, normal ``n0``), so a cap cannot run down a flared or bent
            vessel whose side still faces within ``max_angle``; ``None``: no limit.
    Returns:
        ``(cap_id, wall_id, records)``: ``(f,)`` int32 each, and per cap a dict
        ``{"id", "region", "name", "center", "normal", "faces", "wall_faces",
        "planarity", "distance"}`` (``center``: area-weighted cap centroid,
        ``normal``: mean cap normal, ``distance``: given centre to nearest
        region vertex; lengths in the frame's units).
    Raises:
        InputError naming the cap (unknown region, centre too far, overlapping caps).
    """
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    V = np.asarray(vertices, np.float64)
    F = np.asarray(faces, np.int64)
    fr = np.asarray(face_region).astype(np.int64)
    if fr.shape != (len(F),):
        raise InputError(f"face_region: expected shape ({len(F)},), got {fr.shape}")
    N, area = face_normals(V, F)
    FC = V[F].mean(1)
    adj = face_adjacency(F)
    cap_id = np.zeros(len(F), np.int32)
    wall_id = np.zeros(len(F), np.int32)
    cos_t = np.cos(np.radians(max_angle))
    records = []
    for k, spec in enumerate(caps, start=1):
        try:
            r = int(spec["region"])
            c = np.asarray(spec["center"], np.float64).reshape(3)
        except (KeyError, TypeError, ValueError):
            raise InputError(f"caps[{k - 1}]: expected a dict with 'region' and a 3-vector 'center', got {spec!r}") from None
        name = str(spec.get("name", f"{STRUCTURES.get(r, r)}_{k}"))
        label = f"caps: cap {name!r} (region {r})"
        if not np.all(np.isfinite(c)):
            raise InputError(f"{label}: centre is not finite: {c.tolist()}")
        fidx = np.flatnonzero(fr == r)
        if len(fidx) == 0:
            raise InputError(f"{label}: the mesh has no faces of region {r}")
        Fr = F[fidx]
        vidx = np.unique(Fr)
        edge = float(np.linalg.norm(V[Fr[:, [1, 2, 0]]] - V[Fr], axis=2).mean())
        if max_distance is None:
            limit = 3.0 * edge
        else:
            limit = float(max_distance)
        dist, _ = cKDTree(V[vidx]).query(c)
        if dist > limit:
            raise InputError(
                f"{label}: centre {np.round(c, 4).tolist()} is {dist:.4g} from the nearest vertex of its region "
                f"(limit {limit:.4g}, same units as the mesh); check the centre and its frame"
            )
        # seed face: the region face nearest to the centre (centroid distance)
        d2 = ((FC[fidx] - c) ** 2).sum(1)
        order = np.argsort(d2)
        seed_local = order[0]
        g = None
        if spec.get("normal") is not None:
            try:
                g = np.asarray(spec["normal"], np.float64).reshape(3)
            except (TypeError, ValueError):
                raise InputError(f"{label}: 'normal' must be 3 numbers, got {spec['normal']!r}") from None
            if not (np.all(np.isfinite(g)) and np.linalg.norm(g) > 0):
                raise InputError(f"{label}: 'normal' must be a finite non-zero vector, got {g.tolist()}")
            g = g / np.linalg.norm(g)
            if N[fidx[seed_local]] @ g < cos_t:
                near = order[d2[order] <= (dist + limit) ** 2]
                ok = near[N[fidx[near]] @ g >= cos_t]
                if len(ok):
                    seed_local = ok[0]
        seed = fidx[seed_local]
        if cap_id[seed]:
            other = records[cap_id[seed] - 1]["name"]
            raise InputError(f"{label}: its seed face already belongs to cap {other!r}; the two centres are too close")
        nb = np.concatenate([[seed], adj[seed].indices])
        nb = nb[fr[nb] == r]
        if g is not None:
            n0 = g  # a known vessel direction (the phantom's) beats a face normal on a rounded rim
        else:
            n0 = (N[nb] * area[nb, None]).sum(0)
            n0 /= max(np.linalg.norm(n0), 1e-300)
        p0 = (FC[nb] * area[nb, None]).sum(0) / max(area[nb].sum(), 1e-300)
        h = np.inf if plane_tolerance is None else float(plane_tolerance) * edge
        free = (fr == r) & (cap_id == 0)
        capf = np.array([seed])
        for _ in range(refine + 1):
            # connected growth from the seed over faces within max_angle of n0 and near the cap plane;
            # then n0, p0 <- the grown cap's mean normal and centroid, and regrow
            ok = free & (N @ n0 >= cos_t) & (np.abs((FC - p0) @ n0) <= h)
            ok[seed] = True
            sel = np.flatnonzero(ok)
            _, comp = connected_components(adj[sel][:, sel], directed=False)
            new = sel[comp == comp[np.searchsorted(sel, seed)]]
            if np.array_equal(new, capf):
                break
            capf = new
            n0 = (N[capf] * area[capf, None]).sum(0)
            n0 /= max(np.linalg.norm(n0), 1e-300)
            p0 = (FC[capf] * area[capf, None]).sum(0) / max(area[capf].sum(), 1e-300)
        cap_id[capf] = k
        # wall rings: faces sharing a vertex with the previous ring, same region, not a cap or another wall
        ring = face_rings(F, capf, int(wall_rings), candidates=(fr == r) & (cap_id == 0) & (wall_id == 0))
        wall_id[ring > 0] = k
        nwall = int((ring > 0).sum())
        a = area[capf]
        cn = (N[capf] * a[:, None]).sum(0)
        cn /= max(np.linalg.norm(cn), 1e-300)
        centroid = (FC[capf] * a[:, None]).sum(0) / max(a.sum(), 1e-300)
        rec = {
            "id": k, "region": r, "name": name,
            "center": centroid.tolist(), "normal": cn.tolist(),
            "faces": int(len(capf)), "wall_faces": int(nwall),
            "planarity": planarity(V[np.unique(F[capf])]),
            "distance": float(dist),
        }
        if len(capf) < 4:
            log.warning("%s: only %d cap faces; is the vessel end flat and the centre on it?", label, len(capf))
        if nwall == 0 and wall_rings > 0:
            log.warning("%s: no wall faces of its own (its neighbours are already another cap's wall): the caps are "
                        "too close for this mesh; use more vertices per structure", label)
        records.append(rec)
    return cap_id, wall_id, records


def _spec_to_grid(spec, template: Template, image, i):
    """One cap spec with its centre (and normal) moved into the template's grid frame."""
    if not isinstance(spec, dict) or "region" not in spec or "center" not in spec:
        raise InputError(f"caps[{i}]: expected a dict with 'region' and 'center', got {spec!r}")
    frame = spec.get("frame", "world")
    name = spec.get("name", f"caps[{i}]")
    label = f"caps: cap {name!r}"
    try:
        c = np.asarray(spec["center"], np.float64).reshape(3)
    except (TypeError, ValueError):
        raise InputError(f"caps[{i}]: 'center' must be 3 numbers, got {spec['center']!r}") from None
    cube = template.cube
    out = dict(spec)
    if frame == "world":
        if cube is None:
            raise InputError(f"{label}: centre given in world mm but the template has no cube (it is in the original's "
                             "[0, 1] frame); give original01 or grid centres")
        out["center"] = world_to_grid(c, cube)[0]
    elif frame == "grid":
        out["center"] = c
    elif frame == "original01":
        if image is not None:
            if cube is None:
                raise InputError(f"{label}: the template has no cube to map the image's world mm into")
            shape, affine = image
            out["center"] = world_to_grid(original01_to_world(c, shape, affine), cube)[0]
            if spec.get("normal") is not None:  # LPS direction -> RAS
                out["normal"] = np.asarray(spec["normal"], np.float64) * [-1.0, -1.0, 1.0]
        elif cube is None:
            out["center"] = 2.0 * c - 1.0  # the template itself is in the original's frame (read by g = 2 x - 1)
        else:
            raise InputError(
                f"{label}: frame 'original01' depends on the image the segmentation came from, and this template "
                "was built from labels heartkit was not given here; build it with --labels (or pass image=(shape, affine))"
            )
    else:
        raise InputError(f"{label}: unknown frame {frame!r} (expected one of {', '.join(CAP_FRAMES)})")
    return out


def apply_caps(template: Template, caps, max_angle: float = 60.0, wall_rings: int = 4,
               max_distance: float | None = None, image=None):
    """A copy of ``template`` with caps grown from ``caps``.

    Args:
        template: the :class:`Template` (grid frame).
        caps: a list of ``{"region", "name", "center"[, "normal"][, "frame"]}``
            (``frame`` one of :data:`CAP_FRAMES`; ``"world"``, the default, for mm
            centres such as a phantom's ``Subject.caps``), or the path of a caps
            file for :func:`read_cap_centers`.
        max_angle, wall_rings: see :func:`grow_caps`.
        max_distance: mm when the template has a cube, else grid units (default:
            3 mean edge lengths of the cap's region).
        image: ``(shape, affine)`` of the label volume the template was built
            from: needed for ``original01`` centres on a template with a cube.
    Returns:
        ``(template, report)``: the new template (``cap_id``, ``wall_id`` and
        ``caps`` set, grid frame) and per cap the :func:`grow_caps` record with
        lengths in mm when the cube is known (``"units"`` says which).
    """
    if isinstance(caps, (str, Path)):
        caps = read_cap_centers(caps)
    if not isinstance(caps, (list, tuple)):
        raise InputError(f"caps: expected a list of cap dicts or a YAML path, got {type(caps).__name__}")
    cube = template.cube
    scale = cube.extent / 2.0 if cube is not None else 1.0
    specs = [_spec_to_grid(s, template, image, i) for i, s in enumerate(caps)]
    md = None if max_distance is None else max_distance / scale
    cap_id, wall_id, recs = grow_caps(template.vertices, template.faces, template.face_region, specs,
                                      max_angle, wall_rings, md)
    units = "mm" if cube is not None else "grid"
    report = []
    for r in recs:
        rr = dict(r, planarity=r["planarity"] * scale, distance=r["distance"] * scale, units=units)
        report.append(rr)
        log.info("cap %d %s (region %d): %d faces, %d wall faces, planarity %.3g %s",
                 r["id"], r["name"], r["region"], r["faces"], r["wall_faces"], rr["planarity"], units)
    t = Template(
        template.vertices, template.faces, template.region, template.face_region, cap_id, wall_id,
        template.cube, [{"region": r["region"], "name": r["name"], "center": r["center"], "normal": r["normal"]} for r in recs],
        template.name,
    )
    return t, report


def cap_report(template: Template) -> list[dict]:
    """Per cap id present in ``template.cap_id``: faces, wall faces, region, planarity, normal.

    Planarity is in mm when the template has a cube, else in grid units
    (``"units"``). Works on the original's templates too (per-region cap ids:
    one row per (cap id, region) pair there).
    """
    V = template.world_vertices() if template.cube is not None else template.vertices
    units = "mm" if template.cube is not None else "grid"
    N, area = face_normals(V, template.faces)
    out = []
    for k in sorted(int(x) for x in np.unique(template.cap_id) if x > 0):
        for r in sorted(int(x) for x in np.unique(template.face_region[template.cap_id == k])):
            f = np.flatnonzero((template.cap_id == k) & (template.face_region == r))
            n = (N[f] * area[f, None]).sum(0)
            n /= max(np.linalg.norm(n), 1e-300)
            name = template.caps[k - 1].get("name") if 0 < k <= len(template.caps) else f"{STRUCTURES.get(r, r)}_{k}"
            out.append({
                "id": k, "region": r, "name": name, "faces": int(len(f)),
                "wall_faces": int(((template.wall_id == k) & (template.face_region == r)).sum()),
                "planarity": planarity(V[np.unique(template.faces[f])]),
                "normal": n.tolist(), "units": units,
            })
    return out
