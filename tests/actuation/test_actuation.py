"""Actuation patterns: structure, the 99 % / 0.5 mm bar for interior moves, edges reported."""

import numpy as np
import pytest

from coilbot.actuation.paths import rest_positions, simulate_pattern
from coilbot.actuation.patterns import DEFAULT_PARAMS, batch_patterns, params_for, pattern_for_move
from coilbot.actuation.verify import representative_moves, verify_move
from coilbot.errors import BadInput
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.simulator import NO_NOISE, Simulator

BOARD = CoilArray(5)
SIM = Simulator(BOARD)
INTERIOR = [(s, a) for kind, s, a in representative_moves(5) if kind.startswith("interior")]

#: Boards beyond the paper's coils, with the pattern current each runs at: an 8x12 board of the
#: paper's coils at full current, and two-layer coils (1.6 mm apart, in series), whose stronger
#: field tips the magnet at 1 A and runs at 0.5 A (durations doubled).
OTHER_BOARDS = {"8x12": (CoilArray(8, 12), 1.0), "5x5 two-layer": (CoilArray(5, layers=2), 0.5)}
_OTHER_SIMS: dict = {}


def _other(name):
    arr, current = OTHER_BOARDS[name]
    if name not in _OTHER_SIMS:
        _OTHER_SIMS[name] = Simulator(arr)
    sim = _OTHER_SIMS[name]
    return arr, sim, params_for(sim, current=current)


OTHER_INTERIOR = [(name, s, a) for name, (arr, _) in OTHER_BOARDS.items()
                  for kind, s, a in representative_moves(arr) if kind.startswith("interior")]


def test_centre_to_corner_pattern_structure():
    pat = pattern_for_move(BOARD, (5, 5), "NE")  # centre of coil (3, 3) -> corner (4, 6)
    assert pat.target == (4, 6)
    assert pat.coils == ((3, 3), (2, 3), (2, 4), (3, 4))
    np.testing.assert_array_equal(pat.currents[0], [0, -1, -1, -1])  # pull: own coil off
    np.testing.assert_array_equal(pat.currents[-1], [-1, -1, -1, -1])  # hold: all four repel
    assert np.all(np.diff(-pat.currents[:, 0]) >= 0)  # own coil's repulsion only ramps up
    assert pat.interior and pat.duration == pytest.approx(0.7 + 4 * 0.06 + 0.2)


def test_corner_to_centre_pattern_ends_attracting_the_target():
    pat = pattern_for_move(Lattice(5), (6, 4), "NE")  # corner -> centre of coil (3, 3)
    assert pat.target == (5, 5) and pat.coils[0] == (3, 3)
    assert pat.currents[0, 0] == 0 and np.all(pat.currents[0, 1:] < 0)
    assert pat.currents[-1, 0] == DEFAULT_PARAMS.current


def test_edge_patterns_list_missing_coils_and_off_board_moves_are_refused():
    pat = pattern_for_move(BOARD, (1, 5), "NE")  # onto the top edge: coils of row 0 do not exist
    assert set(pat.missing) == {(0, 3), (0, 4)}
    # own coil (1, 3), the corner's other on-board coil (1, 4), and the mirrors of (0, 3), (0, 4)
    # through row 1, which attract throughout to push the robot north onto the edge corner
    assert pat.coils == ((1, 3), (1, 4), (2, 3), (2, 4))
    k = DEFAULT_PARAMS.edge_current  # edge moves run gently, at 0.3 of full current
    np.testing.assert_allclose(pat.currents[:-1, 2:], DEFAULT_PARAMS.edge_pull * k * DEFAULT_PARAMS.current)
    assert np.all(pat.currents[-1, 2:] == 0)  # the hold needs no push
    np.testing.assert_allclose(pat.currents[-1, :2], -k)
    assert pat.durations[0] == pytest.approx(DEFAULT_PARAMS.edge_pull_time / k)
    back = pattern_for_move(BOARD, (0, 4), "SW")  # edge corner -> centre of coil (1, 2)
    # the target (1, 2) and the mirrors through it of the corner coils beside it, (0, 2) -> (2, 2)
    # and (1, 3) -> (1, 1), repel (slide); then the target attracts, weakly first
    assert back.coils == ((1, 2), (2, 2), (1, 1))
    np.testing.assert_allclose(back.currents[0], -k)
    np.testing.assert_array_equal(back.currents[1:, 0], [*DEFAULT_PARAMS.edge_enter, 1.0])
    assert np.all(back.currents[1:, 1:] == 0)
    with pytest.raises(BadInput):
        pattern_for_move(BOARD, (0, 4), "NE")  # target off the lattice
    with pytest.raises(BadInput):
        pattern_for_move(BOARD, (1, 2), "NE")  # edge midpoint, not a waypoint
    with pytest.raises(BadInput):
        pattern_for_move(BOARD, (5, 5), "N")


def test_a_pattern_keeps_every_coil_slot_with_a_present_mask():
    pat = pattern_for_move(BOARD, (1, 5), "NE")  # corner (0, 6) on the top edge
    # own coil, the corner's other three coils (two in the missing row 0), then the two mirrors
    assert pat.slots == ((1, 3), (0, 3), (0, 4), (1, 4), (2, 3), (2, 4))
    np.testing.assert_array_equal(pat.present, [True, False, False, True, True, True])
    assert pat.coils == ((1, 3), (1, 4), (2, 3), (2, 4)) and pat.missing == ((0, 3), (0, 4)) and not pat.interior
    np.testing.assert_array_equal(pat.currents, pat.slot_currents[:, [0, 3, 4, 5]])
    grid = pat.as_grid(5)  # (P, 5, 5): row i-1, column j-1 for coil (i, j)
    assert grid.shape == (len(pat.durations), 5, 5)
    np.testing.assert_array_equal(grid[:, 0, 2], pat.currents[:, 0])  # coil (1, 3)
    np.testing.assert_array_equal(grid[:, 1, 3], pat.currents[:, 3])  # coil (2, 4)
    # pull: own coil off, (1, 4) repels, both mirrors attract; hold: own and (1, 4) repel, the mirrors rest
    assert np.count_nonzero(grid[0]) == 3 and np.count_nonzero(grid[-1]) == 2
    with pytest.raises(BadInput, match="outside a 1x1 board"):
        pat.as_grid(1)


def test_batch_patterns_pads_and_idles_missing_coils():
    centre = pattern_for_move(BOARD, (5, 5), "STAY")  # one slot: coil (3, 3) attracts
    edge = pattern_for_move(BOARD, (0, 4), "STAY")  # slots (0, 2), (0, 3) missing; (1, 2), (1, 3) repel
    xy, amps = batch_patterns(BOARD, [centre, edge])
    assert xy.shape == (2, 4, 2) and amps.shape == (1, 2, 4)
    np.testing.assert_array_equal(amps[0], [[1, 0, 0, 0], [0, 0, -1, -1]])
    np.testing.assert_array_equal(xy[0, 0], BOARD.coil_xy(3, 3))
    np.testing.assert_array_equal(xy[1, 2:], BOARD.coil_xy([1, 1], [2, 3]))
    with pytest.raises(BadInput, match="same number of phases"):
        batch_patterns(BOARD, [centre, pattern_for_move(BOARD, (5, 5), "NE")])


def test_interior_moves_quick_check():
    for s, a in INTERIOR[::3]:
        rep = verify_move(BOARD, s, a, rollouts=100, sim=SIM, seed=1)
        assert rep.success_rate == 1.0 and rep.worst_lift < 0 and rep.worst_torque_ratio < 1


@pytest.mark.slow
@pytest.mark.parametrize(("start", "action"), INTERIOR)
def test_every_interior_move_meets_the_bar_over_1000_rollouts(start, action):
    rep = verify_move(BOARD, start, action, rollouts=1000, sim=SIM, seed=0)
    assert rep.success_rate >= 0.99
    assert rep.worst_lift < 0  # pressed to the glass throughout
    assert rep.worst_torque_ratio < 1  # never tips
    assert rep.meets_bar


@pytest.mark.parametrize("name", list(OTHER_BOARDS))
def test_interior_moves_quick_check_on_other_boards(name):
    arr, sim, params = _other(name)
    for _, s, a in [m for m in OTHER_INTERIOR if m[0] == name][::3]:
        rep = verify_move(arr, s, a, rollouts=100, sim=sim, seed=1, params=params)
        assert rep.success_rate == 1.0 and rep.worst_lift < 0 and rep.worst_torque_ratio < 1, (s, a)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "start", "action"), OTHER_INTERIOR)
def test_every_interior_move_meets_the_bar_on_other_boards(name, start, action):
    arr, sim, params = _other(name)
    rep = verify_move(arr, start, action, rollouts=1000, sim=sim, seed=0, params=params)
    assert rep.meets_bar, rep.as_dict()


def test_two_layer_coils_tip_the_magnet_at_full_current():
    # Why the two-layer board runs at 0.5 A: at 1 A the field's torque on the magnet in the
    # centre -> corner pull exceeds what the normal force can hold about the rim.
    arr, sim, _ = _other("5x5 two-layer")
    rep = verify_move(arr, (5, 5), "NW", rollouts=100, sim=sim, seed=1)
    assert rep.success_rate == 1.0 and rep.worst_torque_ratio > 1 and not rep.meets_bar


def test_rectangular_edge_patterns_mirror_within_their_own_rows_and_columns():
    arr = CoilArray(8, 12)
    right = pattern_for_move(arr, (7, 23), "NE")  # centre of coil (4, 12) onto the right edge
    assert set(right.missing) == {(3, 13), (4, 13)}
    assert right.coils == ((4, 12), (3, 12), (3, 11), (4, 11))  # mirrors of column 13 through column 12
    bottom = pattern_for_move(arr, (15, 11), "SE")  # centre of coil (8, 6) onto the bottom edge
    assert set(bottom.missing) == {(9, 6), (9, 7)}
    assert bottom.coils == ((8, 6), (8, 7), (7, 6), (7, 7))
    grid = right.as_grid(8, 12)
    assert grid.shape == (len(right.durations), 8, 12)
    np.testing.assert_array_equal(grid[:, 3, 11], right.currents[:, 0])
    with pytest.raises(BadInput, match="outside a 12x8 board"):
        right.as_grid(12, 8)
    with pytest.raises(BadInput, match="leaves the board"):
        pattern_for_move(arr, (16, 24), "SE")


def test_lower_current_keeps_the_path_and_meets_the_gravity_only_torque_bar():
    # Overdamped and frictionless: scaling every current by k and every duration by 1/k
    # retraces the same path, while the torque against gravity alone scales by k.
    gentle = DEFAULT_PARAMS.scaled(0.25)
    full = verify_move(BOARD, (5, 5), "SW", rollouts=100, sim=SIM, seed=2)
    low = verify_move(BOARD, (5, 5), "SW", rollouts=100, sim=SIM, seed=2, params=gentle)
    assert low.median_error == pytest.approx(full.median_error, rel=1e-3, abs=1e-7)
    assert low.worst_gravity_torque_ratio == pytest.approx(0.25 * full.worst_gravity_torque_ratio, rel=0.02)
    assert full.worst_gravity_torque_ratio > 1 > low.worst_gravity_torque_ratio


def test_top_edge_corner_is_not_a_hold():
    # With only the two coils below it, an edge corner's return-flux maximum lies just beyond
    # the board edge: the robot settles ~1 mm north of the corner (reported, not hidden).
    pat = pattern_for_move(BOARD, (0, 4), "STAY")
    r = simulate_pattern(SIM, pat, noise=NO_NOISE)
    d = r.final[0] - BOARD.lattice.position(0, 4)
    assert abs(d[0]) < 1e-6 and 0.5e-3 < d[1] < 1.25e-3


def test_mirror_coils_bring_the_robot_onto_an_edge_corner():
    # Without the mirrored attracting coils about half the robots slide to the corner below.
    import dataclasses

    bare = dataclasses.replace(DEFAULT_PARAMS, edge_pull=0.0)
    with_mirror = verify_move(BOARD, (1, 5), "NE", rollouts=200, sim=SIM, seed=4)
    without = verify_move(BOARD, (1, 5), "NE", rollouts=200, sim=SIM, seed=4, params=bare)
    assert with_mirror.reached_rate >= 0.98 and with_mirror.lost_rate == 0
    assert without.reached_rate < 0.7


def test_rest_positions_are_the_waypoints_inside_and_beyond_the_edge_at_edge_corners():
    lat = BOARD.lattice
    pts = [(5, 5), (6, 6), (0, 4), (4, 0), (0, 0)]
    off = rest_positions(SIM, pts) - lat.position(*np.array(pts).T)
    np.testing.assert_allclose(off[:2], 0, atol=1e-8)  # symmetric holds: exactly on the waypoint
    assert off[2, 1] == pytest.approx(1.09e-3, abs=0.05e-3) and abs(off[2, 0]) < 1e-8  # north of the top edge
    assert off[3, 0] == pytest.approx(-1.09e-3, abs=0.05e-3)  # west of the left edge
    assert off[4, 0] == pytest.approx(-off[4, 1]) and off[4, 1] > 0.4e-3  # out along the board corner's diagonal


def test_edge_corner_to_centre_gets_back_in_from_beyond_the_edge():
    rep = verify_move(BOARD, (0, 4), "SW", rollouts=200, sim=SIM, seed=5)  # starts ~1.09 mm beyond the edge
    assert rep.success_rate >= 0.99 and rep.worst_lift < 0 and rep.worst_torque_ratio < 1


def test_centre_to_edge_corner_is_gentle_and_reaches_the_corner():
    rep = verify_move(BOARD, (1, 1), "NW", rollouts=200, sim=SIM, seed=6)  # onto the board's corner
    assert rep.reached_rate >= 0.99 and rep.worst_lift < 0 and rep.worst_torque_ratio < 1
    assert rep.median_error > 0.5e-3  # it rests beyond the corner, not on it
