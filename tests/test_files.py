"""Atomic writes: the target appears whole or not at all, with a normal file mode."""

import os
import sys
import threading

import numpy as np
import pytest

from coilbot.files import atomic_path, write_json, write_npz, write_text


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


def test_atomic_path_never_sets_the_process_umask(tmp_path, monkeypatch):
    # os.umask can only be read by setting it, which changes it for every thread for a moment.
    def no_umask(mask):
        raise AssertionError(f"os.umask({mask:#o}) called")

    umask = os.umask(0o027)
    os.umask(umask)
    monkeypatch.setattr(os, "umask", no_umask)
    target = write_json(tmp_path / "a.json", {"x": 1})
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_concurrent_writers_and_plain_files_keep_the_umask_mode(tmp_path):
    # Threads creating plain files while others write atomically: every file gets 0o666 & ~umask.
    # The old atomic_path set the umask to 0 for a moment, and a plain file created in that moment
    # came out 0o666: this caught it in about 1 run of 4 (a race), the test above every time.
    old_umask, old_interval = os.umask(0o027), sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    wrong: list[tuple[str, int]] = []

    def plain(k):
        for i in range(1500):
            p = tmp_path / f"plain{k}_{i}"
            p.open("w").close()
            mode = p.stat().st_mode & 0o777
            if mode != 0o640:
                wrong.append((p.name, mode))
            p.unlink()

    def atomic(k):
        for i in range(1500):
            mode = write_text(tmp_path / f"atomic{k}.txt", str(i)).stat().st_mode & 0o777
            if mode != 0o640:
                wrong.append((f"atomic{k}", mode))

    try:
        threads = [threading.Thread(target=f, args=(k,)) for k in range(3) for f in (plain, atomic)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old_interval)
        os.umask(old_umask)
    assert wrong == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["atomic0.txt", "atomic1.txt", "atomic2.txt"]
