"""Triangle-mesh geometry shared by every stage: the one copy of each operation.

A leaf package: it imports numpy, scipy, libigl, pyvista and scikit-image, and nothing
from the rest of heartkit except :mod:`heartkit.errors`. One job per module, in the
style of PyTorch3D's ``ops/``; every function states its array shapes and frame (it
works in whatever frame its input is in: world mm, voxel or grid).

=================  ==========================================================
module             what
=================  ==========================================================
``arrays``         validate ``(V, F)`` arrays (:func:`check_mesh`)
``volume``         signed enclosed volume (divergence theorem)
``topology``       edge multiplicities, closed / manifold / genus report, components, unreferenced vertices
``adjacency``      sparse face-face (shared edge), face-vertex and vertex-vertex adjacency
``boundary``       boundary loops of an open surface
``normals``        face normals and areas
``plane``          least-squares plane fit and planarity
``quality``        triangle angles
``polydata``       ``pyvista.PolyData`` <-> ``(V, F)``
``regions``        reading ``RegionId`` and other integer arrays of a mesh
``rings``          face rings grown around a set of faces
``intersection``   self-intersecting faces (libigl's exact CGAL predicates)
``sampling``       Euclidean farthest-point sampling
``spread``         how far a displacement reaches from where it was applied
``isosurface``     a binary mask's level-set surface (marching cubes) in world mm
``label_surfaces`` smoothed closed surfaces of every structure of a label volume (ground truth)
=================  ==========================================================
"""

from .adjacency import face_adjacency, vertex_adjacency, vertex_face_incidence, vertex_neighbors
from .arrays import check_mesh
from .boundary import boundary_loops
from .intersection import self_intersecting_faces, self_intersecting_pairs
from .isosurface import mask_isosurface
from .label_surfaces import label_surfaces, mask_surface
from .normals import face_normals
from .plane import fit_plane, plane_distance
from .quality import triangle_min_angles
from .polydata import polydata_arrays, polydata_faces, to_polydata
from .regions import int_cell_array, region_ids
from .rings import face_rings
from .sampling import farthest_points
from .spread import deformation_spread
from .topology import check_surface, edge_counts, is_closed_manifold, largest_component, remove_unreferenced, surface_report
from .volume import signed_volume

__all__ = [
    "check_mesh", "face_adjacency", "vertex_face_incidence", "vertex_adjacency", "vertex_neighbors",
    "boundary_loops", "triangle_min_angles", "signed_volume", "edge_counts", "surface_report", "check_surface", "is_closed_manifold", "largest_component",
    "remove_unreferenced", "face_normals", "fit_plane", "plane_distance", "to_polydata", "polydata_faces",
    "polydata_arrays", "region_ids", "int_cell_array", "face_rings", "self_intersecting_faces",
    "self_intersecting_pairs", "farthest_points", "mask_isosurface", "mask_surface", "label_surfaces", "deformation_spread",
]
