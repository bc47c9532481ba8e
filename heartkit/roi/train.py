"""Train the localiser on phantoms of every field of view (``heartkit localiser``).

Each training subject is a phantom (:func:`heartkit.phantom.generate_subject`) drawn with its own
field of view, uniform in ``fov_mm`` (160-400 mm: wide fields are centred on the body, the heart
off-centre), CT or MR in turn, at a random cardiac phase, with the scanner's axis codes and slices.
Input: the normalised image on the localiser's coarse cube (:func:`~heartkit.roi.coarse.coarse_volume`);
target: the fraction of each output voxel (2^3 coarse voxels) inside the labelled heart (labels 1-7),
resampled the same way. Loss: binary cross-entropy plus soft Dice. One subject in ten is held out: the log and the file
record its centre error (mm) and Dice; the shipped file's numbers are in ``pretrained/README.md``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .._log import get_logger, progress
from ..errors import InputError
from .coarse import COARSE_SIZE, coarse_cube, coarse_volume
from .net import LOCALISER_FORMAT, Localiser
from ..data.preprocess import normalize_intensity
from ..frames import voxel_to_world
from ..io.atomic import atomic_path
from ..phantom import generate_subject
from ..phantom.params import random_phase
from .locate import heart_region

log = get_logger(__name__)

__all__ = ["FOV_RANGE_MM", "localiser_sample", "train_localiser"]

#: fields of view the localiser trains on (mm)
FOV_RANGE_MM = (160.0, 400.0)
#: voxels per axis the training phantoms are rendered at
RENDER_SIZE = 80


def localiser_sample(seed: int, size: int = COARSE_SIZE, render: int = RENDER_SIZE) -> dict:
    """One training subject: ``{"x": [N,N,N] float16 input, "y": [N,N,N] float16 heart fraction, "center": (3,)
    world mm centroid of the heart, "fov_mm", "modality"}``."""

    rng = np.random.default_rng([int(seed), 0x10C])
    fov = float(rng.uniform(*FOV_RANGE_MM))
    modality = "ct" if seed % 2 == 0 else "mr"
    s = generate_subject(seed, size=render, modality=modality, phase=random_phase(seed), fov_mm=fov)
    cube = coarse_cube(s.image.shape, s.affine, size)
    x = coarse_volume(normalize_intensity(s.image, modality), s.affine, cube)
    heart = (s.labels > 0).astype(np.float32)
    y = np.clip(coarse_volume(heart, s.affine, cube, cval=0.0), 0.0, 1.0)
    n = size // 2
    y = y.reshape(n, 2, n, 2, n, 2).mean((1, 3, 5))  # the output's 2x pooled voxels
    center = voxel_to_world(np.argwhere(s.labels > 0).mean(0, keepdims=True), s.affine)[0]
    return {"x": x.astype(np.float16), "y": y.astype(np.float16), "center": center, "fov_mm": fov,
            "modality": modality, "cube": Localiser.output_cube(cube)}


def _sample(args):
    return localiser_sample(*args)


def _evaluate(model, samples) -> dict:
    import torch

    errs, dice = [], []
    model.eval()
    with torch.no_grad():
        for s in samples:
            p = torch.sigmoid(model(torch.from_numpy(s["x"].astype(np.float32))[None, None]))[0, 0].numpy()
            y = s["y"].astype(np.float32)
            dice.append(float(2 * (np.minimum(p, 1) * y).sum() / (p.sum() + y.sum() + 1e-6)))
            try:
                errs.append(float(np.linalg.norm(heart_region(p, s["cube"]).center - s["center"])))
            except InputError:
                errs.append(float("inf"))
    model.train()
    return {"center_error_mm_mean": float(np.mean(errs)), "center_error_mm_max": float(np.max(errs)),
            "dice": float(np.mean(dice)), "n": len(samples)}


def train_localiser(out, n: int = 200, seed: int = 900000, minutes: float = 6.0, max_steps: int | None = None,
                    batch_size: int = 4, lr: float = 2e-3, workers: int = 1, size: int = COARSE_SIZE,
                    widths=(8, 8, 16, 32), show_progress: bool = True) -> dict:
    """Generate phantoms, train a :class:`~heartkit.roi.net.Localiser`, write it atomically to ``out``.

    Args:
        out: the ``.pt`` file to write.
        n: training subjects (seeds ``seed .. seed + n - 1``; every tenth is held out).
        seed: first seed (keep it away from the seeds of any evaluation split).
        minutes: training time budget (after the data is made). max_steps: or a step budget.
        batch_size, lr: Adam's batch and learning rate. workers: processes making phantoms.
        size, widths: the coarse cube and the network's channels.
    Returns:
        the metadata written with the weights (``"trained"``: steps, seconds, held-out numbers).
    """
    import torch

    if int(n) < 10:
        raise InputError(f"n: the localiser needs at least 10 subjects, got {n}")
    out = Path(out)
    t0 = time.perf_counter()
    jobs = [(seed + i, size) for i in range(int(n))]
    bar = {} if show_progress else {"disable": True}
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=int(workers)) as pool:
            samples = list(progress(pool.map(_sample, jobs), total=len(jobs), desc="localiser data", unit="subject", **bar))
    else:
        samples = [_sample(j) for j in progress(jobs, desc="localiser data", unit="subject", **bar)]
    data_s = time.perf_counter() - t0
    held = samples[::10]
    train = [s for i, s in enumerate(samples) if i % 10]
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = Localiser(widths, size)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    X = torch.from_numpy(np.stack([s["x"] for s in train]).astype(np.float32))[:, None]
    Y = torch.from_numpy(np.stack([s["y"] for s in train]).astype(np.float32))[:, None]
    t1 = time.perf_counter()
    step, losses = 0, []
    while True:
        idx = rng.choice(len(train), size=min(batch_size, len(train)), replace=False)
        x = X[idx] * float(rng.uniform(0.85, 1.15)) + float(rng.uniform(-0.1, 0.1))  # intensity jitter
        logits = model(x)
        y = Y[idx]
        p = torch.sigmoid(logits)
        bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, y)
        dice = 1 - (2 * (p * y).sum() + 1) / (p.sum() + y.sum() + 1)
        loss = bce + dice
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        losses.append(float(loss.detach()))
        if step % 50 == 0:
            log.info("localiser step %d: loss %.4f (mean of the last 50)", step, float(np.mean(losses[-50:])))
        if (max_steps is not None and step >= max_steps) or (time.perf_counter() - t1) / 60.0 >= minutes:
            break
    train_s = time.perf_counter() - t1
    ev = _evaluate(model, held)
    log.info("localiser: %d steps in %.0f s; held out (%d): centre error %.1f mm mean, %.1f max, Dice %.3f",
             step, train_s, ev["n"], ev["center_error_mm_mean"], ev["center_error_mm_max"], ev["dice"])
    meta = {
        "format": LOCALISER_FORMAT, "config": model.config(),
        "trained": {"n": int(n), "seed": int(seed), "fov_range_mm": list(FOV_RANGE_MM), "steps": step,
                    "batch_size": batch_size, "lr": lr, "data_seconds": data_s, "train_seconds": train_s,
                    "final_loss": float(np.mean(losses[-50:])), "held_out": ev},
    }
    with atomic_path(out) as tmp:
        torch.save(dict(meta, state_dict=model.state_dict()), tmp)
    return meta
