"""Overdamped motion: drag calibration, time scaling, friction, noise and seeding."""

import numpy as np
import pytest

from coilbot.actuation import pattern_for_move, simulate_pattern
from coilbot.errors import BadInput
from coilbot.layout import CoilArray
from coilbot.physics.simulator import DEFAULT_DRAG, NO_NOISE, NOMINAL_NOISE, Noise, Simulator

BOARD = CoilArray(4)
SIM = Simulator(BOARD)


def test_velocity_is_force_over_drag():
    # One short step from rest: displacement = F / drag * dt to first order.
    x0 = BOARD.coil_centres[5] + [1.0e-3, 0.3e-3]
    coil = BOARD.coil_centres[5:6]
    fine = Simulator(BOARD, dt=1e-5)
    F, _ = fine.force_torque(x0[None], coil, [0.8])
    r = fine.run(x0, coil, [[0.8]], [fine.dt])
    np.testing.assert_allclose(r.final[0] - x0, F[0, :2] / DEFAULT_DRAG * fine.dt, rtol=1e-4)


def test_centre_to_corner_takes_about_one_second_and_time_scales_with_drag():
    pat = pattern_for_move(BOARD, (3, 3), "NE")
    assert 0.8 <= pat.duration <= 1.2
    r = simulate_pattern(SIM, pat, noise=NO_NOISE)
    goal = BOARD.lattice.position(2, 4)
    assert np.linalg.norm(r.final[0] - goal) < 0.15e-3
    # doubling the drag, the time step and every duration gives the same path
    slow = Simulator(BOARD, drag=2 * DEFAULT_DRAG, dt=2 * SIM.dt)
    r2 = slow.run(BOARD.lattice.position(3, 3), pat.coil_xy(BOARD), pat.currents, 2 * pat.durations)
    np.testing.assert_allclose(r2.final, r.final, atol=1e-12)


def test_coulomb_friction_stops_a_weak_pull():
    x0 = BOARD.coil_centres[5] + [1.0e-3, 0.0]
    coil = BOARD.coil_centres[5:6]
    F, _ = SIM.force_torque(x0[None], coil, [0.2])
    normal = SIM.robot.weight - F[0, 2]
    mu_stick = 1.05 * np.linalg.norm(F[0, :2]) / normal
    stuck = Simulator(BOARD, friction=mu_stick).run(x0, coil, [[0.2]], [0.2])
    np.testing.assert_allclose(stuck.final[0], x0, atol=1e-15)
    free = SIM.run(x0, coil, [[0.2]], [0.2])
    assert np.linalg.norm(free.final[0] - x0) > 0.3e-3


def test_seed_reproduces_and_noise_has_its_size():
    pat = pattern_for_move(BOARD, (3, 3), "SW")
    a = simulate_pattern(SIM, pat, rollouts=50, seed=7)
    b = simulate_pattern(SIM, pat, rollouts=50, seed=7)
    c = simulate_pattern(SIM, pat, rollouts=50, seed=8)
    np.testing.assert_array_equal(a.final, b.final)
    assert not np.array_equal(a.final, c.final)
    z = SIM.run(BOARD.lattice.position(3, 3), pat.coil_xy(BOARD), pat.currents, 0 * pat.durations,
                rollouts=4000, noise=NOMINAL_NOISE, seed=1)
    off = z.start - BOARD.lattice.position(3, 3)
    assert off.std(axis=0) == pytest.approx([0.2e-3, 0.2e-3], rel=0.05)


def test_moment_spread_scales_the_force():
    x0 = np.array([[0.7e-3, -0.2e-3]])
    F1, T1 = SIM.force_torque(x0, [[0.0, 0.0]], [1.0], moment=[SIM.robot.moment])
    F2, T2 = SIM.force_torque(x0, [[0.0, 0.0]], [1.0], moment=[1.05 * SIM.robot.moment])
    np.testing.assert_allclose(F2, 1.05 * F1, rtol=1e-12)
    np.testing.assert_allclose(T2, 1.05 * T1, rtol=1e-12)


def test_bad_inputs():
    with pytest.raises(BadInput):
        Simulator(BOARD, drag=0)
    with pytest.raises(BadInput):
        Noise(start_sigma=-1)
    with pytest.raises(BadInput):
        SIM.run([0, 0], [[0, 0]], [[1.5]], [0.1])  # above the 1 A driver limit
    with pytest.raises(BadInput):
        SIM.run([0, 0], [[0, 0]], [[1.0, 1.0]], [0.1])


def test_position_diffusion_spreads_like_a_random_walk():
    # No current: the only motion is the random walk, std = diffusion * sqrt(t) per axis.
    r = SIM.run([0.0, 0.0], [[0.0, 0.0]], [[0.0]], [0.5], rollouts=4000, noise=Noise(diffusion=0.1e-3), seed=5)
    assert r.final.std(axis=0) == pytest.approx([0.1e-3 * np.sqrt(0.5)] * 2, rel=0.05)
    assert np.abs(r.final.mean(axis=0)).max() < 5e-6


def test_oil_drag_by_hand():
    # mu (pi a^2 / h + 32 a / 3) for 100 cSt oil (0.097 Pa s) under the N52 disc (a = 1.5625 mm), h = 8 um:
    # 0.097 * (0.95874 + 0.016667) = 0.094614 N s/m, close to the calibrated default of 0.1.
    from coilbot.physics.simulator import oil_drag

    assert oil_drag(0.097, 1.5625e-3, 8e-6) == pytest.approx(0.097 * (np.pi * 1.5625e-3**2 / 8e-6 + 0.016666667),
                                                             rel=1e-7)
    assert oil_drag(0.097, 1.5625e-3, 8e-6) == pytest.approx(0.09461, abs=1e-5)
    assert oil_drag(0.194, 1.5625e-3, 8e-6) == pytest.approx(2 * oil_drag(0.097, 1.5625e-3, 8e-6))
    with pytest.raises(BadInput, match="oil film thickness must be a positive finite number"):
        oil_drag(0.097, 1.5625e-3, 0.0)


def test_a_south_up_robot_feels_the_reversed_force_and_follows_reversed_patterns_exactly():
    from coilbot.actuation import simulate_path
    from coilbot.physics.robot import Robot

    south = Simulator(BOARD, robot=Robot(polarity=-1))
    assert south.robot.orientation == "south-up" and SIM.robot.orientation == "north-up"
    xy = BOARD.coil_centres[5][None] + [[0.7e-3, -0.4e-3]]
    F, T = SIM.force_torque(xy, BOARD.coil_centres[5:7], [0.8, -0.3])
    Fs, Ts = south.force_torque(xy, BOARD.coil_centres[5:7], [0.8, -0.3])
    np.testing.assert_array_equal(Fs, -F)
    np.testing.assert_array_equal(Ts, -T)
    # the patterns are signed for the simulator's robot (every current negated): the same path exactly
    pat = pattern_for_move(BOARD, (3, 3), "NE", polarity=-1)
    np.testing.assert_array_equal(pat.currents, -pattern_for_move(BOARD, (3, 3), "NE").currents)
    pts = [(3, 3), (2, 4), (3, 5)]
    np.testing.assert_array_equal(simulate_path(south, pts, rollouts=4, seed=2).path,
                                  simulate_path(SIM, pts, rollouts=4, seed=2).path)
    # driven with the north-up currents, it is pushed off the coil instead of onto the corner
    wrong = south.run(BOARD.lattice.position(3, 3), pattern_for_move(BOARD, (3, 3), "NE").coil_xy(BOARD),
                      pattern_for_move(BOARD, (3, 3), "NE").currents, pat.durations)
    assert np.linalg.norm(wrong.final[0] - BOARD.lattice.position(2, 4)) > 1e-3
    with pytest.raises(BadInput, match="robot polarity must be one of 1, -1"):
        pattern_for_move(BOARD, (3, 3), "NE", polarity=0)


def test_params_follow_the_drag_and_the_current():
    # twice the drag: every phase twice as long, the same path (as the drag scaling above)
    from coilbot.actuation import DEFAULT_PARAMS, params_for

    assert params_for(SIM) == DEFAULT_PARAMS
    slow = Simulator(BOARD, drag=2 * DEFAULT_DRAG)
    p2 = params_for(slow)
    assert p2.pull_time == 2 * DEFAULT_PARAMS.pull_time and p2.ramp == DEFAULT_PARAMS.ramp
    assert p2.edge_enter_time == tuple(2 * t for t in DEFAULT_PARAMS.edge_enter_time)
    half = params_for(SIM, current=0.5)
    assert half.current == 0.5 and half.pull_time == 2 * DEFAULT_PARAMS.pull_time
    with pytest.raises(BadInput, match="pattern current must be a number in"):
        params_for(SIM, current=1.5)
    r1 = simulate_pattern(SIM, pattern_for_move(BOARD, (3, 3), "NE"), noise=NO_NOISE)
    r2 = simulate_pattern(Simulator(BOARD, drag=2 * DEFAULT_DRAG, dt=2 * SIM.dt),
                          pattern_for_move(BOARD, (3, 3), "NE", params=p2), noise=NO_NOISE)
    np.testing.assert_allclose(r2.final, r1.final, atol=1e-12)


def test_a_rectangular_board_loses_the_robot_past_each_edge_of_its_own():
    # 2 x 4 coils: the edges lie 2 pitches out in x but 1 pitch in y; a robot ending more than a
    # quarter pitch beyond either is lost (a square rule on the larger side would keep the first,
    # one on the smaller side would lose the second).
    p = 5.04e-3
    sim = Simulator(CoilArray(2, 4))
    ends = [[0.0, 1.3 * p], [2.2 * p, 0.0], [0.0, -1.2 * p], [-2.2 * p, 1.2 * p]]
    r = sim.run(ends, [[0.0, 0.0]], [[0.0]], [0.01])
    np.testing.assert_array_equal(r.lost, [True, False, False, False])
