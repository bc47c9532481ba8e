"""The whole model learns: overfit one 32^3 phantom with a small template (METHOD.md sections 2-3 together).

Real pieces end to end: phantom (heartkit.phantom) -> template (heartkit.template.build_template,
~250 vertices per structure) -> deformation space (heartkit.space.build_space, 25/100 handles) ->
HeartDeformNet (default CPU config, segmentation head on) trained with total_loss -> predicted V of
the last block rasterised with heartkit.metrics.mesh_to_labels -> whole-heart Dice against the
subject's own label map.

Loss weights are METHOD.md's except the cap terms (x2 instead of x20): on a 250-vertex-per-structure
template the 4-ring wall bands cover most of each vessel stub and the phantom's vessel ends are
rounded, so at x20 flattening caps dominates the first few hundred steps (Dice ~0.84 after 300 steps;
measured, see the issue report). The cap terms themselves are tested in test_losses_terms.py.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import torch

STEPS = 300
CHECK_EVERY = 25
TARGET_DICE = 0.85


@pytest.mark.slow
def test_full_model_overfits_one_phantom(one_thread):
    from heartkit.data import normalize_intensity, points_to_grid, sample_volume
    from heartkit.frames import Cube, grid_to_world
    from heartkit.losses import LossConfig, MeshTopology, total_loss
    from heartkit.metrics import dice, mesh_to_labels
    from heartkit.nn import HeartDeformNet, ModelConfig
    from heartkit.phantom import generate_subject, reference_subject
    from heartkit.space.build import build_space
    from heartkit.template.build import build_template

    t_start = time.perf_counter()
    ref = reference_subject("wh", size=64)
    template = build_template(ref.labels, ref.affine, target_vertices=250, caps=ref.caps)
    space = build_space(template, counts=(25, 100), tet_vertices=4000)

    S = 32
    subj = generate_subject(3, size=S)
    cube = Cube.for_image(subj.image.shape, subj.affine, S)
    image = torch.as_tensor(normalize_intensity(sample_volume(subj.image, subj.affine, cube), "ct"))[None, None]
    occ = torch.as_tensor(sample_volume((subj.labels > 0).astype(np.float32), subj.affine, cube))[None, None]
    truth = subj.truth()
    batch = {
        "image": image,
        "occupancy": occ,
        "gt_points": [torch.as_tensor(points_to_grid(np.asarray(truth.points), cube))],
        "gt_normals": [torch.as_tensor(np.asarray(truth.point_data["Normals"]), dtype=torch.float32)],
        "gt_region": [torch.as_tensor(np.asarray(truth.point_data["RegionId"])).long()],
    }

    torch.manual_seed(0)
    model = HeartDeformNet(ModelConfig(input_size=S, handle_counts=(25, 25, 100)), space, device="cpu")
    topo = MeshTopology.from_template(template)
    cfg = LossConfig(cap_weight=2.0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)

    def wh_dice() -> float:
        model.eval()
        with torch.no_grad():
            V = model(image)["blocks"][-1]["V"][0].numpy()
        model.train()
        pred = mesh_to_labels(grid_to_world(V, cube), template.faces, template.face_region, subj.labels.shape, subj.affine)
        return float(dice(pred, subj.labels)["WH"])

    d0 = wh_dice()
    t0 = time.perf_counter()
    history = []
    for step in range(1, STEPS + 1):
        out = model(image)
        loss, terms = total_loss(out, batch, topo, cfg)
        opt.zero_grad()
        loss.backward()
        opt.step()
        history.append(terms)
        if step % CHECK_EVERY == 0:
            d = wh_dice()
            if d >= TARGET_DICE:
                break
    train_s = time.perf_counter() - t0
    p_first, p_last = history[0]["b2/point_V"], history[-1]["b2/point_V"]
    print(f"overfit: {step} steps, {train_s:.1f} s training ({time.perf_counter() - t_start:.1f} s in all), "
          f"{template.n_vertices} vertices; WH Dice {d0:.3f} -> {d:.3f}; "
          f"block-3 point loss {p_first:.4f} -> {p_last:.4f} ({p_first / p_last:.1f}x); seg {history[-1]['seg']:.3f}")
    assert d >= TARGET_DICE, f"whole-heart Dice {d:.3f} after {step} steps (from {d0:.3f})"
    assert p_last < 0.7 * p_first
    assert history[-1]["seg"] < 0.7 * history[0]["seg"]

    # the trained model deforms another template through its handles: W interpolated onto the
    # LV blood pool's vertices (heartkit.space.build.space_onto) reproduces V there
    from heartkit.space.build import space_onto

    model.eval()
    keep = np.flatnonzero(template.region == 3)
    with torch.no_grad():
        V = model(image)["blocks"][-1]["V"][0]
        onto = model.predict_onto(image, space_onto(space, template.vertices[keep]))
    assert onto[-1].shape == (1, len(keep), 3)
    torch.testing.assert_close(onto[-1][0], V[keep], atol=1e-4, rtol=0)
