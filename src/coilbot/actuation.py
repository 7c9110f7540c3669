"""Coil patterns for waypoint moves, found with the simulator and verified under noise.

Sign convention: positive current attracts the north-up magnet (counter-
clockwise seen from above), negative current repels it.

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
tipping ratio stays below 0.65 (the bar :class:`MoveReport` checks).  The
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
by :func:`verify_move`, not assumed.  All durations are for the default drag
(:data:`coilbot.physics.simulator.DEFAULT_DRAG`); they scale linearly with
drag and inversely with the current scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot.errors import BadInput
from coilbot.layout import STEPS, WAYPOINT_ACTIONS, CoilArray, Lattice
from coilbot.physics.simulator import DEFAULT_DRAG, NOMINAL_NOISE, Noise, Rollout, Simulator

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
        """The same pattern at another full current: durations scale as ``1 / current``."""
        k = self.current / current
        return PatternParams(
            current=current,
            pull_time=self.pull_time * k,
            ramp=self.ramp,
            ramp_time=self.ramp_time * k,
            hold_time=self.hold_time * k,
            push_time=self.push_time * k,
            attract_ramp=self.attract_ramp,
            attract_time=self.attract_time * k,
            attract_others=self.attract_others,
            stay_time=self.stay_time * k,
            edge_pull=self.edge_pull,
            edge_pull_time=self.edge_pull_time * k,
            edge_current=self.edge_current,
            edge_slide_time=self.edge_slide_time * k,
            edge_enter=self.edge_enter,
            edge_enter_time=tuple(t * k for t in self.edge_enter_time),
            edge_settle_time=self.edge_settle_time * k,
        )


DEFAULT_PARAMS = PatternParams()

#: The default patterns at 0.28 A, durations stretched 1/0.28: the same paths, with
#: the field's tipping torque below what gravity alone resists (about 3.6 s per move).
GRAVITY_SAFE_PARAMS = DEFAULT_PARAMS.scaled(0.28)


@dataclass(frozen=True, eq=False)
class ActuationPattern:
    """The coil currents that carry out one waypoint move.

    Attributes
    ----------
    start, target : (int, int)
        Lattice points of the move.
    action : str
        Move name (``WAYPOINT_ACTIONS``).
    coils : tuple of (int, int)
        Driven coils, 1-based ``(i, j)``, all on the board.
    currents : ndarray, shape (P, J)
        Current of each coil in each phase, A (positive attracts).
    durations : ndarray, shape (P,)
        Length of each phase, s.
    phase_names : tuple of str
        What each phase does.
    missing : tuple of (int, int)
        Coils the full pattern would drive that lie off the board.
    """

    start: tuple[int, int]
    action: str
    target: tuple[int, int]
    coils: tuple[tuple[int, int], ...]
    currents: np.ndarray
    durations: np.ndarray
    phase_names: tuple[str, ...]
    missing: tuple[tuple[int, int], ...] = ()

    @property
    def duration(self) -> float:
        """Total length, s."""
        return float(np.sum(self.durations))

    @property
    def interior(self) -> bool:
        """Whether every coil of the full pattern exists."""
        return not self.missing

    def coil_xy(self, board: CoilArray) -> np.ndarray:
        """Board coordinates of the driven coils, shape (J, 2), m."""
        return np.array([board.coil_centres[board.coil_index(i, j)] for i, j in self.coils]).reshape(-1, 2)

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


def _board(board) -> CoilArray:
    if isinstance(board, CoilArray):
        return board
    if isinstance(board, Lattice):
        return CoilArray(board.n, board.pitch)
    raise BadInput(f"expected a CoilArray or Lattice, got {type(board).__name__}")


def _coil_of(r: int, c: int) -> tuple[int, int]:
    # lattice centre (2i-1, 2j-1) -> coil (i, j)
    return (r + 1) // 2, (c + 1) // 2


def _corner_coils(K: tuple[int, int]) -> list[tuple[int, int]]:
    R, C = K
    return [_coil_of(R + dr, C + dc) for dr in (-1, 1) for dc in (-1, 1)]


def pattern_slots(board, start, action: str, *, params: PatternParams = DEFAULT_PARAMS):
    """The full pattern of a move before dropping coils that lie off the board.

    Returns
    -------
    target : (int, int)
        Lattice point the move aims at.
    coils : list of (int, int)
        Coils ``(i, j)`` the full pattern drives, possibly off the board.
    currents : ndarray, shape (P, J)
        Phase currents of those coils, A.
    durations : ndarray, shape (P,)
        Phase lengths, s.
    names : list of str
        Phase descriptions.
    """
    arr = _board(board)
    lat = arr.lattice
    r, c = (int(v) for v in start)
    if not lat.contains(r, c) or not lat.is_waypoint(r, c):
        raise BadInput(f"start must be a waypoint (centre or corner) of the {lat.size}x{lat.size} lattice, got {start!r}")
    if action not in WAYPOINT_ACTIONS:
        raise BadInput(f"unknown waypoint move {action!r}; expected one of {', '.join(WAYPOINT_ACTIONS)}")
    target = lat.step(r, c, action)
    if not lat.contains(*target):
        raise BadInput(f"move {action} from {(r, c)} leaves the board: no coil pattern exists for it")
    I = params.current
    if action == "STAY":
        if lat.is_centre(r, c):
            wanted = [_coil_of(r, c)]
            rows, names, durs = [[I]], ["hold: attract own coil"], [params.stay_time]
        else:
            wanted = _corner_coils((r, c))
            rows, names, durs = [[-I] * 4], ["hold: repel the corner's coils"], [params.stay_time]
    elif lat.is_centre(r, c):
        own = _coil_of(r, c)
        others = [ij for ij in _corner_coils(target) if ij != own]
        wanted = [own, *others]
        rows = [[0.0, -I, -I, -I]]
        names = ["pull: other corner coils repel"]
        durs = [params.pull_time]
        for f in params.ramp:
            rows.append([-f * I, -I, -I, -I])
            names.append(f"ramp: own coil repels at {f:g}")
            durs.append(params.ramp_time)
        rows.append([-I, -I, -I, -I])
        names.append("hold: all four corner coils repel")
        durs.append(params.hold_time)
    else:
        own = _coil_of(*target)
        others = [ij for ij in _corner_coils((r, c)) if ij != own]
        if all(1 <= i <= arr.n and 1 <= j <= arr.n for i, j in others):
            wanted = [own, *others]
            q = params.attract_others
            rows = [[0.0, -I, -I, -I]] + [[f * I, -q * I, -q * I, -q * I] for f in params.attract_ramp]
            names = ["push: other corner coils repel"] + [f"attract: target coil at {f:g}" for f in params.attract_ramp]
            durs = [params.push_time] + [params.attract_time] * len(params.attract_ramp)
        else:
            # Edge corner: the robot rests ~1 mm beyond the edge, outside every coil.  Slide it
            # along the edge with the target and the mirrors (through the target) of the two
            # corner coils beside it repelling, then let the target attract gently (a weak
            # pull from outside a coil lifts less than the weight), then fully.
            side = [ij for ij in others if ij[0] == own[0] or ij[1] == own[1]]
            mirrors = [(2 * own[0] - i, 2 * own[1] - j) for i, j in side]
            wanted = [own, *mirrors]
            zeros = [0.0] * len(mirrors)
            k = params.edge_current
            rows = [[-k * I] + [-k * I] * len(mirrors)] + [[a * I] + zeros for a in params.edge_enter] + [[I] + zeros]
            names = ["slide: target and mirrored side coils repel"]
            names += [f"enter: target attracts at {a:g}" for a in params.edge_enter] + ["settle: target attracts"]
            durs = [params.edge_slide_time / k, *params.edge_enter_time, params.edge_settle_time]
            return (int(target[0]), int(target[1])), wanted, np.array(rows, dtype=float), np.array(durs, dtype=float), names
    rows = np.array(rows, dtype=float)
    if action != "STAY":
        # Centre -> corner at the edge: mirror each off-board corner coil through the robot's coil.
        n = arr.n
        pivot = wanted[0]
        support = []
        for i, j in wanted[1:]:
            if 1 <= i <= n and 1 <= j <= n:
                continue
            mi = 2 * pivot[0] - i if not 1 <= i <= n else i
            mj = 2 * pivot[1] - j if not 1 <= j <= n else j
            if 1 <= mi <= n and 1 <= mj <= n and (mi, mj) not in wanted and (mi, mj) not in support:
                support.append((mi, mj))
        if support:
            col = np.full((rows.shape[0], len(support)), params.edge_pull * I)
            col[-1] = 0.0  # the hold needs no push
            # With coils on one side only the magnet is pressed down weakly: run the whole move at
            # edge_current of full current (same path, durations / edge_current) so it never tips.
            k = params.edge_current
            rows = np.hstack([rows, col]) * k
            durs = [params.edge_pull_time / k] + [d / k for d in durs[1:]]
            wanted = wanted + support
    return (int(target[0]), int(target[1])), wanted, rows, np.array(durs, dtype=float), names


def pattern_for_move(board, start, action: str, *, params: PatternParams = DEFAULT_PARAMS) -> ActuationPattern:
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
        Tuned currents and durations.

    Returns
    -------
    ActuationPattern

    Raises
    ------
    BadInput
        If ``start`` is not a waypoint, ``action`` is not a waypoint action, or
        the target lies off the lattice (no coil can drive that move).
    """
    arr = _board(board)
    target, wanted, rows, durs, names = pattern_slots(arr, start, action, params=params)
    on = [1 <= i <= arr.n and 1 <= j <= arr.n for i, j in wanted]
    keep = [k for k, ok in enumerate(on) if ok]
    return ActuationPattern(
        start=(int(start[0]), int(start[1])),
        action=action,
        target=target,
        coils=tuple(wanted[k] for k in keep),
        currents=rows[:, keep],
        durations=durs,
        phase_names=tuple(names),
        missing=tuple(ij for ij, ok in zip(wanted, on) if not ok),
    )


@dataclass(frozen=True)
class MoveReport:
    """Verification of one move over many noisy rollouts.

    Attributes
    ----------
    start, target : (int, int)
        Lattice points.
    action : str
        The move.
    interior : bool
        Whether the full pattern's coils all exist.
    rollouts : int
        Number of rollouts.
    success_rate : float
        Fraction ending within :data:`SUCCESS_RADIUS` of the target.
    reached_rate : float
        Fraction ending nearer the target than any other waypoint (and on the
        board): the MDP's notion of success.
    lost_rate : float
        Fraction that left the board.
    median_error, p99_error : float
        Final distance to the target, m.
    worst_lift : float
        Largest net vertical force ``F_z - weight`` over all rollouts and times, N
        (negative: always pressed to the glass).
    lifted_rate : float
        Fraction of rollouts with a positive net vertical force at some time.
    worst_torque_ratio : float
        Largest ``|tau_xy| / ((weight - F_z) radius)`` (the tipping criterion; < 1 holds flat).
    worst_gravity_torque_ratio : float
        Largest ``|tau_xy| / (weight radius)`` (gravity alone as the restoring torque).
    tipped_rate : float
        Fraction of rollouts whose tipping ratio exceeded 1 at some time.
    duration : float
        Pattern length, s.
    """

    start: tuple[int, int]
    target: tuple[int, int]
    action: str
    interior: bool
    rollouts: int
    success_rate: float
    reached_rate: float
    lost_rate: float
    median_error: float
    p99_error: float
    worst_lift: float
    lifted_rate: float
    worst_torque_ratio: float
    worst_gravity_torque_ratio: float
    tipped_rate: float
    duration: float

    @property
    def meets_bar(self) -> bool:
        """>= 99 % success, always pressed down and never tipped."""
        return self.success_rate >= 0.99 and self.worst_lift < 0 and self.worst_torque_ratio < 1

    def as_dict(self) -> dict:
        """JSON-ready fields (SI units; infinities as strings)."""
        out = {}
        for k, v in self.__dict__.items():
            if isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, (float, np.floating)):
                v = float(v) if np.isfinite(v) else str(v)
            out[k] = v
        out["meets_bar"] = self.meets_bar
        return out


def simulate_pattern(
    sim: Simulator, pattern: ActuationPattern, start_xy=None, *, rollouts: int = 1, noise: Noise = NOMINAL_NOISE,
    seed=None, record_every: int | None = None, moment=None,
) -> Rollout:
    """Run a pattern in the simulator from its start waypoint (or ``start_xy``, shape (2,) or (R, 2))."""
    lat = sim.coils.lattice
    xy = lat.position(*pattern.start) if start_xy is None else start_xy
    return sim.run(
        xy, pattern.coil_xy(sim.coils), pattern.currents, pattern.durations,
        rollouts=rollouts, noise=noise, seed=seed, record_every=record_every, moment=moment,
    )


def path_actions(lattice: Lattice, points) -> list[str]:
    """Waypoint move names along a path of lattice points (each step one diagonal)."""
    pts = [(int(r), int(c)) for r, c in points]
    names = {v: k for k, v in STEPS.items() if k in WAYPOINT_ACTIONS and k != "STAY"}
    out = []
    for (r, c), (r2, c2) in zip(pts, pts[1:]):
        for p in ((r, c), (r2, c2)):
            if not lattice.contains(*p) or not lattice.is_waypoint(*p):
                raise BadInput(f"path point {p} is not a waypoint of the {lattice.size}x{lattice.size} lattice")
        step = (r2 - r, c2 - c)
        if step not in names:
            raise BadInput(f"path steps must be single diagonal moves, got {(r, c)} -> {(r2, c2)}")
        out.append(names[step])
    return out


@dataclass(frozen=True)
class PathRun:
    """A path followed in the simulator through the actuation patterns.

    Attributes
    ----------
    points : ndarray of int, shape (K, 2)
        The planned waypoints (lattice points).
    ideal : ndarray, shape (K, 2)
        Their board positions, m.
    actions : tuple of str
        The K-1 moves.
    arrivals : ndarray, shape (K, R, 2)
        Robot positions at the start and after each move, m.
    arrival_error : ndarray, shape (K, R)
        Distance of each arrival from its planned waypoint, m.
    cross_track : ndarray, shape (R,)
        Largest distance of the trajectory from the planned polyline, m.
    path : ndarray, shape (T, R, 2)
        Recorded trajectory, m.
    times : ndarray, shape (T,)
        Times of ``path``, s.
    max_lift : ndarray, shape (R,)
        Largest net vertical force over the whole path, N.
    max_torque_ratio : ndarray, shape (R,)
        Largest tipping ratio over the whole path.
    """

    points: np.ndarray
    ideal: np.ndarray
    actions: tuple
    arrivals: np.ndarray
    arrival_error: np.ndarray
    cross_track: np.ndarray
    path: np.ndarray
    times: np.ndarray
    max_lift: np.ndarray
    max_torque_ratio: np.ndarray

    @property
    def success(self) -> np.ndarray:
        """Whether every arrival after a move was within :data:`SUCCESS_RADIUS`, shape (R,)."""
        return np.all(self.arrival_error[1:] < SUCCESS_RADIUS, axis=0)


def _polyline_distance(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    # distance of points p (..., 2) from the polyline (K, 2)
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("...kd,kd->...k", p[..., None, :] - a, ab) / np.maximum(np.sum(ab**2, axis=1), 1e-30), 0, 1)
    q = a + t[..., None] * ab
    return np.min(np.linalg.norm(p[..., None, :] - q, axis=-1), axis=-1)


def simulate_path(
    sim: Simulator, points, *, rollouts: int = 1, noise: Noise = NOMINAL_NOISE, seed=None, record_every: int = 10,
    params: PatternParams = DEFAULT_PARAMS,
) -> PathRun:
    """Follow a planned waypoint path in the physics, move by move, open loop.

    Each move's pattern starts from wherever the previous move left the
    robot; the start offset is drawn once at the beginning, each move's
    coil currents get their own errors, and each robot keeps one magnet
    moment throughout.

    Parameters
    ----------
    sim : Simulator
        Physics.
    points : sequence of (int, int)
        Lattice points of the path, consecutive points one diagonal apart.
    rollouts : int
        Robots followed at once.
    noise : Noise
        Disturbances.
    seed : int or Generator
        Randomness.
    record_every : int
        Simulator steps between recorded positions.
    params : PatternParams
        Pattern numbers.

    Returns
    -------
    PathRun
    """
    lat = sim.coils.lattice
    pts = np.array([(int(r), int(c)) for r, c in points], dtype=np.int64).reshape(-1, 2)
    if len(pts) < 1:
        raise BadInput("a path needs at least one waypoint")
    actions = path_actions(lat, pts)
    rng = np.random.default_rng(seed)
    ideal = lat.position(pts[:, 0], pts[:, 1])
    pos = np.broadcast_to(ideal[0], (rollouts, 2)) + noise.start_sigma * rng.standard_normal((rollouts, 2))
    moment = sim.robot.moment * (1 + noise.moment_sigma * rng.standard_normal(rollouts))
    later = Noise(current_sigma=noise.current_sigma, diffusion=noise.diffusion)
    arrivals, paths, times = [pos.copy()], [], []
    t0 = 0.0
    lift = np.full(rollouts, -np.inf)
    ratio = np.zeros(rollouts)
    for (r, c), a in zip(pts[:-1], actions):
        pat = pattern_for_move(sim.coils, (r, c), a, params=params)
        roll = simulate_pattern(sim, pat, pos, noise=later, seed=rng, record_every=record_every, moment=moment)
        paths.append(roll.path[:-1])
        times.append(roll.times[:-1] + t0)
        t0 += roll.times[-1]
        pos = roll.final
        arrivals.append(pos.copy())
        lift = np.maximum(lift, roll.max_lift)
        ratio = np.maximum(ratio, roll.max_torque_ratio)
    paths.append(pos[None])
    times.append(np.array([t0]))
    path = np.concatenate(paths)
    arr = np.array(arrivals)
    return PathRun(
        points=pts,
        ideal=ideal,
        actions=tuple(actions),
        arrivals=arr,
        arrival_error=np.linalg.norm(arr - ideal[:, None, :], axis=-1),
        cross_track=np.max(_polyline_distance(path, ideal), axis=0) if len(ideal) > 1 else np.linalg.norm(path - ideal[0], axis=-1).max(axis=0),
        path=path,
        times=np.concatenate(times),
        max_lift=lift,
        max_torque_ratio=ratio,
    )


#: How long :func:`rest_positions` lets the hold pattern settle, s (at the default drag).
REST_TIME = 2.0


def rest_positions(sim: Simulator, starts, *, params: PatternParams = DEFAULT_PARAMS) -> np.ndarray:
    """Where each waypoint's STAY pattern holds a noise-free robot.

    A robot that arrives at a waypoint sits where that waypoint's hold puts
    it: exactly on interior centres and corners (by symmetry), about 1 mm
    beyond the board edge at edge corners.

    Parameters
    ----------
    sim : Simulator
        Physics.
    starts : sequence of (int, int)
        Waypoints.

    Returns
    -------
    ndarray, shape (N, 2)
        Rest positions, m.
    """
    arr = sim.coils
    lat = arr.lattice
    pts = [(int(r), int(c)) for r, c in starts]
    if not pts:
        return np.zeros((0, 2))
    slots = [pattern_slots(arr, p, "STAY", params=params) for p in pts]
    J = max(len(sl[1]) for sl in slots)
    xy = np.zeros((len(pts), J, 2))
    amps = np.zeros((len(pts), J))
    for k, (_, coils, rows, _, _) in enumerate(slots):
        for m, (i, j) in enumerate(coils):
            xy[k, m] = lat.position(2 * i - 1, 2 * j - 1)
            amps[k, m] = rows[0, m] if (1 <= i <= arr.n and 1 <= j <= arr.n) else 0.0
    start = lat.position(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
    roll = sim.run(start, xy, amps[None], [REST_TIME * sim.drag / DEFAULT_DRAG])
    return roll.final


def report_from_rollout(sim: Simulator, pattern: ActuationPattern, roll: Rollout) -> MoveReport:
    """Summarise rollouts of a pattern as a :class:`MoveReport`."""
    lat = sim.coils.lattice
    goal = lat.position(*pattern.target)
    err = np.linalg.norm(roll.final - goal, axis=1)
    nearest = np.array([lat.nearest_waypoint(xy) == pattern.target for xy in roll.final])
    return MoveReport(
        start=pattern.start,
        target=pattern.target,
        action=pattern.action,
        interior=pattern.interior,
        rollouts=int(err.size),
        success_rate=float(np.mean((err < SUCCESS_RADIUS) & ~roll.lost)),
        reached_rate=float(np.mean(nearest & ~roll.lost)),
        lost_rate=float(np.mean(roll.lost)),
        median_error=float(np.median(err)),
        p99_error=float(np.percentile(err, 99)),
        worst_lift=float(np.max(roll.max_lift)),
        lifted_rate=float(np.mean(roll.max_lift > 0)),
        worst_torque_ratio=float(np.max(roll.max_torque_ratio)),
        worst_gravity_torque_ratio=float(np.max(roll.max_gravity_torque_ratio)),
        tipped_rate=float(np.mean(roll.max_torque_ratio > 1)),
        duration=pattern.duration,
    )


def verify_move(
    board, start, action: str, *, rollouts: int = 1000, noise: Noise = NOMINAL_NOISE, seed=0,
    sim: Simulator | None = None, params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
) -> MoveReport:
    """Monte Carlo check of one move's pattern under noise.

    Parameters
    ----------
    board : CoilArray or Lattice
        The board.
    start : (int, int)
        Start waypoint.
    action : str
        Move.
    rollouts : int
        Independent noisy rollouts.
    noise : Noise
        Disturbances (default: the issue's nominal noise).
    seed : int or Generator
        Randomness.
    sim : Simulator, optional
        Simulator to use (default: one for ``board`` with default physics).
    params : PatternParams
        Pattern numbers.
    from_rest : bool
        Start (before the start offset) where the start waypoint's hold puts
        the robot (:func:`rest_positions`; the waypoint itself in the interior,
        ~1 mm beyond the edge at edge corners), rather than on the waypoint.

    Returns
    -------
    MoveReport
    """
    arr = _board(board)
    sim = sim if sim is not None else Simulator(arr)
    pat = pattern_for_move(arr, start, action, params=params)
    xy = rest_positions(sim, [pat.start], params=params)[0] if from_rest else None
    roll = simulate_pattern(sim, pat, xy, rollouts=rollouts, noise=noise, seed=seed)
    return report_from_rollout(sim, pat, roll)


def representative_moves(n: int) -> list[tuple[str, tuple[int, int], str]]:
    """One move of every kind on an ``n``×``n`` board: interior, edge and corner cases.

    Returns
    -------
    list of (kind, start, action)
        ``kind`` names the neighbourhood, e.g. ``"interior"``, ``"to top edge"``.
    """
    lat = Lattice(n)
    mid = 2 * ((n + 1) // 2) - 1  # a centre row/column near the middle
    out = []
    for a in ("NE", "SE", "SW", "NW"):
        out.append(("interior centre->corner", (mid, mid), a))
    for a in ("NE", "SE", "SW", "NW"):
        dr, dc = STEPS[a]
        out.append(("interior corner->centre", (mid - dr, mid - dc), a))
    out.append(("interior stay at centre", (mid, mid), "STAY"))
    out.append(("interior stay at corner", (mid + 1, mid + 1), "STAY"))
    # edges: centre next to the top edge moving onto it; corner on the top edge moving in
    out.append(("centre->corner on top edge", (1, mid), "NE"))
    out.append(("corner on top edge->centre", (0, mid + 1), "SW"))
    out.append(("stay at top-edge corner", (0, mid + 1), "STAY"))
    out.append(("centre->board corner", (1, 1), "NW"))
    out.append(("board corner->centre", (0, 0), "SE"))
    out.append(("stay at board corner", (0, 0), "STAY"))
    out.append(("centre->corner on left edge", (mid, 1), "SW"))
    out.append(("corner on left edge->centre", (mid + 1, 0), "NE"))
    return [(k, s, a) for k, s, a in out if lat.contains(*lat.step(*s, a))]
