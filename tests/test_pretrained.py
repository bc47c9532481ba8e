"""The committed pretrained model loads and reproduces its recorded metrics on data_synthetic/."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT

PRE = ROOT / "pretrained"
#: absolute tolerance on whole-heart Dice (0-1): same code and data, so only float
#: summation order (BLAS threads, CPU kind) can differ
TOL = 0.005


@pytest.fixture(scope="module")
def predictor():
    if not (PRE / "model.pt").exists():
        pytest.skip("pretrained/model.pt is not committed")
    from heartkit.prediction import Predictor
    from heartkit.space import default_space

    return Predictor.from_checkpoint(PRE / "model.pt", space=default_space("wh"))


def test_pretrained_reproduces_recorded_dice(predictor):
    from heartkit.demo import DATA_SYNTHETIC, reference_dice

    recorded = json.loads((PRE / "metrics.json").read_text())["data_synthetic"]
    names = ["ct/case_000", "ct/case_005", "mr/case_001"]
    got = reference_dice(predictor, [DATA_SYNTHETIC / n for n in names])
    for n in names:
        assert got[n] == pytest.approx(recorded[n], abs=TOL), n
    # and the model is a real one: much better than chance overlap
    assert min(got.values()) > 0.7


def test_pretrained_is_small_and_weights_only():
    if not (PRE / "model.pt").exists():
        pytest.skip("pretrained/model.pt is not committed")
    import torch

    assert (PRE / "model.pt").stat().st_size < 20e6
    payload = torch.load(PRE / "model.pt", map_location="cpu", weights_only=True)
    assert {"config", "state_dict", "space_hash"} <= set(payload)
