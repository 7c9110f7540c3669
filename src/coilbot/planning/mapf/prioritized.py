"""Prioritized planning with space-time A* (scalable, not optimal).

Robots are planned one at a time in priority order; each takes its fastest
path (space-time A*) among the moves that every higher-priority robot's
plan leaves compatible, parked robots included (a robot on its goal holds
there for ever).  For the first phase the robots not planned yet are taken
to hold on their starts, so nobody plans a first move that would trap them.

When a robot finds no path, it is moved to the front of the order and the
plan is repaired (at most ``restarts`` times): robots are taken again in the
new order, each keeping its previous path while that path is still allowed.
The first order tried puts robots whose start lies next to another robot's
goal before that robot, then longest distance first.  Planning is
deterministic in ``seed`` (used only to break distance ties in the first
order).
"""

from __future__ import annotations

import time

import numpy as np

from coilbot.errors import BadInput
from coilbot.planning.mapf import _kernels as K
from coilbot.planning.mapf._lowlevel import Search
from coilbot.planning.mapf.problem import InfeasiblePlan, JointPlan, Problem, check_objective, make_plan

#: Default bounds.
RESTARTS = 20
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


def _plan_in_order(search: Search, order: list[int], previous: dict):
    """Paths in ``order``, keeping each previous path that is still allowed.

    Returns ``(paths, None, FOUND)`` or ``(paths so far, robot that failed, status)``.
    """
    p = search.problem
    tab = search.table
    start_holds = tab.moves.hold(p.starts)
    first_phase = np.zeros((1, search.M), dtype=np.int16)  # conflicts of the unplanned robots' first-phase holds
    for r in order:
        K.mark_moves(first_phase, 0, tab.ids, tab.ptr[start_holds[r]], tab.ptr[start_holds[r] + 1], 1)
    # Row 0 is the first phase, the last row every time after the last plan ends.
    reserved = np.zeros((2, search.M), dtype=np.int16)
    paths: dict[int, np.ndarray] = {}
    for r in order:
        m0 = int(start_holds[r])
        K.mark_moves(first_phase, 0, tab.ids, tab.ptr[m0], tab.ptr[m0 + 1], -1)
        saved = reserved[0].copy()
        reserved[0] += first_phase[0]
        if r in previous and K.path_allowed(reserved, previous[r][1], search.park[r]):
            path, moves = previous[r]
        else:
            path, status = search.path(r, reserved, np.full(reserved.shape[0] - 1, -1, dtype=np.int64))
            if path is None:
                return {**previous, **paths}, r, status
            moves = search.moves_of(path)
        reserved[0] = saved
        paths[r] = (path, moves)
        reserved = _grow(reserved, len(moves) + 1)
        K.mark_path(reserved, moves, search.park[r], tab.ptr, tab.ids, 1)
    return paths, None, K.FOUND


def _default_order(search: Search, seed: int) -> list[int]:
    """Robots whose start lies near another's goal go before it; otherwise longest distance first.

    A robot parked on its goal next to another robot's start would trap that
    robot, so the other one is planned (and leaves) first.  Cycles of such
    precedences are broken in distance order.
    """
    p = search.problem
    R = p.n_robots
    tab = search.table
    rng = np.random.default_rng(seed)
    dist = np.array([search.h[r][p.starts[r]] for r in range(R)])
    rank = list(np.lexsort((rng.random(R), -dist)))
    holds_s, holds_g = tab.moves.hold(p.starts), tab.moves.hold(p.goals)
    before = {a: {b for b in range(R) if b != a and tab.incompatible(int(holds_g[a]), int(holds_s[b]))}
              for a in range(R)}  # robots b that must leave before a parks
    order: list[int] = []
    placed: set[int] = set()
    while len(order) < R:
        ready = [r for r in rank if r not in placed and before[r] <= placed]
        r = ready[0] if ready else next(r for r in rank if r not in placed)
        order.append(int(r))
        placed.add(r)
    return order


def prioritized_plan(
    problem: Problem,
    objective: str = "sum",
    *,
    order=None,
    restarts: int = RESTARTS,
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
        paths, bad, status = _plan_in_order(search, order, paths)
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
