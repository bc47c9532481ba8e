"""Training step cost on this CPU: data (augmented sample), forward, loss, backward + Adam step.

Default CPU config (64^3 input, ModelConfig defaults, 75/75/600 handles) on a
7-structure template of about 5,600 vertices (800 per structure, the default
template size) built from a synthetic label map. W is a normalised Gaussian
stand-in (timing does not depend on W's values). Prints each part's seconds and
its ratio to the whole step measured in the same run, then the per-sample cost of
batch 1 / 2 in the contiguous and channels-last layouts against batch 1 contiguous
(``train.batch_size``, ``train.channels_last``); ``HEARTKIT_FAST=1`` shrinks
to 32^3 and fewer vertices.

    .venv/bin/python benchmarks/training.py [--threads N] [--steps K]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def synthetic_labels(shape=(96, 96, 96)) -> np.ndarray:
    """Seven blob structures (labels 1..7) in a box: enough to build a 7-structure template."""
    i, j, k = np.meshgrid(*[np.linspace(-1, 1, s) for s in shape], indexing="ij")
    lab = np.zeros(shape, np.uint8)
    centres = [(-0.1, -0.2, -0.2), (0.3, 0.3, 0.2), (-0.1, -0.2, -0.2), (-0.35, 0.3, 0.15), (-0.45, -0.35, -0.25),
               (0.2, 0.0, 0.45), (-0.05, -0.45, 0.35)]
    radii = [(0.33, 0.3, 0.36), (0.2, 0.2, 0.17), (0.22, 0.19, 0.25), (0.2, 0.18, 0.2), (0.22, 0.2, 0.28),
             (0.1, 0.1, 0.25), (0.1, 0.1, 0.22)]
    for lbl, c, r in zip((1, 2, 3, 4, 5, 6, 7), centres, radii):
        m = ((i - c[0]) / r[0]) ** 2 + ((j - c[1]) / r[1]) ** 2 + ((k - c[2]) / r[2]) ** 2 <= 1
        lab[m & (lab == 0) if lbl != 3 else m] = lbl
    return lab


def main(argv=None) -> int:
    from heartkit._log import fast_mode
    from heartkit.data import AugmentConfig, CaseDataset, collate
    from heartkit.io import write_nifti
    from heartkit.nn import HeartDeformNet, ModelConfig
    from heartkit.space import DeformationSpace
    from heartkit.template import build_template
    from heartkit.training.build import default_loss as _default_loss, to_device as _to_device

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3 if fast_mode() else 6)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    size = 32 if fast_mode() else 64
    per = 150 if fast_mode() else 800
    counts = (24, 24, 96) if fast_mode() else (75, 75, 600)

    tmp = Path(tempfile.mkdtemp(prefix="hk_bench_train_"))
    lab = synthetic_labels()
    A = np.diag([1.4, 1.4, 1.4, 1.0])
    rng = np.random.default_rng(0)
    img = np.where(lab > 0, 300.0, -800.0) + rng.normal(0, 20, lab.shape)
    case = tmp / "data" / "case"
    case.mkdir(parents=True)
    write_nifti(case / "image.nii.gz", img, A, dtype=np.int16)
    write_nifti(case / "label.nii.gz", lab, A, dtype=np.uint8)

    t0 = time.perf_counter()
    tpl = build_template(lab, A, target_vertices=per, smooth_iterations=20, name="bench")
    V = tpl.vertices
    handles, weights = {}, {}
    for c in counts:  # farthest points, Gaussian stand-in W
        h = [0]
        d = np.linalg.norm(V - V[0], axis=1)
        for _ in range(c - 1):
            h.append(int(d.argmax()))
            d = np.minimum(d, np.linalg.norm(V - V[h[-1]], axis=1))
        d2 = ((V[:, None] - V[h][None]) ** 2).sum(-1)
        W = np.exp(-d2 / (2 * 0.1**2))
        W /= W.sum(1, keepdims=True)
        handles[c], weights[c] = np.array(h), W
    space = DeformationSpace(tpl, handles, weights, k=2)
    print(f"template: {tpl.n_vertices} vertices, {len(tpl.faces)} faces ({time.perf_counter() - t0:.1f} s to build)")

    ds = CaseDataset(tmp / "data", size=size, augment=AugmentConfig(), max_points=4000, modality="ct")
    plain = CaseDataset(tmp / "data", size=size, max_points=4000, modality="ct")
    plain[0]
    torch.manual_seed(0)
    model = HeartDeformNet(ModelConfig(input_size=size, handle_counts=counts), space, device="cpu")
    loss_fn = _default_loss({}, space, torch.device("cpu"))
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    print(f"model: {model.describe()['total']:,} parameters, input {size}^3, threads {torch.get_num_threads()}")

    parts = {"data": [], "forward": [], "loss": [], "backward+step": [], "eval forward": []}
    for s in range(args.steps + 1):
        ds.set_epoch(s)
        t0 = time.perf_counter()
        batch = _to_device(collate([ds[0]]), torch.device("cpu"))
        t1 = time.perf_counter()
        model.train()
        out = model(batch["image"])
        t2 = time.perf_counter()
        loss, _ = loss_fn(out, batch)
        t3 = time.perf_counter()
        opt.zero_grad()
        loss.backward()
        opt.step()
        t4 = time.perf_counter()
        model.eval()
        with torch.no_grad():
            model(batch["image"], with_seg=False)
        t5 = time.perf_counter()
        if s == 0:
            continue  # warm-up
        for k, v in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
            parts[k].append(v)
    step = np.mean(parts["data"]) + np.mean(parts["forward"]) + np.mean(parts["loss"]) + np.mean(parts["backward+step"])
    print(f"\n{'part':<16}{'seconds':>10}{'x step':>10}   (mean of {args.steps} steps)")
    for k, v in parts.items():
        print(f"{k:<16}{np.mean(v):>10.3f}{np.mean(v) / step:>10.2f}")
    print(f"{'training step':<16}{step:>10.3f}{1.0:>10.2f}")
    t0 = time.perf_counter()
    plain._plain.clear()
    plain[0]
    print(f"un-augmented sample {time.perf_counter() - t0:.3f} s (cached after the first read: ~0)")

    # Batch size and memory layout (train.batch_size, train.channels_last): model forward + loss +
    # backward + Adam per *sample*, against batch 1 in the contiguous layout (a plain model), same run.
    print(f"\n{'batch, layout':<26}{'s / sample':>11}{'speedup':>9}   (forward+loss+backward+step, mean of {args.steps})")
    ref = None
    for B, cl in ((1, False), (1, True), (2, False), (2, True)):
        torch.manual_seed(0)
        m = HeartDeformNet(ModelConfig(input_size=size, handle_counts=counts), space, device="cpu")
        fmt = torch.channels_last_3d if cl else torch.contiguous_format
        m.to(memory_format=fmt)
        o = torch.optim.Adam(m.parameters(), lr=1e-3)
        batch = _to_device(collate([plain[0]] * B), torch.device("cpu"))
        x = batch["image"].contiguous(memory_format=fmt)
        ts = []
        for s in range(args.steps + 1):
            t0 = time.perf_counter()
            loss, _ = loss_fn(m(x), batch)
            o.zero_grad()
            loss.backward()
            o.step()
            if s:
                ts.append((time.perf_counter() - t0) / B)
        per_sample = float(np.mean(ts))
        ref = ref or per_sample
        name = f"{B}, {'channels-last' if cl else 'contiguous'}"
        print(f"{name:<26}{per_sample:>11.3f}{ref / per_sample:>9.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
