"""Magnet-magnet pair force: the table against direct magpylib, symmetry, the dipole tail, the cache."""

import numpy as np
import pytest
from scipy.constants import mu_0

from coilbot.errors import BadInput
from coilbot.physics import pairs
from coilbot.physics.robot import MAGNET_PRESETS, N52_DISC
from coilbot.physics.table import shipped_dir

#: 24 separations from contact (3.125 mm, the discs' diameter) to 40 mm.
SEPARATIONS = np.geomspace(3.125e-3, 40e-3, 24)


def _getft(magnet, d, polarity):
    # getFT's mesh converges slowly where the rims nearly touch: a fine mesh there, a coarse one beyond.
    near = d < 1.5 * magnet.diameter
    F = np.empty((len(d), 3))
    T = np.empty((len(d), 3))
    for mask, cells in ((near, 20000), (~near, 4000)):
        F[mask], T[mask] = pairs.getft_pair_force_torque(magnet, d[mask], polarity=polarity, meshing=cells)
    return F, T


@pytest.mark.parametrize("preset", sorted(MAGNET_PRESETS))
@pytest.mark.parametrize("polarity", [1, -1])
def test_table_within_one_percent_of_magpylib_getft(preset, polarity):
    magnet = MAGNET_PRESETS[preset]
    table = pairs.pair_table(magnet)
    F, T = _getft(magnet, SEPARATIONS, polarity)
    got = table.force(SEPARATIONS, magnet.moment, polarity * magnet.moment)
    rel = np.abs(got / F[:, 0] - 1)
    assert rel.max() < 0.01, (preset, polarity, rel.max())
    # like poles repel (+x on the disc at +x), unlike attract
    assert np.all(np.sign(F[:, 0]) == polarity)
    # mirror symmetry: no lateral or vertical force, no torque about the centre (getFT's mesh, not assumed)
    scale = np.abs(F[:, :1])
    assert np.all(np.abs(F[:, 1:]) < 1e-9 * scale)
    assert np.all(np.abs(T) < 1e-9 * scale * magnet.diameter)


def test_contact_force_is_several_times_the_dipole_and_converged():
    # Flat discs touching rim to rim: f / f_dip = 4.04 (N52) and 6.12 (thin N50); a finer quadrature moves it < 2e-4.
    for magnet, expected in ((MAGNET_PRESETS["n52"], 4.037), (MAGNET_PRESETS["n50-thin"], 6.118)):
        table = pairs.pair_table(magnet)
        assert table.shape_ratio(magnet.diameter) == pytest.approx(expected, rel=2e-4)
        fine, _ = pairs.direct_pair_force_torque(magnet, [magnet.diameter], n_phi=2048, n_z=32)
        assert table.force(magnet.diameter, magnet.moment, magnet.moment) == pytest.approx(fine[0, 0], rel=2e-4)
        # below contact (a trial point only) the contact value is kept
        assert table.shape_ratio(0.5 * magnet.diameter) == table.shape_ratio(magnet.diameter)


def test_spline_between_nodes_matches_the_quadrature():
    magnet = N52_DISC
    table = pairs.pair_table(magnet)
    mid = np.arange(len(table.ratio) - 1) + 0.5
    u = np.concatenate([mid[:12], mid[12::8]]) * table.u_step  # contact, where q curves most, then a sample
    d = magnet.diameter * (1 + u**2)
    F, _ = pairs.direct_pair_force_torque(magnet, d)
    np.testing.assert_allclose(table.force(d, magnet.moment, magnet.moment), F[:, 0], rtol=2e-4)


def test_far_tail_is_the_dipole_force_with_the_closed_form_octupole_correction():
    for magnet in MAGNET_PRESETS.values():
        table = pairs.pair_table(magnet)
        m, a, t = magnet.moment, magnet.radius, magnet.thickness
        d = np.array([60e-3, 100e-3, 0.3, 1.0])
        assert np.all(d > table.join)
        dipole = 3 * mu_0 * m * m / (4 * np.pi * d**4)
        f = table.force(d, m, m)
        # tends to the point-dipole force, with the dipole-octupole term (5/4)(3a^2 - t^2)/d^2 as the leading error
        octupole = 1.25 * (3 * a**2 - t**2)
        np.testing.assert_allclose((f / dipole - 1) * d**2, octupole, rtol=0.005)
        assert abs(f[-1] / dipole[-1] - 1) < 1e-5
        # and it is the magpylib force out there too
        F, _ = pairs.direct_pair_force_torque(magnet, d[:2])
        np.testing.assert_allclose(f[:2], F[:, 0], rtol=1e-5)
        np.testing.assert_allclose(pairs.dipole_pair_force(m, -m, d), -dipole, rtol=1e-14)


def test_tail_is_continuous_at_the_join():
    table = pairs.pair_table(N52_DISC)
    j = table.join
    m = N52_DISC.moment
    inside, outside = table.force([j * (1 - 1e-12), j * (1 + 1e-12)], m, m)
    assert outside == pytest.approx(inside, rel=1e-9)
    assert j == pytest.approx(16 * N52_DISC.diameter)


def test_pair_forces_are_radial_opposite_and_scale_with_both_moments():
    table = pairs.pair_table(N52_DISC)
    m = N52_DISC.moment
    pos = np.array([[0.0, 0.0], [6e-3, 8e-3], [-20e-3, 1e-3]])
    moment = np.array([m, -0.9 * m, 1.1 * m])
    F = pairs.pair_forces(table, pos, moment)
    np.testing.assert_allclose(F.sum(axis=0), 0, atol=1e-12 * np.abs(F).max())  # Newton's third law
    # robot 1 alone on robot 0: unlike poles attract toward it, with f(10 mm) * 0.9
    F01 = pairs.pair_forces(table, pos[:2], moment[:2])
    f = table.force(10e-3, m, 0.9 * m)
    np.testing.assert_allclose(F01[0], f * np.array([0.6, 0.8]), rtol=1e-12)
    # batched over rollouts
    Fb = pairs.pair_forces(table, np.stack([pos, pos[::-1]]), np.stack([moment, moment[::-1]]))
    np.testing.assert_allclose(Fb[1], F[::-1], rtol=1e-12)


def test_shipped_tables_for_both_presets_load_without_building(tmp_path, monkeypatch):
    monkeypatch.setenv("COILBOT_CACHE", str(tmp_path / "empty"))
    for magnet in MAGNET_PRESETS.values():
        key = pairs.pair_key(magnet, pairs.PairSpec())
        assert (shipped_dir() / f"pair_table_{key}.npz").is_file()
        pairs._MEMO.pop(key, None)
        assert pairs.pair_table(magnet).key == key
    assert not (tmp_path / "empty").exists()


def test_cache_builds_writes_and_reloads(tmp_path, monkeypatch):
    monkeypatch.setenv("COILBOT_CACHE", str(tmp_path))
    spec = pairs.PairSpec(nodes=9, n_phi=32, n_z=2)
    key = pairs.pair_key(N52_DISC, spec)
    pairs._MEMO.pop(key, None)
    built = pairs.pair_table(N52_DISC, spec)
    assert [f.name for f in tmp_path.iterdir()] == [f"pair_table_{key}.npz"]
    pairs._MEMO.pop(key)
    again = pairs.pair_table(N52_DISC, spec)
    assert again is not built
    np.testing.assert_array_equal(again.ratio, built.ratio)
    pairs._MEMO.pop(key)
    assert pairs.pair_key(MAGNET_PRESETS["n50-thin"], spec) != key


def test_bad_inputs():
    with pytest.raises(BadInput):
        pairs.PairSpec(nodes=3)
    with pytest.raises(BadInput):
        pairs.direct_pair_force_torque(N52_DISC, [1e-3])  # closer than contact
