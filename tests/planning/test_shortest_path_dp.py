"""The paper's backward-recursion planner against hand paths and Dijkstra."""

import math

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import shortest_path as cs_shortest_path

from coilbot.errors import BadInput
from coilbot.layout import STEPS, WAYPOINT_ACTIONS, Lattice
from coilbot.planning.shortest_path import backward_recursion, dijkstra, shortest_path, waypoint_graph


def assert_legal(n, res, start, goal, obstacles=()):
    lat = Lattice(n)
    assert res.path[0] == start and res.path[-1] == goal
    assert len(res.actions) == res.moves == len(res.path) - 1
    for a, b, act in zip(res.path[:-1], res.path[1:], res.actions):
        r, c = lat.waypoint_point(a)
        assert lat.step(r, c, act) == lat.waypoint_point(b)
        assert b not in obstacles
    assert len(set(res.path)) == len(res.path)  # no loops


def test_paper_example_138_to_85_takes_14_moves():
    # 138 = (11, 21), 85 = (7, 7): dr = -4, dc = -14, so 9 NW and 5 SW moves.
    res = shortest_path(11, 138, 85, cost="steps")
    assert_legal(11, res, 138, 85)
    assert res.moves == 14 and res.cost == 14.0 and res.first_stage == 14
    assert sorted(res.actions) == ["NW"] * 9 + ["SW"] * 5
    d = shortest_path(11, 138, 85, cost="distance")
    assert_legal(11, d, 138, 85)
    assert d.moves == 14
    assert d.cost == pytest.approx(dijkstra(waypoint_graph(11, 85, cost="distance"), 138)[0], rel=1e-12)


def test_distance_cost_by_hand():
    # 1x1 board: corners 1 (0,0), 2 (0,2), 4 (2,0), 5 (2,2), centre 3 (1,1).
    # 1 -> 3 -> 5: the predicted states are 3 (distance sqrt 2 from 5) and 5 (0).
    res = shortest_path(1, 1, 5, cost="distance")
    assert res.path == (1, 3, 5) and res.actions == ("SE", "SE")
    assert res.cost == pytest.approx(math.sqrt(2))
    # the move into the goal costs 0: a zero-weight edge, which Dijkstra must keep
    assert dijkstra(waypoint_graph(1, 5, cost="distance"), 3) == (0.0, (3, 5))
    assert dijkstra(waypoint_graph(1, 5, cost="distance"), 1) == (pytest.approx(math.sqrt(2)), (1, 3, 5))
    # 4x4, start (7, 7) to goal (1, 1): six NW moves, predicted states at
    # distances 5, 4, ..., 0 diagonals: cost 15 sqrt 2.
    lat = Lattice(4)
    res = shortest_path(4, lat.waypoint_number(7, 7), lat.waypoint_number(1, 1), cost="distance")
    assert res.actions == ("NW",) * 6
    assert res.cost == pytest.approx(15 * math.sqrt(2))
    # a start equal to the goal is a path of no moves
    zero = shortest_path(4, 6, 6)
    assert zero.path == (6,) and zero.moves == 0 and zero.cost == 0.0


def test_obstacles_force_a_detour():
    lat = Lattice(11)
    # Block the whole column c = 14 except its bottom corner (22, 14):
    # the robot must go round below it.
    wall = [lat.waypoint_number(r, 14) for r in range(0, 21, 2)]
    res = shortest_path(11, 138, 85, cost="steps", obstacles=wall)
    assert_legal(11, res, 138, 85, wall)
    assert (22, 14) in res.points
    # from row 11 down to row 22 and back up to row 7: 11 + 15 = 26 row changes
    # while c falls by 14: 26 moves.
    assert res.moves == 26
    assert res.cost == dijkstra(waypoint_graph(11, 85, cost="steps", obstacles=wall), 138)[0]


def test_no_path_reasons():
    with pytest.raises(BadInput, match="goal 13 is enclosed"):
        shortest_path(11, 138, 13, obstacles=[1, 2, 24, 25])
    with pytest.raises(BadInput, match="start 138 is enclosed"):
        shortest_path(11, 138, 13, obstacles=[126, 127, 149, 150])
    lat = Lattice(11)
    wall = [lat.waypoint_number(r, 4) for r in range(0, 23, 2)]
    with pytest.raises(BadInput, match="obstacles separate start 138"):
        shortest_path(11, 138, 13, obstacles=wall)
    with pytest.raises(BadInput, match="start 138 is an obstacle"):
        shortest_path(11, 138, 13, obstacles=[138])
    with pytest.raises(BadInput, match="goal 13 is also an obstacle"):
        shortest_path(11, 138, 13, obstacles=[13])
    with pytest.raises(BadInput, match="1..265"):
        shortest_path(11, 0, 13)
    with pytest.raises(BadInput, match="1..41"):
        shortest_path(4, 1, 42)
    with pytest.raises(BadInput, match="integer"):
        shortest_path(4, 1.5, 6)
    with pytest.raises(BadInput, match="cost"):
        shortest_path(4, 1, 6, cost="time")


def test_recursion_matches_all_pairs_unit_costs():
    # Independent reference: scipy's all-pairs BFS on the unweighted graph.
    n = 4
    lat = Lattice(n)
    g = waypoint_graph(n, 20, cost="steps", obstacles=[8, 21])
    W = lat.n_waypoints
    rows, cols = np.nonzero(g.successor >= 0)
    tgt = g.successor[rows, cols]
    keep = tgt != rows
    A = sp.csr_array((np.ones(keep.sum()), (rows[keep], tgt[keep])), shape=(W, W))
    D = cs_shortest_path(A, unweighted=True, directed=True)
    V, Q, stages = backward_recursion(g)
    np.testing.assert_array_equal(V, D[:, 19])
    assert stages == int(np.max(V[np.isfinite(V)]))


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 6),
    data=st.data(),
    cost=st.sampled_from(["steps", "distance"]),
)
def test_random_boards_match_dijkstra(n, data, cost):
    W = Lattice(n).n_waypoints
    start = data.draw(st.integers(1, W), label="start")
    goal = data.draw(st.integers(1, W), label="goal")
    others = [k for k in range(1, W + 1) if k not in (start, goal)]
    some = st.lists(st.sampled_from(others), unique=True, max_size=len(others)) if others else st.just([])
    obstacles = data.draw(some, label="obstacles")
    graph = waypoint_graph(n, goal, cost=cost, obstacles=obstacles)
    ref_cost, ref_path = dijkstra(graph, start)
    if not math.isfinite(ref_cost):
        with pytest.raises(BadInput, match="no path"):
            shortest_path(n, start, goal, cost=cost, obstacles=obstacles)
        return
    res = shortest_path(n, start, goal, cost=cost, obstacles=obstacles)
    assert_legal(n, res, start, goal, obstacles)
    assert res.cost == pytest.approx(ref_cost, rel=1e-12, abs=1e-12)
    assert "STAY" not in res.actions
    # the running costs along the path add up to the reported cost
    lat = Lattice(n)
    g = lat.waypoint_point(goal)
    if cost == "distance":
        total = sum(math.dist(lat.waypoint_point(b), g) for b in res.path[1:])
    else:
        total = float(res.moves)
    assert res.cost == pytest.approx(total, rel=1e-12, abs=1e-12)
    # the paper's stopping stage is the fewest moves; the fixed point is never earlier
    fewest = len(dijkstra(waypoint_graph(n, goal, cost="steps", obstacles=obstacles), start)[1]) - 1
    assert res.first_stage == fewest <= res.moves


def test_graph_tables_by_hand():
    g = waypoint_graph(1, 3, cost="distance")
    # state 1 (0,0): NE, SW, NW leave the board; SE reaches 3 (index 2); STAY stays
    np.testing.assert_array_equal(g.successor[0], [-1, 2, -1, -1, 0])
    assert g.running_cost[0, WAYPOINT_ACTIONS.index("SE")] == 0.0
    assert g.running_cost[0, WAYPOINT_ACTIONS.index("STAY")] == pytest.approx(math.sqrt(2))
    assert np.isinf(g.running_cost[0, WAYPOINT_ACTIONS.index("NE")])
    assert set(STEPS) >= set(WAYPOINT_ACTIONS)
