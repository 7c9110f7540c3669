"""The move rule derived from the physics, for planners on a coil board's waypoint graph.

:class:`PhysicsRule` answers ``compatible(move_a, move_b)`` from the
separation table of :mod:`coilbot.actuation.separation`: two moves may share
a phase when their coil patterns drive no coil with different currents and
simulated rollouts showed that neither disturbs the other robot beyond
0.5 mm.  The table is per move type and neighbour offset, not one distance;
:class:`~coilbot.planning.mapf.rules.SeparationRule` keeps a fixed distance
for tests and studies.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from coilbot.actuation.separation import (
    BoardSeparation,
    SeparationTable,
    board_separation,
)
from coilbot.errors import BadInput
from coilbot.layout import PITCH, STEPS, WAYPOINT_ACTIONS, Lattice
from coilbot.planning.mapf.graph import Graph, board_graph
from coilbot.planning.mapf.rules import _check_move

# action index of a lattice step (dr, dc), both in -1..1, at [(dr + 1) * 3 + dc + 1]; -1: not a waypoint move
_ACTION_OF_STEP = np.full(9, -1, dtype=np.int64)
for _k, _a in enumerate(WAYPOINT_ACTIONS):
    _ACTION_OF_STEP[(STEPS[_a][0] + 1) * 3 + STEPS[_a][1] + 1] = _k


@dataclass(frozen=True, eq=False)
class PhysicsRule:
    """Two moves may share a phase when the physics says so (see the module docstring).

    Parameters
    ----------
    graph : Graph
        The waypoint graph of an ``n``×``n`` board (:func:`~coilbot.planning.mapf.graph.board_graph`,
        obstacles allowed), at the paper's pitch.
    n : int
        Coils per side.
    table : SeparationTable, optional
        Default: the shipped table of the default physics.
    """

    graph: Graph
    n: int
    table: SeparationTable | None = None

    def __post_init__(self) -> None:
        lat = Lattice(self.n)
        pos = self.graph.positions
        on = (pos >= 0) & (pos < lat.size) & (pos == np.round(pos))
        if not np.all(on) or np.any((pos[:, 0] - pos[:, 1]) % 2 != 0) or abs(self.graph.unit_m - PITCH / 2) > 1e-12:
            raise BadInput(f"the physics rule needs the waypoint graph of a {self.n}x{self.n} board at the "
                           f"{PITCH * 1e3} mm pitch (board_graph({self.n})), got {self.graph.name}")

    @classmethod
    def for_board(cls, n: int, obstacles=(), table: SeparationTable | None = None, *,
                  unholdable: bool = True) -> "PhysicsRule":
        """The rule on the waypoint graph of an ``n``×``n`` board with obstacles.

        ``unholdable=False`` also removes the waypoints no robot can be held at
        beside another (the board-edge corners): the rule refuses them anyway
        whenever two robots are on the board, and without them it has a finite
        :attr:`reach`, which makes the planners' conflict table smaller.
        """
        if not unholdable:
            sep = board_separation(n, table)
            obstacles = sorted({int(o) for o in obstacles} | {int(k) + 1 for k in np.flatnonzero(~sep.holdable)})
        return cls(board_graph(n, obstacles), n, table)

    def check_robots(self, starts, goals) -> None:
        """Refuse, with the reason, several robots of which one starts or ends where it cannot be held.

        Parameters
        ----------
        starts, goals : sequence of int
            Paper state numbers.
        """
        if len(starts) < 2:
            return
        hold = self.separation.holdable
        for what, states in (("start", starts), ("goal", goals)):
            for i, s in enumerate(states):
                if 1 <= int(s) <= len(hold) and not hold[int(s) - 1]:
                    raise BadInput(
                        f"the {what} of robot {i}, state {s}, is a board-edge corner: a robot there settles about "
                        "1.1 mm beyond the edge and cannot be held within 0.5 mm, so the physics rule keeps several "
                        "robots off the edge corners (one robot alone may use them); choose another state, or plan "
                        "under a fixed separation (--separation K)")

    @cached_property
    def separation(self) -> BoardSeparation:
        """The board's vectorised rule."""
        return board_separation(self.n, self.table)

    @cached_property
    def _waypoint(self) -> np.ndarray:
        # node id -> 0-based waypoint index of the board
        lat = Lattice(self.n)
        return np.array([lat.waypoint_number(int(r), int(c)) - 1 for r, c in self.graph.positions], dtype=np.int64)

    @property
    def reach(self) -> float:
        """Start nodes farther apart than this are always compatible, lattice units.

        Infinite when the graph keeps waypoints that cannot be held beside
        another robot (refused at any distance).
        """
        if not np.all(self.separation.holdable[self._waypoint]):
            return float("inf")
        return float(self.separation.table.radius) + 2 * np.sqrt(2.0)

    def move_numbers(self, src, dst) -> np.ndarray:
        """The board's move numbers (:class:`~coilbot.actuation.separation.BoardMoves`) of graph moves."""
        src = np.asarray(src, dtype=np.int64)
        dst = np.asarray(dst, dtype=np.int64)
        step = np.rint(self.graph.positions[dst] - self.graph.positions[src]).astype(np.int64)
        inside = np.all(np.abs(step) <= 1, axis=-1)
        action = np.where(inside, _ACTION_OF_STEP[(np.clip(step[..., 0], -1, 1) + 1) * 3
                                                  + np.clip(step[..., 1], -1, 1) + 1], -1)
        if np.any(action < 0):
            raise BadInput("a move must be a hold or one diagonal step of the waypoint graph")
        return self.separation.moves.move_id(self._waypoint[src], action)

    def compatible(self, move_a, move_b) -> bool:
        """Whether two robots may make these moves (pairs of node ids) in the same phase."""
        (u, v), (x, y) = _check_move(self.graph, move_a, "move_a"), _check_move(self.graph, move_b, "move_b")
        return bool(self.compatible_many([u], [v], [x], [y])[0])

    def compatible_many(self, a_src, a_dst, b_src, b_dst) -> np.ndarray:
        """:meth:`compatible` elementwise over arrays of node ids, shape (n,) -> (n,) bool."""
        a = self.move_numbers(np.reshape(a_src, -1), np.reshape(a_dst, -1))
        b = self.move_numbers(np.reshape(b_src, -1), np.reshape(b_dst, -1))
        return self.separation.compatible(a, b)
