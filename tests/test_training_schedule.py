"""Learning-rate schedules (heartkit.training.schedule): the cosine budget decay and its config checks."""

from __future__ import annotations

import csv
import math

import pytest
import torch

import _training_helpers as T
from heartkit.errors import InputError
from heartkit.training import load_config, resolve_config, train
from heartkit.training.schedule import BudgetCosine, make_scheduler


def _opt(lr=1e-2):
    return torch.optim.SGD([torch.nn.Parameter(torch.zeros(3))], lr=lr)


def test_cosine_follows_the_step_budget():
    opt = _opt()
    s = BudgetCosine(opt, min_lr=1e-4, max_steps=100)
    lrs = []
    for step in (0, 25, 50, 75, 100, 150):
        s.before_step(step, elapsed=0.0)
        lrs.append(opt.param_groups[0]["lr"])
    a, b = 1e-2, 1e-4
    want = [b + (a - b) * (1 + math.cos(math.pi * p)) / 2 for p in (0, 0.25, 0.5, 0.75, 1.0, 1.0)]
    assert lrs == pytest.approx(want, rel=1e-12)
    assert lrs[2] == pytest.approx((a + b) / 2) and lrs[-1] == pytest.approx(b)  # half-way: the mean; past the end: min_lr


def test_cosine_follows_the_time_budget_and_warms_up():
    opt = _opt()
    s = BudgetCosine(opt, min_lr=0.0, warmup_steps=10, max_minutes=2.0, total_steps=10_000)
    s.before_step(0, elapsed=0.0)
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-3)  # warm-up step 1 of 10
    s.before_step(20, elapsed=60.0)  # half the 2 minutes: time, not steps, is the binding budget
    assert opt.param_groups[0]["lr"] == pytest.approx(5e-3)
    s.before_step(30, elapsed=120.0)
    assert opt.param_groups[0]["lr"] == pytest.approx(0.0, abs=1e-15)
    assert s.progress(5000, 0.0) == 0.5  # the epoch budget counts too


def test_state_round_trip_and_kind_mismatch():
    opt = _opt()
    s = make_scheduler(opt, {"kind": "cosine", "min_lr": 0.0, "warmup_steps": 0}, {"epochs": 2, "max_steps": 10}, "min", 5)
    s.before_step(5, 0.0)  # the group's lr is now decayed; the base rate must survive a reload
    s2 = make_scheduler(_opt(lr=123.0), {"kind": "cosine", "min_lr": 0.0}, {"epochs": 2, "max_steps": 10}, "min", 5)
    s2.load_state_dict(s.state_dict())
    assert s2.base == [1e-2]
    p = make_scheduler(_opt(), {"kind": "plateau", "factor": 0.5, "patience": 1, "threshold": 1e-4, "min_lr": 0.0},
                       {"epochs": 2}, "min", 5)
    with pytest.raises(ValueError):
        p.load_state_dict(s.state_dict())
    with pytest.raises(ValueError):
        s.load_state_dict(p.state_dict())


def test_config_checks_the_schedule():
    with pytest.raises(InputError, match="scheduler.kind"):
        resolve_config(load_config(None, ["data.train=a", "scheduler.kind=step"]))
    with pytest.raises(InputError, match="scheduler.warmup_steps"):
        resolve_config(load_config(None, ["data.train=a", "scheduler.warmup_steps=-1"]))


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    return T.tiny_setup(tmp_path_factory.mktemp("sched"), n_train=2, n_val=0)


def test_trainer_decays_over_max_steps(setup, tmp_path):
    tr, _, sp = setup
    cfg = T.tiny_config(tr, None, sp, epochs=5, max_steps=4, monitor="train_loss")
    cfg["optim"]["lr"] = 2e-3
    cfg["scheduler"] = {"kind": "cosine", "min_lr": 1e-5, "warmup_steps": 0}
    s = train(cfg, tmp_path / "r")
    rows = list(csv.DictReader(open(tmp_path / "r" / "log.csv")))
    assert s["steps"] == 4 and [int(r["step"]) for r in rows] == [2, 4]
    # the logged rate is the one of each epoch's last step (steps 1 and 3 done before it)
    want = [1e-5 + (2e-3 - 1e-5) * (1 + math.cos(math.pi * k / 4)) / 2 for k in (1, 3)]
    assert [float(r["lr"]) for r in rows] == pytest.approx(want, rel=1e-6)


def test_channels_last_changes_speed_not_results(setup, tmp_path):
    """train.channels_last only changes the CNN's memory layout: the same run to float rounding."""
    tr, _, sp = setup
    out = {}
    for cl in (False, True):
        cfg = T.tiny_config(tr, None, sp, epochs=1, max_steps=2, monitor="train_loss", channels_last=cl)
        cfg["augment"]["enabled"] = False
        cfg["model"]["dropout"] = 0.0
        out[cl] = train(cfg, tmp_path / f"r{cl}")["final"]["train_loss"]
    assert out[True] == pytest.approx(out[False], rel=1e-4)
