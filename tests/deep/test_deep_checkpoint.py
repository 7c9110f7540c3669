"""deep.checkpoint: a checkpoint set is switched in whole, resolved through its pointer, and cleaned."""

import os

import pytest

from coilbot.deep import checkpoint
from coilbot.errors import BadInput


def _write(files):
    def write(d):
        for name, text in files.items():
            (d / name).write_text(text)
    return write


def test_save_switches_the_pointer_keeps_the_previous_and_resolves(tmp_path):
    run = tmp_path / "run"
    assert checkpoint.current(run) is None and checkpoint.resolve(run) == run
    a = checkpoint.save(run, _write({"x": "1"}), step=10)
    assert a.name == "ckpt-000000010" and (run / "checkpoint").read_text() == "ckpt-000000010\n"
    b = checkpoint.save(run, _write({"x": "2"}), step=20)
    c = checkpoint.save(run, _write({"x": "3"}), step=30)
    assert checkpoint.current(run) == c and checkpoint.resolve(run / "checkpoint") == c
    assert sorted(p.name for p in run.iterdir()) == ["checkpoint", "ckpt-000000020", "ckpt-000000030"]
    assert checkpoint.save(run, _write({"x": "changed"}), step=30) == c and (c / "x").read_text() == "3"
    assert b.is_dir() and not a.exists()
    # Without a step: the next number (best/ keeps one network whatever its step).
    assert checkpoint.save(tmp_path / "best", _write({}), step=None).name == "ckpt-000000000"
    assert checkpoint.save(tmp_path / "best", _write({}), step=None).name == "ckpt-000000001"


def test_a_flat_directory_resolves_to_itself(tmp_path):
    (tmp_path / "config.json").write_text("{}")
    assert checkpoint.resolve(tmp_path) == tmp_path and checkpoint.resolve(tmp_path / "config.json") == tmp_path


def test_clean_removes_what_a_killed_session_left(tmp_path):
    run = tmp_path / "run"
    checkpoint.save(run, _write({"x": "1"}), step=10)
    checkpoint.save(run, _write({"x": "2"}), step=20)
    (run / ".ckpt-000000030.tmp-0123abcd").mkdir()  # killed while staging
    (run / "ckpt-000000030").mkdir()  # killed after the rename, before the pointer switch
    (run / ".checkpoint.deadbeef").write_text("ckpt-000000030")  # killed while writing the pointer
    (run / ".eval.0123abcd.csv").write_text("half")
    (run / "notes.txt").write_text("the user's")
    removed = checkpoint.clean(run, ("eval.csv",))
    assert sorted(p.name for p in removed) == [".checkpoint.deadbeef", ".ckpt-000000030.tmp-0123abcd",
                                               ".eval.0123abcd.csv", "ckpt-000000030"]
    assert sorted(p.name for p in run.iterdir()) == ["checkpoint", "ckpt-000000010", "ckpt-000000020", "notes.txt"]


def test_a_pointer_that_is_not_a_checkpoint_name_is_refused(tmp_path):
    (tmp_path / "checkpoint").write_text("../../etc\n")
    with pytest.raises(BadInput, match="must hold a name like 'ckpt-000050000', got '../../etc'"):
        checkpoint.resolve(tmp_path)
    (tmp_path / "checkpoint").write_text("ckpt-000000007\n")
    with pytest.raises(BadInput, match="names ckpt-000000007, which is not a directory"):
        checkpoint.current(tmp_path)
    os.unlink(tmp_path / "checkpoint")
    os.mkfifo(tmp_path / "checkpoint")
    with pytest.raises(BadInput, match="is a FIFO"):
        checkpoint.current(tmp_path)
