"""The documented ``heartkit predict ... --checkpoint pretrained/model.pt`` works on a fresh clone.

A fresh clone has no deformation space anywhere: ``Predictor.from_checkpoint`` rebuilds it once
from the committed default template into the space cache (``$HEARTKIT_CACHE/spaces``) and finds
it there afterwards. The whole module shares ONE empty cache folder, filled by the first CLI run
(the only real build, 10 s to a minute on 2 cores); the API tests that start from an empty cache
of their own stand the build in with the space that run cached.
"""

from __future__ import annotations

import logging
import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT

PRE = ROOT / "pretrained"
CASE = ROOT / "data_synthetic" / "ct" / "case_000"
BUILDING = "building it once"

pytestmark = pytest.mark.skipif(not (PRE / "model.pt").exists(), reason="pretrained/model.pt is not committed")


def documented_predict(readme: Path) -> list[str]:
    """The first ``heartkit predict`` line of ``readme``'s code blocks, ``[optional]`` parts dropped, as argv."""
    for line in readme.read_text().splitlines():
        if line.strip().startswith("heartkit predict"):
            return shlex.split(re.sub(r"\s*\[[^\]]*\]", "", line.strip()))
    raise AssertionError(f"{readme}: documents no `heartkit predict` command")


def run_cli(argv: list[str], cwd: Path, cache: Path) -> tuple[subprocess.CompletedProcess, float]:
    """``argv`` (starting with ``heartkit``) as a user's shell runs it: the venv's console script, in ``cwd``."""
    assert argv[0] == "heartkit"
    exe = Path(sys.executable).parent / "heartkit"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "heartkit.cli"]
    env = dict(os.environ, HEARTKIT_CACHE=str(cache), HEARTKIT_NO_PROGRESS="1")
    t0 = time.perf_counter()
    p = subprocess.run(cmd + argv[1:], cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    return p, time.perf_counter() - t0


def workdir(root: Path) -> Path:
    """A folder laid out like the checkout for the documented commands (links to the real files)."""
    root.mkdir(parents=True)
    for name in ("data_synthetic", "pretrained"):
        (root / name).symlink_to(ROOT / name)
    for name in ("image.nii.gz", "subject.json"):  # README's generic `heartkit predict image.nii.gz ...`
        (root / name).symlink_to(CASE / name)
    return root


def wh_dice_of_written(path: Path) -> float:
    """Whole-heart Dice of a written world-mm mesh against ``data_synthetic/ct/case_000/label.nii.gz``."""
    from heartkit.io.mesh import read_mesh
    from heartkit.io.nifti import read_nifti
    from heartkit.metrics.dice import dice
    from heartkit.metrics.voxelize import mesh_to_labels

    m = read_mesh(path)
    assert m.field_data["heartkit_frame"][0] == "world"
    lab, aff = read_nifti(CASE / "label.nii.gz")
    F = np.asarray(m.faces).reshape(-1, 4)[:, 1:]
    pl = mesh_to_labels(np.asarray(m.points), F, np.asarray(m.point_data["RegionId"]), lab.shape, aff)
    return float(dice(pl, lab)["WH"])


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """The module's one space cache: empty here, filled by :func:`first_run`."""
    return tmp_path_factory.mktemp("heartkit_cache")


@pytest.fixture(scope="module")
def first_run(cache, tmp_path_factory):
    """pretrained/README.md's command, on an empty cache: builds the space (the module's only build)."""
    assert not any(cache.rglob("*.npz"))
    cwd = workdir(tmp_path_factory.mktemp("fresh") / "clone")
    proc, secs = run_cli(documented_predict(PRE / "README.md"), cwd, cache)
    return proc, secs, cwd


@pytest.fixture
def heartkit_cache(cache, monkeypatch) -> Path:
    """This process uses the module's (filled) cache."""
    monkeypatch.setenv("HEARTKIT_CACHE", str(cache))
    return cache


def test_pretrained_readme_command_on_a_fresh_clone(first_run, cache):
    proc, secs, cwd = first_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert documented_predict(PRE / "README.md")[1:] == [
        "predict", "data_synthetic/ct/case_000/image.nii.gz", "--checkpoint", "pretrained/model.pt", "--out", "pred/"]
    warn = [ln for ln in proc.stderr.splitlines() if BUILDING in ln]
    assert len(warn) == 1 and warn[0].startswith("WARNING") and str(cache / "spaces") in warn[0], proc.stderr
    files = sorted(cache.rglob("*.npz"))
    assert [f.parent for f in files] == [cache / "spaces"], files
    out = cwd / "pred"
    for b in (1, 2, 3):
        assert (out / f"mesh_block{b}.vtp").exists() and (out / f"mesh_S_block{b}.vtp").exists()
    # world mm, on the image: the last block written (the fitted mesh when the model's head has 8 classes, else
    # the network's block 3) overlaps the label map like the recorded metrics say
    import json

    last = max(int(p.stem.rsplit("block", 1)[1]) for p in out.glob("mesh_S_block*.vtp"))
    recorded = json.loads((PRE / "metrics.json").read_text())["data_synthetic"]["ct/case_000"]
    assert wh_dice_of_written(out / f"mesh_S_block{last}.vtp") == pytest.approx(recorded, abs=0.005)
    assert wh_dice_of_written(out / f"mesh_block{last}.vtp") > recorded - 0.05
    print(f"fresh clone: predict with the space build {secs:.1f} s")


def documented_commands(readme: Path, verbs=("predict", "evaluate", "fit")) -> list[list[str]]:
    """``heartkit predict`` / ``evaluate`` lines of ``readme``, in order, ``[optional]`` parts dropped.

    All of those of the code block that uses the committed model on ``data_synthetic/``, then the
    ``predict`` line of the command-line synopsis (its ``evaluate`` line names a placeholder cohort).
    """
    blocks = re.findall(r"```(?:bash|sh)?\n(.*?)```", readme.read_text(), flags=re.S)
    usage = next(b for b in blocks if "data_synthetic/ct4d" in b)
    synopsis = next(b for b in blocks if "heartkit demo" in b and "heartkit phantom" in b)
    out = []
    for block, allowed in ((usage, verbs), (synopsis, ("predict",))):
        for line in block.splitlines():
            words = line.strip().split()
            if len(words) > 1 and words[0] == "heartkit" and words[1] in allowed:
                out.append(shlex.split(re.sub(r"\s*\[[^\]]*\]", "", line.strip())))
    return out


def test_readme_commands_then_find_the_space_in_the_cache(first_run, cache, tmp_path):
    """README's predict and evaluate lines, as shown and in order, in one fresh folder: no second build."""
    assert first_run[0].returncode == 0, first_run[0].stderr[-3000:]
    cmds = documented_commands(ROOT / "README.md")
    lines = [" ".join(c[1:3]) for c in cmds]
    assert "predict data_synthetic/ct4d/case_000" in lines and "evaluate --pred" in lines, lines
    assert "fit data_synthetic/ct/case_000/truth.vtp" in lines, lines
    cwd = workdir(tmp_path / "clone")
    (cached,) = cache.rglob("*.npz")
    for argv in cmds:
        out = Path(argv[argv.index("--out") + 1])
        if (cwd / out).exists():  # two documented lines may write the same --out: each runs as a user would, anew
            import shutil

            shutil.rmtree(cwd / out)
        proc, secs = run_cli(argv, cwd, cache)
        assert proc.returncode == 0, (argv, proc.stderr[-3000:])
        assert BUILDING not in proc.stderr and "space for wh_template" not in proc.stderr, proc.stderr
        if argv[1] == "predict":
            assert f"deformation space 764f532c6dd69e88: {cached}" in proc.stderr, proc.stderr
        print(f"{' '.join(argv)}: {secs:.1f} s")
    # the 4D series: one folder per phase; its evaluation reports per-phase volumes and the EF error
    series = ROOT / "data_synthetic" / "ct4d" / "case_000"
    n = len(list(series.glob("phase_*/image.nii.gz")))
    assert len(list((cwd / "pred4d").glob("case_000/phase_*/mesh_S_block3.vtp"))) == n
    import json

    motion = json.loads((cwd / "eval4d" / "motion_summary.json").read_text())
    assert {r["series"] for r in motion["series"]} == {"case_000"}  # one series (its S and V meshes)
    for r in motion["series"]:
        ef = r["ef"]["LV"]
        assert len(r["volumes_ml"]["pred"]["LV"]) == n and ef["pred"] > 0.1, r  # the predicted heart contracts
        assert ef["abs_error_pts"] == pytest.approx(100 * abs(ef["pred"] - ef["truth"])), r
    assert list((cwd / "eval4d").glob("motion_*.png")) and (cwd / "eval4d" / "motion_volumes.csv").exists()
    # the fit: the template's handles on the phantom's true surface, far closer than any trained model
    fit = json.loads((cwd / "fit" / "fit.json").read_text())
    assert fit["kind"] == "surface" and fit["counts"] == [75, 600] and fit["residual_mm"] < 3.0, fit
    assert set(fit["residual_mm_by_structure"]) == {"Myo", "LA", "LV", "RA", "RV", "Ao", "PA"}
    recorded = json.loads((PRE / "metrics.json").read_text())["data_synthetic"]["ct/case_000"]
    assert wh_dice_of_written(cwd / "fit" / "mesh.vtp") > max(0.9, recorded)


def test_space_file_hash_matches_the_loaded_space(first_run, cache):
    from heartkit.space.container import file_space_hash as _space_file_hash
    from heartkit.space import DeformationSpace

    (cached,) = cache.rglob("*.npz")
    assert _space_file_hash(cached) == DeformationSpace.load(cached).hash() == "764f532c6dd69e88"
    assert _space_file_hash(CASE / "label.nii.gz") is None


@pytest.fixture
def stand_in_build(first_run, cache, tmp_path, monkeypatch):
    """An EMPTY cache for this process; ``default_space`` (the slow build) answers with the module's cached space."""
    from heartkit.space import DeformationSpace
    from heartkit.space import defaults

    (cached,) = cache.rglob("*.npz")
    built = DeformationSpace.load(cached)
    calls = []

    def fake_default_space(variant="wh", counts=(75, 600), k=2, cache_dir=None):
        calls.append((variant, list(counts), k, Path(cache_dir)))
        return built

    empty = tmp_path / "empty_cache"
    monkeypatch.setenv("HEARTKIT_CACHE", str(empty))
    monkeypatch.setattr(defaults, "default_space", fake_default_space)
    return calls, empty / "spaces"


def test_predictor_from_checkpoint_with_an_empty_cache(stand_in_build, caplog, monkeypatch):
    """The old pretrained checkpoint (no recipe): template hash + handle counts pick the wh template."""
    from heartkit.prediction import Predictor

    calls, folder = stand_in_build
    monkeypatch.chdir(ROOT)
    with caplog.at_level(logging.WARNING, logger="heartkit"):
        pred = Predictor.from_checkpoint("pretrained/model.pt")
    assert calls == [("wh", [75, 600], 2, folder)]
    assert pred.space.hash() == "764f532c6dd69e88" and pred.model.handle_counts == (75, 75, 600)
    (rec,) = [r for r in caplog.records if BUILDING in r.getMessage()]
    assert rec.levelno == logging.WARNING and str(folder) in rec.getMessage()
    p = pred.predict_file(CASE / "image.nii.gz")
    assert p.mesh(-1, "S").n_points == pred.space.template.n_vertices


def test_new_checkpoints_record_the_recipe_and_use_it(stand_in_build, tmp_path):
    import torch

    from heartkit.prediction import Predictor
    from heartkit.template.defaults import default_template

    calls, folder = stand_in_build
    old = Predictor.from_checkpoint(PRE / "model.pt")  # through the stand-in
    payload = old.model.checkpoint_payload()
    recipe = {"template": "wh", "template_hash": default_template("wh").hash(), "counts": [75, 600], "k": 2}
    assert payload["space_recipe"] == recipe
    del payload["template_hash"]  # the recipe alone must do
    payload["handle_counts"] = [75, 75, 75]
    torch.save(payload, tmp_path / "model.pt")
    calls.clear()
    pred = Predictor.from_checkpoint(tmp_path / "model.pt")
    assert calls == [("wh", [75, 600], 2, folder)] and pred.model.handle_counts == (75, 75, 75)


def test_checkpoint_whose_space_nothing_rebuilds(heartkit_cache, tmp_path, capsys):
    """Space hash unknown everywhere: one line naming the checkpoint and --space (the cached wh space is not it)."""
    import torch

    from heartkit.cli import main
    from heartkit.errors import MissingFileError
    from heartkit.prediction import Predictor

    payload = torch.load(PRE / "model.pt", map_location="cpu", weights_only=True)
    payload["space_hash"] = "0123456789abcdef"
    ckpt = tmp_path / "lost" / "model.pt"
    ckpt.parent.mkdir()
    torch.save(payload, ckpt)
    with pytest.raises(MissingFileError) as e:
        Predictor.from_checkpoint(ckpt)
    msg = str(e.value)
    assert msg.startswith(f"{ckpt}: deformation space 0123456789abcdef: not found in ") and "\n" not in msg, msg
    assert str(heartkit_cache / "spaces") in msg and "no committed default template rebuilds it" in msg
    assert msg.endswith("pass --space with the space file the model was trained with"), msg
    capsys.readouterr()
    rc = main(["predict", str(CASE / "image.nii.gz"), "--checkpoint", str(ckpt), "--out", str(tmp_path / "pred")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err[-1] == f"heartkit predict: error: {msg}", err
    assert not (tmp_path / "pred").exists()
