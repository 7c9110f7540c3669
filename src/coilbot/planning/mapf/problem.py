"""A joint planning problem, its feasibility checks, and the joint plan every planner returns.

Conventions (DESIGN.md, "Stage 2"): robots are indices ``0..R-1`` in the
order given; a joint plan is one list of node ids per robot, all of length
``makespan + 1``, holding repeating the node.  Robot ``i``'s cost is the
time at which it reaches its goal and never leaves again; the sum of costs
adds them, the makespan is their maximum.  A robot that has arrived stays
on its goal and still constrains the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from coilbot.errors import BadInput
from coilbot.planning.mapf.graph import Graph
from coilbot.planning.mapf.rules import MoveRule

#: Objectives understood by the planners.
OBJECTIVES: tuple[str, ...] = ("sum", "makespan")


class InfeasiblePlan(BadInput):
    """No joint plan: which robots, and why.

    Attributes
    ----------
    robots : tuple of int
        The robots involved (indices into the problem's robots).
    reason : str
        One of ``"too_close_at_start"``, ``"same_goal"``, ``"goals_too_close"``,
        ``"goal_blocked"``, ``"unreachable"``, ``"no_plan"`` (proved by
        exhaustive search) and ``"limit"`` (a node or time limit stopped the
        search before it found a plan).
    """

    def __init__(self, message: str, robots: Sequence[int], reason: str):
        super().__init__(message)
        self.robots = tuple(int(r) for r in robots)
        self.reason = reason


def check_objective(objective: str) -> str:
    """``objective`` if it is one of :data:`OBJECTIVES`, else a one-line error."""
    if objective not in OBJECTIVES:
        raise BadInput(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    return objective


@dataclass(frozen=True, eq=False)
class Problem:
    """Robots with starts and goals on a graph under a move rule.

    Build with :meth:`from_labels`, which checks feasibility up front.

    Attributes
    ----------
    rule : MoveRule
        The rule; ``rule.graph`` is the graph.
    starts, goals : ndarray of int64, shape (R,)
        Node ids.
    """

    rule: MoveRule
    starts: np.ndarray
    goals: np.ndarray

    @property
    def graph(self) -> Graph:
        """The graph the robots move on."""
        return self.rule.graph

    @property
    def n_robots(self) -> int:
        """The number of robots."""
        return len(self.starts)

    @classmethod
    def from_labels(cls, rule: MoveRule, starts: Sequence[int], goals: Sequence[int]) -> "Problem":
        """Problem from external labels (paper state numbers on a board).

        Raises
        ------
        InfeasiblePlan
            Robots too close at the start, sharing a goal or with goals too
            close, a goal blocked by an obstacle or unreachable from the start.
        BadInput
            Labels that are not nodes, or mismatched lengths.
        """
        graph = rule.graph
        if len(starts) != len(goals) or len(starts) == 0:
            raise BadInput(f"need one goal per start and at least one robot, got {len(starts)} starts and {len(goals)} "
                           f"goals")
        for i, g in enumerate(goals):
            if int(g) in graph.obstacles:
                raise InfeasiblePlan(f"goal {g} of robot {i} is an obstacle: no plan can end there; "
                                     "remove the obstacle or move the goal", [i], "goal_blocked")
        s = np.array([graph.node(x, f"start of robot {i}") for i, x in enumerate(starts)], dtype=np.int64)
        g = np.array([graph.node(x, f"goal of robot {i}") for i, x in enumerate(goals)], dtype=np.int64)
        return cls.from_nodes(rule, s, g)

    @classmethod
    def from_nodes(cls, rule: MoveRule, starts, goals) -> "Problem":
        """Problem from node ids, with the same checks as :meth:`from_labels`."""
        s = np.asarray(starts, dtype=np.int64).reshape(-1)
        g = np.asarray(goals, dtype=np.int64).reshape(-1)
        V = rule.graph.n_nodes
        if s.shape != g.shape or len(s) == 0 or s.min() < 0 or g.min() < 0 or max(s.max(), g.max()) >= V:
            raise BadInput(f"starts and goals must be equal-length arrays of node ids in 0..{V - 1}")
        problem = cls(rule, s, g)
        problem._check_pairs()
        problem._check_reachable()
        for arr in (s, g):
            arr.setflags(write=False)
        return problem

    def label(self, node: int) -> int:
        """The waypoint number of graph node ``node``."""
        return int(self.graph.labels[node])

    def _distance_note(self, a: int, b: int) -> str:
        graph = self.graph
        d = float(np.linalg.norm(graph.positions[a] - graph.positions[b]))
        mm = f", {d * graph.unit_m * 1e3:.1f} mm" if graph.unit_m > 0 else ""
        return f"{d:.3g} lattice units{mm}"

    def _check_pairs(self) -> None:
        s, g, rule = self.starts, self.goals, self.rule
        R = self.n_robots
        for i in range(R):
            for j in range(i + 1, R):
                if not rule.compatible((s[i], s[i]), (s[j], s[j])):
                    raise InfeasiblePlan(
                        f"robots {i} and {j} are too close at the start: states {self.label(s[i])} and "
                        f"{self.label(s[j])} are {self._distance_note(s[i], s[j])} apart, which the rule forbids; "
                        "start them farther apart", [i, j], "too_close_at_start")
                if g[i] == g[j]:
                    raise InfeasiblePlan(f"robots {i} and {j} have the same goal {self.label(g[i])}; give each robot "
                                         "its own goal", [i, j], "same_goal")
                if not rule.compatible((g[i], g[i]), (g[j], g[j])):
                    raise InfeasiblePlan(
                        f"the goals of robots {i} and {j}, states {self.label(g[i])} and {self.label(g[j])}, are "
                        f"{self._distance_note(g[i], g[j])} apart, which the rule forbids: they could never both "
                        "arrive; move one goal", [i, j], "goals_too_close")

    def _check_reachable(self) -> None:
        for i, (s, g) in enumerate(zip(self.starts, self.goals)):
            if self.graph.distances(int(g))[s] < 0:
                raise InfeasiblePlan(
                    f"goal {self.label(g)} of robot {i} cannot be reached from its start {self.label(s)}: "
                    "obstacles separate them; remove an obstacle", [i], "unreachable")


def robot_costs(paths: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Each robot's cost: the time from which it stays on its goal, shape (R,).

    Parameters
    ----------
    paths : ndarray of int, shape (R, T + 1)
        Joint plan (node ids).
    goals : ndarray of int, shape (R,)
    """
    paths = np.asarray(paths)
    away = paths != np.asarray(goals)[:, None]
    T1 = paths.shape[1]
    # last time away from the goal, plus one; 0 for a robot that never leaves it
    last = np.where(away.any(axis=1), T1 - np.argmax(away[:, ::-1], axis=1), 0)
    return last.astype(np.int64)


@dataclass(frozen=True, eq=False)
class JointPlan:
    """A joint plan and how it was found.

    Attributes
    ----------
    paths : ndarray of int64, shape (R, makespan + 1)
        Node ids, one row per robot; holding repeats the node.
    labels : ndarray of int64, shape (R, makespan + 1)
        The same in external labels (paper state numbers on a board).
    costs : ndarray of int64, shape (R,)
        Time from which each robot stays on its goal.
    planner : str
        ``"exact"``, ``"cbs"`` or ``"prioritized"``.
    optimal : bool
        Whether the plan is proved optimal for ``objective``.
    objective : str
        ``"sum"`` or ``"makespan"``.
    stats : dict
        Planner counters (nodes expanded, seconds, ...).
    """

    paths: np.ndarray
    labels: np.ndarray
    costs: np.ndarray
    planner: str
    optimal: bool
    objective: str
    stats: dict = field(default_factory=dict)

    @property
    def makespan(self) -> int:
        """The time step at which the last robot arrives."""
        return int(self.costs.max())

    @property
    def sum_of_costs(self) -> int:
        """The sum of the robots' arrival times."""
        return int(self.costs.sum())


def make_plan(problem: Problem, paths: Sequence[np.ndarray], planner: str, optimal: bool, objective: str,
              **stats) -> JointPlan:
    """Pad per-robot paths (each ending on its goal) to one length and wrap them as a :class:`JointPlan`."""
    paths = [np.asarray(p, dtype=np.int64) for p in paths]
    costs = np.array([robot_costs(p[None, :], problem.goals[i:i + 1])[0] for i, p in enumerate(paths)], dtype=np.int64)
    T = int(costs.max())
    out = np.empty((len(paths), T + 1), dtype=np.int64)
    for i, p in enumerate(paths):
        n = min(len(p), T + 1)
        out[i, :n] = p[:n]
        out[i, n:] = problem.goals[i]
    out.setflags(write=False)
    labels = problem.graph.labels[out]
    labels.setflags(write=False)
    costs.setflags(write=False)
    return JointPlan(out, labels, costs, planner, optimal, objective, dict(stats))


def random_placement(rule: MoveRule, n_robots: int, rng: np.random.Generator) -> list[int] | None:
    """``n_robots`` distinct nodes whose holds the rule allows pairwise, or None when the board fills up.

    Drawn one robot at a time uniformly among the nodes whose hold is
    compatible with the holds of the robots placed so far.
    """
    from coilbot.planning.mapf.rules import conflict_table

    graph = rule.graph
    holds = graph.moves.hold(np.arange(graph.n_nodes))
    table = conflict_table(rule)
    free = np.ones(graph.n_nodes, dtype=bool)
    nodes = []
    for _r in range(n_robots):
        cand = np.flatnonzero(free)
        if not len(cand):
            return None
        u = int(rng.choice(cand))
        nodes.append(u)
        bad = table.conflicts(int(holds[u]))
        free[graph.moves.src[bad[np.isin(bad, holds)]]] = False
        free[u] = False
    return nodes


def random_problem(rule: MoveRule, n_robots: int, rng: np.random.Generator | int, *, max_tries: int = 1000) -> Problem:
    """Random starts and goals that the rule allows (pairwise compatible holds), each goal reachable.

    Starts are drawn by :func:`random_placement`, then goals likewise.

    Parameters
    ----------
    rule : MoveRule
    n_robots : int
    rng : numpy.random.Generator or int
        Generator or seed.
    max_tries : int
        Restarts allowed when the board fills up before every robot is placed.
    """
    rng = np.random.default_rng(rng)
    graph = rule.graph
    for _ in range(max_tries):
        s, g = random_placement(rule, n_robots, rng), random_placement(rule, n_robots, rng)
        if s is not None and g is not None and all(graph.distances(gi)[si] >= 0 for si, gi in zip(s, g)):
            return Problem.from_nodes(rule, s, g)
    raise BadInput(f"could not place {n_robots} robots on {graph.name} under the rule in {max_tries} tries; "
                   "use fewer robots or a smaller separation")
