"""One policy for an existing output across every ``heartkit`` subcommand (heartkit.io.output)."""

from __future__ import annotations

import pytest

from heartkit.cli import COMMANDS, build_parser, main
from heartkit.errors import InputError, OutputExistsError
from heartkit.io.output import refuse_existing

#: the stages that continue where they stopped
RESUMABLE = {"train", "demo", "study"}


def _subparsers():
    p = build_parser()
    (sub,) = [a for a in p._actions if a.dest == "command"]
    return sub.choices


def test_every_subcommand_has_overwrite_and_says_the_policy():
    subs = _subparsers()
    assert set(subs) == set(COMMANDS)
    for name, sp in subs.items():
        opts = {o: a for a in sp._actions for o in a.option_strings}
        assert "--overwrite" in opts, name
        assert "refused unless --overwrite" in opts["--overwrite"].help, (name, opts["--overwrite"].help)
        assert ("--resume" in opts) == (name in RESUMABLE), name


@pytest.mark.parametrize("name", ["demo", "study"])
def test_fresh_is_a_hidden_alias_of_overwrite(name):
    sp = _subparsers()[name]
    assert "--fresh" not in sp.format_help()
    assert sp.parse_args(["--fresh"]).overwrite and not sp.parse_args([]).overwrite


def test_refuse_existing(tmp_path):
    f = tmp_path / "x.txt"
    assert refuse_existing(f) == f  # not there: fine
    f.write_text("x")
    with pytest.raises(OutputExistsError, match=r"--out: .*x\.txt already exists \(pass --overwrite"):
        refuse_existing(f)
    assert refuse_existing(f, overwrite=True) == f
    with pytest.raises(OutputExistsError, match="or --resume"):
        refuse_existing(f, resume=False)
    assert refuse_existing(f, resume=True) == f
    with pytest.raises(InputError, match="exclude each other"):
        refuse_existing(f, overwrite=True, resume=True)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(OutputExistsError):
        refuse_existing(empty)
    assert refuse_existing(empty, allow_empty=True) == empty


@pytest.mark.parametrize("argv", [
    ["evaluate", "--pred", "{d}", "--truth", "{d}", "--out", "{out}"],
    ["cfd-template", "lv", "--out", "{out}.vtp"],
    ["demo", "--fast", "--out", "{out}"],
    ["study", "--fast", "--out", "{out}"],
    ["phantom", "--out", "{out}"],
    ["train", "--out", "{run}"],
])
def test_an_existing_output_is_refused_before_any_work(argv, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "kept.txt").write_text("kept")
    (tmp_path / "out.vtp").write_text("kept")
    run = tmp_path / "run"
    run.mkdir()
    (run / "last.pt").write_bytes(b"")  # a training run's checkpoint (never read: refused first)
    rc = main([a.format(d=tmp_path, out=out, run=run) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2 and "--overwrite" in err, err
    assert (out / "kept.txt").read_text() == "kept" and (tmp_path / "out.vtp").read_text() == "kept"
