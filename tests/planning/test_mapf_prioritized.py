"""Prioritized planning: SIPP equals space-time A*, and its plans are valid."""

import numpy as np
import pytest

from coilbot.planning.mapf import ClassicRule, SeparationRule, board_graph, grid_graph, prioritized_plan, random_problem
from coilbot.planning.mapf import _kernels as K
from coilbot.planning.mapf import prioritized as P
from coilbot.planning.mapf._lowlevel import Search
from coilbot.planning.mapf.validate import validate_plan


@pytest.mark.parametrize("rule", [SeparationRule(board_graph(8), 4),
                                  ClassicRule(grid_graph(10, 10, obstacles=list(range(40, 47))))])
def test_sipp_equals_space_time_astar_on_reservation_tables(rule):
    # Every single-robot search of prioritized planning, solved both ways: same cost (or both none),
    # and SIPP's path obeys the table.
    rng = np.random.default_rng(5)
    compared = 0
    for _ in range(6):
        problem = random_problem(rule, 8, rng)
        search = Search(problem)
        fast = search.fastest

        def both(robot, forbid, fast=fast, search=search, problem=problem):
            nonlocal compared
            a, _ = fast(robot, forbid)
            b, _ = search.path(robot, forbid, np.full(forbid.shape[0] - 1, -1, dtype=np.int64))
            assert (a is None) == (b is None)
            if a is not None:
                assert len(a) == len(b)
                assert a[0] == problem.starts[robot] and a[-1] == problem.goals[robot]
                assert K.path_allowed(forbid, search.moves_of(a), search.park[robot])
            compared += 1
            return a, K.FOUND if a is not None else K.NO_PATH

        search.fastest = both
        P._plan_in_order(search, P._default_order(search, 0), {}, P.WAIT)
    assert compared >= 40


@pytest.mark.parametrize(("rule", "robots"), [(SeparationRule(board_graph(16), 6), 10),
                                          (ClassicRule(grid_graph(32, 32)), 32),
                                          (SeparationRule(board_graph(11), 6), 8)])
def test_prioritized_plans_are_valid(rule, robots):
    rng = np.random.default_rng(11)
    for _ in range(2):
        problem = random_problem(rule, robots, rng)
        jp = prioritized_plan(problem)
        check = validate_plan(rule, problem.starts, problem.goals, jp.paths)
        assert check.ok, check.violations[:3]
        assert check.costs == tuple(jp.costs.tolist()) and not jp.optimal
        lower = sum(int(rule.graph.distances(int(g))[s]) for s, g in zip(problem.starts, problem.goals))
        assert jp.sum_of_costs >= lower


def test_prioritized_is_deterministic():
    rule = SeparationRule(board_graph(11), 6)
    problem = random_problem(rule, 8, np.random.default_rng(2))
    a, b = prioritized_plan(problem, seed=3), prioritized_plan(problem, seed=3)
    assert np.array_equal(a.paths, b.paths)
