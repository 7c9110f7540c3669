"""MDPs of the coil board: the paper's waypoint problem and the whole lattice.

Both builders share one assembly routine, :func:`_assemble`, that turns a
per-move outcome model ``(r, c, action) -> [(point or None, probability)]``
into a :class:`~coilbot.mdp.model.TabularMDP`.  The slip model of DESIGN.md is
one such outcome model; the physics-estimated MDP passes its own.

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

from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, WAYPOINT_ACTIONS, Lattice
from coilbot.mdp.model import TabularMDP

#: Label of the absorbing terminal state "robot lost at the edge".
OFF = "off"

#: Default slip model: (intended move, no motion, each neighbouring direction).
PAPER_SLIP: tuple[float, float, float] = (0.8, 0.1, 0.05)

#: Cases understood by the builders.
CASES: tuple[str, ...] = ("deterministic", "stochastic")

#: An outcome model: ``(r, c, action) -> [((r2, c2) or None, probability), ...]``;
#: ``None`` (or a point off the lattice) means the robot leaves the board.
Outcomes = Callable[[int, int, str], Sequence[tuple[tuple[int, int] | None, float]]]

# Neighbouring directions of each move, 45 degrees either side, for the slip.
_RING = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")
_WAYPOINT_RING = ("NE", "SE", "SW", "NW")


def paper_start(n: int) -> tuple[int, int]:
    """Lattice point of the paper's default start, the centre of coil ``(n, n)``."""
    return Lattice(n).coil_centre(n, n)


def paper_goal(n: int) -> tuple[int, int]:
    """Lattice point of the paper's default goal, the centre of coil ``(1, 1)``."""
    return Lattice(n).coil_centre(1, 1)


def waypoint_label(n: int, r: int, c: int) -> int:
    """Paper state number (the waypoint MDP's state label) of lattice point ``(r, c)``."""
    return Lattice(n).waypoint_number(r, c)


def lattice_label(r: int, c: int) -> str:
    """State label ``"r,c"`` of a lattice point in :func:`lattice_mdp`."""
    return f"{int(r)},{int(c)}"


def _check_slip(slip) -> tuple[float, float, float]:
    try:
        p_move, p_none, p_side = (float(x) for x in slip)
    except (TypeError, ValueError):
        raise BadInput(f"slip must be three probabilities (intended, no motion, each neighbour), got {slip!r}") from None
    if min(p_move, p_none, p_side) < 0 or abs(p_move + p_none + 2 * p_side - 1.0) > 1e-9:
        raise BadInput(
            f"slip probabilities must be >= 0 with intended + none + 2*neighbour = 1, got {slip!r} "
            f"(sum {p_move + p_none + 2 * p_side:g}); the paper's is (0.8, 0.1, 0.05)"
        )
    return p_move, p_none, p_side


def _check_case(case: str) -> str:
    if case not in CASES:
        raise BadInput(f"case must be one of {', '.join(CASES)}, got {case!r}")
    return case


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
    _check_case(case)
    p_move, p_none, p_side = _check_slip(slip)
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


def _assemble(
    lattice: Lattice,
    points: np.ndarray,
    labels: list,
    actions: Sequence[str],
    outcomes: Outcomes,
    goal: int,
    blocked: set[int],
    *,
    step_reward: float,
    goal_reward: float,
    edge_reward: float,
    gamma: float,
    name: str,
) -> TabularMDP:
    """Build the MDP from an outcome model (see the module docstring for the rules).

    ``points`` (K, 2) are the board states in order, ``goal`` and ``blocked``
    are indices into them; state ``K`` is ``"off"``.
    """
    K = len(points)
    off = K
    index = {(int(r), int(c)): k for k, (r, c) in enumerate(points)}
    s_l, a_l, n_l, p_l, r_l = [], [], [], [], []
    for s, (r, c) in enumerate(points):
        r, c = int(r), int(c)
        if s == goal or s in blocked:
            _self_loops(s, len(actions), s_l, a_l, n_l, p_l, r_l)
            continue
        for a, act in enumerate(actions):
            acc: dict[int, float] = {}
            for dest, p in outcomes(r, c, act):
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
            for s2, p in acc.items():
                s_l.append(s)
                a_l.append(a)
                n_l.append(s2)
                p_l.append(p)
                r_l.append(edge_reward if s2 == off else goal_reward if s2 == goal else step_reward)
    _self_loops(off, len(actions), s_l, a_l, n_l, p_l, r_l)
    terminal = np.zeros(K + 1, dtype=bool)
    terminal[[goal, off, *sorted(blocked)]] = True
    return TabularMDP.from_transitions(
        K + 1, len(actions), s_l, a_l, n_l, p_l, r_l,
        gamma=gamma, terminal=terminal, states=[*labels, OFF], actions=tuple(actions), name=name,
    )


def _self_loops(s: int, A: int, *lists) -> None:
    # Terminal rows are ignored by solvers; written out explicitly (reward 0)
    # so every row of the matrix is a proper distribution.
    s_l, a_l, n_l, p_l, r_l = lists
    s_l.extend([s] * A)
    a_l.extend(range(A))
    n_l.extend([s] * A)
    p_l.extend([1.0] * A)
    r_l.extend([0.0] * A)


def _as_int(x, what: str) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise BadInput(f"{what} must be an integer paper state number, got {x!r}")
    return int(x)


def _waypoint_index(lattice: Lattice, spec, what: str) -> int:
    """0-based waypoint index of a paper number or an ``(r, c)`` pair."""
    if isinstance(spec, (tuple, list, np.ndarray)) and len(spec) == 2:
        return lattice.waypoint_number(int(spec[0]), int(spec[1])) - 1
    number = _as_int(spec, what)
    if not 1 <= number <= lattice.n_waypoints:
        raise BadInput(
            f"{what} must be a waypoint state in 1..{lattice.n_waypoints} on a {lattice.n}x{lattice.n} board, got {number}"
        )
    return number - 1


def waypoint_mdp(
    n: int,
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
    """The paper's waypoint MDP on an ``n``×``n`` board.

    Parameters
    ----------
    n : int
        Coils per side (11 for the paper: 265 waypoints; 4: 41).
    case : {"deterministic", "stochastic"}
        Deterministic moves, or the slip model (ignored when ``outcomes`` is given).
    step_reward, goal_reward, edge_reward : float
        Reward of an ordinary transition (the paper's case 1: −5, case 2: −15),
        of entering the goal (+500) and of leaving the board (−500).
    gamma : float
        Discount factor.
    goal : int or (int, int), optional
        Goal as a paper state number or a lattice point; default the centre
        of coil (1, 1), lattice (1, 1), state ``n + 2``.
    obstacles : iterable of int or (int, int)
        Blocked waypoints (paper numbers or lattice points).
    outcomes : callable, optional
        ``(r, c, action) -> [((r2, c2) or None, p), ...]`` replacing the slip
        model, called for every non-terminal waypoint and every action
        (STAY included).  Outcomes must be waypoints, ``None`` or off-lattice
        points (off the board).
    slip : (float, float, float)
        Intended move, no motion, each neighbouring diagonal.

    Returns
    -------
    TabularMDP
        ``W + 1`` states: paper numbers ``1..W`` (ints, index ``k - 1``)
        then ``"off"``; actions ``WAYPOINT_ACTIONS`` by name.  Terminal: the
        goal, ``"off"`` and the obstacles.
    """
    lat = Lattice(n)
    _check_case(case)
    goal_k = _waypoint_index(lat, lat.coil_centre(1, 1) if goal is None else goal, "goal")
    blocked = {_waypoint_index(lat, o, "obstacle") for o in obstacles}
    if goal_k in blocked:
        raise BadInput(f"goal state {goal_k + 1} is also listed as an obstacle; remove one of them")
    model = outcomes if outcomes is not None else slip_outcomes(lat, _WAYPOINT_RING, case, slip)
    label = "custom" if outcomes is not None else case
    return _assemble(
        lat, lat.waypoints, [int(k) for k in range(1, lat.n_waypoints + 1)], WAYPOINT_ACTIONS, model, goal_k, blocked,
        step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward, gamma=gamma,
        name=f"waypoint-{n}x{n}-{label}",
    )


def _lattice_index(lattice: Lattice, spec, what: str) -> int:
    """Row-major index of a lattice point given as ``(r, c)`` or ``"r,c"``."""
    return lattice.point_index(*lattice.parse_point(spec, what))


def lattice_mdp(
    n: int,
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
    """The whole-lattice MDP (pixel simulator, DQN): ``(2n+1)**2`` points, 9 actions.

    The default rewards are the paper's 5 : 500 : 500 ratio scaled to a unit
    goal reward (−0.01 per step, +1 goal, −1 off the board), a scale DQN
    trains well on; pass ``step_reward=-5, goal_reward=500, edge_reward=-500``
    for the paper's values.  (A step cost as large as the edge penalty would
    make leaving the board the best thing to do from far away.)

    Parameters
    ----------
    n : int
        Coils per side (11: 23×23 = 529 points).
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
        Replaces the slip model, as in :func:`waypoint_mdp`.
    slip : (float, float, float)
        Intended move, no motion, each neighbouring direction.

    Returns
    -------
    TabularMDP
        ``size**2 + 1`` states: ``"r,c"`` at index ``r * size + c``, then
        ``"off"``; actions ``LATTICE_ACTIONS`` by name.
    """
    lat = Lattice(n)
    _check_case(case)
    goal_k = _lattice_index(lat, (1, 1) if goal is None else goal, "goal")
    blocked = {_lattice_index(lat, o, "obstacle") for o in obstacles}
    if goal_k in blocked:
        raise BadInput(f"goal {lattice_label(*lat.index_point(goal_k))} is also listed as an obstacle; remove one of them")
    points = np.array([(r, c) for r in range(lat.size) for c in range(lat.size)], dtype=np.int64)
    model = outcomes if outcomes is not None else slip_outcomes(lat, _RING, case, slip)
    label = "custom" if outcomes is not None else case
    return _assemble(
        lat, points, [lattice_label(r, c) for r, c in points], LATTICE_ACTIONS, model, goal_k, blocked,
        step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward, gamma=gamma,
        name=f"lattice-{n}x{n}-{label}",
    )
