"""Several robots at once: agreement with the single-robot simulator, pair forces, hard-disc contacts, drift."""

import numpy as np
import pytest
from scipy.constants import mu_0
from scipy.integrate import quad

from coilbot.actuation import pattern_for_move
from coilbot.errors import BadInput
from coilbot.layout import CoilArray
from coilbot.physics.multi import OVERLAP_TOL, board_currents, free_drift, run_robots
from coilbot.physics.pairs import PairTable, pair_forces, pair_table
from coilbot.physics.robot import Robot
from coilbot.physics.simulator import Noise, Simulator

BOARD = CoilArray(4)
SIM = Simulator(BOARD)
D = SIM.robot.magnet.diameter
M = SIM.robot.moment
NOISY = Noise(start_sigma=0.2e-3, current_sigma=0.05, moment_sigma=0.05, diffusion=0.02e-3)


def _board_pattern(board, start, action):
    pat = pattern_for_move(board, start, action)
    idx = [board.coil_index(i, j) for i, j in pat.coils]
    return board_currents(board.n_coils, [idx], [pat.currents], [pat.durations])


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_one_robot_is_the_single_robot_simulator(friction):
    # Same draws, same steps: only the grouping of the spline sum differs (last bits).
    sim = Simulator(BOARD, friction=friction)
    cur, dur = _board_pattern(BOARD, (3, 3), "NE")
    x0 = BOARD.lattice.position(3, 3)
    one = sim.run(x0, BOARD.coil_centres, cur, dur, rollouts=40, noise=NOISY, seed=11, record_every=9)
    many = run_robots(sim, x0[None], cur, dur, rollouts=40, noise=NOISY, seed=11, record_every=9)
    np.testing.assert_array_equal(many.start[:, 0], one.start)
    np.testing.assert_array_equal(many.moment[:, 0], one.moment)
    np.testing.assert_array_equal(many.times, one.times)
    np.testing.assert_allclose(many.path[:, :, 0], one.path, rtol=0, atol=1e-15)  # 1e-12 of a millimetre
    np.testing.assert_allclose(many.final[:, 0], one.final, rtol=0, atol=1e-15)
    np.testing.assert_allclose(many.max_lift[:, 0], one.max_lift, rtol=0, atol=1e-12 * sim.robot.weight)
    # the tipping ratio divides by the normal force, which in one rollout cancels to 1e-3 of the weight
    np.testing.assert_allclose(many.max_torque_ratio[:, 0], one.max_torque_ratio, rtol=1e-9)
    np.testing.assert_allclose(many.max_gravity_torque_ratio[:, 0], one.max_gravity_torque_ratio, rtol=1e-12)
    np.testing.assert_array_equal(many.lost[:, 0], one.lost)
    assert np.linalg.norm(one.final - x0, axis=1).min() > 2e-3  # it did move
    assert many.contacts.sum() == 0 and np.all(np.isinf(many.min_separation))


def test_robots_without_pair_force_each_follow_the_single_robot_path():
    # Two robots far apart, both patterns on the board at once: without the magnet-magnet force each
    # moves as a lone robot under the same board currents.
    board = CoilArray(6)
    sim = Simulator(board)
    a, b = pattern_for_move(board, (3, 3), "SE"), pattern_for_move(board, (9, 9), "NW")
    cur, dur = board_currents(
        board.n_coils, [[board.coil_index(*c) for c in p.coils] for p in (a, b)], [a.currents, b.currents],
        [a.durations, b.durations])
    starts = board.lattice.position(np.array([3, 9]), np.array([3, 9]))
    both = run_robots(sim, starts, cur, dur, pair_force=False)
    for k in range(2):
        alone = sim.run(starts[k], board.coil_centres, cur, dur)
        np.testing.assert_allclose(both.final[0, k], alone.final[0], rtol=0, atol=1e-15)
    with_pairs = run_robots(sim, starts, cur, dur)
    moved = np.linalg.norm(with_pairs.final - both.final, axis=-1)
    assert np.all(moved > 0.05e-3) and np.all(moved < 0.5e-3)  # 14-21 mm apart: felt, and small


def test_pair_force_moves_robots_by_force_over_drag():
    # One short step from rest with no coil current: displacement = F_pair / drag * dt.
    fine = Simulator(BOARD, dt=1e-8)
    start = np.array([[0.0, 0.0], [5e-3, 2e-3], [-1e-3, 6e-3]])
    table = pair_table(fine.robot.magnet)
    moment = np.array([[M, 0.95 * M, 1.05 * M]])
    for pol in ([1, 1, 1], [1, -1, 1], [-1, -1, 1]):
        r = run_robots(fine, start, np.zeros((1, BOARD.n_coils)), [fine.dt], polarity=pol, moment=moment)
        F = pair_forces(table, start, moment[0] * pol)
        np.testing.assert_allclose(r.final[0] - start, F / fine.drag * fine.dt, rtol=1e-5)
        np.testing.assert_allclose((r.final[0] - start).sum(axis=0), 0, atol=1e-17)  # action = reaction


def test_flipped_robot_under_inverted_currents_follows_the_same_path():
    cur, dur = _board_pattern(BOARD, (3, 3), "SW")
    x0 = BOARD.lattice.position(3, 3)
    north = run_robots(SIM, x0[None], cur, dur, record_every=20)
    south = run_robots(SIM, x0[None], -cur, dur, polarity=[-1], record_every=20)
    np.testing.assert_array_equal(south.path, north.path)
    np.testing.assert_array_equal(south.max_lift, north.max_lift)
    # the uninverted pattern pushes the flipped robot the other way
    wrong = run_robots(SIM, x0[None], cur, dur, polarity=[-1])
    assert np.linalg.norm(wrong.final[0, 0] - north.final[0, 0]) > 2e-3


def _distances(path):
    d = np.linalg.norm(path[..., :, None, :] - path[..., None, :, :], axis=-1)
    K = path.shape[-2]
    return d[..., ~np.eye(K, dtype=bool)]


def test_two_robots_pushed_together_touch_once_and_never_overlap():
    # No magnet-magnet force: one coil attracts both robots, from either side, onto its centre.
    coil = BOARD.coil_index(2, 2)
    c = BOARD.coil_centres[coil]
    cur = np.zeros((1, BOARD.n_coils))
    cur[0, coil] = 1.0
    start = c + np.array([[-2.2e-3, 0.0], [2.2e-3, 0.0]])
    r = run_robots(SIM, start, cur, [1.0], pair_force=False, rollouts=3, noise=Noise(start_sigma=0.1e-3), seed=4,
                   record_every=1)
    assert _distances(r.path).min() >= D * (1 - OVERLAP_TOL)
    np.testing.assert_array_equal(r.contact_count[:, 0, 1], [1, 1, 1])
    np.testing.assert_array_equal(r.contact_count, np.swapaxes(r.contact_count, 1, 2))
    np.testing.assert_allclose(r.min_separation[:, 0, 1], D, rtol=1e-9)
    # they end touching, straddling the coil centre
    np.testing.assert_allclose(np.linalg.norm(r.final[:, 1] - r.final[:, 0], axis=-1), D, rtol=1e-9)
    np.testing.assert_allclose(r.final.mean(axis=1), np.broadcast_to(c, (3, 2)), atol=0.05e-3)
    # first contact: when the two separations first reached D in the recorded path
    sep = np.linalg.norm(r.path[:, :, 1] - r.path[:, :, 0], axis=-1)
    for n in range(3):
        first = r.times[np.argmax(sep[:, n] <= D * (1 + 1e-9))]
        assert r.first_contact_time[n, 0, 1] == pytest.approx(first, abs=1e-9)
        assert 0 < first < 0.5
    assert np.all(r.contact_time[:, 0, 1] > 0.4) and np.all(r.contact_time[:, 0, 1] <= 1.0 + 1e-9)


def test_contacts_begun_are_counted_each_time():
    # Together on coil (2, 2), apart onto coils (2, 1) and (2, 3), together again: two contacts.
    mid, left, right = (BOARD.coil_index(2, j) for j in (2, 1, 3))
    cur = np.zeros((3, BOARD.n_coils))
    cur[[0, 2], mid] = 1.0
    cur[1, [left, right]] = 1.0
    c = BOARD.coil_centres[mid]
    start = c + np.array([[-2.0e-3, 0.0], [2.0e-3, 0.0]])
    r = run_robots(SIM, start, cur, [0.8, 0.05, 0.8], pair_force=False)
    assert r.contact_count[0, 0, 1] == 2
    assert r.first_contact_time[0, 0, 1] < 0.8


def test_a_cluster_of_unlike_robots_snaps_together_without_overlap():
    # Alternating polarities 4 mm apart: they snap into one cluster (sub-stepped: 0.6 N at contact);
    # no pair ever overlaps, and internal forces and symmetric pushes keep the centre of mass.
    start = np.array([[0.0, 0.0], [4.0e-3, 0.0], [0.0, 4.0e-3], [4.0e-3, 4.0e-3]])
    r = run_robots(SIM, start, np.zeros((1, BOARD.n_coils)), [0.5], polarity=[1, -1, -1, 1], record_every=1)
    assert _distances(r.path).min() >= D * (1 - OVERLAP_TOL)
    np.testing.assert_allclose(r.final[0].mean(axis=0), start.mean(axis=0), atol=1e-15)
    d = np.linalg.norm(r.final[0, :, None] - r.final[0, None], axis=-1)
    touching = np.isclose(d, D, rtol=1e-6)
    assert np.triu(touching, 1).sum() >= 3  # one connected cluster of four
    assert np.all(r.contact_count[0][touching] >= 1)
    assert r.contacts[0] == np.triu(r.contact_count[0], 1).sum()
    assert np.all(r.first_contact_time[0][touching] < 0.05)


def test_two_free_robots_drift_as_the_closed_form_dipole_law():
    # Overdamped, each robot moves at f / drag, so d' = 2 f(d) / drag.  For point dipoles
    # f = k / d^4 (k = 3 mu0 m^2 / 4 pi): d^4 d' = 2 k / drag, hence d^5 = d0^5 + 10 k t / drag.
    dipole = PairTable(diameter=D, ratio=np.ones(9), u_step=0.5)
    k = 3 * mu_0 * M**2 / (4 * np.pi)
    t, d = free_drift(SIM, 15e-3, duration=1.0, pair_force=dipole)
    np.testing.assert_allclose(d**5, 15e-3**5 + 10 * k * t / SIM.drag, rtol=1e-6)
    # unlike poles close, d^5 = d0^5 - 10 k t / drag, faster and faster until contact (a finer step)
    fine = Simulator(BOARD, dt=2e-4)
    t, d = free_drift(fine, 15e-3, polarity=(1, -1), duration=0.6, pair_force=dipole, record_every=50)
    t_contact = (15e-3**5 - D**5) * SIM.drag / (10 * k)
    before = t < t_contact - 0.01
    np.testing.assert_allclose(d[before], (15e-3**5 - 10 * k * t[before] / SIM.drag) ** 0.2, rtol=1e-5)
    np.testing.assert_allclose(d[t > t_contact + 0.01], D, rtol=1e-9)


def test_free_drift_with_the_magpylib_table_matches_the_integrated_law():
    # time from 15 mm to 20 mm = integral of drag / (2 f(d)) dd, with the tabulated f; about 1.6 s for N52.
    for preset in ("n52", "n50-thin"):
        sim = Simulator(BOARD, robot=Robot.preset(preset))
        m = sim.robot.moment
        table = pair_table(sim.robot.magnet)
        t_hand = quad(lambda s, sim=sim, table=table, m=m: sim.drag / (2 * table.force(s, m, m)), 15e-3, 20e-3)[0]
        t, d = free_drift(sim, 15e-3, duration=1.2 * t_hand, record_every=1)
        assert np.interp(20e-3, d, t) == pytest.approx(t_hand, rel=1e-4)
        v0 = (d[1] - d[0]) / (t[1] - t[0])
        assert v0 == pytest.approx(2 * table.force(15e-3, m, m) / sim.drag, rel=5e-3)  # over the first step
    # the N52 pair: 6.0 mm/s apart at 15 mm, 20 mm after 1.6 s
    m = M
    assert 2 * pair_table(SIM.robot.magnet).force(15e-3, m, m) / SIM.drag == pytest.approx(6.0e-3, rel=0.01)


def test_board_currents_merge_phases_hold_last_phase_and_refuse_conflicts():
    # robot 0: two phases (0.2 s, 0.3 s); robot 1: one 0.4 s phase, held to 0.5 s; robot 2 flipped, 0.1 s
    board, dur = board_currents(
        6, [[0, 1], [4], [5]], [[[0.5, -0.2], [0.0, 0.3]], [[1.0]], [[-0.3]]],
        [[0.2, 0.3], [0.4], [0.1]], polarity=[1, 1, -1])
    np.testing.assert_allclose(dur, [0.1, 0.1, 0.2, 0.1])
    np.testing.assert_allclose(board, [
        [0.5, -0.2, 0, 0, 1.0, 0.3], [0.5, -0.2, 0, 0, 1.0, 0.3],
        [0.0, 0.3, 0, 0, 1.0, 0.3], [0.0, 0.3, 0, 0, 1.0, 0.3]])
    # a flipped robot wanting coil 1 at -0.3 A (board +0.3 A) clashes with robot 0's -0.2 A in its first phase
    with pytest.raises(BadInput, match="robots 0 and 1 drive coil 1"):
        board_currents(6, [[0, 1], [1]], [[[0.5, -0.2], [0.0, 0.3]], [[-0.3]]], [[0.2, 0.3], [0.5]],
                       polarity=[1, -1])
    shared, _ = board_currents(6, [[1], [1]], [[[0.3]], [[-0.3]]], [[0.5], [0.5]], polarity=[1, -1])
    np.testing.assert_allclose(shared[0, 1], 0.3)


def test_bad_inputs():
    cur = np.zeros((1, BOARD.n_coils))
    with pytest.raises(BadInput, match="closer than the magnet diameter"):
        run_robots(SIM, [[0.0, 0.0], [2e-3, 0.0]], cur, [0.1])
    with pytest.raises(BadInput, match="board-level"):
        run_robots(SIM, [[0.0, 0.0]], np.zeros((1, 3)), [0.1])
    with pytest.raises(BadInput, match="polarity"):
        run_robots(SIM, [[0.0, 0.0]], cur, [0.1], polarity=[0.5])
    with pytest.raises(BadInput):
        run_robots(SIM, [[0.0, 0.0]], cur + 2.0, [0.1])  # above the 1 A driver limit


def test_per_rollout_currents_and_seeds():
    cur, dur = _board_pattern(BOARD, (3, 3), "NE")
    other = 0.8 * cur
    x0 = BOARD.lattice.position(3, 3)[None]
    both = run_robots(SIM, x0, np.stack([cur, other], axis=1), dur)
    np.testing.assert_array_equal(both.final[0], run_robots(SIM, x0, cur, dur).final[0])
    np.testing.assert_array_equal(both.final[1], run_robots(SIM, x0, other, dur).final[0])
    a = run_robots(SIM, x0, cur, dur, rollouts=5, noise=NOISY, seed=3)
    b = run_robots(SIM, x0, cur, dur, rollouts=5, noise=NOISY, seed=3)
    np.testing.assert_array_equal(a.final, b.final)


def test_fast_coil_kernels_equal_the_table_superposition():
    # The multi-robot kernels (row-wise spline near, vectorised dipoles far) against superpose,
    # at points inside and outside the table of every coil of an 11x11 board.
    from numba import njit

    from coilbot.physics.table import add_coil_spline_rowwise, add_far_coil_dipoles, superpose

    @njit
    def fast(coeffs, origin, step, extent, height, k_dip, pos, coil_xy, w):
        out = np.zeros((pos.shape[0], 5))
        for r in range(pos.shape[0]):
            add_far_coil_dipoles(height, k_dip, extent, pos[r, 0], pos[r, 1], coil_xy, w, out[r])
            for a in range(coil_xy.shape[0]):
                x, y = pos[r, 0] - coil_xy[a, 0], pos[r, 1] - coil_xy[a, 1]
                if abs(x) <= extent and abs(y) <= extent:
                    add_coil_spline_rowwise(coeffs, origin, step, x, y, w[a], out[r])
        return out

    board = CoilArray(11)
    table = Simulator(board).table
    rng = np.random.default_rng(0)
    pos = rng.uniform(-30e-3, 30e-3, (400, 2))
    w = rng.uniform(-1, 1, board.n_coils)
    ref = superpose(table, pos, board.coil_centres, w)
    got = fast(table._coeffs_last, float(table.axis[0]), table.step, table.extent, table.height,
               mu_0 * table.moment_c / (4 * np.pi), pos, np.ascontiguousarray(board.coil_centres), w)
    scale = np.abs(ref).max(axis=0)  # per channel
    np.testing.assert_allclose(got / scale, ref / scale, rtol=0, atol=1e-12)
