"""Atomic writes: the target appears whole or not at all, with a normal file mode."""

import os

import numpy as np
import pytest

from coilbot.files import atomic_path, write_json, write_npz


def test_crash_leaves_no_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash")
    assert list(tmp_path.iterdir()) == []


def test_replaces_old_file_and_keeps_umask_mode(tmp_path):
    target = write_json(tmp_path / "a.json", {"x": 1})
    write_json(target, {"x": 2})
    assert target.read_text().strip() == '{\n  "x": 2\n}'
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_npz_refuses_object_arrays(tmp_path):
    with pytest.raises(TypeError, match="pickle"):
        write_npz(tmp_path / "x.npz", a=np.array([{"a": 1}], dtype=object))
    path = write_npz(tmp_path / "y.npz", a=np.arange(3))
    with np.load(path, allow_pickle=False) as z:
        assert z["a"].tolist() == [0, 1, 2]
