"""The coil table's disk cache and its mirror symmetry."""

import sys

import numpy as np
import pytest

from coilbot.layout import CoilArray
from coilbot.physics import fields
from coilbot.physics import table as tb
from coilbot.physics.robot import Robot

SMALL = tb.TableSpec(step=0.4e-3, extent=1.6e-3, filaments=1, n_phi=16, n_z=2)


def test_cache_builds_writes_and_reloads(tmp_path, monkeypatch):
    monkeypatch.setenv("COILBOT_CACHE", str(tmp_path))
    coil, robot = CoilArray(2), Robot(gap=0.55e-3)
    tb._MEMO.pop(tb.table_key(coil, robot, SMALL), None)
    t1 = tb.coil_table(coil, robot, SMALL)
    files = list(tmp_path.glob("coil_table_*.npz"))
    assert [f.name for f in files] == [f"coil_table_{t1.key}.npz"]
    tb._MEMO.clear()
    t2 = tb.coil_table(coil, robot, SMALL)
    assert t2 is not t1
    np.testing.assert_array_equal(t1.values, t2.values)
    with np.load(files[0], allow_pickle=False) as z:
        assert z["quadrant"].shape == (5, 5, 5)
    # a different height is a different table
    assert tb.table_key(coil, Robot(gap=0.6e-3), SMALL) != t1.key
    # the mirrored grid equals a direct computation at a negative point
    F, T = fields.direct_force_torque(coil, robot, [[-0.8e-3, -1.2e-3]], filaments=1, n_phi=16, n_z=2)
    g = len(t1.axis) // 2
    np.testing.assert_allclose(t1.values[g - 3, g - 2, :3], F[0], rtol=1e-9)
    np.testing.assert_allclose(t1.values[g - 3, g - 2, 3:], T[0, :2], rtol=1e-9)
    tb._MEMO.clear()


def test_shipped_default_table_is_found_without_building(tmp_path, monkeypatch):
    monkeypatch.setenv("COILBOT_CACHE", str(tmp_path / "empty"))
    tb._MEMO.clear()
    t = tb.coil_table(CoilArray(11))
    assert (tb.shipped_dir() / f"coil_table_{t.key}.npz").is_file()
    assert not (tmp_path / "empty").exists()


def test_both_magnet_presets_have_shipped_tables(tmp_path, monkeypatch):
    monkeypatch.setenv("COILBOT_CACHE", str(tmp_path / "empty"))
    for name in ("n52", "n50-thin"):
        robot = Robot.preset(name)
        key = tb.table_key(CoilArray(11), robot, tb.TableSpec())
        assert (tb.shipped_dir() / f"coil_table_{key}.npz").is_file(), name


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="XDG_CACHE_HOME is the Linux convention; "
                    "macOS and Windows have their own cache folders")
def test_cache_dir_follows_xdg_unless_coilbot_cache_is_set(tmp_path, monkeypatch):
    monkeypatch.delenv("COILBOT_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert tb.cache_dir() == tmp_path / "xdg" / "coilbot"
    monkeypatch.setenv("COILBOT_CACHE", str(tmp_path / "mine"))
    assert tb.cache_dir() == tmp_path / "mine"
