"""DistributedDataParallel: 2 CPU processes (torchrun, gloo, localhost) stay in sync."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import torch
import yaml

import _training_helpers as T


@pytest.mark.skipif(not torch.distributed.is_available(), reason="torch.distributed not built")
def test_two_processes_stay_in_sync(tmp_path):
    tr, va, sp = T.tiny_setup(tmp_path, n_train=4, n_val=1)
    cfg = T.tiny_config(tr, va, sp, epochs=2, num_threads=2, max_minutes=0.5)
    # the cosine schedule reads the run's clock each step: every rank must use the same one (rank 0's)
    cfg["scheduler"] = {"kind": "cosine", "min_lr": 1e-5}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    env = dict(os.environ, HEARTKIT_NO_PROGRESS="1", OMP_NUM_THREADS="1")
    # heartkit train --nproc 2: starts torchrun --standalone with 2 processes
    cmd = [sys.executable, "-m", "heartkit.training.cli", "--config", str(tmp_path / "c.yaml"), "--out", str(out), "--nproc", "2"]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["world_size"] == 2 and s["threads_per_process"] == 1
    assert s["steps"] == 4  # 4 cases over 2 processes: 2 steps per epoch on each
    assert len(s["rank_fingerprints"]) == 2 and s["ranks_in_sync"]  # parameters bitwise identical on both ranks
    assert s["param_fingerprint"] != T.initial_fingerprint(cfg, sp)  # ... and they trained
    # only rank 0 wrote: one set of files, no temporary leftovers
    names = sorted(q.name for q in out.iterdir())
    assert names == ["best.pt", "config.yaml", "last.pt", "log.csv", "loss_curve.png", "summary.json"], names
