"""Graphs and move rules of joint planning: counts, numbering, geometry, the conflict table."""

import itertools

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.layout import Lattice
from coilbot.planning.mapf import ClassicRule, SeparationRule, board_graph, conflict_table, grid_graph
from coilbot.planning.mapf.rules import min_swept_distance


def test_board_graph_matches_the_paper_numbering():
    g = board_graph(11)
    assert g.n_nodes == 265
    # 121 centres with 4 diagonal neighbours each, every edge stored both ways
    assert len(g.indices) == 2 * 121 * 4
    assert g.unit_m == pytest.approx(2.52e-3)
    lat = Lattice(11)
    # row 11 holds states 128..138, centres at c = 1, 3, ..., 21: state 133 is the board's centre coil (6, 6)
    k = g.node(133)
    assert tuple(g.positions[k]) == (11.0, 11.0) == tuple(map(float, lat.waypoint_point(133)))
    nbrs = sorted(int(g.labels[v]) for v in g.neighbours(k))
    assert nbrs == sorted(lat.waypoint_number(11 + dr, 11 + dc) for dr, dc in itertools.product((-1, 1), repeat=2))
    # state 1 (corner (0, 0)) has one neighbour, the centre of coil (1, 1) = state 13
    assert [int(g.labels[v]) for v in g.neighbours(g.node(1))] == [13]


def test_obstacles_are_removed_nodes():
    g = board_graph(4, obstacles=[6])
    assert g.n_nodes == 40 and 6 not in g.labels.tolist()
    with pytest.raises(BadInput, match="obstacle"):
        g.node(6)
    with pytest.raises(BadInput, match="1..41"):
        board_graph(4, obstacles=[42])
    grid = grid_graph(3, 4, obstacles=[(1, 1), 7])
    assert grid.n_nodes == 10 and 5 not in grid.labels.tolist() and 7 not in grid.labels.tolist()
    # cell 6 = (1, 2): neighbours (0, 2) = 2, (2, 2) = 10; (1, 1) and (1, 3) are blocked
    assert sorted(int(grid.labels[v]) for v in grid.neighbours(grid.node(6))) == [2, 10]


def test_moves_numbering_holds_first():
    g = grid_graph(2, 2)
    mv = g.moves
    assert mv.n_moves == 4 + 8
    for u in range(4):
        assert mv.src[mv.hold(u)] == mv.dst[mv.hold(u)] == u
        assert mv.find(u, u) == mv.hold(u)
    assert mv.find(0, 3) == -1  # diagonal cells are not adjacent on a 4-connected grid
    assert mv.dst[mv.find(0, 1)] == 1


def test_min_swept_distance_matches_dense_sampling():
    rng = np.random.default_rng(3)
    pa0, pa1, pb0, pb1 = (rng.integers(-4, 5, size=(200, 2)).astype(float) for _ in range(4))
    s = np.linspace(0, 1, 20001)[:, None, None]
    sampled = np.linalg.norm((pa0 + s * (pa1 - pa0)) - (pb0 + s * (pb1 - pb0)), axis=-1).min(axis=0)
    exact = min_swept_distance(pa0, pa1, pb0, pb1)
    assert np.all(exact <= sampled + 1e-12)
    assert np.allclose(exact, sampled, atol=1e-3)


def test_separation_rule_hand_cases():
    g = board_graph(5)  # 11 x 11 lattice
    node = {tuple(map(int, p)): k for k, p in enumerate(g.positions)}
    rule = SeparationRule(g, 4)
    a, b = node[1, 1], node[1, 5]  # 4 apart on a row
    assert rule.compatible((a, a), (b, b))  # exactly k apart is allowed
    assert not SeparationRule(g, 4.01).compatible((a, a), (b, b))
    # both step diagonally towards each other: end 2 apart
    assert not rule.compatible((a, node[2, 2]), (b, node[2, 4]))
    # same direction, side by side, keeps the distance 4 throughout
    assert rule.compatible((a, node[2, 2]), (b, node[2, 6]))
    # two robots crossing diagonals of one coil meet at its centre (distance 0) mid-phase
    c1, c2, c3, c4 = node[0, 0], node[1, 1], node[0, 2], node[2, 2]
    assert not SeparationRule(g, 0.5).compatible((c1, c2), (c3, node[1, 1]))
    # a swap is refused even with k = 0; so is a shared target
    assert not SeparationRule(g, 0).compatible((c1, c2), (c2, c1))
    assert not SeparationRule(g, 0).compatible((c1, c2), (c4, c2))
    # mid-phase only: ends and starts 2 apart, the robots pass within 0 of each other
    p, q = node[4, 4], node[5, 5]
    assert not SeparationRule(g, 1).compatible((p, q), (q, p))


def test_classic_rule_is_vertex_and_swap_only():
    g = grid_graph(1, 3)
    rule = ClassicRule(g)
    assert not rule.compatible((0, 1), (2, 1))  # same target
    assert not rule.compatible((0, 1), (1, 0))  # swap
    assert rule.compatible((0, 1), (1, 2))  # following is allowed
    assert rule.compatible((0, 0), (2, 2))


@pytest.mark.parametrize("rule", [SeparationRule(board_graph(3), 3), SeparationRule(board_graph(3), 0),
                                  ClassicRule(grid_graph(3, 3, obstacles=[4]))])
def test_conflict_table_equals_brute_force(rule):
    g = rule.graph
    mv = g.moves
    tab = conflict_table(rule)
    assert conflict_table(rule) is tab  # cached on the rule
    for a in range(mv.n_moves):
        expect = [b for b in range(mv.n_moves)
                  if not rule.compatible((mv.src[a], mv.dst[a]), (mv.src[b], mv.dst[b]))]
        assert tab.conflicts(a).tolist() == expect
    # the vectorised form agrees with the scalar one everywhere
    a, b = (x.ravel() for x in np.meshgrid(np.arange(mv.n_moves), np.arange(mv.n_moves)))
    vec = rule.compatible_many(mv.src[a], mv.dst[a], mv.src[b], mv.dst[b])
    assert vec.tolist() == [rule.compatible((mv.src[p], mv.dst[p]), (mv.src[q], mv.dst[q])) for p, q in zip(a, b)]
    # arrival sets: moves refused with every move into the node
    for v in range(g.n_nodes):
        into = [m for m in range(mv.n_moves) if mv.dst[m] == v]
        expect = [b for b in range(mv.n_moves) if all(tab.incompatible(m, b) for m in into)]
        assert tab.arrival_ids[tab.arrival_ptr[v]:tab.arrival_ptr[v + 1]].tolist() == expect


def test_rule_without_hints_builds_the_same_table():
    g = board_graph(3)
    fast = SeparationRule(g, 3)

    class Plain:  # only the interface: graph and compatible
        graph = g

        def compatible(self, a, b):
            return fast.compatible(a, b)

    a, b = conflict_table(fast), conflict_table(Plain())
    assert np.array_equal(a.ptr, b.ptr) and np.array_equal(a.ids, b.ids)


def test_bad_rules_and_separations_are_refused():
    with pytest.raises(BadInput, match="separation"):
        SeparationRule(board_graph(2), -1)
    with pytest.raises(BadInput, match="compatible"):
        conflict_table(object())
