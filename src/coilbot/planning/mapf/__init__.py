"""Joint planning for several robots on one board (multi-agent path finding).

Robots move in lock-step phases on a :class:`~coilbot.planning.mapf.graph.Graph`
(the waypoint graph of a coil board, or a plain grid); whether two robots'
moves may share a phase is decided by one rule object's ``compatible``
(:mod:`coilbot.planning.mapf.rules`; the default on a coil board is
:class:`~coilbot.planning.mapf.physics.PhysicsRule`, derived from the physics).  Planners:

* :func:`~coilbot.planning.mapf.joint.exact_plan` — exhaustive search of the
  joint state graph, the reference (2–3 robots, small boards);
* :func:`~coilbot.planning.mapf.cbs.cbs_plan` — Conflict-Based Search,
  optimal for the sum of costs or the makespan (up to ~8 robots);
* :func:`~coilbot.planning.mapf.prioritized.prioritized_plan` — prioritized
  planning with space-time search, fast and not optimal (dozens of robots).

:func:`plan` chooses among them; :func:`~coilbot.planning.mapf.validate.validate_plan`
checks any plan independently.
"""

from __future__ import annotations

from coilbot.errors import BadInput
from coilbot.planning.mapf.cbs import cbs_plan
from coilbot.planning.mapf.graph import Graph, board_graph, grid_graph
from coilbot.planning.mapf.joint import exact_plan
from coilbot.planning.mapf.physics import PhysicsRule
from coilbot.planning.mapf.prioritized import prioritized_plan
from coilbot.planning.mapf.problem import InfeasiblePlan, JointPlan, Problem, check_objective, random_problem
from coilbot.planning.mapf.rules import (
    DEFAULT_SEPARATION,
    ClassicRule,
    ConflictTable,
    MoveRule,
    SeparationRule,
    conflict_table,
    min_swept_distance,
)

#: Planners understood by :func:`plan`.
PLANNERS: tuple[str, ...] = ("auto", "exact", "cbs", "prioritized")

#: ``auto`` uses CBS up to this many robots, prioritized planning beyond.
AUTO_CBS_ROBOTS = 8


def plan(
    problem: Problem,
    *,
    objective: str = "sum",
    planner: str = "auto",
    time_limit: float = 10.0,
    max_nodes: int | None = None,
    seed: int = 0,
) -> JointPlan:
    """A joint plan by the chosen planner.

    Parameters
    ----------
    problem : Problem
        Robots, starts, goals and the rule (see :meth:`Problem.from_labels`).
    objective : {"sum", "makespan"}
        Sum of costs or makespan (optimal planners minimise it).
    planner : {"auto", "exact", "cbs", "prioritized"}
        ``auto``: CBS for up to :data:`AUTO_CBS_ROBOTS` robots, falling back
        to prioritized planning when CBS reaches its limits (the result then
        says ``optimal=False``); prioritized planning for more robots.
    time_limit : float
        Wall-clock bound of each planner run, seconds (``auto`` may run CBS
        and then prioritized planning, each with this bound).
    max_nodes : int, optional
        Node bound: joint states for ``exact``, constraint-tree nodes for ``cbs``.
    seed : int
        Tie-breaking seed of prioritized planning.

    Raises
    ------
    InfeasiblePlan
        With the robots involved and the reason.
    """
    check_objective(objective)
    if planner not in PLANNERS:
        raise BadInput(f"planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
    limits = {} if max_nodes is None else {"max_nodes": int(max_nodes)}
    if planner == "exact":
        return exact_plan(problem, objective, **({} if max_nodes is None else {"max_states": int(max_nodes)}))
    if planner == "cbs":
        return cbs_plan(problem, objective, time_limit=time_limit, **limits)
    if planner == "prioritized":
        return prioritized_plan(problem, objective, time_limit=time_limit, seed=seed)
    if problem.n_robots <= AUTO_CBS_ROBOTS:
        try:
            return cbs_plan(problem, objective, time_limit=time_limit, **limits)
        except InfeasiblePlan as exc:
            if exc.reason != "limit":
                raise
    return prioritized_plan(problem, objective, time_limit=time_limit, seed=seed)


__all__ = [
    "AUTO_CBS_ROBOTS",
    "DEFAULT_SEPARATION",
    "PLANNERS",
    "ClassicRule",
    "ConflictTable",
    "Graph",
    "InfeasiblePlan",
    "JointPlan",
    "MoveRule",
    "PhysicsRule",
    "Problem",
    "SeparationRule",
    "board_graph",
    "cbs_plan",
    "conflict_table",
    "exact_plan",
    "grid_graph",
    "min_swept_distance",
    "plan",
    "prioritized_plan",
    "random_problem",
]
