"""The separation rule derived from the physics: canonical frames, coil sharing, the shipped table, the rule."""

import numpy as np
import pytest

from coilbot.actuation import pattern_for_move
from coilbot.actuation.separation import (
    D4,
    SUCCESS_RATE,
    BoardMoves,
    board_separation,
    lockstep,
    move_frames,
    ray_summary,
    refusal,
    separation_table,
    simulate_configuration,
)
from coilbot.errors import BadInput
from coilbot.layout import CoilArray
from coilbot.physics.simulator import NO_NOISE, NOMINAL_NOISE, Simulator

BOARD = CoilArray(11)
LAT = BOARD.lattice


@pytest.fixture(scope="module")
def sep():
    return board_separation(11)


def _move(sep, point, action):
    return int(sep.moves.move_id(LAT.waypoint_number(*point) - 1, action))


def _wp(point):
    return LAT.waypoint_number(*point) - 1


def test_the_eight_symmetries_are_the_square_group():
    # each is orthogonal with integer entries, they are distinct, and products stay in the set
    mats = {tuple(g.ravel()) for g in D4}
    assert len(mats) == 8
    for g in D4:
        assert np.array_equal(g @ g.T, np.eye(2, dtype=int))
        for h in D4:
            assert tuple((g @ h).ravel()) in mats


def test_symmetric_moves_have_one_type_and_their_own_frames():
    types = {}
    for a in ("NE", "SE", "SW", "NW"):
        t, frames = move_frames(pattern_for_move(BOARD, (11, 11), a))
        types.setdefault("c->k", set()).add(t)
        assert frames.sum() == 2  # a diagonal move is symmetric under its own mirror only
    assert len(types["c->k"]) == 1
    t_centre, f_centre = move_frames(pattern_for_move(BOARD, (11, 11), "STAY"))
    t_edge_centre, _ = move_frames(pattern_for_move(BOARD, (1, 11), "STAY"))
    assert f_centre.sum() == 8 and t_centre == t_edge_centre  # one coil, whatever lies around it
    # the four edges' centre -> edge corner moves are one type (rotations and mirrors of each other)
    edge = {move_frames(pattern_for_move(BOARD, p, a))[0]
            for p, a in (((1, 11), "NE"), ((1, 11), "NW"), ((11, 1), "SW"), ((21, 11), "SE"), ((11, 21), "NE"))}
    assert len(edge) == 1
    # and differs from the interior move
    assert edge != types["c->k"]


def _clash(a, b) -> bool:
    try:
        lockstep(BOARD, [a, b])
    except BadInput as exc:
        assert "cannot share a phase" in str(exc)  # noqa: PT017 - a helper that classifies, not a test of raising
        return True
    return False


def test_coil_sharing_by_hand(sep):
    # centre -> corner NE from coil (6, 6) drives (6, 6) 0 -> ramp -> repel and (5, 6), (5, 7), (6, 7) repelling
    move = pattern_for_move(BOARD, (11, 11), "NE")
    assert set(move.coils) == {(6, 6), (5, 6), (5, 7), (6, 7)}
    # a robot held at the centre of coil (5, 7) attracts with that coil: clash
    assert _clash(move, pattern_for_move(BOARD, (9, 13), "STAY"))
    # one held at corner (12, 14) repels (6, 7), (6, 8), (7, 7), (7, 8): it shares (6, 7) at -1 A throughout, no clash
    assert not _clash(move, pattern_for_move(BOARD, (12, 14), "STAY"))
    # one held at the centre of coil (6, 8): no coil in common
    assert not _clash(move, pattern_for_move(BOARD, (11, 15), "STAY"))
    # two holds at corners sharing two coils (both repel them): no clash; a centre hold on a corner's coil: clash
    assert not _clash(pattern_for_move(BOARD, (12, 12), "STAY"), pattern_for_move(BOARD, (12, 14), "STAY"))
    assert _clash(pattern_for_move(BOARD, (12, 12), "STAY"), pattern_for_move(BOARD, (11, 11), "STAY"))
    m = _move(sep, (11, 11), "NE")
    for point, expect in (((9, 13), True), ((12, 14), False), ((11, 15), False)):
        assert bool(sep.clash([m], [_move(sep, point, "STAY")])[0]) is expect


def test_the_vectorised_clash_equals_the_board_composition():
    # every pair of moves whose starts are within 4 lattice units on a 4x4 board
    small = CoilArray(4)
    sep = board_separation(4)
    moves = BoardMoves(small)
    valid = [m for m, p in enumerate(moves.patterns) if p is not None]
    pairs = [(a, b) for a in valid for b in valid
             if np.sum((moves.points[a // 5] - moves.points[b // 5]) ** 2) <= 16]
    assert len(pairs) > 2000
    fast = sep.clash([a for a, _ in pairs], [b for _, b in pairs])
    ref = []
    for a, b in pairs:
        try:
            lockstep(small, [moves.patterns[a], moves.patterns[b]])
            ref.append(False)
        except BadInput:
            ref.append(True)
    assert np.array_equal(fast, ref)
    assert 0.1 < np.mean(ref) < 0.9


def test_mirror_images_move_as_mirror_images():
    # The symmetry reduction rests on the physics: a configuration and its mirror image (c -> 22 - c)
    # end as mirror images, noise-free, to rounding.
    sim = Simulator(BOARD)
    a = lockstep(BOARD, [pattern_for_move(BOARD, (11, 11), "NE"), pattern_for_move(BOARD, (11, 17), "STAY")])
    b = lockstep(BOARD, [pattern_for_move(BOARD, (11, 11), "NW"), pattern_for_move(BOARD, (11, 5), "STAY")])
    from coilbot.physics.multi import run_robots

    ra = run_robots(sim, LAT.position(np.array([11, 11]), np.array([11, 17])), *a, noise=NO_NOISE)
    rb = run_robots(sim, LAT.position(np.array([11, 11]), np.array([11, 5])), *b, noise=NO_NOISE)
    np.testing.assert_allclose(rb.final[0] * [-1, 1], ra.final[0], atol=1e-9)
    assert np.linalg.norm(ra.final[0, 0] - LAT.position(11, 11)) > 2e-3  # it did move


def test_a_clashing_configuration_is_not_simulated_and_a_far_one_passes():
    sim = Simulator(BOARD)
    move = pattern_for_move(BOARD, (11, 11), "NE")
    out = simulate_configuration(sim, move, pattern_for_move(BOARD, (9, 13), "STAY"), rollouts=5)
    assert out["clash"] and not out["allowed"]
    far = simulate_configuration(sim, move, pattern_for_move(BOARD, (11, 1), "STAY"), rollouts=40,
                                 noise=NOMINAL_NOISE, rng=np.random.default_rng(0))
    assert far["allowed"] and far["mover_rate"] == 1.0 and far["neighbour_rate"] == 1.0 and far["contacts"] == 0
    # two robots held at adjacent coil centres (5.04 mm) repel each other out of their wells
    close = simulate_configuration(sim, pattern_for_move(BOARD, (11, 11), "STAY"),
                                   pattern_for_move(BOARD, (11, 13), "STAY"), rollouts=20,
                                   noise=NOMINAL_NOISE, rng=np.random.default_rng(0))
    assert not close["allowed"] and close["neighbour_rate"] < 0.5 and close["neighbour_p99"] > 1e-3


# -- the shipped table and the rule on the paper's board ---------------------------------------------


def test_the_shipped_table_is_the_default_physics():
    tab = separation_table()
    assert tab.rollouts == 1000 and tab.radius == 10
    assert len(tab.allowed) == len(tab.index) > 200  # one row per configuration, no duplicates
    assert tab.clash.sum() > 0 and tab.allowed.sum() > 100
    # everything refused lies well inside the simulated radius: farther neighbours are tolerated by the rule
    refused = ~tab.allowed & ~tab.clash
    assert np.hypot(tab.dr, tab.dc)[refused].max() < tab.radius - 3


def test_only_the_board_edge_corners_cannot_be_held(sep):
    pts = sep.moves.points
    edge_corner = (pts[:, 0] % 2 == 0) & ((pts[:, 0] % 22 == 0) | (pts[:, 1] % 22 == 0))
    assert edge_corner.sum() == 44 and np.array_equal(~sep.holdable, edge_corner)
    # beside a robot held at an edge corner nothing is tolerated, at any distance, and an edge corner's own moves
    # are refused with any neighbour
    far_hold, corner = _move(sep, (21, 21), "STAY"), _wp((0, 0))
    assert not sep.tolerates([far_hold], [corner])[0]
    assert not sep.compatible([_move(sep, (0, 12), "SW")], [far_hold])[0]
    # a usable interior move far from everything is tolerated beyond the radius
    assert sep.tolerates([_move(sep, (3, 3), "NE")], [_wp((19, 19))])[0]


def _images(point):
    # the eight images of a lattice point about the board's centre (11, 11)
    rel = np.subtract(point, (11, 11))
    return [tuple(int(v) for v in (11, 11) + g @ rel) for g in D4]


def test_symmetric_cases_are_equal(sep):
    # A move and a neighbour mapped by one symmetry of the board about its centre give one verdict.
    from coilbot.layout import STEPS

    for start, action in (((11, 11), "NE"), ((12, 10), "NE"), ((11, 11), "STAY"), ((12, 12), "STAY"), ((9, 13), "SW")):
        step = np.array(STEPS[action])
        near = [tuple(p) for p in sep.moves.points if 0 < np.sum((p - start) ** 2) <= 100]
        verdicts = []
        for g in D4:
            s2 = tuple(int(v) for v in (11, 11) + g @ np.subtract(start, (11, 11)))
            a2 = next(a for a, d in STEPS.items() if a in ("NE", "SE", "SW", "NW", "STAY") and
                      np.array_equal(d, g @ step))
            ws = [tuple(int(v) for v in (11, 11) + g @ np.subtract(w, (11, 11))) for w in near]
            verdicts.append(sep.tolerates(np.full(len(ws), _move(sep, s2, a2)), [_wp(w) for w in ws]))
        assert all(np.array_equal(v, verdicts[0]) for v in verdicts)
        assert 0 < verdicts[0].sum() < len(near)  # some neighbours refused, some tolerated


def test_hand_checked_entries(sep):
    tab = sep.table
    m = _move(sep, (11, 11), "NE")

    def why(move, point):
        return refusal(tab, int(sep.rows([move], [_wp(point)])[0]))

    # adjacent moves that drive one coil at two currents: refused as a clash, not simulated
    assert why(m, (9, 13)) == "clash" and why(m, (12, 12)) == "clash"
    # two robots held at adjacent coil centres (5.04 mm) and two coils apart (10.08 mm) are pushed out of
    # their wells; three coils apart (15.12 mm) they stay
    hold = _move(sep, (11, 11), "STAY")
    assert why(hold, (11, 13)) == "mover" and why(hold, (11, 15)) == "mover" and why(hold, (11, 17)) == ""
    # centre -> corner NE: a robot held 15.12 mm due east (beside the target) makes it fail; 20.16 mm is enough;
    # the same distance due west (behind the move) is tolerated already
    assert why(m, (11, 17)) == "mover" and why(m, (11, 19)) == "" and why(m, (11, 5)) == ""
    row = int(sep.rows([m], [_wp((11, 17))])[0])
    assert tab.mover_rate[row] < SUCCESS_RATE and tab.neighbour_rate[row] >= SUCCESS_RATE
    rays = {r["direction"]: r["min_mm"] for r in ray_summary(sep, (11, 11), "STAY")}
    assert rays["E"] == pytest.approx(15.12) and rays["NE"] == pytest.approx(4 * np.hypot(1, 1) * 2.52)


@pytest.mark.parametrize("n", [3, 7])
def test_the_shipped_table_covers_boards_it_was_not_derived_on(n):
    # shipped for 4, 5, 6, 8 and 11; the configurations of other sizes are among them (translations and symmetries)
    sep = board_separation(n)
    pts, holdable = sep.moves.points, np.flatnonzero(sep.holdable)
    found = 0
    for m in np.flatnonzero(sep.usable):
        d2 = np.sum((pts[holdable] - pts[sep.moves.waypoint(m)]) ** 2, axis=1)
        near = holdable[(d2 > 0) & (d2 <= sep.table.radius ** 2)]
        rows = sep.rows(np.full(len(near), m), near)  # raises when a configuration is missing
        found += int(np.sum(rows >= 0))
    assert found > 0
