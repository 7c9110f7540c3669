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
