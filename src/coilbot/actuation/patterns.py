"""Coil patterns for waypoint moves, found with the simulator and verified under noise.

Sign convention: positive current attracts the north-up magnet (counter-
clockwise seen from above), negative current repels it.  A south-up robot
(:attr:`coilbot.physics.robot.Robot.polarity` = -1) is driven by the same
patterns with every current negated (``pattern_for_move(..., polarity=-1)``;
every function here that takes a simulator signs them for its robot): the
force on it is the same, since it is linear in both the moment and the
currents.

The patterns rest on two facts of the coil field (see
``coilbot.physics`` and the potential-landscape figure):

* an attracting coil holds the robot at its centre, pressed to the glass;
* the return flux just outside a *repelling* coil is aligned with the
  magnet, so repelling coils pull the robot toward their outer traces and
  press it down; the four repelling coils around a corner make the corner a
  stable minimum.

**Centre → corner** (robot on coil C, target corner K shared by C and three
other coils).  Switching C to repel at once would start the robot on a
hilltop, pushed *up* several times its weight.  Instead:

1. *pull*: C off, the other three coils around K repel.  Their return flux
   draws the robot off C's centre toward K, to a point about 1.2 mm along
   the diagonal, pressed down by ~2 mN;
2. *ramp*: C's repelling current steps up in fractions of full current;
   the equilibrium walks out to K, always outside C's repelling core;
3. *hold*: all four repel; the robot settles at K.

**Corner → centre** (robot on corner K, target centre C):

1. *push*: C off, the other three coils around K repel: the robot slides
   off the corner into C (the same equilibrium as step 1 above);
2. *attract*: C attracts at full current and the other three repel weakly;
   the robot settles at C's centre, pressed down hard.

Attracting C directly from K would lift the magnet (just outside an
attracting coil the field points against the moment) and tip it.

**Tipping.**  At 1 A the field's torque on the magnet is ~3.3 times what
gravity alone could resist about the rim, but the same patterns press the
magnet down with 1-5 times its weight, and against that normal force the
tipping ratio stays below 0.65 (the bar :class:`~coilbot.actuation.verify.MoveReport` checks).  The
overdamped, frictionless motion retraces the same path when every current
is scaled by ``k`` and every duration by ``1/k`` (:meth:`PatternParams.scaled`);
at ``k <= 0.3`` gravity alone keeps the magnet flat, at 3.3× the move time.

**STAY** holds: C attracts (at a centre) or the coils around K repel (at a
corner).

Moves whose target is off the lattice have no pattern (nothing to drive).
Moves near the board edge use whichever coils exist, plus *mirror* coils:
for centre → corner, each corner coil that lies off the board is replaced
by its mirror image through the robot's coil, which attracts, pushing the
robot toward the edge corner.  An edge corner cannot be held exactly: with
coils on one side only, the return-flux maximum lies about 1 mm beyond the
edge, where the robot settles, outside every coil.  From there corner →
centre slides it along the edge (the target and the mirrors, through the
target, of the two corner coils beside it repel), then lets the target
attract weakly (0.2 of full current for 3.5 s: from outside a coil a
full-current pull would lift and tip the magnet), then at full current.  Edge results are reported
by :func:`~coilbot.actuation.verify.verify_move`, not assumed.  All durations are for the default drag
(:data:`coilbot.physics.simulator.DEFAULT_DRAG`); they scale linearly with
drag and inversely with the current scale.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, Lattice

#: A move is a success when it ends this close to the target waypoint, m.
SUCCESS_RADIUS = 0.5e-3


@dataclass(frozen=True)
class PatternParams:
    """Tuned numbers of the patterns (currents in A, durations in s at the default drag).

    Parameters
    ----------
    current : float
        Full coil current.
    pull_time : float
        Centre → corner step 1.
    ramp : tuple of float
        Fractions of full repelling current of C in step 2, one phase each.
    ramp_time : float
        Length of each ramp phase.
    hold_time : float
        Centre → corner step 3.
    push_time : float
        Corner → centre step 1.
    attract_ramp : tuple of float
        Fractions of full attracting current of the target coil in step 2, one phase each.
    attract_time : float
        Length of each phase of step 2.
    attract_others : float
        Repelling fraction of the three other corner coils during step 2.
    stay_time : float
        Length of a STAY.
    edge_pull : float
        Centre → corner at the board edge: each coil of the corner that lies
        off the board is replaced by its mirror image through the robot's coil,
        which *attracts* at this fraction of full current throughout (outside
        an attracting coil the robot is pushed away, toward the corner).
    edge_pull_time : float
        Length of the pull phase of a centre → corner move with mirror coils
        (at full current; see ``edge_current``).
    edge_current : float
        Moves at the board edge run at this fraction of full current (every
        duration divided by it): with coils on one side only the magnet is
        pressed down weakly and would tip at full current.  For corner →
        centre this applies to the slide.
    edge_slide_time, edge_settle_time : float
        Corner → centre from a board-edge corner: slide (target and mirrored
        side coils repel) and settle (target attracts at full current).
    edge_enter, edge_enter_time : tuple of float
        Between slide and settle, the target attracts at these fractions of
        full current for these times: weak at first, since from outside a
        coil a strong pull lifts and tips the magnet.
    """

    current: float = 1.0
    pull_time: float = 0.7
    ramp: tuple[float, ...] = (0.15, 0.35, 0.6, 0.85)
    ramp_time: float = 0.06
    hold_time: float = 0.2
    push_time: float = 0.5
    attract_ramp: tuple[float, ...] = (0.5, 1.0)
    attract_time: float = 0.15
    attract_others: float = 0.3
    stay_time: float = 0.25
    edge_pull: float = 0.6
    edge_pull_time: float = 1.2
    edge_current: float = 0.3
    edge_slide_time: float = 1.0
    edge_enter: tuple[float, ...] = (0.15,)
    edge_enter_time: tuple[float, ...] = (4.5,)
    edge_settle_time: float = 0.4

    def scaled(self, current: float) -> "PatternParams":
        """The same pattern at another full current: durations (the ``*_time`` fields) scale as ``1 / current``."""
        return replace(self.stretched(self.current / current), current=current)

    def stretched(self, factor: float) -> "PatternParams":
        """The same pattern with every duration times ``factor`` (the ``*_time`` fields), currents kept.

        Overdamped motion at ``factor`` times the drag follows the same path
        in ``factor`` times the time.
        """
        factor = _checks.positive_float(factor, "duration factor")
        times = {f.name: getattr(self, f.name) for f in fields(self) if f.name.endswith("_time")}
        return replace(self, **{name: tuple(t * factor for t in v) if isinstance(v, tuple) else v * factor
                                for name, v in times.items()})


DEFAULT_PARAMS = PatternParams()

#: The default patterns at 0.28 A, durations stretched 1/0.28: the same paths, with
#: the field's tipping torque below what gravity alone resists (about 3.6 s per move).
GRAVITY_SAFE_PARAMS = DEFAULT_PARAMS.scaled(0.28)


@dataclass(frozen=True, eq=False)
class ActuationPattern:
    """The coil currents that carry out one waypoint move.

    The pattern keeps every coil *slot* of the full move, including coils
    that would lie off the board; ``present`` marks the slots that exist and
    are driven.  :attr:`coils` and :attr:`currents` are the driven ones.

    Attributes
    ----------
    start, target : (int, int)
        Lattice points of the move.
    action : str
        Move name (``WAYPOINT_ACTIONS``).
    slots : tuple of (int, int)
        Every coil ``(i, j)`` (1-based) of the full pattern, possibly off the board.
    slot_currents : ndarray, shape (P, K)
        Current of each slot in each phase, A (positive attracts).
    durations : ndarray, shape (P,)
        Length of each phase, s.
    phase_names : tuple of str
        What each phase does.
    present : ndarray of bool, shape (K,)
        Whether each slot is a coil on the board.
    """

    start: tuple[int, int]
    action: str
    target: tuple[int, int]
    slots: tuple[tuple[int, int], ...]
    slot_currents: np.ndarray
    durations: np.ndarray
    phase_names: tuple[str, ...]
    present: np.ndarray

    @property
    def coils(self) -> tuple[tuple[int, int], ...]:
        """Driven coils, 1-based ``(i, j)``, all on the board."""
        return tuple(ij for ij, on in zip(self.slots, self.present) if on)

    @property
    def currents(self) -> np.ndarray:
        """Current of each driven coil in each phase, shape (P, J), A."""
        return self.slot_currents[:, self.present]

    @property
    def missing(self) -> tuple[tuple[int, int], ...]:
        """Coils the full pattern would drive that lie off the board."""
        return tuple(ij for ij, on in zip(self.slots, self.present) if not on)

    @property
    def duration(self) -> float:
        """Total length, s."""
        return float(np.sum(self.durations))

    @property
    def interior(self) -> bool:
        """Whether every coil of the full pattern exists."""
        return bool(np.all(self.present))

    def coil_xy(self, board: CoilArray) -> np.ndarray:
        """Board coordinates of the driven coils, shape (J, 2), m."""
        ij = np.array(self.coils, dtype=np.int64).reshape(-1, 2)
        return board.coil_xy(ij[:, 0], ij[:, 1])

    def as_grid(self, rows: int, cols: int | None = None) -> np.ndarray:
        """Currents of every phase on a ``rows``×``cols`` board (``cols`` default ``rows``), shape (P, rows, cols), A.

        Entry ``[p, i - 1, j - 1]`` is coil ``(i, j)``'s current in phase ``p``;
        undriven coils are 0.
        """
        cols = rows if cols is None else cols
        ij = np.array(self.coils, dtype=np.int64).reshape(-1, 2)
        outside = (ij[:, 0] > rows) | (ij[:, 1] > cols)
        if outside.any():
            raise BadInput(f"the pattern drives coil {tuple(ij[outside][0])}, outside a {rows}x{cols} board")
        grid = np.zeros((len(self.durations), rows, cols))
        grid[:, ij[:, 0] - 1, ij[:, 1] - 1] = self.currents
        return grid

    def as_dict(self) -> dict:
        """JSON-ready description (currents in A, durations in s)."""
        return {
            "start": list(self.start),
            "action": self.action,
            "target": list(self.target),
            "coils": [list(c) for c in self.coils],
            "phases": [
                {"name": n, "duration_s": float(d), "currents_A": [float(x) for x in row]}
                for n, d, row in zip(self.phase_names, self.durations, self.currents)
            ],
            "missing_coils": [list(c) for c in self.missing],
        }


def coil_array(board) -> CoilArray:
    """The :class:`CoilArray` of a board given as a CoilArray or a Lattice (default coil geometry)."""
    if isinstance(board, CoilArray):
        return board
    if isinstance(board, Lattice):
        return CoilArray(board.rows, board.cols, pitch=board.pitch)
    raise BadInput(f"expected a CoilArray or Lattice, got {type(board).__name__}")


def params_for(sim, base: PatternParams = DEFAULT_PARAMS, *, current: float | None = None) -> PatternParams:
    """``base`` for a simulator's board, magnet and oil: the patterns that follow from a board file.

    At ``current`` (default the board's coil limit ``sim.coils.max_current``;
    :meth:`PatternParams.scaled`), every duration stretched by
    ``sim.drag / DEFAULT_DRAG`` (the tuned durations are for the default
    drag).  The default board gives ``base`` back, number for number.  (The
    robot's orientation signs the currents in :func:`pattern_for_move`.)

    Parameters
    ----------
    sim : coilbot.physics.simulator.Simulator or coilbot.boardfile.Board
        Anything with the board (``coils``), the magnet (``robot``) and the ``drag``.
    base : PatternParams
        Tuned numbers at ``base.current`` and the default drag.
    current : float, optional
        Full current of the patterns, A, at most the coil limit (a board
        file's ``pattern_current_A``: stronger coils or magnets tip the
        magnet at full current).
    """
    from coilbot.physics.simulator import DEFAULT_DRAG

    limit = sim.coils.max_current
    current = limit if current is None else _checks.in_range(
        current, "pattern current", 0.0, limit, lo_open=True, unit="A, at most the coil limit")
    out = base.scaled(current) if current != base.current else base
    if sim.drag != DEFAULT_DRAG:
        out = out.stretched(sim.drag / DEFAULT_DRAG)
    return out


def check_board(sim, board) -> None:
    """BadInput unless ``sim`` simulates ``board`` (the same lattice)."""
    if coil_array(board).lattice != sim.coils.lattice:
        raise BadInput(f"the simulator's board ({sim.coils.lattice}) is not the board given "
                       f"({coil_array(board).lattice}); build the simulator for that board")


# -- one function per kind of move ------------------------------------------------
# Each returns the phases of the full pattern over coil slots that may lie off the
# board; pattern_for_move marks which exist.


@dataclass(frozen=True)
class _Phases:
    coils: list  # slots (i, j)
    currents: np.ndarray  # (P, K), A
    durations: list  # (P,), s
    names: list  # (P,)


def _coil_of(r: int, c: int) -> tuple[int, int]:
    # lattice centre (2i-1, 2j-1) -> coil (i, j)
    return (r + 1) // 2, (c + 1) // 2


def _corner_coils(K: tuple[int, int]) -> list[tuple[int, int]]:
    R, C = K
    return [_coil_of(R + dr, C + dc) for dr in (-1, 1) for dc in (-1, 1)]


def _hold(lat: Lattice, r: int, c: int, params: PatternParams) -> _Phases:
    # STAY: a centre attracts its own coil; a corner repels the (up to) four coils around it.
    full = params.current
    if lat.is_centre(r, c):
        rows = np.array([[full]], dtype=float)
        return _Phases([_coil_of(r, c)], rows, [params.stay_time], ["hold: attract own coil"])
    rows = np.array([[-full] * 4], dtype=float)
    return _Phases(_corner_coils((r, c)), rows, [params.stay_time], ["hold: repel the corner's coils"])


def _centre_to_corner(own: tuple[int, int], corner: tuple[int, int], params: PatternParams) -> _Phases:
    # pull (own coil off, the corner's other three repel), ramp own coil's repulsion, hold (all four repel)
    full = params.current
    others = [ij for ij in _corner_coils(corner) if ij != own]
    rows = [[0.0, -full, -full, -full]]
    names = ["pull: other corner coils repel"]
    durs = [params.pull_time]
    for f in params.ramp:
        rows.append([-f * full, -full, -full, -full])
        names.append(f"ramp: own coil repels at {f:g}")
        durs.append(params.ramp_time)
    rows.append([-full, -full, -full, -full])
    names.append("hold: all four corner coils repel")
    durs.append(params.hold_time)
    return _Phases([own, *others], np.array(rows, dtype=float), durs, names)


def _with_mirror_pushers(move: _Phases, arr: CoilArray, params: PatternParams) -> _Phases:
    # Centre -> corner at the edge: mirror each off-board corner coil through the robot's coil
    # (slot 0); the mirrors attract, pushing the robot toward the edge corner.
    full = params.current
    pivot = move.coils[0]
    support = []
    for i, j in move.coils[1:]:
        if arr.has_coil(i, j):
            continue
        mi = 2 * pivot[0] - i if not 1 <= i <= arr.rows else i
        mj = 2 * pivot[1] - j if not 1 <= j <= arr.cols else j
        if arr.has_coil(mi, mj) and (mi, mj) not in move.coils and (mi, mj) not in support:
            support.append((mi, mj))
    if not support:
        return move
    col = np.full((move.currents.shape[0], len(support)), params.edge_pull * full)
    col[-1] = 0.0  # the hold needs no push
    # With coils on one side only the magnet is pressed down weakly: run the whole move at
    # edge_current of full current (same path, durations / edge_current) so it never tips.
    k = params.edge_current
    rows = np.hstack([move.currents, col]) * k
    durs = [params.edge_pull_time / k] + [d / k for d in move.durations[1:]]
    return _Phases(move.coils + support, rows, durs, move.names)


def _corner_to_centre(own: tuple[int, int], others: list, params: PatternParams) -> _Phases:
    # push (target off, the corner's other three repel), then the target attracts, the others repel weakly
    full = params.current
    q = params.attract_others
    rows = [[0.0, -full, -full, -full]] + [[f * full, -q * full, -q * full, -q * full] for f in params.attract_ramp]
    names = ["push: other corner coils repel"] + [f"attract: target coil at {f:g}" for f in params.attract_ramp]
    durs = [params.push_time] + [params.attract_time] * len(params.attract_ramp)
    return _Phases([own, *others], np.array(rows, dtype=float), durs, names)


def _edge_corner_to_centre(own: tuple[int, int], others: list, params: PatternParams) -> _Phases:
    # Edge corner: the robot rests ~1 mm beyond the edge, outside every coil.  Slide it
    # along the edge with the target and the mirrors (through the target) of the two
    # corner coils beside it repelling, then let the target attract gently (a weak
    # pull from outside a coil lifts less than the weight), then fully.
    full = params.current
    side = [ij for ij in others if ij[0] == own[0] or ij[1] == own[1]]
    mirrors = [(2 * own[0] - i, 2 * own[1] - j) for i, j in side]
    zeros = [0.0] * len(mirrors)
    k = params.edge_current
    rows = [[-k * full] + [-k * full] * len(mirrors)]
    rows += [[a * full] + zeros for a in params.edge_enter] + [[full] + zeros]
    names = ["slide: target and mirrored side coils repel"]
    names += [f"enter: target attracts at {a:g}" for a in params.edge_enter] + ["settle: target attracts"]
    durs = [params.edge_slide_time / k, *params.edge_enter_time, params.edge_settle_time]
    return _Phases([own, *mirrors], np.array(rows, dtype=float), durs, names)


def _move_phases(arr: CoilArray, start: tuple[int, int], action: str, target, params: PatternParams) -> _Phases:
    lat = arr.lattice
    if action == "STAY":
        return _hold(lat, *start, params)
    if lat.is_centre(*start):
        return _with_mirror_pushers(_centre_to_corner(_coil_of(*start), target, params), arr, params)
    own = _coil_of(*target)
    others = [ij for ij in _corner_coils(start) if ij != own]
    if all(arr.has_coil(i, j) for i, j in others):
        return _corner_to_centre(own, others, params)
    return _edge_corner_to_centre(own, others, params)


def pattern_for_move(board, start, action: str, *, params: PatternParams = DEFAULT_PARAMS,
                     polarity: int = 1) -> ActuationPattern:
    """Coil pattern for one waypoint move.

    Parameters
    ----------
    board : CoilArray or Lattice
        The board.
    start : (int, int)
        Lattice point of the robot (a coil centre or a corner).
    action : str
        One of ``NE, SE, SW, NW, STAY``.
    params : PatternParams
        Tuned currents and durations (:func:`params_for` a simulator's board,
        magnet and oil).
    polarity : int
        The robot's: +1 north up, -1 south up (every current negated).

    Returns
    -------
    ActuationPattern

    Raises
    ------
    BadInput
        If ``start`` is not a waypoint, ``action`` is not a waypoint action, or
        the target lies off the lattice (no coil can drive that move).
    """
    arr = coil_array(board)
    lat = arr.lattice
    _checks.choice(polarity, "robot polarity", (1, -1), fix="+1 north up, -1 south up")
    r, c = (int(v) for v in start)
    if not lat.contains(r, c) or not lat.is_waypoint(r, c):
        h, w = lat.shape
        raise BadInput(f"start must be a waypoint (centre or corner) of the {h}x{w} lattice, got {start!r}")
    if action not in WAYPOINT_ACTIONS:
        raise BadInput(f"unknown waypoint move {action!r}; expected one of {', '.join(WAYPOINT_ACTIONS)}")
    target = lat.step(r, c, action)
    if not lat.contains(*target):
        raise BadInput(f"move {action} from {(r, c)} leaves the board: no coil pattern exists for it")
    move = _move_phases(arr, (r, c), action, target, params)
    present = np.array([arr.has_coil(i, j) for i, j in move.coils], dtype=bool)
    present.setflags(write=False)
    return ActuationPattern(
        start=(r, c),
        action=action,
        target=(int(target[0]), int(target[1])),
        slots=tuple(move.coils),
        slot_currents=-move.currents if polarity < 0 else move.currents,
        durations=np.array(move.durations, dtype=float),
        phase_names=tuple(move.names),
        present=present,
    )


def batch_patterns(board: CoilArray, patterns) -> tuple[np.ndarray, np.ndarray]:
    """Coil positions and currents of several patterns, one robot each, for one simulator run.

    Every pattern keeps its coil slots in order, padded to the longest pattern
    with idle coils; slots off the board are idle too (zero current, so their
    position is never used).  Keeping the slot columns fixed keeps each
    column's drawn current error with the same coil.

    Parameters
    ----------
    board : CoilArray
        The board.
    patterns : sequence of ActuationPattern, length N
        Patterns with the same number of phases P.

    Returns
    -------
    coil_xy : ndarray, shape (N, J, 2)
        Coil centres per robot, m.
    currents : ndarray, shape (P, N, J)
        Phase currents per robot, A.
    """
    if not patterns:
        raise BadInput("batch_patterns needs at least one pattern")
    phases = {len(p.durations) for p in patterns}
    if len(phases) != 1:
        raise BadInput(f"patterns run together must have the same number of phases, got {sorted(phases)}")
    J = max(len(p.slots) for p in patterns)
    xy = np.zeros((len(patterns), J, 2))
    amps = np.zeros((phases.pop(), len(patterns), J))
    for k, pat in enumerate(patterns):
        K = len(pat.slots)
        xy[k, np.flatnonzero(pat.present)] = pat.coil_xy(board)
        amps[:, k, :K] = pat.slot_currents * pat.present
    return xy, amps


def neighbourhood_pattern(board, start, action: str, *, coils: int = 9, staged: bool = True, push: float = 0.6,
                          params: PatternParams = DEFAULT_PARAMS) -> ActuationPattern:
    """Centre → corner with the target corner's four coils only, or with all nine coils around the robot.

    The paper (section II.A, Fig. 1(iv)(c)) says a centre → corner move needs
    "all nine neighbouring coils".  The nine are the robot's coil C and its
    eight neighbours.  The four around the target corner K (C and three
    others) repel, as in :func:`pattern_for_move`; the five on the far side
    *attract* at ``push`` of full current: the robot lies outside them, where
    an attracting coil's field points against the moment, so they push it
    toward K (the mirror coils at the board edge work the same way).

    Parameters
    ----------
    board : CoilArray or Lattice
    start : (int, int)
        A coil centre whose eight neighbouring coils all exist.
    action : str
        NE, SE, SW or NW.
    coils : {4, 9}
        The corner's four coils, or all nine.
    staged : bool
        True: :func:`pattern_for_move`'s pull → ramp → hold phases (with nine
        coils the five pushers are on during pull and ramp, off for the
        hold; four staged coils *are* ``pattern_for_move``).  False: one
        phase, every coil at its final current (the four at full repulsion)
        for the staged pattern's total time.
    push : float
        Attracting fraction of full current of the five far coils.
    params : PatternParams

    Returns
    -------
    ActuationPattern
        Slots: C, the corner's three other coils, then (nine) the five far
        coils in row-major order.
    """
    arr = coil_array(board)
    base = pattern_for_move(arr, start, action, params=params)
    i, j = _coil_of(*base.start)
    block = [(i + a, j + b) for a in (-1, 0, 1) for b in (-1, 0, 1)]
    if action == "STAY" or not arr.lattice.is_centre(*base.start) or not all(arr.has_coil(*ij) for ij in block):
        raise BadInput(f"a neighbourhood pattern moves from a coil centre with all eight neighbouring coils to a "
                       f"corner; got {action} from {tuple(base.start)} on the {arr.n}x{arr.n} board")
    if coils not in (4, 9):
        raise BadInput(f"coils must be 4 or 9, got {coils!r}")
    if not 0 <= push <= 1:
        raise BadInput(f"push must be a fraction of full current in [0, 1], got {push!r}")
    far = [ij for ij in block if ij not in base.slots] if coils == 9 else []
    full = params.current
    if staged:
        col = np.full((len(base.durations), len(far)), push * full)
        col[-1] = 0.0  # the hold needs no push
        rows, durs, names = np.hstack([base.slot_currents, col]), base.durations, base.phase_names
    else:
        rows = np.array([[-full] * 4 + [push * full] * len(far)])
        durs = np.array([base.duration])
        names = (f"one step: the corner's four coils repel{', the far five attract' if far else ''}",)
    slots = (*base.slots, *far)
    present = np.ones(len(slots), dtype=bool)
    present.setflags(write=False)
    return ActuationPattern(start=base.start, action=action, target=base.target, slots=slots,
                            slot_currents=rows, durations=np.asarray(durs, dtype=float), phase_names=tuple(names),
                            present=present)
