"""Single-robot search under constraints, shared by CBS and prioritized planning."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coilbot.planning.mapf import _kernels as K
from coilbot.planning.mapf.problem import Problem
from coilbot.planning.mapf.rules import ConflictTable, conflict_table

_NO_CAT = np.zeros((0, 0), dtype=np.int16)


@dataclass(eq=False)
class Search:
    """Arrays of one problem that every single-robot search reads.

    Attributes
    ----------
    problem : Problem
    table : ConflictTable
        The rule's incompatible move pairs.
    h : list of ndarray
        Hop distance of every node to each robot's goal.
    park : ndarray of int64, shape (R,)
        Each robot's hold on its goal (the move it makes for ever once there).
    max_expansions : int
        Bound on expansions of one single-robot search.
    """

    problem: Problem
    max_expansions: int = 1_000_000
    table: ConflictTable = field(init=False)
    h: list = field(init=False)
    park: np.ndarray = field(init=False)
    expansions: int = 0
    calls: int = 0

    def __post_init__(self) -> None:
        self.table = conflict_table(self.problem.rule)
        graph = self.problem.graph
        self.h = [graph.distances(int(g)) for g in self.problem.goals]
        self.from_start = [graph.distances(int(u)) for u in self.problem.starts]
        self.park = np.asarray(self.table.moves.hold(self.problem.goals), dtype=np.int64)
        moves = self.table.moves
        self.move_ptr, self.move_dst = moves.ptr, moves.dst
        self.M = moves.n_moves

    def path(self, robot: int, forbid: np.ndarray, req: np.ndarray, cat: np.ndarray | None = None,
             finish_after: int = 0):
        """Fastest path of ``robot`` under a forbidden-move table; ``None`` when there is none.

        Returns
        -------
        path : ndarray of int64 or None
            Node ids from the start to the arrival on the goal.
        status : int
            ``_kernels.FOUND``, ``NO_PATH`` or ``LIMIT``.
        """
        p = self.problem
        path, status, n = K.space_time_astar(
            self.move_ptr, self.move_dst, self.h[robot], int(p.starts[robot]), int(p.goals[robot]),
            forbid, req, _NO_CAT if cat is None else cat, int(finish_after), self.max_expansions,
        )
        self.expansions += n
        self.calls += 1
        return (path if status == K.FOUND else None), status

    def fastest(self, robot: int, forbid: np.ndarray):
        """Like :meth:`path` without required nodes or tie-breaks, by safe-interval planning (SIPP)."""
        p = self.problem
        path, status, n = K.sipp(self.move_ptr, self.move_dst, self.h[robot], int(p.starts[robot]),
                                 int(p.goals[robot]), forbid, self.max_expansions)
        self.expansions += n
        self.calls += 1
        return (path if status == K.FOUND else None), status

    def moves_of(self, path: np.ndarray) -> np.ndarray:
        """Move ids along a path."""
        return K.path_moves(self.move_ptr, self.move_dst, path)


_WARM = False


def warm_up() -> None:
    """Compile (or load from numba's disk cache) every planner kernel once per process.

    Planners call this before starting their clocks, so a time limit never
    counts compilation.
    """
    global _WARM
    if _WARM:
        return
    _WARM = True
    from coilbot.planning.mapf.cbs import cbs_plan
    from coilbot.planning.mapf.graph import grid_graph
    from coilbot.planning.mapf.prioritized import prioritized_plan
    from coilbot.planning.mapf.rules import ClassicRule

    # two robots swapping ends of a corridor with one side pocket: splits, a merged pair, SIPP
    problem = Problem.from_labels(ClassicRule(grid_graph(2, 4, obstacles=[4, 6, 7])), [0, 3], [3, 0])
    for objective in ("sum", "makespan"):
        cbs_plan(problem, objective, merge_after=1, time_limit=np.inf)
        cbs_plan(problem, objective, heuristic="wdg", merge_after=None, time_limit=np.inf)
    prioritized_plan(problem, time_limit=np.inf)
