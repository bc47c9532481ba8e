"""The UNet baseline's prediction: label maps on the cube grid, their meshes and volumes in world units.

``unet_mc`` of the paper's comparison study: :func:`predict_labels` (argmax of a
:class:`~heartkit.nn.unet.ResidualUNet`'s full-resolution logits), then
:func:`labels_to_mesh` (marching cubes per structure, through
:func:`heartkit.metrics.surface.surface_from_labels`, the kit's ground-truth meshing of label
maps) into one ``pyvista.PolyData`` in world mm that
:func:`heartkit.metrics.evaluate.evaluate_case` reads. :func:`label_volumes_ml` gives the
structures' volumes straight from the voxels.
"""

from __future__ import annotations

import numpy as np
import torch

from .._log import get_logger
from ..errors import InputError
from ..frames import Cube
from ..geometry import label_surfaces, to_polydata, voxel_count_volumes
from ..labels import STRUCTURES
from ..metrics.surface import surface_from_labels

log = get_logger(__name__)

__all__ = ["predict_labels", "labels_to_mesh", "label_volumes_ml"]


def _as_cube(cube) -> Cube:
    if isinstance(cube, Cube):
        return cube
    if isinstance(cube, dict):
        try:
            return Cube.from_dict(cube)
        except (KeyError, TypeError) as e:
            raise InputError(f"cube: not a Cube dict (center, extent, size): {e}") from None
    raise InputError(f"cube: expected a heartkit.frames.Cube or its to_dict(), got {type(cube).__name__}")


def _check_labels(labels, cube: Cube) -> np.ndarray:
    lab = labels.detach().cpu().numpy() if torch.is_tensor(labels) else np.asarray(labels)
    n = cube.size
    if lab.shape != (n, n, n):
        raise InputError(f"labels: expected the cube's grid ({n}, {n}, {n}), got shape {lab.shape}")
    if not (np.issubdtype(lab.dtype, np.integer) or lab.dtype == bool):
        raise InputError(f"labels: expected an integer label map, got dtype {lab.dtype}")
    if lab.size and (int(lab.min()) < 0 or int(lab.max()) > max(STRUCTURES)):
        raise InputError(f"labels: values must be in 0..{max(STRUCTURES)}, got {int(lab.min())}..{int(lab.max())}")
    return lab.astype(np.uint8)


def predict_labels(model, image_tensor: torch.Tensor) -> np.ndarray:
    """The argmax label map of a segmentation network's full-resolution logits.

    Runs without gradients in eval mode (the model's mode is restored afterwards).

    Args:
        model: a :class:`~heartkit.nn.unet.ResidualUNet` (any module whose
            ``model(image, with_seg=True)["seg"][0]`` is ``[1, C, N, N, N]`` class logits, ``C >= 2``).
        image_tensor: ``[1, 1, N, N, N]`` float32, the cube's image (grid frame); moved to the model's device.
    Returns:
        ``[N, N, N]`` uint8 labels ``0..C-1`` on the cube grid (voxel ``[i, j, k]`` of the cube's array).
    """
    if not torch.is_tensor(image_tensor) or image_tensor.dim() != 5 or tuple(image_tensor.shape[:2]) != (1, 1):
        raise InputError(f"image_tensor: expected a tensor [1, 1, N, N, N], got "
                         f"{tuple(image_tensor.shape) if torch.is_tensor(image_tensor) else type(image_tensor).__name__}")
    try:
        device = next(model.parameters()).device
    except (StopIteration, AttributeError):
        raise InputError(f"model: expected a torch module with parameters, got {type(model).__name__}") from None
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            out = model(image_tensor.to(device=device, dtype=torch.float32), with_seg=True)
    finally:
        model.train(was_training)
    seg = out.get("seg") if isinstance(out, dict) else None
    if not seg:
        raise InputError("model: its output has no 'seg' logits")
    z = seg[0]
    if z.dim() != 5 or z.shape[1] < 2 or tuple(z.shape[2:]) != tuple(image_tensor.shape[2:]):
        raise InputError(f"model: expected full-resolution class logits [1, C>=2, N, N, N], got {tuple(z.shape)} "
                         "(a 1-channel occupancy head has no classes to take the argmax of)")
    if z.shape[1] > 256:
        raise InputError(f"model: {z.shape[1]} classes do not fit uint8 labels")
    return z[0].argmax(0).to(torch.uint8).cpu().numpy()


def labels_to_mesh(labels, cube, smooth: bool = False):
    """One surface per structure of a label map on a cube, in world mm: the ``unet_mc`` meshes.

    Marching cubes of each structure's binary mask at 0.5, unsmoothed, every connected component
    kept (:func:`heartkit.metrics.surface.surface_from_labels`: zero-padded so it closes at the
    cube's border, oriented outward). With ``smooth`` the ground-truth recipe is used instead
    (:func:`heartkit.geometry.voxels.label_surfaces`: blur, windowed-sinc smoothing, decimation, largest
    component only). Structures absent from ``labels`` are left out (debug log).

    Args:
        labels: ``[N, N, N]`` integer labels 0..7 (numpy or torch) on ``cube``'s grid (voxel frame).
        cube: the :class:`~heartkit.frames.Cube` (or its ``to_dict()``, as in a batch's ``cube`` list).
        smooth: see above.
    Returns:
        ``pyvista.PolyData`` (triangles, world mm RAS) with cell and point ``RegionId`` (int32, 1..7)
        and ``field_data["heartkit_frame"] = "world"``.
    Raises:
        InputError: bad labels, or no structure present (nothing to mesh).
    """

    cube = _as_cube(cube)
    lab = _check_labels(labels, cube)
    present = [s for s in sorted(STRUCTURES) if np.any(lab == s)]
    for s in sorted(set(STRUCTURES) - set(present)):
        log.debug("labels_to_mesh: structure %d (%s) absent from the labels: no surface", s, STRUCTURES[s])
    if not present:
        raise InputError("labels: no structure (1..7) present, nothing to mesh")
    if smooth:
        return label_surfaces(lab, cube.affine, structures=present)
    surf = surface_from_labels(lab, cube.affine, structures=present)
    mesh = to_polydata(surf.vertices, surf.faces)
    mesh.cell_data["RegionId"] = surf.face_region.astype(np.int32)
    point = np.zeros(len(surf.vertices), np.int32)
    point[surf.faces.ravel()] = np.repeat(surf.face_region, 3)  # each structure has its own vertices
    mesh.point_data["RegionId"] = point
    mesh.field_data["heartkit_frame"] = np.array(["world"])
    return mesh


def label_volumes_ml(labels, cube) -> dict[str, float]:
    """Volume of every structure from its voxels: count x ``cube.spacing^3`` mm^3 / 1000.

    Args:
        labels: ``[N, N, N]`` integer labels 0..7 on ``cube``'s grid.
        cube: :class:`~heartkit.frames.Cube` or its ``to_dict()``.
    Returns:
        ``{name: mL}`` for the seven structures of :data:`heartkit.labels.STRUCTURES` (0.0 when absent).
    """
    cube = _as_cube(cube)
    lab = _check_labels(labels, cube)
    mm3 = voxel_count_volumes(lab, cube.spacing ** 3, max(STRUCTURES) + 1)
    return {name: float(mm3[s] / 1000.0) for s, name in STRUCTURES.items()}
