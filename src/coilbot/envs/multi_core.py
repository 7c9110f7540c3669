"""Joint dynamics of several robots on the waypoint graph: one phase of moves, checked by the rule.

Everything the multi-robot environments (:mod:`coilbot.envs.multi`), the
independent tabular learners (:mod:`coilbot.tabular.multi`) and the
benchmark share about how a phase plays out lives here, as arrays and pure
functions:

* :class:`JointBoard` holds the waypoint graph, the move rule, the table
  ``target[u, a]`` of where action ``a`` takes a robot on node ``u``
  (:data:`OFF` when it would leave the board; ``u`` itself when the target
  is an obstacle: the robot cannot enter it and holds) and the move id of
  each ``(u, a)`` in the rule's :class:`~coilbot.planning.mapf.rules.ConflictTable`;
* :func:`resolve_phase` decides which proposed moves are made, under one
  of the :data:`CONFLICT_MODES`;
* :func:`phase_rewards` scores the phase for every agent.

**Conflict modes.**  Whether two moves may share a phase is the rule's
``compatible`` (through its cached conflict table), the one function the
planners and the validator call too.

``"hold"`` (refused and held, the default)
    Every robot whose proposed move the rule refuses against another
    robot's move holds instead; repeated until the phase is compatible (a
    robot that holds is never refused).  Each refused robot receives
    ``conflict_reward``.
``"penalise"``
    The moves are made even when the rule refuses them, except that two
    robots never end on one node or swap nodes (those moves are refused and
    held as above).  Every robot in a pair of made moves that the rule
    refuses receives ``conflict_reward``; such pairs are counted as
    separation violations.
``"end"``
    As ``"hold"``, and the episode ends (terminated) in a phase where any
    move was refused.

A move off the board (``off_board="lose"``, the default, as the single-robot
waypoint MDP) loses the robot: the episode ends, that robot's agent receives
``edge_reward``.  With ``off_board="hold"`` such a move is a hold: no coil
can drive a robot off the board (the actuation layer has no pattern for
it), so the robot stays where it is.  The episode succeeds (terminated, ``goal_reward``
to every agent) in the phase after which every robot stands on its goal.

**Costs.**  ``cost="makespan"``: every agent receives ``step_reward`` in
every phase after which some robot is still off its goal (a shared,
cooperative cost: the return counts the team's makespan).
``cost="sum"``: each agent receives ``step_reward`` in each phase after
which its own robot is off its goal (the agents' returns add up to the
phases robots spend away from their goals).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import STEPS, WAYPOINT_ACTIONS, Lattice
from coilbot.planning.mapf.graph import Graph, board_graph
from coilbot.planning.mapf.rules import DEFAULT_SEPARATION, MoveRule, SeparationRule, conflict_table

#: How refused moves are handled (see the module docstring).
CONFLICT_MODES: tuple[str, ...] = ("hold", "penalise", "end")
HOLD, PENALISE, END = 0, 1, 2

#: Cost models (see the module docstring).
COSTS: tuple[str, ...] = ("makespan", "sum")
MAKESPAN, SUM = 0, 1

#: ``target[u, a]`` of a move that would leave the board.
OFF = -1

#: What a move off the board does (see the module docstring).
OFF_BOARD: tuple[str, ...] = ("lose", "hold")

#: Index of STAY in :data:`~coilbot.layout.WAYPOINT_ACTIONS`.
STAY = WAYPOINT_ACTIONS.index("STAY")


@dataclass(frozen=True)
class Rewards:
    """Rewards of one phase (the lattice tasks' case-1 rewards divided by 500, as Pixels-v0).

    Attributes
    ----------
    step, goal, edge, conflict : float
        Per phase cost (see ``cost``), joint success, losing a robot off the
        board, a refused or violating move.
    cost : {"makespan", "sum"}
        Who pays ``step`` (see the module docstring).
    """

    step: float = -0.01
    goal: float = 1.0
    edge: float = -1.0
    conflict: float = -0.05
    cost: str = "makespan"

    def __post_init__(self) -> None:
        for name in ("step", "goal", "edge", "conflict"):
            object.__setattr__(self, name, _checks.finite_float(getattr(self, name), f"{name}_reward"))
        _checks.choice(self.cost, "cost", COSTS)

    @property
    def as_array(self) -> np.ndarray:
        """``(step, goal, edge, conflict, cost code)`` for the compiled kernels."""
        return np.array([self.step, self.goal, self.edge, self.conflict, COSTS.index(self.cost)], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class JointBoard:
    """The waypoint graph of an ``n``×``n`` board under a move rule, with its action tables.

    Parameters
    ----------
    n : int
        Coils per side.
    rule : MoveRule
        Its ``graph`` must be the board's waypoint graph
        (:func:`~coilbot.planning.mapf.graph.board_graph`, obstacles removed).
    off_board : {"lose", "hold"}
        A move off the board loses the robot (:data:`OFF` in :attr:`target`)
        or is a hold (``target[u, a] = u``).
    """

    n: int
    rule: MoveRule
    off_board: str = "lose"

    def __post_init__(self) -> None:
        _checks.choice(self.off_board, "off_board", OFF_BOARD)

    @classmethod
    def build(cls, n: int, *, obstacles=(), separation: float = DEFAULT_SEPARATION,
              rule: MoveRule | None = None, off_board: str = "lose") -> "JointBoard":
        """A board with ``rule``, or by default a :class:`SeparationRule` of ``separation`` lattice units."""
        n = _checks.positive_int(n, "board (coils per side)")
        if rule is None:
            rule = SeparationRule(board_graph(n, list(obstacles)), separation)
        elif not isinstance(rule, MoveRule):
            raise BadInput(f"rule needs a .graph and a .compatible(move_a, move_b) method, got {type(rule).__name__}")
        lat = Lattice(n)
        graph = rule.graph
        if graph.n_nodes + len(graph.obstacles) != lat.n_waypoints or graph.unit_m <= 0:
            raise BadInput(f"the rule's graph must be the waypoint graph of the {n}x{n} board "
                           f"(coilbot.planning.mapf.board_graph({n}, obstacles)), got {graph.name}")
        return cls(n, rule, off_board)

    @property
    def graph(self) -> Graph:
        """The waypoint graph of the rule."""
        return self.rule.graph

    @property
    def n_nodes(self) -> int:
        """Nodes of the waypoint graph."""
        return self.graph.n_nodes

    @cached_property
    def lattice(self) -> Lattice:
        """The board's lattice (coil centres, waypoints, paper numbers)."""
        return Lattice(self.n)

    @cached_property
    def target(self) -> np.ndarray:
        """Node reached by action ``a`` from node ``u``, shape (V, 5) int64 (off the board: :data:`OFF`, or ``u``)."""
        graph, lat = self.graph, self.lattice
        blocked = set(graph.obstacles)
        out = np.empty((graph.n_nodes, len(WAYPOINT_ACTIONS)), dtype=np.int64)
        for u, (r, c) in enumerate(graph.positions.astype(int)):
            for a, name in enumerate(WAYPOINT_ACTIONS):
                dr, dc = STEPS[name]
                r2, c2 = r + dr, c + dc
                if not lat.contains(r2, c2):
                    out[u, a] = OFF if self.off_board == "lose" else u
                elif lat.waypoint_number(r2, c2) in blocked:
                    out[u, a] = u  # an obstacle cannot be entered: the robot holds
                else:
                    out[u, a] = graph.node(lat.waypoint_number(r2, c2))
        out.setflags(write=False)
        return out

    @cached_property
    def move_id(self) -> np.ndarray:
        """Move id of ``(u, target[u, a])`` in the graph's move numbering, shape (V, 5); -1 off the board."""
        moves = self.graph.moves
        out = np.full(self.target.shape, -1, dtype=np.int64)
        for u in range(self.n_nodes):
            for a in range(self.target.shape[1]):
                v = int(self.target[u, a])
                if v != OFF:
                    out[u, a] = moves.find(u, v)
        out.setflags(write=False)
        return out

    @cached_property
    def table(self):
        """The rule's conflict table (built once per rule)."""
        return conflict_table(self.rule)

    def points(self, nodes) -> np.ndarray:
        """Lattice points ``(r, c)`` of node ids, shape (..., 2) int."""
        return self.graph.positions[np.asarray(nodes, dtype=np.int64)].astype(np.int64)

    def refuses(self, move_a: int, move_b: int) -> bool:
        """Whether the rule refuses move ids ``move_a`` and ``move_b`` in one phase."""
        return self.table.incompatible(int(move_a), int(move_b))


def _classic_clash(src: np.ndarray, dst: np.ndarray, i: int, j: int) -> bool:
    # two robots on one node, or swapping nodes
    return bool(dst[i] == dst[j] or (src[i] == dst[j] and dst[i] == src[j] and src[i] != dst[i]))


def resolve_phase(board: JointBoard, nodes, actions,
                  mode: str = "hold") -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """Which of the robots' proposed moves are made in one phase.

    Parameters
    ----------
    board : JointBoard
    nodes : array_like of int, shape (R,)
        Node of each robot at the start of the phase.
    actions : array_like of int, shape (R,)
        Action of each robot (:data:`~coilbot.layout.WAYPOINT_ACTIONS` order).
    mode : {"hold", "penalise", "end"}

    Returns
    -------
    next_nodes : ndarray of int64, shape (R,)
        Node of each robot after the phase (its own node when it holds or
        is lost off the board).
    refused : ndarray of bool, shape (R,)
        Robots whose move was refused (``hold``/``end``), or that are in a
        pair of made moves the rule refuses (``penalise``).
    violations : int
        Pairs of made moves the rule refuses (0 under ``hold`` and ``end``
        unless the robots already stood too close).
    lost : ndarray of bool, shape (R,)
        Robots whose action would take them off the board.
    """
    code = CONFLICT_MODES.index(_checks.choice(mode, "on_conflict", CONFLICT_MODES))
    src = np.asarray(nodes, dtype=np.int64)
    act = np.asarray(actions, dtype=np.int64)
    R = len(src)
    target = board.target[src, act]
    lost = target == OFF
    dst = np.where(lost, src, target)
    mid = np.where(lost, board.move_id[src, STAY], board.move_id[src, act])
    held = board.move_id[src, STAY]
    refused = np.zeros(R, dtype=bool)
    changed = True
    while changed:  # hold every refused mover until the phase is compatible
        changed = False
        for i in range(R):
            for j in range(i + 1, R):
                if code == PENALISE:
                    clash = _classic_clash(src, dst, i, j)
                else:
                    clash = board.refuses(mid[i], mid[j])
                if not clash:
                    continue
                for k in (i, j):
                    if dst[k] != src[k]:
                        dst[k], mid[k], refused[k], changed = src[k], held[k], True, True
    violations = 0
    for i in range(R):
        for j in range(i + 1, R):
            if board.refuses(mid[i], mid[j]):
                violations += 1
                if code == PENALISE:
                    refused[i] = refused[j] = True
    return dst, refused, violations, lost


def phase_rewards(rewards: Rewards, next_nodes, goals, refused, lost) -> tuple[np.ndarray, bool, bool]:
    """Every agent's reward for one phase, and whether it ends the episode.

    Returns
    -------
    reward : ndarray, shape (R,)
    success : bool
        Every robot on its goal (and none lost).
    terminated : bool
        Success or a robot lost (the ``"end"`` mode adds refused moves; see :func:`joint_step`).
    """
    at_goal = np.asarray(next_nodes) == np.asarray(goals)
    any_lost = bool(np.any(lost))
    success = bool(at_goal.all()) and not any_lost
    if rewards.cost == "makespan":
        r = np.full(len(at_goal), 0.0 if success else rewards.step)
    else:
        r = np.where(at_goal, 0.0, rewards.step)
    r = r + np.where(refused, rewards.conflict, 0.0) + np.where(lost, rewards.edge, 0.0)
    if success:
        r = r + rewards.goal
    return r, success, success or any_lost


def joint_step(board: JointBoard, rewards: Rewards, nodes, goals, actions, mode: str = "hold") -> dict:
    """One phase: :func:`resolve_phase` then :func:`phase_rewards`.

    Returns
    -------
    dict
        ``nodes`` (R,), ``reward`` (R,), ``terminated``, ``success``,
        ``refused`` (R,), ``violations``, ``lost`` (R,), ``moved`` (R,) bool.
    """
    nxt, refused, violations, lost = resolve_phase(board, nodes, actions, mode)
    reward, success, terminated = phase_rewards(rewards, nxt, goals, refused, lost)
    if mode == "end" and refused.any():
        terminated = True
    return {"nodes": nxt, "reward": reward, "terminated": terminated, "success": success, "refused": refused,
            "violations": violations, "lost": lost, "moved": nxt != np.asarray(nodes)}
