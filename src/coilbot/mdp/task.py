"""The task on a coil board: what the board MDPs and the board environments are built from.

A :class:`BoardTask` says what the robot must do: the board, which points are
states, the goal, the start, the obstacles, the rewards and the dynamics
(deterministic or the slip model).  It is validated once, when it is made;
:func:`~coilbot.mdp.builders.board_mdp` turns it into a TabularMDP and the
Gymnasium envs (Waypoint-v0, Lattice-v0, Pixels-v0) build one from their
keyword arguments, so all of them accept and refuse the same things.

Points are given as a lattice point ``(r, c)`` or ``"r,c"``, or, on the
waypoint board, as a paper state number; the task stores lattice points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, WAYPOINT_ACTIONS, Lattice, as_lattice

#: Default slip model: (intended move, no motion, each neighbouring direction).
PAPER_SLIP: tuple[float, float, float] = (0.8, 0.1, 0.05)

#: Cases understood by the builders.
CASES: tuple[str, ...] = ("deterministic", "stochastic")

#: State spaces: the paper's waypoints (centres and corners, 5 actions) or every lattice point (9 actions).
STATE_SPACES: tuple[str, ...] = ("waypoint", "lattice")

#: A start (or, for Pixels-v0, a goal) drawn afresh each episode.
RANDOM = "random"


def paper_start(board) -> tuple[int, int]:
    """Lattice point of the paper's default start, the centre of the bottom-right coil ``(rows, cols)``.

    ``board`` is coils per side (a square board: coil ``(n, n)``), a Lattice or a CoilArray.
    """
    lat = as_lattice(board)
    return lat.coil_centre(lat.rows, lat.cols)


def paper_goal(board) -> tuple[int, int]:
    """Lattice point of the paper's default goal, the centre of coil ``(1, 1)`` (``board``: as :func:`paper_start`)."""
    return as_lattice(board).coil_centre(1, 1)


def lattice_label(r: int, c: int) -> str:
    """State label ``"r,c"`` of a lattice point on the whole-lattice board."""
    return f"{int(r)},{int(c)}"


def check_slip(slip) -> tuple[float, float, float]:
    """The slip model ``(intended, no motion, each neighbour)`` as three floats summing (with 2x neighbour) to 1."""
    try:
        p_move, p_none, p_side = (float(x) for x in slip)
    except (TypeError, ValueError):
        raise BadInput(f"slip must be three probabilities (intended, no motion, each neighbour), got "
                       f"{slip!r}") from None
    if min(p_move, p_none, p_side) < 0 or abs(p_move + p_none + 2 * p_side - 1.0) > 1e-9:
        raise BadInput(
            f"slip probabilities must be >= 0 with intended + none + 2*neighbour = 1, got {slip!r} "
            f"(sum {p_move + p_none + 2 * p_side:g}); the paper's is (0.8, 0.1, 0.05)"
        )
    return p_move, p_none, p_side


@dataclass(frozen=True)
class BoardTask:
    """Reach a goal on a coil board (the defaults are the paper's task, DESIGN.md).

    Parameters
    ----------
    board : int, Lattice or CoilArray
        Coils per side of a square board, or any board (its lattice is kept;
        the coil geometry does not enter the task).
    case : {"deterministic", "stochastic"}
        Deterministic moves, or the slip model ``slip``.
    states : {"waypoint", "lattice"}
        The paper's waypoints (diagonal moves, :data:`~coilbot.layout.WAYPOINT_ACTIONS`)
        or the whole lattice (compass moves, :data:`~coilbot.layout.LATTICE_ACTIONS`).
    step_reward, goal_reward, edge_reward : float
        Reward of an ordinary transition, of entering the goal, of leaving the board.
    slip : (float, float, float)
        Intended move, no motion, each neighbouring direction.
    gamma : float
        Discount factor in [0, 1].
    goal : point, paper number, "random" or None
        Stored as a lattice point ``(r, c)`` (or ``"random"``); default the
        centre of coil (1, 1).
    start : point, paper number, "random" or None
        Stored likewise; default the centre of the bottom-right coil (rows, cols).
    obstacles : iterable of points or paper numbers
        Stored as a tuple of lattice points.
    """

    board: Lattice | int = 11
    case: str = "deterministic"
    states: str = "waypoint"
    step_reward: float = -5.0
    goal_reward: float = 500.0
    edge_reward: float = -500.0
    slip: tuple[float, float, float] = PAPER_SLIP
    gamma: float = 0.9
    goal: tuple[int, int] | str | None = None
    start: tuple[int, int] | str | None = None
    obstacles: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        put("board", as_lattice(self.board))
        put("case", _checks.choice(self.case, "case", CASES))
        put("states", _checks.choice(self.states, "states", STATE_SPACES))
        for name in ("step_reward", "goal_reward", "edge_reward"):
            put(name, _checks.finite_float(getattr(self, name), name))
        put("slip", check_slip(self.slip))
        put("gamma", _checks.in_range(self.gamma, "discount gamma", 0.0, 1.0))
        put("goal", self._point(paper_goal(self.board) if self.goal is None else self.goal, "goal", RANDOM))
        put("start", self._point(paper_start(self.board) if self.start is None else self.start, "start", RANDOM))
        put("obstacles", tuple(self._point(o, "obstacle") for o in self.obstacles))
        for what in ("goal", "start"):
            if getattr(self, what) in self.obstacles:
                raise BadInput(f"{what} {self.label(getattr(self, what))} is also listed as an obstacle; remove one of "
                               f"them")
        if self.start == self.goal != RANDOM:
            raise BadInput(f"start and goal are the same point {self.label(self.goal)}; choose another start or "
                           f"'random'")

    def _point(self, spec, what: str, *special: str):
        """Lattice point ``(r, c)`` of a point spec, checked to be a state of this task."""
        if isinstance(spec, str) and spec in special:
            return spec
        lat = self.lattice
        if self.states == "waypoint" and _checks.is_integer(spec):
            number = _checks.integer(spec, what, minimum=1, maximum=lat.n_waypoints,
                                     fix=f"paper state numbers of a {self.board.dims} board")
            return lat.waypoint_point(number)
        if not isinstance(spec, (str, tuple, list, np.ndarray)):
            form = ("a paper state number, " if self.states == "waypoint" else "") + "a lattice point 'r,c' or (r, c)"
            _checks.fail(what, form + "".join(f" or {s!r}" for s in special), spec)
        r, c = lat.parse_point(spec, what)
        if self.states == "waypoint" and not lat.is_waypoint(r, c):
            raise BadInput(f"{what} ({r}, {c}) is an edge midpoint, not a waypoint (coil centre or corner)")
        return r, c

    # -- the state space -----------------------------------------------------------

    @property
    def lattice(self) -> Lattice:
        """The board's lattice."""
        return self.board

    @property
    def n(self) -> int:
        """Coils per side of a square board (BadInput on a rectangular one)."""
        return self.board.n

    @property
    def actions(self) -> tuple[str, ...]:
        """Action labels, in the fixed order of :mod:`coilbot.layout`."""
        return WAYPOINT_ACTIONS if self.states == "waypoint" else LATTICE_ACTIONS

    @cached_property
    def points(self) -> np.ndarray:
        """Lattice point of every board state in state order, shape (K, 2) int (``"off"`` is state K)."""
        if self.states == "waypoint":
            return self.lattice.waypoints
        h, w = self.lattice.shape
        out = np.stack(np.divmod(np.arange(h * w), w), axis=1).astype(np.int64)
        out.setflags(write=False)
        return out

    def index(self, point) -> int:
        """State index of lattice point ``(r, c)``."""
        r, c = int(point[0]), int(point[1])
        if self.states == "waypoint":
            return self.lattice.waypoint_number(r, c) - 1
        return self.lattice.point_index(r, c)

    def label(self, point):
        """State label of lattice point ``(r, c)``: the paper number, or ``"r,c"`` on the whole lattice."""
        r, c = int(point[0]), int(point[1])
        return self.lattice.waypoint_number(r, c) if self.states == "waypoint" else lattice_label(r, c)

    @property
    def goal_index(self) -> int | None:
        """State index of the goal (None for a random goal)."""
        return None if self.goal == RANDOM else self.index(self.goal)

    @property
    def start_index(self) -> int | None:
        """State index of the start (None for a random start)."""
        return None if self.start == RANDOM else self.index(self.start)
