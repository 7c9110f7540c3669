"""CBS's parts against brute force: MDD layers, mutually incompatible move sets, the heuristic's bound."""

import numpy as np
import pytest

from coilbot.planning.mapf import (
    ClassicRule,
    InfeasiblePlan,
    SeparationRule,
    board_graph,
    conflict_table,
    exact_plan,
    grid_graph,
    random_problem,
)
from coilbot.planning.mapf import _kernels as K
from coilbot.planning.mapf._lowlevel import Search
from coilbot.planning.mapf.cbs import _CBS

RULES = [("board", 3, 2.0), ("board", 4, 3.0), ("board", 4, 4.0), ("grid", 4, 0.0)]


def _rule(kind, n, k):
    if kind == "board":
        return SeparationRule(board_graph(n), k)
    return ClassicRule(grid_graph(n, n, obstacles=[5, 10]))


def _random_constraints(rng, table, n_nodes, horizon):
    kinds = rng.choice([K.NOT_MOVE, K.NOT_AT, K.AVOID_MOVE], size=int(rng.integers(0, 8)))
    rows = []
    for kind in kinds:
        t = int(rng.integers(0, horizon))
        item = int(rng.integers(0, n_nodes)) if kind == K.NOT_AT else int(rng.integers(0, table.moves.n_moves))
        rows.append((int(kind), t, item))
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def _brute_layers(table, forbid, req, start, goal, cost):
    """Nodes at each time on some path that obeys the tables and enters ``goal`` at exactly ``cost``."""
    moves, T = table.moves, forbid.shape[0] - 1
    layers = [set() for _ in range(cost + 1)]

    def walk(path):
        t = len(path) - 1
        if t == cost:
            if path[-1] == goal and (cost == 0 or path[-2] != goal):
                for s, u in enumerate(path):
                    layers[s].add(u)
            return
        u = path[-1]
        for m in range(moves.ptr[u], moves.ptr[u + 1]):
            v = int(moves.dst[m])
            need = req[t + 1] if t + 1 < T else -1
            if forbid[min(t, T), m] == 0 and (need < 0 or v == need):
                walk(path + [v])

    walk([start])
    return layers


@pytest.mark.parametrize(("kind", "n", "k"), RULES)
def test_mdd_layers_equal_brute_force_enumeration(kind, n, k):
    rule = _rule(kind, n, k)
    table, graph = conflict_table(rule), rule.graph
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(40):
        start, goal = (int(x) for x in rng.choice(graph.n_nodes, size=2, replace=False))
        cons = _random_constraints(rng, table, graph.n_nodes, 6)
        T = max(7, int(cons[:, 1].max(initial=0)) + 1)
        forbid, req, after, ok = K.constraint_tables(table.moves.n_moves, cons, T, goal, *table.kernel_arrays)
        h = graph.distances(goal)
        path, status, _ = K.space_time_astar(table.moves.ptr, table.moves.dst, h, start, goal, forbid, req,
                                             np.zeros((0, 0), dtype=np.int16), after, 10**6)
        if status != K.FOUND or len(path) - 1 > 8:
            continue
        cost = len(path) - 1
        layers = K.mdd_layers(table.moves.ptr, table.moves.dst, h, start, goal, forbid, req, cost)
        expected = _brute_layers(table, forbid, req, start, goal, cost)
        assert [set(np.flatnonzero(row).tolist()) for row in layers] == expected
        singles = K.mdd_singletons(layers)
        assert singles.tolist() == [next(iter(s)) if len(s) == 1 else -1 for s in expected]
        assert all(path[t] in expected[t] for t in range(cost + 1))  # the optimal path is in its own MDD
        compared += 1
    assert compared >= 15


@pytest.mark.parametrize(("kind", "n", "k"), RULES + [("board", 5, 6.0)])
def test_mutual_conflict_sets_are_incompatible_pairwise_and_maximal(kind, n, k):
    rule = _rule(kind, n, k)
    table, graph, moves = conflict_table(rule), rule.graph, conflict_table(rule).moves
    rng = np.random.default_rng(3)
    pair = lambda m: (int(moves.src[m]), int(moves.dst[m]))  # noqa: E731
    for _ in range(30):
        seed, other = (int(x) for x in rng.choice(moves.n_moves, size=2))
        start_a, start_b = int(moves.src[seed]), int(rng.integers(0, graph.n_nodes))
        t = int(rng.integers(0, 4))
        dist_a, dist_b = graph.distances(start_a), graph.distances(start_b)
        candidates = np.unique(np.concatenate([[other], rng.choice(moves.n_moves, size=5)])).astype(np.int64)
        xs, ys = K.mutual_conflict_sets(table.ptr, table.ids, moves.src, seed, candidates, dist_a, dist_b, t)
        assert seed in xs
        for x in xs:
            assert 0 <= dist_a[moves.src[x]] <= t
            for y in ys:
                assert not rule.compatible(pair(x), pair(y))
        # Y is every move robot b can make at t that is incompatible with all of X
        expected = [m for m in range(moves.n_moves) if 0 <= dist_b[moves.src[m]] <= t
                    and all(not rule.compatible(pair(x), pair(m)) for x in xs)]
        if any(not rule.compatible(pair(seed), pair(c)) for c in candidates):
            assert ys.tolist() == expected


@pytest.mark.parametrize(("heuristic", "objective"), [("cg", "sum"), ("wdg", "sum"), ("wdg", "makespan")])
def test_root_bound_never_above_the_optimum(heuristic, objective):  # (cg has nothing for makespan)
    # the root has no constraints, so its cost plus heuristic must not exceed the exact optimum
    checked = 0
    for seed in range(30):
        kind, n, k = RULES[seed % len(RULES)]
        problem = random_problem(_rule(kind, n, k), 2 + seed % 2, np.random.default_rng(seed))
        try:
            optimum = exact_plan(problem, objective)
        except InfeasiblePlan:  # an instance with no plan says nothing about the bound
            continue
        value = optimum.sum_of_costs if objective == "sum" else optimum.makespan
        run = _CBS(Search(problem), objective, list(range(problem.n_robots)), 100, np.inf, heuristic=heuristic)
        root = run.root([()] * problem.n_robots)
        run.compute_h(root)
        assert run.key(root)[0] <= value
        checked += root.h > 0
    assert checked >= 1  # some root had a positive heuristic, so the bound was tested
