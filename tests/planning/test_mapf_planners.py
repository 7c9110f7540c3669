"""Joint planners on hand-checked instances, infeasibility messages, and the validator."""

import numpy as np
import pytest

from coilbot.planning.mapf import (
    ClassicRule,
    InfeasiblePlan,
    Problem,
    SeparationRule,
    board_graph,
    grid_graph,
    plan,
    random_problem,
)
from coilbot.planning.mapf.validate import min_separation, validate_plan

PLANNERS = ("exact", "cbs", "prioritized")


def _valid(problem, jp):
    check = validate_plan(problem.rule, problem.starts, problem.goals, jp.paths)
    assert check.ok, check.violations
    assert check.costs == tuple(jp.costs.tolist())
    assert jp.paths.shape == (problem.n_robots, jp.makespan + 1)
    return check


def _corridor_with_pocket():
    # . . . .      row 0: cells 0..3, a corridor
    # # . # #      row 1: only cell 5, a pocket under cell 1
    return grid_graph(2, 4, obstacles=[(1, 0), (1, 2), (1, 3)])


@pytest.mark.parametrize("planner", ["exact", "cbs"])
def test_swap_in_a_corridor_uses_the_pocket(planner):
    # Hand count: robot 0 ducks into the pocket (0-1-5, wait for robot 1 to pass,
    # 5-1-2-3: cost 5) while robot 1 walks straight through (3-2-1-0: cost 3):
    # sum 8.  Whoever ducks needs 5 phases, so the makespan is 5.
    problem = Problem.from_labels(ClassicRule(_corridor_with_pocket()), [0, 3], [3, 0])
    jp = plan(problem, objective="sum", planner=planner)
    assert jp.sum_of_costs == 8 and jp.optimal
    assert 5 in jp.labels[0].tolist() or 5 in jp.labels[1].tolist()
    _valid(problem, jp)
    jp = plan(problem, objective="makespan", planner=planner)
    assert jp.makespan == 5
    _valid(problem, jp)


def test_swap_in_a_corridor_without_pocket_has_no_plan():
    problem = Problem.from_labels(ClassicRule(grid_graph(1, 4)), [0, 3], [3, 0])
    with pytest.raises(InfeasiblePlan, match="no joint plan exists") as exc:
        plan(problem, planner="exact")
    assert exc.value.reason == "no_plan" and exc.value.robots == (0, 1)
    with pytest.raises(InfeasiblePlan) as exc:
        plan(problem, planner="cbs", max_nodes=200)
    assert exc.value.reason in ("limit", "no_plan")


@pytest.mark.parametrize("planner", PLANNERS)
def test_two_robots_crossing_on_the_board(planner):
    # On a 3x3 board, robot 0 goes (1,1) -> (5,5) and robot 1 (1,5) -> (5,1): each has one
    # shortest path (4 diagonal steps) and both pass the centre (3,3).  With k = 2 a wait of
    # one phase is not enough (distance sqrt 2 at t = 2); two waits are (distances 2, 2, 2.83),
    # and a detour also costs 2: the optimum is 4 + 6 = 10, makespan 6.
    g = board_graph(3)
    node = {tuple(map(int, p)): k for k, p in enumerate(g.positions)}
    problem = Problem.from_nodes(SeparationRule(g, 2), [node[1, 1], node[1, 5]], [node[5, 5], node[5, 1]])
    for objective, expect in (("sum", 10), ("makespan", 6)):
        jp = plan(problem, objective=objective, planner=planner)
        value = jp.sum_of_costs if objective == "sum" else jp.makespan
        if planner == "prioritized":
            assert value >= expect and not jp.optimal
        else:
            assert value == expect and jp.optimal
        _valid(problem, jp)
        assert min_separation(g, jp.paths) >= 2 - 1e-9


@pytest.mark.parametrize("planner", PLANNERS)
def test_known_optimum_around_a_wall(planner):
    # pymapf's README instance: a 3x3 grid with a wall in the middle; each robot needs 4
    # moves and there is a conflict-free pair of shortest paths, so 8 is optimal.
    problem = Problem.from_labels(ClassicRule(grid_graph(3, 3, obstacles=[(1, 1)])), [0, 6], [8, 2])
    jp = plan(problem, planner=planner)
    assert jp.sum_of_costs == 8 and jp.makespan == 4
    _valid(problem, jp)


def test_robot_starting_on_its_goal_must_make_room():
    # Robot 1 sits on its goal in the middle of a corridor with a side cell; robot 0 must pass.
    # Cells: 0 1 2 in a row, 4 under 1.  Robot 0: 0 -> 2, robot 1: 1 -> 1.
    g = grid_graph(2, 3, obstacles=[(1, 0), (1, 2)])
    problem = Problem.from_labels(ClassicRule(g), [0, 1], [2, 1])
    for planner in ("exact", "cbs"):
        jp = plan(problem, planner=planner)
        # robot 1 steps down to 4 while robot 0 follows into 1, then steps back up while
        # robot 0 moves on to 2 (following is no conflict): costs 2 and 2
        assert jp.costs.tolist() == [2, 2]
        _valid(problem, jp)


def test_infeasibility_names_robots_and_reason():
    g = board_graph(4)
    rule = SeparationRule(g, 6)
    with pytest.raises(InfeasiblePlan, match="robots 0 and 1 are too close at the start") as exc:
        Problem.from_labels(rule, [1, 2], [40, 30])
    assert exc.value.reason == "too_close_at_start" and "mm" in str(exc.value)
    with pytest.raises(InfeasiblePlan, match="same goal 41") as exc:
        Problem.from_labels(rule, [1, 41 - 4], [41, 41])
    assert exc.value.reason in ("same_goal", "too_close_at_start")
    with pytest.raises(InfeasiblePlan, match="same goal 41") as exc:
        Problem.from_labels(rule, [1, 5], [41, 41])
    assert exc.value.reason == "same_goal" and exc.value.robots == (0, 1)
    with pytest.raises(InfeasiblePlan, match="goals of robots 0 and 1") as exc:
        Problem.from_labels(rule, [1, 5], [40, 41])
    assert exc.value.reason == "goals_too_close"
    blocked = board_graph(4, obstacles=[41])
    with pytest.raises(InfeasiblePlan, match="goal 41 of robot 1 is an obstacle") as exc:
        Problem.from_labels(SeparationRule(blocked, 6), [1, 5], [36, 41])
    assert exc.value.reason == "goal_blocked" and exc.value.robots == (1,)
    # state 1 (corner (0, 0)) has one neighbour, state 6 (centre of coil (1, 1)); block it
    walled = board_graph(4, obstacles=[6])
    with pytest.raises(InfeasiblePlan, match="goal 1 of robot 0 cannot be reached") as exc:
        Problem.from_labels(SeparationRule(walled, 6), [41], [1])
    assert exc.value.reason == "unreachable"


def test_limit_is_reported_as_such():
    g = board_graph(4)
    problem = random_problem(SeparationRule(g, 6), 3, np.random.default_rng(7))
    with pytest.raises(InfeasiblePlan) as exc:
        plan(problem, planner="exact", max_nodes=3)
    assert exc.value.reason == "limit" and "limit" in str(exc.value)


def test_validator_catches_each_kind_of_violation():
    g = grid_graph(1, 4)
    rule = ClassicRule(g)
    ok = validate_plan(rule, [0, 3], [1, 2], [[0, 1], [3, 2]])
    assert ok.ok and ok.costs == (1, 1)
    cases = {
        "one length": [[0, 1], [3, 2, 2]],
        "not an edge": [[0, 2], [3, 3]],
        "starts on node": [[1, 1], [3, 2]],
        "ends on node": [[0, 0], [3, 2]],
    }
    for what, paths in cases.items():
        assert any(what in v for v in validate_plan(rule, [0, 3], [1, 2], paths).violations), what
    # swap and shared node, and the rule itself
    swap = validate_plan(rule, [1, 2], [2, 1], [[1, 2], [2, 1]]).violations
    assert any("swap" in v for v in swap) and any("refused by the rule" in v for v in swap)
    meet = validate_plan(rule, [0, 2], [1, 2], [[0, 1, 1], [2, 1, 2]]).violations
    assert any("both on node 1" in v for v in meet)
    # obstacles given by label are checked too
    assert any("obstacle 1" in v for v in validate_plan(rule, [0], [2], [[0, 1, 2]], obstacles=[1]).violations)
    # separation: two robots on a 3x3 board passing 2 apart violate k = 3
    b = board_graph(3)
    node = {tuple(map(int, p)): k for k, p in enumerate(b.positions)}
    far = [[node[1, 1], node[1, 1]], [node[1, 5], node[1, 5]]]
    assert validate_plan(SeparationRule(b, 4), [node[1, 1], node[1, 5]], [node[1, 1], node[1, 5]], far).ok
    assert not validate_plan(SeparationRule(b, 4.5), [node[1, 1], node[1, 5]], [node[1, 1], node[1, 5]], far).ok


def test_min_separation_hand_value():
    b = board_graph(3)
    node = {tuple(map(int, p)): k for k, p in enumerate(b.positions)}
    # (1,1) -> (2,2) and (1,5) -> (2,4): ends 2 apart, the closest instant
    assert min_separation(b, [[node[1, 1], node[2, 2]], [node[1, 5], node[2, 4]]]) == pytest.approx(2.0)
