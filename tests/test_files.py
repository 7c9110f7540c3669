"""Atomic writes: the target appears whole or not at all, with a normal file mode."""

import os
import sys
import threading

import numpy as np
import pytest

from coilbot.files import atomic_path, write_json, write_npz, write_text


def test_crash_leaves_no_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError):  # noqa: PT012 - the crash inside the write is what is tested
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


# -- targets that are not regular files, and writability before the work ------------------------------------------

from coilbot import files  # noqa: E402
from coilbot.errors import BadInput  # noqa: E402


def _special_targets(tmp_path):
    """A FIFO, a symlink to a regular file, a dangling symlink and a directory, each named as a target."""
    (tmp_path / "real.txt").write_text("keep")
    os.mkfifo(tmp_path / "fifo.json")
    os.symlink(tmp_path / "real.txt", tmp_path / "link.json")
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling.json")
    (tmp_path / "dir.json").mkdir()
    return {"fifo.json": "a FIFO", "link.json": "a symlink", "dangling.json": "a symlink", "dir.json": "a directory"}


def test_atomic_writes_refuse_targets_that_are_not_regular_files(tmp_path):
    kinds = _special_targets(tmp_path)
    before = {p.name: os.lstat(p) for p in tmp_path.iterdir()}
    for name, kind in kinds.items():
        with pytest.raises(BadInput, match=f"exists and is {kind}, not a regular file"):
            write_json(tmp_path / name, {"x": 1})
        with pytest.raises(BadInput, match=kind):
            files.check_writable(tmp_path / name, "--out")
    after = {p.name: os.lstat(p) for p in tmp_path.iterdir()}
    assert {k: (v.st_ino, v.st_mode) for k, v in after.items()} == {k: (v.st_ino, v.st_mode) for k, v in before.items()}
    assert (tmp_path / "real.txt").read_text() == "keep"  # the symlink's target was not written through


def test_a_target_that_turns_into_a_symlink_during_the_write_is_not_replaced(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(BadInput, match="a symlink"):  # noqa: PT012 - the swap happens inside the write
        with atomic_path(target) as tmp:
            tmp.write_text("new")
            os.symlink(tmp_path / "elsewhere", target)
    assert target.is_symlink() and [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_check_writable_refuses_before_anything_is_created(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(BadInput, match="does not exist"):
        files.check_writable(tmp_path / "missing" / "out.json", "--out")
    with pytest.raises(BadInput, match="is not a directory"):
        files.check_writable(tmp_path / "file" / "out.json", "--out")
    with pytest.raises(BadInput, match="is not a directory"):
        files.check_writable(tmp_path / "file" / "run", "--log", directory=True)
    with pytest.raises(BadInput, match="exists and is not a regular file, not a directory|not a directory"):
        files.check_writable(tmp_path / "file", "--log", directory=True)
    # /proc refuses new files even to root, whose permission bits are otherwise ignored.
    with pytest.raises(BadInput, match="cannot create files in /proc"):
        files.check_writable("/proc/coilbot-out.json", "--out")
    # A directory to be made under a writable ancestor is fine, and is not made by the check.
    assert files.check_writable(tmp_path / "a" / "b", "--out", directory=True) == tmp_path / "a" / "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permission bits")
def test_check_writable_refuses_a_read_only_directory(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    with pytest.raises(BadInput, match="cannot create files in"):
        files.check_writable(ro / "out.json", "--out")


def test_stale_temporary_files_of_named_targets_are_removed(tmp_path):
    stale = [tmp_path / ".eval.0123abcd.csv", tmp_path / ".model.deadbeef.safetensors"]
    keep = [tmp_path / ".eval.notahex0.csv", tmp_path / "eval.csv", tmp_path / ".other.0123abcd.csv"]
    for p in stale + keep:
        p.write_text("x")
    removed = files.remove_stale_temps(tmp_path, ["eval.csv", "model.safetensors"])
    assert sorted(removed) == sorted(stale) and all(p.exists() for p in keep)


def test_staged_directory_appears_whole_or_not_at_all(tmp_path):
    with pytest.raises(RuntimeError):  # noqa: PT012 - the kill inside the staging is what is tested
        with files.staged_dir(tmp_path / "ckpt") as d:
            (d / "a").write_text("1")
            raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []
    with files.staged_dir(tmp_path / "ckpt") as d:
        (d / "a").write_text("1")
        assert not (tmp_path / "ckpt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt"] and (tmp_path / "ckpt" / "a").read_text() == "1"


# -- reading: one line for every bad file ------------------------------------------------------------------------


def test_read_json_limits(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"n": ' + "9" * 400 + "}")
    with pytest.raises(BadInput, match="has 400 digits, over the limit of 20"):
        files.read_json(p)
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(BadInput, match="nested too deeply"):
        files.read_json(p)
    p.write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(BadInput, match=r"not UTF-8 text \(byte 13"):
        files.read_json(p)
    p.write_text('{"n": -12345678901234567890, "x": [1.5]}')  # 20 digits: at the limit
    assert files.read_json(p) == {"n": -12345678901234567890, "x": [1.5]}
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(BadInput, match="is a FIFO"):  # refused without opening it (which would block)
        files.read_json(tmp_path / "fifo")


def test_read_npz_refuses_an_array_header_larger_than_the_limit_before_loading(tmp_path, monkeypatch):
    import io
    import zipfile

    # A member of a few hundred bytes whose header claims 500 million float64 (4 GB).
    buf = io.BytesIO()
    header = np.lib.format.header_data_from_array_1_0(np.zeros(1))
    header["shape"] = (500_000_000,)
    np.lib.format.write_array_header_1_0(buf, header)
    buf.write(b"\0" * 8)
    with zipfile.ZipFile(tmp_path / "bomb.npz", "w") as z:
        z.writestr("p.npy", buf.getvalue())
    with pytest.raises(BadInput, match="declare is 4,000,000,000, over the limit of 1,073,741,824 bytes"):
        files.read_npz(tmp_path / "bomb.npz")
    # Zeros compress ~1000:1: 8 MB of them in an 8 kB file, refused by the zip directory's sizes.
    np.savez_compressed(tmp_path / "zeros.npz", z=np.zeros(1_000_000))
    monkeypatch.setenv("COILBOT_MAX_NPZ_BYTES", "1000000")
    with pytest.raises(BadInput, match="uncompressed size of its members is 8,000,128, over the limit of 1,000,000"):
        files.read_npz(tmp_path / "zeros.npz")
    monkeypatch.setenv("COILBOT_MAX_NPZ_BYTES", "lots")
    with pytest.raises(BadInput, match="COILBOT_MAX_NPZ_BYTES must be a positive integer, got 'lots'"):
        files.read_npz(tmp_path / "zeros.npz")
    monkeypatch.delenv("COILBOT_MAX_NPZ_BYTES")
    assert files.read_npz(tmp_path / "zeros.npz")["z"].shape == (1_000_000,)
