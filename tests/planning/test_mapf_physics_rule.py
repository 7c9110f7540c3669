"""The physics-derived rule behind the planners' interface, and every planner's plans validated under it."""

import numpy as np
import pytest

from coilbot.actuation.separation import board_separation
from coilbot.errors import BadInput
from coilbot.planning.mapf import (
    MoveRule,
    PhysicsRule,
    Problem,
    board_graph,
    cbs_plan,
    exact_plan,
    prioritized_plan,
    random_problem,
)
from coilbot.planning.mapf.validate import validate_plan


@pytest.fixture(scope="module")
def rule():
    return PhysicsRule.for_board(11, unholdable=False)


def _node(rule, state):
    return rule.graph.node(state)


def test_it_is_a_move_rule_over_the_boards_moves(rule):
    assert isinstance(rule, MoveRule)
    g = rule.graph
    assert g.n_nodes == 265 - 44  # the edge corners left out
    assert rule.reach == pytest.approx(10 + 2 * np.sqrt(2))
    assert PhysicsRule.for_board(11).reach == np.inf  # with them, refused at any distance
    rng = np.random.default_rng(0)
    mv = g.moves
    a, b = rng.integers(0, mv.n_moves, 3000), rng.integers(0, mv.n_moves, 3000)
    many = rule.compatible_many(mv.src[a], mv.dst[a], mv.src[b], mv.dst[b])
    one = [rule.compatible((mv.src[i], mv.dst[i]), (mv.src[j], mv.dst[j])) for i, j in zip(a[:300], b[:300])]
    assert np.array_equal(many[:300], one)
    assert np.array_equal(many, rule.compatible_many(mv.src[b], mv.dst[b], mv.src[a], mv.dst[a]))  # symmetric
    # it agrees with the board's rule it wraps, move for move
    sep = board_separation(11)
    assert np.array_equal(many, sep.compatible(rule.move_numbers(mv.src[a], mv.dst[a]),
                                               rule.move_numbers(mv.src[b], mv.dst[b])))


def test_same_target_swaps_and_distance(rule):
    g = rule.graph
    u, v = _node(rule, 133), _node(rule, 121)  # centre (11, 11) and corner (10, 10)
    assert not rule.compatible((u, v), (v, u))  # swap
    w = g.neighbours(v)[0] if g.neighbours(v)[0] != u else g.neighbours(v)[1]
    assert not rule.compatible((u, v), (w, v))  # same target
    far = _node(rule, 36 + 4)  # centre (3, 9), about 21 mm from (11, 11)
    assert rule.compatible((u, u), (far, far))
    assert not rule.compatible((u, u), (_node(rule, 134), _node(rule, 134)))  # adjacent coil centres


def test_a_graph_that_is_not_the_boards_is_refused():
    from coilbot.planning.mapf import grid_graph

    with pytest.raises(BadInput, match="waypoint graph of a 6x6 board"):
        PhysicsRule(grid_graph(4, 4), 6)  # no physical scale, and cells (r, c) of both parities
    with pytest.raises(BadInput, match="waypoint graph of a 4x4 board"):
        PhysicsRule(board_graph(5), 4)  # waypoints off the 4x4 lattice


def test_edge_corner_robots_are_refused_with_the_reason():
    rule = PhysicsRule.for_board(11)
    rule.check_robots([1], [12])  # one robot may use edge corners
    with pytest.raises(BadInput, match="the start of robot 1, state 12, is a board-edge corner"):
        rule.check_robots([133, 12], [85, 100])


@pytest.mark.parametrize("robots", [2, 3, 4])
def test_every_planner_s_plans_pass_the_validator_under_the_physics_rule(rule, robots):
    rng = np.random.default_rng(robots)
    planners = [cbs_plan, prioritized_plan]
    checked = 0
    for _ in range(6):
        p = random_problem(rule, robots, rng)
        for planner in planners:
            try:
                jp = planner(p, time_limit=5.0)
            except BadInput:
                continue  # a planner may give up (limits); what it returns must be valid
            check = validate_plan(rule, p.starts, p.goals, jp.paths)
            assert check.ok, check.violations[:3]
            assert check.sum_of_costs == jp.sum_of_costs
            checked += 1
    assert checked >= 8


def test_cbs_equals_the_exact_search_under_the_physics_rule():
    # a 5x5 board (edge corners out: 41 waypoints): two robots, both objectives, where a plan exists
    rule = PhysicsRule.for_board(5, unholdable=False)
    rng = np.random.default_rng(4)
    compared = 0
    for _ in range(5):
        p = random_problem(rule, 2, rng)
        for objective in ("sum", "makespan"):
            try:
                ref = exact_plan(p, objective)
            except BadInput:
                continue
            got = cbs_plan(p, objective)
            assert validate_plan(rule, p.starts, p.goals, got.paths).ok
            key = "sum_of_costs" if objective == "sum" else "makespan"
            assert getattr(got, key) == getattr(ref, key)
            compared += 1
    assert compared >= 6


def test_a_problem_the_physics_refuses_at_the_start():
    rule = PhysicsRule.for_board(11, unholdable=False)
    with pytest.raises(BadInput, match="too close at the start"):
        Problem.from_labels(rule, [133, 134], [85, 100])
