"""The exact reference: search of the joint state graph (2–3 robots, small boards).

Written for obvious correctness, not speed; every other planner is tested
against it.

* **Makespan**: A* over joint positions (unit cost per phase, heuristic the
  largest hop distance of a robot to its goal, consistent).  A joint move is
  one move (or hold) per robot such that every pair of moves is compatible
  under the rule; the first time all robots stand on their goals is the
  optimal makespan (the goals are pairwise compatible, so they may then hold
  for ever).
* **Sum of costs**: Dijkstra's algorithm (A* with the sum of the robots'
  hop distances to their goals, a consistent heuristic) over states
  ``(positions, done)``.  A robot that is not done pays 1 per phase; a
  robot standing on its goal may declare itself done, after which it holds
  there for ever at no cost (and still constrains the others).  A robot's
  total payment is then the time from which it stays on its goal, and the
  cheapest way to make every robot done is the optimal sum of costs.
"""

from __future__ import annotations

import heapq
import itertools

import numpy as np

from coilbot.planning.mapf.problem import InfeasiblePlan, JointPlan, Problem, check_objective, make_plan

#: Default bound on expanded joint states.
MAX_STATES = 2_000_000


def _joint_moves(steps: list[tuple[int, ...]], positions: tuple[int, ...], frozen: tuple[bool, ...], compatible):
    """Every tuple of next positions reachable in one phase (frozen robots hold).

    ``steps[u]`` lists the nodes one move from ``u``, ``u`` itself first.
    """
    options = [(u,) if frozen[i] else steps[u] for i, u in enumerate(positions)]
    chosen: list[int] = []

    def extend(i: int):
        if i == len(positions):
            yield tuple(chosen)
            return
        for v in options[i]:
            if all(compatible(positions[j], chosen[j], positions[i], v) for j in range(i)):
                chosen.append(v)
                yield from extend(i + 1)
                chosen.pop()

    yield from extend(0)


def _steps(problem: Problem) -> list[tuple[int, ...]]:
    graph = problem.graph
    return [(u, *map(int, graph.neighbours(u))) for u in range(graph.n_nodes)]


def _memo_compatible(rule):
    cache: dict[tuple[int, int, int, int], bool] = {}

    def compatible(u, v, x, y):
        key = (u, v, x, y)
        if key not in cache:
            cache[key] = bool(rule.compatible((u, v), (x, y)))
        return cache[key]

    return compatible


def _trace(parent: dict, state) -> list:
    out = [state]
    while parent[out[-1]] is not None:
        out.append(parent[out[-1]])
    return out[::-1]


def _no_plan(problem: Problem, expanded: int, limit: int, exhausted: bool):
    robots = list(range(problem.n_robots))
    if exhausted:
        raise InfeasiblePlan(
            f"no joint plan exists for robots {robots}: exhaustive search of all {expanded} reachable joint states "
            "never brought every robot to its goal under the rule; move a start or goal, or relax the rule",
            robots, "no_plan")
    raise InfeasiblePlan(
        f"no plan for robots {robots} within the limit of {limit} joint states; raise max_states or use "
        "planner='cbs'", robots, "limit")


def _astar(problem: Problem, roots, successors, h, is_goal, max_states: int, tie_break=lambda s: 0) -> list:
    """A* from ``roots`` (cost 0); ``successors(state)`` yields ``(next_state, step_cost)``.

    ``tie_break(state)`` orders states of equal ``f`` (it never changes which
    cost is found, only which optimal plan and how fast).
    """
    best: dict = {}
    parent: dict = {}
    heap = []
    tie = itertools.count()
    for s in roots:
        best[s], parent[s] = 0, None
        heapq.heappush(heap, (h(s), tie_break(s), next(tie), 0, s))
    closed = set()
    while heap:
        _, _, _, cost, state = heapq.heappop(heap)
        if state in closed:
            continue
        closed.add(state)
        if is_goal(state):
            return _trace(parent, state)
        if len(closed) > max_states:
            _no_plan(problem, len(closed), max_states, False)
        for s2, step in successors(state):
            c2 = cost + step
            if s2 not in closed and c2 < best.get(s2, np.inf):
                best[s2], parent[s2] = c2, state
                heapq.heappush(heap, (c2 + h(s2), tie_break(s2), next(tie), c2, s2))
    _no_plan(problem, len(closed), max_states, True)


def _makespan(problem: Problem, max_states: int) -> list[tuple[int, ...]]:
    compatible = _memo_compatible(problem.rule)
    goals = tuple(map(int, problem.goals))
    dist = [problem.graph.distances(g) for g in goals]
    frozen = (False,) * problem.n_robots

    steps = _steps(problem)

    def successors(positions):
        for nxt in _joint_moves(steps, positions, frozen, compatible):
            yield nxt, 1

    def h(positions):  # each robot needs at least its own distance
        return max(int(dist[i][p]) for i, p in enumerate(positions))

    def total(positions):  # among equal f, robots nearer their goals first
        return sum(int(dist[i][p]) for i, p in enumerate(positions))

    roots = [tuple(map(int, problem.starts))]
    return _astar(problem, roots, successors, h, lambda s: s == goals, max_states, total)


def _sum_of_costs(problem: Problem, max_states: int) -> list[tuple[int, ...]]:
    compatible = _memo_compatible(problem.rule)
    R = problem.n_robots
    goals = tuple(map(int, problem.goals))
    dist = [problem.graph.distances(g) for g in goals]

    def h(state):  # each robot not done needs at least its own distance
        positions, done = state
        return sum(int(dist[i][p]) for i, p in enumerate(positions) if not done[i])

    def with_done_choices(positions, done):
        # robots newly on their goals may (or may not) declare themselves done
        free = [i for i in range(R) if not done[i] and positions[i] == goals[i]]
        for k in range(len(free) + 1):
            for subset in itertools.combinations(free, k):
                yield positions, tuple(d or i in subset for i, d in enumerate(done))

    steps = _steps(problem)

    def successors(state):
        positions, done = state
        step = R - sum(done)  # every robot not yet done pays for this phase
        for nxt in _joint_moves(steps, positions, done, compatible):
            for s2 in with_done_choices(nxt, done):
                yield s2, step

    roots = list(with_done_choices(tuple(map(int, problem.starts)), (False,) * R))
    trace = _astar(problem, roots, successors, h, lambda s: all(s[1]), max_states)
    return [positions for positions, _ in trace]


def exact_plan(problem: Problem, objective: str = "sum", *, max_states: int = MAX_STATES) -> JointPlan:
    """Optimal joint plan by exhaustive search of the joint state graph.

    Parameters
    ----------
    problem : Problem
    objective : {"sum", "makespan"}
    max_states : int
        Bound on expanded joint states.

    Raises
    ------
    InfeasiblePlan
        ``reason="no_plan"`` when the search proved that no plan exists,
        ``"limit"`` when ``max_states`` stopped it.
    """
    check_objective(objective)
    run = _sum_of_costs if objective == "sum" else _makespan
    joint = run(problem, int(max_states))
    paths = np.array(joint, dtype=np.int64).T
    return make_plan(problem, list(paths), "exact", True, objective)
