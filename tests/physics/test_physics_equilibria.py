"""Equilibria: an attracting coil holds its centre, four repelling coils hold their corner.

Every test runs on the paper's coils (a 4x4 board), on an 8x12 rectangular
board and on two-layer coils (the spiral continued 1.6 mm below).
"""

import numpy as np
import pytest

from coilbot.layout import CoilArray
from coilbot.physics.simulator import Simulator, potential_map

BOARDS = {"4x4": CoilArray(4), "8x12": CoilArray(8, 12), "4x4 two-layer": CoilArray(4, layers=2)}
_SIMS: dict = {}


@pytest.fixture(params=list(BOARDS))
def board(request):
    """(BOARD, SIM) of each board."""
    arr = BOARDS[request.param]
    if request.param not in _SIMS:
        _SIMS[request.param] = Simulator(arr)
    return arr, _SIMS[request.param]


def test_attracting_coil_holds_the_robot_from_anywhere_inside_it(board):
    BOARD, SIM = board
    centre = BOARD.coil_centres[BOARD.coil_index(2, 2)]
    u = np.linspace(-2.3e-3, 2.3e-3, 7)  # up to the outermost trace (2.34 mm)
    starts = centre + np.stack(np.meshgrid(u, u), -1).reshape(-1, 2)
    r = SIM.run(starts, centre[None], [[1.0]], [1.0])
    assert np.max(np.linalg.norm(r.final - centre, axis=1)) < 0.02e-3
    # pressed to the glass throughout, except from the coil's very corners, where at 1 A the
    # field outside the outer turn points against the moment and lifts by ~0.06 mN
    inner = np.max(np.abs(starts - centre), axis=1) < 2.0e-3
    assert np.all(r.max_lift[inner] < 0)
    # the neighbouring coil's centre lies outside the basin: outside an attracting coil the
    # return flux opposes the moment, so a robot there is pushed further away
    nb = BOARD.coil_centres[BOARD.coil_index(2, 3)]
    r2 = SIM.run(nb, centre[None], [[1.0]], [1.0])
    assert np.linalg.norm(r2.final[0] - centre) > np.linalg.norm(nb - centre) + 0.5e-3


def test_repelling_coils_around_a_corner_hold_it(board):
    BOARD, SIM = board
    corner = BOARD.lattice.position(4, 4)
    coils = [BOARD.coil_centres[BOARD.coil_index(i, j)] for i in (2, 3) for j in (2, 3)]
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    starts = corner + 1.0e-3 * np.column_stack([np.cos(ang), np.sin(ang)])
    r = SIM.run(starts, coils, [[-1.0] * 4], [1.0])
    assert np.max(np.linalg.norm(r.final - corner, axis=1)) < 0.05e-3
    assert np.all(r.max_lift < 0)
    # the potential has its minimum at the corner
    xs = corner[0] + np.linspace(-2e-3, 2e-3, 41)
    ys = corner[1] + np.linspace(-2e-3, 2e-3, 41)
    U = potential_map(SIM, xs, ys, coils, [-1.0] * 4)
    iy, ix = np.unravel_index(np.argmin(U), U.shape)
    assert (iy, ix) == (20, 20)


def test_three_repelling_coils_push_the_robot_into_the_fourth(board):
    BOARD, SIM = board
    # With the corner's own coil C off, the other three push a robot at the corner into C
    # (the first phase of both the centre->corner and corner->centre patterns).
    corner = BOARD.lattice.position(4, 4)
    own = BOARD.coil_centres[BOARD.coil_index(3, 2)]  # south-west of the corner
    others = [BOARD.coil_centres[BOARD.coil_index(i, j)] for i, j in ((2, 2), (2, 3), (3, 3))]
    r = SIM.run(corner, others, [[-1.0] * 3], [1.5])
    d_own = np.linalg.norm(r.final[0] - own)
    assert 1.0e-3 < d_own < 2.2e-3  # off C's centre, inside C, on the diagonal
    np.testing.assert_allclose(r.final[0, 0] - own[0], r.final[0, 1] - own[1], atol=1e-6)


def test_potential_map_equals_minus_m_dot_volume_averaged_field(board):
    BOARD, SIM = board
    # U = -m <B_z>_V for the north-up magnet: check the integrated table force against a direct
    # magpylib volume average (Gauss-Legendre in r and z, uniform in angle) of the coil's B_z.
    from coilbot.physics import fields

    centre = BOARD.coil_centres[BOARD.coil_index(2, 2)]
    xs = centre[0] + np.linspace(0.0, 2.0e-3, 81)
    ys = centre[1] + np.array([0.0, 0.6e-3])
    U = potential_map(SIM, xs, ys, centre[None], [1.0])
    mag, h = SIM.robot.magnet, SIM.robot.height
    xr, wr = np.polynomial.legendre.leggauss(8)
    xz, wz = np.polynomial.legendre.leggauss(4)
    rr = (xr + 1) / 2 * mag.radius
    phi = np.arange(32) * 2 * np.pi / 32
    R, P, Z = np.meshgrid(rr, phi, xz * mag.thickness / 2 + h, indexing="ij")
    W = (wr * rr)[:, None, None] * np.ones_like(P) * wz[None, None, :]

    def bz_avg(x, y):
        pts = np.stack([x + R * np.cos(P), y + R * np.sin(P), Z], -1).reshape(-1, 3)
        return np.sum(fields.coil_field(BOARD, pts)[:, 2] * W.ravel()) / np.sum(W)

    m = SIM.robot.moment
    for iy, ix in ((0, 80), (1, 40), (1, 80)):
        expected = -m * (bz_avg(xs[ix] - centre[0], ys[iy] - centre[1]) - bz_avg(0.0, 0.0))
        assert U[iy, ix] == pytest.approx(expected, rel=0.01)
