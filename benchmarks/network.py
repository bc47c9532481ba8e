"""The network's forward time at 64^3 split into encoder, sampling, GCN and W P; a training step; parameter counts.

Default CPU config (``ModelConfig()``) on the committed whole-heart template
(``templates/wh_template.vtp``; a ~5,600-vertex toy when it is absent), handle
sets 75/75/600, batch 1, one CPU thread, median of several runs after warm-up.
W's *values* are synthetic (random rows summing to 1): the cost of ``V = W P``
depends only on its shape. The last line is ``non-cnn/encoder: X`` =
(sampling + GCN + W P) / encoder, forward at 64^3.

    python benchmarks/network.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch


def benchmark_space(counts=(75, 600), seed=0):
    """A deformation space for timing: the default template if present, synthetic W."""
    from heartkit.errors import HeartkitError
    from heartkit.geometry import farthest_points
    from heartkit.nn.toy import toy_template
    from heartkit.space.container import DeformationSpace

    try:
        from heartkit.template.defaults import default_template

        t = default_template("wh")
        source = "templates/wh_template.vtp"
    except HeartkitError:
        t = toy_template(sphere_subdivisions=4, n_around=64, n_rings=48)
        source = "toy (templates/wh_template.vtp not found)"
    rng = np.random.default_rng(seed)
    handles, weights = {}, {}
    for c in counts:
        h = farthest_points(t.vertices, c)
        W = rng.random((t.n_vertices, c))
        W /= W.sum(1, keepdims=True)
        W[h] = np.eye(c)
        handles[c], weights[c] = h, W
    return DeformationSpace(t, handles, weights, meta={"note": "synthetic W for timing"}), source


def _median(values):
    return statistics.median(values)


def main(repeats: int = 5, size: int = 64) -> float:
    from heartkit.losses import LossConfig, MeshTopology, face_centroids, face_normals, total_loss
    from heartkit.nn import HeartDeformNet, ModelConfig
    from heartkit.nn.timing import SectionTimer

    torch.set_num_threads(1)
    torch.manual_seed(0)
    space, source = benchmark_space()
    cfg = ModelConfig(input_size=size)
    model = HeartDeformNet(cfg, space, device="cpu")
    d = model.describe()
    orig = HeartDeformNet(ModelConfig.original(), space, device="cpu").describe()
    print(f"template: {source}, {d['vertices']} vertices, {len(space.template.faces)} faces; handles {d['handle_counts']}")
    print(f"input {size}^3, batch 1, 1 thread, median of {repeats}")
    for name, dd in (("CPU default", d), ("original size", orig)):
        print(f"parameters ({name}): total {dd['total']:,}  encoder {dd['encoder']:,}  "
              f"decoder {dd['decoder']:,}  GCN {dd['gcn']:,}")

    x = torch.randn(1, 1, size, size, size)
    model.eval()
    runs = []
    with torch.no_grad():
        model(x)
        for _ in range(repeats):
            tm = SectionTimer()
            t0 = time.perf_counter()
            model(x, timer=tm)
            tm.totals["total"] = time.perf_counter() - t0
            runs.append(dict(tm.totals))
    sec = {k: _median([r.get(k, 0.0) for r in runs]) for k in ("encoder", "sampling", "gcn", "wp", "total")}
    print("forward (eval, no grad):")
    for k in ("encoder", "sampling", "gcn", "wp", "total"):
        print(f"  {k:9s} {sec[k] * 1e3:8.1f} ms")

    # one training step: full model (seg head on), all losses, Adam
    topo = MeshTopology.from_template(space.template)
    V0 = torch.as_tensor(space.template.vertices, dtype=torch.float32) * 0.95
    F = torch.as_tensor(space.template.faces)
    batch = {"gt_points": [face_centroids(V0, F)], "gt_normals": [face_normals(V0, F)],
             "gt_region": [torch.as_tensor(space.template.face_region).long()],
             "occupancy": (x > 0).float()}
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    model.train()
    lcfg = LossConfig()

    def step():
        out = model(x)
        loss, _ = total_loss(out, batch, topo, lcfg)
        opt.zero_grad()
        loss.backward()
        opt.step()

    step()
    ts = []
    for _ in range(max(2, repeats // 2)):
        t0 = time.perf_counter()
        step()
        ts.append(time.perf_counter() - t0)
    print(f"training step (forward + seg head + losses + backward + Adam): {_median(ts) * 1e3:.0f} ms")
    ratio = (sec["sampling"] + sec["gcn"] + sec["wp"]) / sec["encoder"]
    print(f"non-cnn/encoder: {ratio:.3f}")
    return ratio


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--size", type=int, default=64)
    a = ap.parse_args()
    main(a.repeats, a.size)
