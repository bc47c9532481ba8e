"""Write a :class:`~heartkit.cfd.pipeline.CfdResult` in the svMultiPhysics / SimVascular layout.

::

    OUT/mesh-complete/mesh-complete.mesh.vtu       tets: point GlobalNodeID, cell GlobalElementID, ModelRegionID
    OUT/mesh-complete/mesh-complete.exterior.vtp   the boundary: point GlobalNodeID, cell ModelFaceID, GlobalElementID
    OUT/mesh-complete/mesh-surfaces/<face>.vtp     one file per face (wall, caps), same arrays
    OUT/mesh-complete/walls_combined.vtp           the wall faces
    OUT/motion/frame_NNN.vtp                       the boundary at frame NNN: Displacement (mm), Velocity (mm/s)
    OUT/motion.pvd                                 ParaView collection of the frames with their times (s)
    OUT/motion/<face>_displacement.dat             svMultiPhysics temporal and spatial values (docs/cfd.md)
    OUT/volumes.csv, OUT/volume_curve.png, OUT/quality.json

All coordinates are world mm (RAS) of the image; ids are 1-based. Called inside
:func:`heartkit.io.atomic_dir`, so a failed write leaves no OUT.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..io import atomic_write_json
from ..io.atomic import atomic_write_bytes
from ..io.mesh import write_mesh
from ..geometry import to_polydata
from ..viz.report import new_figure, save_figure
from .tetmesh import tets_of_faces

__all__ = ["write_layout", "write_displacement_dat", "read_displacement_dat"]


def _surface(V, F, gid, fid, eid):
    m = to_polydata(V, F)
    m.point_data["GlobalNodeID"] = np.asarray(gid, np.int32)
    m.cell_data["ModelFaceID"] = np.asarray(fid, np.int32)
    m.cell_data["GlobalElementID"] = np.asarray(eid, np.int32)
    return m


def _sub(V, F, keep):
    used = np.unique(F[keep])
    new = -np.ones(len(V), np.int64)
    new[used] = np.arange(len(used))
    return used, new[F[keep]]


def write_displacement_dat(path, node_ids, times, displacement) -> Path:
    """svMultiPhysics' "temporal and spatial values" file of a prescribed displacement.

    Args:
        node_ids: ``(q,)`` 1-based GlobalNodeID of the face's nodes.
        times: ``(T,)`` s, starting at 0, increasing; the last is the period.
        displacement: ``(T, q, 3)`` mm.
    """
    ids = np.asarray(node_ids, np.int64)
    t = np.asarray(times, np.float64)
    D = np.asarray(displacement, np.float64)
    buf = io.StringIO()
    buf.write(f"3 {len(t)} {len(ids)}\n")
    buf.write("\n".join(f"{x:.9g}" for x in t) + "\n")
    for q, g in enumerate(ids):
        buf.write(f"{int(g)}\n")
        np.savetxt(buf, D[:, q, :], fmt="%.9g")
    return atomic_write_bytes(path, buf.getvalue().encode())


def read_displacement_dat(path):
    """Read a file written by :func:`write_displacement_dat`: ``(node_ids (q,), times (T,), displacement (T, q, 3))``."""
    tok = Path(path).read_text().split()
    ndof, nt, nn = int(tok[0]), int(tok[1]), int(tok[2])
    t = np.array(tok[3:3 + nt], np.float64)
    rest = tok[3 + nt:]
    step = 1 + nt * ndof
    ids = np.array([int(rest[k * step]) for k in range(nn)], np.int64)
    D = np.array([[float(x) for x in rest[k * step + 1:(k + 1) * step]] for k in range(nn)]).reshape(nn, nt, ndof)
    return ids, t, D.transpose(1, 0, 2)


def _volume_figure(path, res) -> None:
    """``volume_curve.png``: the cavity volume (mL) and dV/dt (mL/s) against time (s)."""
    fig = new_figure((9, 3.4), layout=None)
    ax = fig.subplots(1, 2)
    ax[0].plot(res.times, res.volumes_ml, "-", label="spline frames")
    ax[0].plot(res.phase_times, res.phase_volumes_ml, "o", label="predicted phases")
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel(f"{res.cavity} volume (mL)")
    ax[0].legend(fontsize=8)
    ax[1].plot(res.times, res.dvdt_ml_s, "-")
    ax[1].axhline(0, color="0.7", lw=0.8)
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("dV/dt (mL/s)")
    fig.suptitle(f"{res.name}: {len(res.phase_times)} phases, {len(res.times)} frames, period {res.period:g} s", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def write_layout(folder, res) -> list[Path]:
    """Write everything into ``folder`` (an existing, empty folder). Returns the paths written."""
    folder = Path(folder)
    mc = folder / "mesh-complete"
    paths = []
    TV, TT = res.tet_vertices, res.tets
    n = len(res.surface_vertices)
    F, fid = res.faces, res.face_id
    import pyvista as pv

    grid = pv.UnstructuredGrid({pv.CellType.TETRA: TT}, TV)
    grid.point_data["GlobalNodeID"] = np.arange(1, len(TV) + 1, dtype=np.int32)
    grid.cell_data["GlobalElementID"] = np.arange(1, len(TT) + 1, dtype=np.int32)
    grid.cell_data["ModelRegionID"] = np.ones(len(TT), np.int32)
    paths.append(write_mesh(mc / "mesh-complete.mesh.vtu", grid))
    eid = tets_of_faces(TT, F) + 1
    gid = np.arange(1, n + 1)
    ext = _surface(TV[:n], F, gid, fid, eid)
    ext.field_data["ModelFaceNames"] = np.array(res.face_names)
    paths.append(write_mesh(mc / "mesh-complete.exterior.vtp", ext))
    for k, nm in enumerate(res.face_names, start=1):
        keep = fid == k
        used, Fk = _sub(TV[:n], F, keep)
        paths.append(write_mesh(mc / "mesh-surfaces" / f"{nm}.vtp", _surface(TV[used], Fk, used + 1, fid[keep], eid[keep])))
    used, Fw = _sub(TV[:n], F, fid == 1)
    paths.append(write_mesh(mc / "walls_combined.vtp", _surface(TV[used], Fw, used + 1, fid[fid == 1], eid[fid == 1])))
    # motion
    rows = []
    for j, t in enumerate(res.times):
        m = _surface(res.positions[j], F, gid, fid, eid)
        m.point_data["Displacement"] = res.displacements[j]
        m.point_data["Velocity"] = res.velocities[j]
        m.field_data["TimeValue"] = np.array([t])
        p = write_mesh(folder / "motion" / f"frame_{j:03d}.vtp", m)
        paths.append(p)
        rows.append(f'    <DataSet timestep="{t:.9g}" group="" part="0" file="motion/{p.name}"/>')
    pvd = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n  <Collection>\n'
           + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    paths.append(atomic_write_bytes(folder / "motion.pvd", pvd.encode()))
    t_dat = np.concatenate([res.times, [res.period]])
    D_dat = np.concatenate([res.displacements, res.displacements[:1] * 0.0])  # back at frame 0 after one period
    for k, nm in enumerate(res.face_names, start=1):
        used = np.unique(F[fid == k])
        paths.append(write_displacement_dat(folder / "motion" / f"{nm}_displacement.dat", used + 1, t_dat, D_dat[:, used]))
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["frame", "time_s", f"{res.cavity}_volume_ml", f"{res.cavity}_dVdt_ml_per_s"])
    for j, t in enumerate(res.times):
        w.writerow([j, f"{t:.9g}", f"{res.volumes_ml[j]:.9g}", f"{res.dvdt_ml_s[j]:.9g}"])
    paths.append(atomic_write_bytes(folder / "volumes.csv", buf.getvalue().encode()))
    _volume_figure(folder / "volume_curve.png", res)
    paths.append(folder / "volume_curve.png")
    paths.append(atomic_write_json(folder / "quality.json", res.quality))
    return paths
