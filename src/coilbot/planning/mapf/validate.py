"""An independent check of any joint plan.

It shares no conflict-detection code with the planners: it walks the plan
phase by phase and asks the rule about every pair of robots through
``rule.compatible`` alone, checks moves against the graph's adjacency
directly, and recounts the costs from the paths.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coilbot.errors import BadInput
from coilbot.planning.mapf.rules import MoveRule, min_swept_distance


@dataclass(frozen=True)
class Validation:
    """Outcome of :func:`validate_plan`.

    Attributes
    ----------
    violations : tuple of str
        One line per violation (empty for a valid plan).
    costs : tuple of int
        Time from which each robot stays on its goal.
    """

    violations: tuple[str, ...]
    costs: tuple[int, ...]

    @property
    def ok(self) -> bool:
        """Whether the plan has no violation."""
        return not self.violations

    @property
    def sum_of_costs(self) -> int:
        """The sum of the robots' arrival times."""
        return sum(self.costs)

    @property
    def makespan(self) -> int:
        """The time step at which the last robot arrives."""
        return max(self.costs, default=0)


def _costs(paths: list[list[int]], goals: Sequence[int]) -> tuple[int, ...]:
    out = []
    for path, goal in zip(paths, goals):
        cost = 0
        for t, node in enumerate(path):
            if node != goal:
                cost = t + 1
        out.append(cost)
    return tuple(out)


def validate_plan(rule: MoveRule, starts: Sequence[int], goals: Sequence[int], paths,
                  *, obstacles: Sequence[int] = ()) -> Validation:
    """Check a joint plan of node ids against the graph and the rule.

    Parameters
    ----------
    rule : MoveRule
        The rule the plan must obey; ``rule.graph`` is the graph.
    starts, goals : sequence of int
        Node ids.
    paths : sequence of sequence of int, shape (R, T + 1)
        Node ids per robot and time.
    obstacles : sequence of int
        Labels that no path may visit (besides the graph's own obstacles).

    Returns
    -------
    Validation
        Every violation found: paths of unequal length, wrong ends, steps
        that are not moves of the graph, obstacles visited, two robots on one
        node or swapping nodes, and pairs of moves in one phase that the rule
        refuses (robots hold on their goals after the plan ends, so the final
        holds are checked too).
    """
    graph = rule.graph
    paths = [[int(x) for x in p] for p in paths]
    R = len(paths)
    bad: list[str] = []
    if len(starts) != R or len(goals) != R:
        raise BadInput(f"need one start and one goal per path, got {len(starts)}, {len(goals)} for {R} paths")
    lengths = {len(p) for p in paths}
    if len(lengths) > 1 or 0 in lengths:
        return Validation((f"paths must be non-empty and of one length, got lengths {[len(p) for p in paths]}",), ())
    blocked = set(graph.obstacles) | {int(o) for o in obstacles}
    neighbours = [set(map(int, graph.neighbours(u))) for u in range(graph.n_nodes)]
    for i, p in enumerate(paths):
        if any(not 0 <= u < graph.n_nodes for u in p):
            bad.append(f"robot {i}: node id outside 0..{graph.n_nodes - 1}")
            continue
        if p[0] != starts[i]:
            bad.append(f"robot {i}: starts on node {p[0]}, not its start {starts[i]}")
        if p[-1] != goals[i]:
            bad.append(f"robot {i}: ends on node {p[-1]}, not its goal {goals[i]}")
        for t, u in enumerate(p):
            if int(graph.labels[u]) in blocked:
                bad.append(f"robot {i}: on obstacle {int(graph.labels[u])} at time {t}")
        for t in range(len(p) - 1):
            if p[t + 1] != p[t] and p[t + 1] not in neighbours[p[t]]:
                bad.append(f"robot {i}: step {p[t]} -> {p[t + 1]} at phase {t} is not an edge of the graph")
    if bad:
        return Validation(tuple(bad), ())
    T = len(paths[0]) - 1
    for t in range(T + 1):
        # the last row: every robot holds on its goal for ever after the plan
        moves = [(p[t], p[t + 1]) if t < T else (p[t], p[t]) for p in paths]
        for i in range(R):
            for j in range(i + 1, R):
                (u, v), (x, y) = moves[i], moves[j]
                where = f"phase {t}" if t < T else "after the end (both parked)"
                if v == y:
                    bad.append(f"robots {i} and {j}: both on node {v} at time {t + 1 if t < T else T}")
                if u == y and v == x and u != v:
                    bad.append(f"robots {i} and {j}: swap nodes {u} and {v} in phase {t}")
                if not rule.compatible(moves[i], moves[j]):
                    bad.append(f"robots {i} and {j}: moves {moves[i]} and {moves[j]} refused by the rule in {where}")
    return Validation(tuple(bad), _costs(paths, goals))


def min_separation(graph, paths) -> float:
    """Smallest distance between any two robots at any instant, lattice units.

    Robots move linearly within each phase (lock-step); ``inf`` for fewer
    than two robots.

    Parameters
    ----------
    graph : Graph
    paths : array_like of int, shape (R, T + 1)
        Node ids.
    """
    paths = np.asarray(paths, dtype=np.int64)
    R = paths.shape[0]
    if R < 2:
        return float("inf")
    P = graph.positions[paths]  # (R, T + 1, 2)
    if paths.shape[1] == 1:
        P = np.concatenate([P, P], axis=1)
    i, j = np.triu_indices(R, k=1)
    d = min_swept_distance(P[i, :-1], P[i, 1:], P[j, :-1], P[j, 1:])
    return float(d.min())
