"""MDPs of the coil board: the paper's waypoint problem and the whole lattice.

Every board MDP is built by :func:`board_mdp` from a
:class:`~coilbot.mdp.task.BoardTask` (the board, states, goal, obstacles,
rewards, dynamics; validated once) and a per-move outcome model
``(r, c, action) -> [(point or None, probability)]``.  The slip model of
DESIGN.md is one such outcome model; the physics-estimated MDP passes its
own.  :func:`waypoint_mdp` and :func:`lattice_mdp` make the task from keyword
arguments.

Modelling choices (the paper leaves them open; see DESIGN.md):

* **States.**  The first states are the board points in their canonical order
  (paper numbers 1..W for :func:`waypoint_mdp`, row-major ``"r,c"`` for
  :func:`lattice_mdp`), followed by **one extra terminal state labelled
  ``"off"``**: the robot is lost at the edge.  Index ``W`` (or ``size**2``)
  is ``"off"``.
* **Rewards** sit on transitions ``r(s, a, s')``: ``goal_reward`` for entering
  the goal, ``edge_reward`` for entering ``"off"``, ``step_reward`` for every
  other transition (a STAY and a blocked move included).  The goal reward
  replaces the step reward, it is not added to it.
* **Goal and "off" are terminal** (value 0, episode ends).
* **Obstacles** are blocked board points.  A move (or slip) into one leaves
  the robot where it was, with ``step_reward``.  Obstacle states stay in the
  state list, so indices never shift, but they are unreachable and marked
  terminal (value 0, no action matters there).
* **Stochastic case** (the slip model): the intended move happens with
  probability ``slip[0]`` (0.8), no motion with ``slip[1]`` (0.1), and each of
  the two neighbouring directions (45° either side on the lattice, i.e. the
  two diagonals adjacent to the intended one on the waypoint board) with
  ``slip[2]`` (0.05).  Outcomes that leave the board go to ``"off"``.
  STAY always stays.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import Lattice, as_lattice
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.task import (
    CASES,
    PAPER_SLIP,
    RANDOM,
    BoardTask,
    check_slip,
    lattice_label,
    paper_goal,
    paper_start,
)

__all__ = [
    "CASES", "OFF", "PAPER_SLIP", "BoardTask", "Outcomes", "board_mdp", "lattice_label", "lattice_mdp", "motion_mdp",
    "paper_goal", "paper_start", "slip_outcomes", "waypoint_label", "waypoint_mdp",
]

#: Label of the absorbing terminal state "robot lost at the edge".
OFF = "off"

#: An outcome model: ``(r, c, action) -> [((r2, c2) or None, probability), ...]``;
#: ``None`` (or a point off the lattice) means the robot leaves the board.
Outcomes = Callable[[int, int, str], Sequence[tuple[tuple[int, int] | None, float]]]

# Neighbouring directions of each move, 45 degrees either side, for the slip.
_RING = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
_WAYPOINT_RING = ("NE", "SE", "SW", "NW")


def waypoint_label(board, r: int, c: int) -> int:
    """Paper state number (the waypoint MDP's label) of lattice point ``(r, c)`` of ``board`` (an int or a Lattice)."""
    return as_lattice(board).waypoint_number(r, c)


def slip_outcomes(lattice: Lattice, ring: Sequence[str], case: str, slip=PAPER_SLIP) -> Outcomes:
    """Outcome model of the deterministic case or of the slip model.

    Parameters
    ----------
    lattice : Lattice
        The board.
    ring : sequence of str
        The moves in cyclic order; a move's neighbours are the entries on
        either side of it in this ring.
    case : {"deterministic", "stochastic"}
        Deterministic: the intended move always happens.
    slip : (float, float, float)
        Probabilities of the intended move, of no motion and of each
        neighbouring move (stochastic case only).

    Returns
    -------
    callable
        ``(r, c, action) -> [((r2, c2) or None, p), ...]``; STAY always stays.
    """
    _checks.choice(case, "case", CASES)
    p_move, p_none, p_side = check_slip(slip)
    ring = tuple(ring)

    def dest(r: int, c: int, action: str):
        r2, c2 = lattice.step(r, c, action)
        return (r2, c2) if lattice.contains(r2, c2) else None

    def outcomes(r: int, c: int, action: str):
        if action == "STAY":
            return [((r, c), 1.0)]
        if case == "deterministic":
            return [(dest(r, c, action), 1.0)]
        k = ring.index(action)
        left, right = ring[(k - 1) % len(ring)], ring[(k + 1) % len(ring)]
        return [
            (dest(r, c, action), p_move),
            ((r, c), p_none),
            (dest(r, c, left), p_side),
            (dest(r, c, right), p_side),
        ]

    return outcomes


def board_mdp(task: BoardTask, outcomes: Outcomes | None = None) -> TabularMDP:
    """The MDP of a task (see the module docstring for the rules).

    Parameters
    ----------
    task : BoardTask
        Board, states, goal, obstacles, rewards, slip model and discount.
    outcomes : callable, optional
        ``(r, c, action) -> [((r2, c2) or None, p), ...]`` replacing the slip
        model, called for every non-terminal board point and every action
        (STAY included).  Outcomes must be states of the task, ``None`` or
        off-lattice points (off the board).

    Returns
    -------
    TabularMDP
        ``K + 1`` states: the task's points in order (paper numbers ``1..W``
        on the waypoint board, ``"r,c"`` at index ``r * size + c`` on the
        whole lattice), then ``"off"``.  Terminal: the goal, ``"off"`` and
        the obstacles.
    """
    if task.goal == RANDOM:
        raise BadInput("a task with a random goal has no single MDP; give the goal point")
    return _assemble(task, outcomes, task.goal_index)


def motion_mdp(task: BoardTask) -> TabularMDP:
    """The task's motion with no goal: every board point moves, only ``"off"`` (and obstacles) absorb.

    The goal of a task is absorbing, so its own rows carry no motion; an env
    whose goal changes between episodes (Pixels-v0 with ``goal="random"``)
    samples this MDP and scores against its current goal itself.
    Rewards: ``step_reward`` and ``edge_reward`` (entering the goal is not special).
    """
    return _assemble(task, None, None)


def _assemble(task: BoardTask, outcomes: Outcomes | None, goal: int | None) -> TabularMDP:
    """Build the MDP of ``task`` from an outcome model; ``goal`` is a state index or None (no goal)."""
    lattice, points = task.lattice, task.points
    actions = task.actions
    model = outcomes if outcomes is not None else slip_outcomes(
        lattice, _WAYPOINT_RING if task.states == "waypoint" else _RING, task.case, task.slip
    )
    K = len(points)
    off = K
    index = {(int(r), int(c)): k for k, (r, c) in enumerate(points)}
    blocked = {task.index(o) for o in task.obstacles}
    s_l, a_l, n_l, p_l, r_l = [], [], [], [], []
    for s, (r, c) in enumerate(points):
        r, c = int(r), int(c)
        if s == goal or s in blocked:
            _self_loops(s, len(actions), s_l, a_l, n_l, p_l, r_l)
            continue
        for a, act in enumerate(actions):
            for s2, p in _outcome_states(model, lattice, index, blocked, r, c, s, act, off).items():
                s_l.append(s)
                a_l.append(a)
                n_l.append(s2)
                p_l.append(p)
                r_l.append(task.edge_reward if s2 == off else task.goal_reward if s2 == goal else task.step_reward)
    _self_loops(off, len(actions), s_l, a_l, n_l, p_l, r_l)
    terminal = np.zeros(K + 1, dtype=bool)
    terminal[[off, *sorted(blocked)] + ([] if goal is None else [goal])] = True
    label = "custom" if outcomes is not None else task.case
    return TabularMDP.from_transitions(
        K + 1, len(actions), s_l, a_l, n_l, p_l, r_l,
        gamma=task.gamma, terminal=terminal, states=[*(task.label(pt) for pt in points), OFF], actions=actions,
        name=f"{task.states}-{task.board.dims}-{label}",
    )


def _outcome_states(model, lattice, index, blocked, r, c, s, act, off) -> dict[int, float]:
    """Next-state index -> probability of action ``act`` from state ``s`` at ``(r, c)`` (zero outcomes dropped)."""
    acc: dict[int, float] = {}
    for dest, p in model(r, c, act):
        p = float(p)
        if p == 0.0:
            continue
        if dest is None or not lattice.contains(int(dest[0]), int(dest[1])):
            s2 = off
        else:
            key = (int(dest[0]), int(dest[1]))
            if key not in index:
                raise BadInput(
                    f"outcome {key} of action {act} from ({r}, {c}) is not a state of this MDP "
                    f"(waypoint MDPs only reach centres and corners); map it to a state or None"
                )
            s2 = index[key]
            if s2 in blocked:
                s2 = s  # the obstacle stops the robot where it was
        acc[s2] = acc.get(s2, 0.0) + p
    return acc


def _self_loops(s: int, A: int, *lists) -> None:
    # Terminal rows are ignored by solvers; written out explicitly (reward 0)
    # so every row of the matrix is a proper distribution.
    s_l, a_l, n_l, p_l, r_l = lists
    s_l.extend([s] * A)
    a_l.extend(range(A))
    n_l.extend([s] * A)
    p_l.extend([1.0] * A)
    r_l.extend([0.0] * A)


def waypoint_mdp(
    board,
    case: str = "deterministic",
    *,
    step_reward: float = -5.0,
    goal_reward: float = 500.0,
    edge_reward: float = -500.0,
    gamma: float = 0.9,
    goal=None,
    obstacles: Iterable = (),
    outcomes: Outcomes | None = None,
    slip=PAPER_SLIP,
) -> TabularMDP:
    """The paper's waypoint MDP on a coil board.

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board (11 for the paper: 265 waypoints;
        4: 41), or any ``rows`` × ``cols`` board.
    case : {"deterministic", "stochastic"}
        Deterministic moves, or the slip model (ignored when ``outcomes`` is given).
    step_reward, goal_reward, edge_reward : float
        Reward of an ordinary transition (the paper's case 1: −5, case 2: −15),
        of entering the goal (+500) and of leaving the board (−500).
    gamma : float
        Discount factor.
    goal : int or (int, int), optional
        Goal as a paper state number or a lattice point; default the centre
        of coil (1, 1), lattice (1, 1), state ``cols + 2``.
    obstacles : iterable of int or (int, int)
        Blocked waypoints (paper numbers or lattice points).
    outcomes : callable, optional
        Replaces the slip model, as in :func:`board_mdp`; outcomes must be
        waypoints, ``None`` or off-lattice points.
    slip : (float, float, float)
        Intended move, no motion, each neighbouring diagonal.

    Returns
    -------
    TabularMDP
        ``W + 1`` states: paper numbers ``1..W`` (ints, index ``k - 1``)
        then ``"off"``; actions ``WAYPOINT_ACTIONS`` by name.  Terminal: the
        goal, ``"off"`` and the obstacles.
    """
    # An MDP has no start of its own: the learner or the env picks it.
    task = BoardTask(board, case, "waypoint", step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward,
                     slip=slip, gamma=gamma, goal=goal, start=RANDOM, obstacles=tuple(obstacles))
    return board_mdp(task, outcomes)


def lattice_mdp(
    board,
    case: str = "deterministic",
    *,
    step_reward: float = -0.01,
    goal_reward: float = 1.0,
    edge_reward: float = -1.0,
    gamma: float = 0.9,
    goal=None,
    obstacles: Iterable = (),
    outcomes: Outcomes | None = None,
    slip=PAPER_SLIP,
) -> TabularMDP:
    """The whole-lattice MDP (pixel simulator, DQN): ``(2 rows + 1)(2 cols + 1)`` points, 9 actions.

    The default rewards are the paper's 5 : 500 : 500 ratio scaled to a unit
    goal reward (−0.01 per step, +1 goal, −1 off the board), a scale DQN
    trains well on; pass ``step_reward=-5, goal_reward=500, edge_reward=-500``
    for the paper's values.  (A step cost as large as the edge penalty would
    make leaving the board the best thing to do from far away.)

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board (11: 23×23 = 529 points), or any board.
    case : {"deterministic", "stochastic"}
        Deterministic moves, or the slip model: intended move, no motion, and
        each compass direction 45° either side of the intended one.
    step_reward, goal_reward, edge_reward, gamma
        As in :func:`waypoint_mdp`.
    goal : (int, int) or "r,c", optional
        Goal lattice point; default the centre of coil (1, 1), ``(1, 1)``.
    obstacles : iterable of (int, int) or "r,c"
        Blocked lattice points.
    outcomes : callable, optional
        Replaces the slip model, as in :func:`board_mdp`.
    slip : (float, float, float)
        Intended move, no motion, each neighbouring direction.

    Returns
    -------
    TabularMDP
        ``H * W + 1`` states (``(H, W)`` the lattice's shape): ``"r,c"`` at index ``r * W + c``, then
        ``"off"``; actions ``LATTICE_ACTIONS`` by name.
    """
    task = BoardTask(board, case, "lattice", step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward,
                     slip=slip, gamma=gamma, goal=goal, start=RANDOM, obstacles=tuple(obstacles))
    return board_mdp(task, outcomes)
