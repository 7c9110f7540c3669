"""CBS is optimal: equal to the exact joint search on random small instances, both objectives.

Every plan either planner returns also passes the independent validator.
The instance mix: coil boards 4x4 to 6x6 (41 to 85 waypoints) under the
separation rule with k = 2, 3, 4 lattice units and 2-3 robots, or k = 6 (the
default) with 2 robots; and 4-connected grids 4x4 to 6x6 with random
obstacles under the classic rule with 2-3 robots.  (Three robots at k = 6 on
these boards are so crowded that CBS needs thousands of nodes; that regime
is measured in benchmarks/multi_robot.py instead.)
"""

from functools import lru_cache

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilbot.planning.mapf import (
    ClassicRule,
    InfeasiblePlan,
    SeparationRule,
    board_graph,
    cbs_plan,
    exact_plan,
    grid_graph,
    random_problem,
)
from coilbot.planning.mapf.validate import validate_plan

CONFIGS = (
    [("board", n, k, r) for n in (4, 5, 6) for k in (2, 3, 4) for r in (2, 3) if not (n == 6 and r == 3 and k == 2)]
    + [("board", n, 6, 2) for n in (4, 5, 6)]
    + [("grid", n, 0, r) for n in (4, 5, 6) for r in (2, 3)]
)


@lru_cache(maxsize=None)
def _rule(kind: str, n: int, k: float, seed: int):
    if kind == "board":
        return SeparationRule(board_graph(n), k)
    rng = np.random.default_rng(seed)
    blocked = [int(c) for c in np.flatnonzero(rng.random(n * n) < 0.15)]
    return ClassicRule(grid_graph(n, n, obstacles=blocked))


def _value(jp, objective):
    return jp.sum_of_costs if objective == "sum" else jp.makespan


def _checked(problem, jp):
    check = validate_plan(problem.rule, problem.starts, problem.goals, jp.paths)
    assert check.ok, check.violations
    assert check.costs == tuple(jp.costs.tolist())
    return jp


@settings(max_examples=230, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(config=st.sampled_from(CONFIGS), seed=st.integers(0, 2**31 - 1), grid_seed=st.integers(0, 3))
def test_cbs_equals_exact_joint_search(config, seed, grid_seed):
    kind, n, k, robots = config
    rule = _rule(kind, n, k, grid_seed if kind == "grid" else 0)
    try:
        problem = random_problem(rule, robots, np.random.default_rng(seed))
    except InfeasiblePlan:
        return  # a grid whose obstacles cut every start from every goal: nothing to compare
    for objective in ("sum", "makespan"):
        try:
            exact = _checked(problem, exact_plan(problem, objective))
        except InfeasiblePlan as exc:
            assert exc.reason == "no_plan"  # noqa: PT017 - proved: then CBS must not find a plan either
            try:
                cbs_plan(problem, objective, max_nodes=300)
            except InfeasiblePlan:
                continue
            raise AssertionError("CBS returned a plan where the exact search proved none exists") from exc
        cbs = _checked(problem, cbs_plan(problem, objective))
        assert cbs.optimal and exact.optimal
        assert _value(cbs, objective) == _value(exact, objective), (objective, problem.starts, problem.goals)


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(config=st.sampled_from([c for c in CONFIGS if c[0] == "board" and c[1] <= 5]),
       seed=st.integers(0, 2**31 - 1), variant=st.sampled_from([("cg", 1), ("wdg", None), ("none", 2)]))
def test_cbs_variants_equal_exact(config, seed, variant):
    # the other code paths of CBS: merged pairs planned jointly from the first split (merge_after=1),
    # the weighted dependency heuristic, no heuristic
    kind, n, k, robots = config
    heuristic, merge_after = variant
    problem = random_problem(_rule(kind, n, k, 0), robots, np.random.default_rng(seed))
    for objective in ("sum", "makespan"):
        try:
            exact = exact_plan(problem, objective)
        except InfeasiblePlan:
            continue
        cbs = _checked(problem, cbs_plan(problem, objective, heuristic=heuristic, merge_after=merge_after))
        assert _value(cbs, objective) == _value(exact, objective), (variant, objective)
