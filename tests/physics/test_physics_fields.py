"""Field and force kernels against closed forms, symmetry, the far field and magpylib getFT."""

import numpy as np
import pytest
from scipy.constants import mu_0
from scipy.special import ellipe, ellipk

from coilbot.layout import CoilArray
from coilbot.physics import fields
from coilbot.physics.robot import N50_THIN_DISC, Robot
from coilbot.physics.table import coil_table, superpose

COIL = CoilArray(3)
ROBOT = Robot()


def test_robot_numbers_by_hand():
    # N52 disc 3.125 x 0.79 mm, Br 1.45 T: V = pi * 1.5625e-3^2 * 0.79e-3 = 6.059e-9 m^3,
    # m = Br / mu0 * V = 6.99e-3 A m^2; weight in oil (7500 - 970) * V * g = 0.388 mN.
    assert ROBOT.magnet.volume == pytest.approx(6.0593e-9, rel=1e-4)
    assert ROBOT.moment == pytest.approx(6.99e-3, rel=1e-3)
    assert ROBOT.weight == pytest.approx(3.880e-4, rel=1e-3)
    assert ROBOT.height == pytest.approx(0.4e-3 + 0.395e-3)
    thin = Robot(magnet=N50_THIN_DISC)
    assert thin.moment == pytest.approx(1.42 / mu_0 * np.pi * 1.5625e-3**2 * 0.5e-3)


def test_turns_fit_the_coil():
    # outer trace centre line at 2.52 - 0.18 = 2.34 mm, then every 0.46 mm inward
    np.testing.assert_allclose(COIL.turn_half_sides, [2.34e-3, 1.88e-3, 1.42e-3, 0.96e-3, 0.50e-3])


def test_square_coil_on_axis_closed_form():
    # A square loop of half side a at height z: B_z = 2 mu0 I a^2 / (pi (a^2 + z^2) sqrt(2 a^2 + z^2)).
    z = np.array([0.3e-3, 0.8e-3, 2e-3, 7e-3])
    verts, w = fields.coil_loops(COIL, filaments=3)
    a = verts[:, 0, 0]
    expected = sum(
        wi * 2 * mu_0 * ai**2 / (np.pi * (ai**2 + z**2) * np.sqrt(2 * ai**2 + z**2)) for ai, wi in zip(a, w)
    )
    B = fields.coil_field(COIL, np.column_stack([0 * z, 0 * z, z]))
    np.testing.assert_allclose(B[:, 2], expected, rtol=1e-10)
    np.testing.assert_allclose(B[:, :2], 0, atol=1e-12)
    assert np.all(B[:, 2] > 0)  # positive current attracts a north-up magnet


def _loop_flux(a, R, z):
    # Maxwell's mutual inductance of two coaxial circles (radii a, R, axial distance z).
    k2 = 4 * a * R / ((a + R) ** 2 + z**2)
    k = np.sqrt(k2)
    return mu_0 * np.sqrt(a * R) * ((2 / k - k) * ellipk(k2) - 2 / k * ellipe(k2))


def test_cylinder_force_from_circular_loop_closed_form():
    # The side-wall (Amperian) kernel against the exact force between a coaxial circular loop and a
    # uniformly magnetised cylinder: F_z = M I [Phi(z_top) - Phi(z_bottom)], Phi the loop's flux
    # through the magnet's end faces (charge picture), by Maxwell's formula.
    import magpylib as magpy

    a, h = 1.9e-3, 1.1e-3
    loop = magpy.current.Circle(current=1.0, diameter=2 * a)
    rho, phi_hat, wts = fields.side_wall_quadrature(ROBOT, n_phi=64, n_z=8)
    B = magpy.getB(loop, rho + np.array([0, 0, h]))[None]
    F, tau = fields.wall_force_torque(B, rho, phi_hat, wts, ROBOT.magnet.volume)
    mag = ROBOT.magnet
    expected = mag.magnetization * (
        _loop_flux(a, mag.radius, h + mag.thickness / 2) - _loop_flux(a, mag.radius, h - mag.thickness / 2)
    ) / mag.moment
    assert F[0, 2] == pytest.approx(expected, rel=1e-6)
    assert F[0, 2] < 0  # attracted: pulled down toward the loop
    np.testing.assert_allclose(F[0, :2], 0, atol=1e-9 * abs(expected))
    np.testing.assert_allclose(tau[0], 0, atol=1e-12)


def test_four_fold_symmetry_of_one_coil():
    xy = np.array([[1.1e-3, 0.4e-3], [2.0e-3, -1.7e-3], [3.3e-3, 2.9e-3]])
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])  # +90 degrees about z
    F, T = fields.direct_force_torque(COIL, ROBOT, xy, n_phi=24, n_z=3)
    F2, T2 = fields.direct_force_torque(COIL, ROBOT, xy @ rot.T, n_phi=24, n_z=3)
    np.testing.assert_allclose(F2[:, :2], F[:, :2] @ rot.T, rtol=1e-6, atol=1e-9 * np.abs(F).max())
    np.testing.assert_allclose(F2[:, 2], F[:, 2], rtol=1e-6)
    np.testing.assert_allclose(T2[:, :2], T[:, :2] @ rot.T, rtol=1e-6, atol=1e-9 * np.abs(T).max())
    # mirror x -> -x: fx and ty change sign
    Fm, Tm = fields.direct_force_torque(COIL, ROBOT, xy * [-1, 1], n_phi=24, n_z=3)
    np.testing.assert_allclose(Fm, F * [-1, 1, 1], rtol=1e-6, atol=1e-9 * np.abs(F).max())
    np.testing.assert_allclose(Tm[:, :2], T[:, :2] * [1, -1], rtol=1e-6, atol=1e-9 * np.abs(T).max())


def test_far_field_dipole_limit():
    # Relative error of the dipole-dipole formula falls like (size / distance)^2.
    m_c = fields.coil_dipole_moment(COIL)
    errs = []
    for d in (20e-3, 40e-3, 80e-3):
        xy = np.array([[d, 0.3 * d]])
        F, T = fields.direct_force_torque(COIL, ROBOT, xy, n_phi=24, n_z=3)
        Fd, Td = fields.dipole_force_torque(m_c, np.column_stack([xy, [ROBOT.height]]))
        errs.append(np.linalg.norm(F - Fd) / np.linalg.norm(Fd))
    assert errs[1] < 0.01 and errs[2] < 0.0025
    assert errs[0] / errs[1] == pytest.approx(4, rel=0.15)


def test_superposition_of_two_coils_equals_magpylib_of_both():
    import magpylib as magpy

    table = coil_table(COIL)
    centres = COIL.coil_centres[[0, 4]]  # coils (1,1) and (2,2)
    currents = np.array([0.7, -0.4])
    pos = np.array([[-3.0e-3, 2.1e-3], [0.5e-3, -0.2e-3], [-5.04e-3, 5.04e-3]])
    got = superpose(table, pos, centres, currents)
    verts, w = fields.coil_loops(COIL)
    polys = [
        magpy.current.Polyline(current=float(I * wi), vertices=v + np.append(c, 0.0))
        for c, I in zip(centres, currents)
        for v, wi in zip(verts, w)
    ]
    rho, phi_hat, wts = fields.side_wall_quadrature(ROBOT, 24, 3)
    obs = np.column_stack([pos, np.full(3, ROBOT.height)])[:, None] + rho[None]
    B = magpy.getB(magpy.Collection(polys), obs.reshape(-1, 3)).reshape(3, -1, 3)
    F, T = fields.wall_force_torque(B, rho, phi_hat, wts, ROBOT.magnet.volume)
    scale = np.abs(F).max()
    np.testing.assert_allclose(got[:, :3], F, atol=2e-3 * scale)
    np.testing.assert_allclose(got[:, 3:], T[:, :2], atol=2e-3 * np.abs(T).max())
    # linear in current, additive over coils
    np.testing.assert_allclose(
        superpose(table, pos, centres, 2 * currents),
        superpose(table, pos, centres[:1], 2 * currents[:1]) + superpose(table, pos, centres[1:], 2 * currents[1:]),
        rtol=1e-12,
        atol=1e-15,
    )


def test_table_fast_path_equals_spline_lookup_inside_and_dipole_outside():
    table = coil_table(COIL)
    rng = np.random.default_rng(3)
    pos = rng.uniform(-25e-3, 25e-3, (400, 2))
    got = superpose(table, pos, [[0.0, 0.0]], [1.0])
    np.testing.assert_allclose(got, table.lookup(pos), rtol=1e-10, atol=1e-12)
    far = pos[np.max(np.abs(pos), axis=1) > table.extent]
    F, T = fields.dipole_force_torque(table.moment_c, np.column_stack([far, np.full(len(far), ROBOT.height)]))
    np.testing.assert_allclose(table.lookup(far)[:, :3], F, rtol=1e-12)


@pytest.mark.slow
def test_table_force_within_one_percent_of_getft():
    table = coil_table(COIL)
    rng = np.random.default_rng(11)
    xy = rng.uniform(-7.5e-3, 7.5e-3, (6, 2))
    F, T = fields.getft_force_torque(COIL, ROBOT, xy, meshing=(40, 10, 6))
    got = table.lookup(xy)
    err_f = np.linalg.norm(got[:, :3] - F, axis=1) / np.linalg.norm(F, axis=1)
    err_t = np.linalg.norm(got[:, 3:] - T[:, :2], axis=1) / np.linalg.norm(T[:, :2], axis=1)
    assert err_f.max() < 0.01
    assert err_t.max() < 0.01


# -- two-layer coils ----------------------------------------------------------------

TWO = CoilArray(3, layers=2, layer_spacing=1.6e-3)


def _square_loop_bz(a, z):
    # on the axis of a square loop of half side a, height z above it, per ampere
    return 2 * mu_0 * a**2 / (np.pi * (a**2 + z**2) * np.sqrt(2 * a**2 + z**2))


@pytest.mark.parametrize("sense", [1, -1])
def test_two_layer_field_on_axis_is_the_closed_form_of_both_layers(sense):
    # The bottom layer sits 1.6 mm below the top: on the axis each of its loops adds the square-loop
    # closed form at z + 1.6 mm, times the layer's sense.
    coil = CoilArray(3, layers=2, layer_spacing=1.6e-3, layer_sense=sense)
    z = np.array([0.3e-3, 0.8e-3, 2e-3, 7e-3])
    verts, w = fields.coil_loops(CoilArray(3), filaments=3)
    a = verts[:, 0, 0]
    one = sum(wi * _square_loop_bz(ai, z) for ai, wi in zip(a, w))
    below = sum(wi * _square_loop_bz(ai, z + 1.6e-3) for ai, wi in zip(a, w))
    B = fields.coil_field(coil, np.column_stack([0 * z, 0 * z, z]))
    np.testing.assert_allclose(B[:, 2], one + sense * below, rtol=1e-10)
    assert fields.coil_dipole_moment(coil) == pytest.approx((1 + sense) * fields.coil_dipole_moment(CoilArray(3)),
                                                            abs=1e-15)


def test_two_layer_field_is_two_one_layer_coils_at_the_two_depths():
    rng = np.random.default_rng(5)
    obs = np.column_stack([rng.uniform(-4e-3, 4e-3, (20, 2)), rng.uniform(0.3e-3, 2e-3, 20)])
    one = fields.coil_field(COIL, obs)
    below = fields.coil_field(COIL, obs + [0.0, 0.0, 1.6e-3])  # the same coil seen from 1.6 mm higher
    np.testing.assert_allclose(fields.coil_field(TWO, obs), one + below, rtol=1e-9, atol=1e-12 * np.abs(one).max())


def test_two_layer_table_equals_direct_magpylib_and_has_the_mid_plane_dipole():
    # The shipped two-layer table (default spec) against the kernel it tabulates, off the grid nodes.
    from coilbot.physics.table import TableSpec, dipole_height

    table = coil_table(TWO)
    spec = TableSpec()
    xy = np.array([[0.13e-3, 0.07e-3], [1.31e-3, 0.57e-3], [-2.47e-3, 1.93e-3], [3.71e-3, -3.33e-3]])
    F, T = fields.direct_force_torque(TWO, ROBOT, xy, filaments=spec.filaments, n_phi=spec.n_phi, n_z=spec.n_z)
    got = table.lookup(xy)
    np.testing.assert_allclose(got[:, :3], F, atol=2e-3 * np.abs(F).max())
    np.testing.assert_allclose(got[:, 3:], T[:, :2], atol=2e-3 * np.abs(T).max())
    one = coil_table(COIL)
    assert table.key != one.key
    # two layers in series pull harder than one: 1.23x on the axis at the default gap
    assert table.lookup([[0.0, 0.0]])[0, 2] / one.lookup([[0.0, 0.0]])[0, 2] == pytest.approx(1.226, abs=0.002)
    # far field: twice the moment, at the mid-plane 0.8 mm below the top copper
    assert table.moment_c == pytest.approx(2 * one.moment_c, rel=1e-12)
    assert table.height == dipole_height(TWO, ROBOT) == pytest.approx(ROBOT.height + 0.8e-3)
    assert dipole_height(COIL, ROBOT) == ROBOT.height


def test_two_layer_far_field_approaches_the_mid_plane_dipole():
    # Two equal layers 1.6 mm apart look like one dipole of twice the moment at their mid-plane:
    # the quadrupole cancels, so the error falls like (size / distance)^2, as a one-layer coil's;
    # the same dipole placed at the top copper is off at first order (error halving per doubling).
    m_c = fields.coil_dipole_moment(TWO)
    mid, top = [], []
    for d in (20e-3, 40e-3, 80e-3):
        xy = np.array([[d, 0.3 * d]])
        F, _ = fields.direct_force_torque(TWO, ROBOT, xy, n_phi=24, n_z=3)
        for h, errs in ((ROBOT.height + 0.8e-3, mid), (ROBOT.height, top)):
            Fd, _ = fields.dipole_force_torque(m_c, np.column_stack([xy, [h]]))
            errs.append(np.linalg.norm(F - Fd) / np.linalg.norm(Fd))
    assert mid[0] < 0.025 and mid[2] < 0.0015
    assert mid[0] / mid[1] == pytest.approx(4, rel=0.15) and mid[1] / mid[2] == pytest.approx(4, rel=0.15)
    assert top[0] / top[1] == pytest.approx(2, rel=0.15) and top[2] > 20 * mid[2]
