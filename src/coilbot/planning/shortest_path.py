"""The paper's deterministic planner: shortest path on the waypoint graph.

Section III-A of the paper sets the waypoint problem up as a free-final-time
minimisation solved by backward recursion,

    V_j(x) = min_u [ l(x, u) + V_{j+1}(f(x, u)) ],   V_N = φ,

with terminal cost φ = 0 at the goal and ∞ everywhere else, running cost
``l(x, u)`` the distance from the predicted state ``f(x, u)`` to the goal, and
obstacles made expensive to enter.  The optimal path is then read forwards
from the start by following the minimising action.

Choices made here (the paper leaves them open):

* The graph: waypoints (paper numbers 1..W), actions ``WAYPOINT_ACTIONS``
  (NE, SE, SW, NW, STAY).  Moves off the board and into obstacles are not
  allowed (infinite cost, the limit of the paper's "high cost").  The goal
  is absorbing at zero cost: the process stops there (free final time).
* Costs: ``"distance"`` — the paper's ``l(x, u)``, Euclidean distance from
  ``f(x, u)`` to the goal in lattice units (half a coil pitch; multiply by
  ``pitch / 2`` for metres), so the move into the goal costs 0; ``"steps"`` —
  1 per move.  STAY costs the same as any move and therefore never helps.
* The paper stops the recursion at the first stage that gives the start a
  finite value.  That is optimal for unit costs but not always for the
  distance cost (a path with more moves can be cheaper), so the recursion
  here runs to its fixed point (at most W stages, costs being positive away
  from the goal); ``first_stage`` records the paper's stopping stage.
* Ties go to the first action in ``WAYPOINT_ACTIONS`` order.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import STEPS, WAYPOINT_ACTIONS, Lattice, as_lattice

#: Running costs understood by :func:`shortest_path`.
COSTS: tuple[str, ...] = ("steps", "distance")


@dataclass(frozen=True)
class WaypointGraph:
    """The deterministic waypoint graph with its running costs.

    Attributes
    ----------
    lattice : Lattice
        The board.
    goal : int
        Goal state (paper number).
    obstacles : tuple of int
        Blocked states (paper numbers), sorted.
    cost : str
        ``"steps"`` or ``"distance"``.
    successor : ndarray of int, shape (W, 5)
        0-based waypoint index reached by each action, −1 where the move is
        not allowed (off the board or into an obstacle).
    running_cost : ndarray of float, shape (W, 5)
        ``l(x, u)``; ``inf`` where the move is not allowed.
    """

    lattice: Lattice
    goal: int
    obstacles: tuple[int, ...]
    cost: str
    successor: np.ndarray
    running_cost: np.ndarray

    @property
    def n(self) -> int:
        """Coils per side of a square board (BadInput on a rectangular one)."""
        return self.lattice.n


def _state_number(lattice: Lattice, value, what: str) -> int:
    return _checks.integer(value, what, minimum=1, maximum=lattice.n_waypoints,
                           fix=f"paper state numbers of a {lattice.dims} board (centres and corners)")


def waypoint_graph(board, goal: int, *, cost: str = "distance", obstacles: Iterable[int] = ()) -> WaypointGraph:
    """Successor and running-cost tables of the waypoint graph.

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board, or any board.
    goal : int
        Goal state, paper numbering.
    cost : {"steps", "distance"}
        Unit cost per move, or the paper's distance from the predicted state
        to the goal (lattice units).
    obstacles : iterable of int
        Blocked states, paper numbering.
    """
    lat = as_lattice(board)
    _checks.choice(cost, "cost", COSTS)
    goal = _state_number(lat, goal, "goal")
    blocked = sorted({_state_number(lat, o, "obstacle") for o in obstacles})
    if goal in blocked:
        raise BadInput(f"goal {goal} is also an obstacle; remove it from the obstacles")
    pts = lat.waypoints  # (W, 2)
    W = len(pts)
    steps = np.array([STEPS[a] for a in WAYPOINT_ACTIONS])  # (5, 2)
    dest = pts[:, None, :] + steps[None, :, :]  # (W, 5, 2)
    shape = np.array(lat.shape)
    inside = np.all((dest >= 0) & (dest < shape), axis=2)
    table = np.full(lat.shape, -1, dtype=np.int64)
    table[pts[:, 0], pts[:, 1]] = np.arange(W)
    succ = np.where(inside, table[np.clip(dest[..., 0], 0, shape[0] - 1), np.clip(dest[..., 1], 0, shape[1] - 1)], -1)
    is_blocked = np.zeros(W, dtype=bool)
    is_blocked[np.array(blocked, dtype=np.int64) - 1] = True
    succ[(succ >= 0) & is_blocked[np.maximum(succ, 0)]] = -1
    if cost == "steps":
        l = np.ones((W, len(WAYPOINT_ACTIONS)))
    else:
        g = pts[goal - 1]
        l = np.hypot(dest[..., 0] - g[0], dest[..., 1] - g[1]).astype(float)
    l = np.where(succ >= 0, l, np.inf)
    succ.setflags(write=False)
    l.setflags(write=False)
    return WaypointGraph(lat, goal, tuple(blocked), cost, succ, l)


def backward_recursion(graph: WaypointGraph, *, max_stages: int | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """Cost-to-go of every waypoint by backward recursion to the fixed point.

    Parameters
    ----------
    graph : WaypointGraph
        Successors and running costs.
    max_stages : int, optional
        Stage limit; default W + 1 (enough: costs are positive off the goal).

    Returns
    -------
    V : ndarray, shape (W,)
        Optimal cost-to-go (``inf`` where the goal cannot be reached).
    Q : ndarray, shape (W, 5)
        ``l(x, u) + V(f(x, u))``.
    stages : int
        Number of stages until V stopped changing.
    """
    succ, l = graph.successor, graph.running_cost
    W = len(succ)
    g = graph.goal - 1
    V = np.full(W, np.inf)
    V[g] = 0.0  # φ: 0 at the goal, ∞ elsewhere
    limit = W + 1 if max_stages is None else int(max_stages)
    for stage in range(1, limit + 1):
        Q = l + np.where(succ >= 0, V[np.maximum(succ, 0)], np.inf)
        V_new = Q.min(axis=1)
        V_new[g] = 0.0  # the goal is absorbing: the process stops there
        if np.array_equal(V_new, V):
            return V, Q, stage - 1
        V = V_new
    Q = l + np.where(succ >= 0, V[np.maximum(succ, 0)], np.inf)
    return V, Q, limit


@dataclass(frozen=True)
class PathResult:
    """An optimal waypoint path.

    Attributes
    ----------
    path : tuple of int
        States visited, paper numbering, start first, goal last.
    actions : tuple of str
        Action names, one per move (``len(path) - 1``).
    moves : int
        Number of moves.
    cost : float
        Total running cost (moves for ``"steps"``; lattice units for
        ``"distance"``).
    cost_kind : str
        ``"steps"`` or ``"distance"``.
    stages : int
        Backward-recursion stages to the fixed point.
    first_stage : int
        Stage at which the start first got a finite value (the paper's
        free final time ``N``; equals the fewest moves).
    points : tuple of (int, int)
        Lattice points of ``path``.
    """

    path: tuple[int, ...]
    actions: tuple[str, ...]
    moves: int
    cost: float
    cost_kind: str
    stages: int
    first_stage: int
    points: tuple[tuple[int, int], ...]

    def to_json(self) -> dict:
        """The CLI's JSON object: path, actions, moves, cost."""
        return {"path": list(self.path), "actions": list(self.actions), "moves": self.moves, "cost": self.cost}


def _no_path_reason(graph: WaypointGraph, start: int) -> str:
    lat = graph.lattice
    succ = graph.successor
    W = len(succ)
    # States that can reach the goal: reverse reachability over allowed moves.
    blocked = {o - 1 for o in graph.obstacles}
    pred: list[list[int]] = [[] for _ in range(W)]
    for s in range(W):
        if s in blocked:
            continue
        for t in succ[s]:
            if t >= 0 and t != s:
                pred[int(t)].append(s)
    if not pred[graph.goal - 1]:
        return f"goal {graph.goal} is enclosed by obstacles (and the board edge): no waypoint can move into it"
    moves_out = [int(t) for t in succ[start - 1] if t >= 0 and t != start - 1]
    if not moves_out:
        return f"start {start} is enclosed by obstacles (and the board edge): it has no allowed move"
    return (
        f"obstacles separate start {start} {lat.waypoint_point(start)} from goal {graph.goal} "
        f"{lat.waypoint_point(graph.goal)}: remove an obstacle to open a way"
    )


def shortest_path(
    board,
    start: int,
    goal: int,
    *,
    cost: str = "distance",
    obstacles: Iterable[int] = (),
) -> PathResult:
    """The paper's optimal waypoint path by backward recursion.

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board, or any board.
    start, goal : int
        States in the paper numbering (1..W).
    cost : {"steps", "distance"}
        Running cost (see the module docstring).
    obstacles : iterable of int
        Blocked states (paper numbering).

    Returns
    -------
    PathResult

    Raises
    ------
    BadInput
        When a state is not a waypoint, the start or goal is an obstacle, or
        no path exists (the message says why).
    """
    lat = as_lattice(board)
    start = _state_number(lat, start, "start")
    obstacles = tuple(obstacles)
    graph = waypoint_graph(lat, goal, cost=cost, obstacles=obstacles)
    if start in graph.obstacles:
        raise BadInput(f"start {start} is an obstacle; remove it from the obstacles or start elsewhere")
    V, Q, stages = backward_recursion(graph)
    s = start - 1
    if not np.isfinite(V[s]):
        raise BadInput(f"no path from {start} to {graph.goal}: {_no_path_reason(graph, start)}")
    first_stage = _first_stage(graph, s)
    path, acts = [s], []
    g = graph.goal - 1
    while s != g:
        a = int(np.argmin(Q[s]))  # first minimiser: ties go to the first action
        acts.append(WAYPOINT_ACTIONS[a])
        s = int(graph.successor[s, a])
        path.append(s)
        if len(path) > len(V) + 1:  # cannot happen with positive costs; guards a bad graph
            raise BadInput("backward recursion produced a cycle; running costs must be positive away from the goal")
    total = float(sum(graph.running_cost[p, WAYPOINT_ACTIONS.index(a)] for p, a in zip(path[:-1], acts)))
    return PathResult(
        path=tuple(p + 1 for p in path),
        actions=tuple(acts),
        moves=len(acts),
        cost=total,
        cost_kind=graph.cost,
        stages=stages,
        first_stage=first_stage,
        points=tuple(lat.waypoint_point(p + 1) for p in path),
    )


def _first_stage(graph: WaypointGraph, s: int) -> int:
    # The paper's stopping rule: the first stage j at which V_j(start) < ∞.
    # Reachability within j moves does not depend on the cost values.
    succ = graph.successor
    reach = np.zeros(len(succ), dtype=bool)
    reach[graph.goal - 1] = True
    stage = 0
    while not reach[s]:
        nxt = reach | np.any((succ >= 0) & reach[np.maximum(succ, 0)], axis=1)
        stage += 1
        if np.array_equal(nxt, reach):
            return -1
        reach = nxt
    return stage


def dijkstra(graph: WaypointGraph, start: int) -> tuple[float, tuple[int, ...]]:
    """Reference shortest path on the same graph by Dijkstra's algorithm (:func:`scipy.sparse.csgraph.dijkstra`).

    Parameters
    ----------
    graph : WaypointGraph
        Successors and running costs (non-negative).
    start : int
        Start state, paper numbering.

    Returns
    -------
    cost : float
        Optimal cost (``inf`` when the goal is unreachable).
    path : tuple of int
        One optimal path in paper numbers (empty when unreachable).
    """
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import dijkstra as csgraph_dijkstra

    W = graph.successor.shape[0]
    s, a = np.nonzero(graph.successor >= 0)
    t = graph.successor[s, a]
    move = t != s  # STAY never shortens a path
    # Each (s, a) reaches a different state, so no entries are summed; the
    # move into the goal costs 0 under "distance", and csgraph keeps a stored
    # zero as an edge.
    edges = csr_array((graph.running_cost[s, a][move], (s[move], t[move])), shape=(W, W))
    s0, g = int(start) - 1, graph.goal - 1
    dist, prev = csgraph_dijkstra(edges, directed=True, indices=s0, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return float("inf"), ()
    path = [g]
    while path[-1] != s0:
        path.append(int(prev[path[-1]]))
    return float(dist[g]), tuple(p + 1 for p in reversed(path))
