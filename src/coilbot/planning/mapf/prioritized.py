"""Prioritized planning with space-time A* (scalable, not optimal).

Robots are planned one at a time in priority order; each takes its fastest
path (space-time A*) among the moves that every higher-priority robot's
plan leaves compatible, parked robots included (a robot on its goal holds
there for ever).  For the first ``wait`` phases the robots not planned yet
are taken to hold on their starts, so nobody plans a pass so close that
they would be trapped there.

When a robot finds no path, it is moved to the front of the order and the
plan is repaired (at most ``restarts`` times): robots are taken again in the
new order, each keeping its previous path while that path is still allowed.
The first order tried is built so that each robot can still reach its goal
once the robots before it have parked (see :func:`_default_order`).
Planning is deterministic in ``seed`` (used only to break distance ties in
the first order).
"""

from __future__ import annotations

import time

import numpy as np

from coilbot.errors import BadInput
from coilbot.planning.mapf import _kernels as K
from coilbot.planning.mapf._lowlevel import Search, warm_up
from coilbot.planning.mapf.problem import InfeasiblePlan, JointPlan, Problem, check_objective, make_plan

#: Default bounds.
RESTARTS = 20
#: Phases for which robots not planned yet are taken to hold on their starts.
WAIT = 8
TIME_LIMIT = 10.0


def _grow(table: np.ndarray, T: int) -> np.ndarray:
    """``table`` (T0 + 1, M) extended to T + 1 rows; new rows repeat the last (for-ever) row."""
    T0 = table.shape[0] - 1
    if T <= T0:
        return table
    out = np.empty((T + 1, table.shape[1]), dtype=table.dtype)
    out[:T0 + 1] = table
    out[T0 + 1:] = table[T0]
    return out


def _plan_in_order(search: Search, order: list[int], previous: dict, wait: int):
    """Paths in ``order``, keeping each previous path that is still allowed.

    Robots not planned yet are taken to hold on their starts for the first
    ``wait`` phases, so that no robot planned before them passes so close
    that they are trapped there.  Returns ``(paths, None, FOUND)`` or
    ``(paths, robot that failed, status)``.
    """
    p = search.problem
    tab = search.table
    start_holds = tab.moves.hold(p.starts)
    W = max(int(wait), 1)
    waiting = np.zeros((W, search.M), dtype=np.int16)  # conflicts of the unplanned robots' holds on their starts
    for r in order:
        for t in range(W):
            K.mark_moves(waiting, t, tab.ids, tab.ptr[start_holds[r]], tab.ptr[start_holds[r] + 1], 1)
    # the last row stands for every time after the last plan ends
    reserved = np.zeros((W + 1, search.M), dtype=np.int16)
    paths: dict[int, np.ndarray] = {}
    for r in order:
        m0 = int(start_holds[r])
        for t in range(W):
            K.mark_moves(waiting, t, tab.ids, tab.ptr[m0], tab.ptr[m0 + 1], -1)
        saved = reserved[:W].copy()
        reserved[:W] += waiting
        if r in previous and K.path_allowed(reserved, previous[r][1], search.park[r]):
            path, moves = previous[r]
        else:
            path, status = search.fastest(r, reserved)
            if path is None:
                return {**previous, **paths}, r, status
            moves = search.moves_of(path)
        reserved[:W] = saved
        paths[r] = (path, moves)
        reserved = _grow(reserved, len(moves) + 1)
        K.mark_path(reserved, moves, search.park[r], tab.ptr, tab.ids, 1)
    return paths, None, K.FOUND


def _default_order(search: Search, seed: int) -> list[int]:
    """An order in which every robot can still reach its goal once those before it have parked.

    Built from the back: the last robot is one whose goal stays reachable
    from its start while all the others hold on their goals; it is removed
    and the rule applied again to the rest.  Among candidates the one with
    the shortest distance goes last (longest distance first overall); when no
    robot qualifies, the shortest remaining goes last anyway.  Deterministic
    in ``seed`` (distance ties).
    """
    p = search.problem
    R = p.n_robots
    tab = search.table
    rng = np.random.default_rng(seed)
    dist = np.array([search.h[r][p.starts[r]] for r in range(R)])
    by_distance = [int(r) for r in np.lexsort((rng.random(R), dist))]  # shortest first
    parked = np.zeros((1, search.M), dtype=np.int16)
    holds = tab.moves.hold(p.goals)
    for r in range(R):
        K.mark_moves(parked, 0, tab.ids, tab.ptr[holds[r]], tab.ptr[holds[r] + 1], 1)
    left = list(by_distance)
    reverse: list[int] = []
    while left:
        pick = left[0]
        for r in left:
            m = int(holds[r])
            K.mark_moves(parked, 0, tab.ids, tab.ptr[m], tab.ptr[m + 1], -1)
            ok = K.bfs_distances(search.move_ptr, search.move_dst, parked[0], int(p.goals[r]))[p.starts[r]] >= 0
            K.mark_moves(parked, 0, tab.ids, tab.ptr[m], tab.ptr[m + 1], 1)
            if ok:
                pick = r
                break
        m = int(holds[pick])
        K.mark_moves(parked, 0, tab.ids, tab.ptr[m], tab.ptr[m + 1], -1)
        left.remove(pick)
        reverse.append(pick)
    return reverse[::-1]


def prioritized_plan(
    problem: Problem,
    objective: str = "sum",
    *,
    order=None,
    restarts: int = RESTARTS,
    wait: int = WAIT,
    time_limit: float = TIME_LIMIT,
    seed: int = 0,
    max_expansions: int = 1_000_000,
) -> JointPlan:
    """A joint plan by prioritized planning (not proved optimal).

    Parameters
    ----------
    problem : Problem
    objective : {"sum", "makespan"}
        Recorded in the result; each robot takes its own fastest path either way.
    order : sequence of int, optional
        First priority order (highest first); default longest distance first.
    restarts : int
        Orders tried after the first fails.
    wait : int
        Phases for which the robots not planned yet are taken to hold on
        their starts while the others plan (so that none is trapped there).
    time_limit : float
        Wall-clock bound, seconds.
    seed : int
        Breaks distance ties in the default order.
    max_expansions : int
        Bound on one single-robot search.

    Raises
    ------
    InfeasiblePlan
        ``reason="limit"`` when no order tried worked.
    """
    check_objective(objective)
    warm_up()
    R = problem.n_robots
    search = Search(problem, int(max_expansions))
    if order is None:
        order = _default_order(search, seed)
    order = [int(r) for r in order]
    if sorted(order) != list(range(R)):
        raise BadInput(f"order must be a permutation of the robots 0..{R - 1}, got {order}")
    started = time.perf_counter()
    failed = []
    paths: dict = {}
    for attempt in range(int(restarts) + 1):
        paths, bad, status = _plan_in_order(search, order, paths, wait)
        if bad is None:
            return make_plan(problem, [paths[r][0] for r in range(R)], "prioritized", False, objective,
                             attempts=attempt + 1, order=order, low_level_calls=search.calls,
                             low_level_expansions=search.expansions, seconds=time.perf_counter() - started)
        failed.append(bad)
        if time.perf_counter() - started > time_limit:
            break
        order = [bad] + [r for r in order if r != bad]
    raise InfeasiblePlan(
        f"prioritized planning found no plan after {len(failed)} priority orders (robots that could not be placed: "
        f"{sorted(set(failed))}); use planner='cbs' for an exhaustive search or move their goals",
        sorted(set(failed)), "limit")
