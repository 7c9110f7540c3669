"""Which moves of two robots may share a phase, derived from the physics (issue 11, item 2).

Two robots' moves may run in the same lock-step phase only if

1. their patterns drive no coil with different currents at the same time
   (the board has one current per coil; :func:`coilbot.physics.multi.board_currents`
   refuses such a pair), and
2. neither disturbs the other: simulated together, with the other robot
   held at a waypoint nearby, the moving robot still ends within
   :data:`~coilbot.actuation.patterns.SUCCESS_RADIUS` of its target in
   at least 99 % of noisy rollouts, and the held robot is displaced by less
   than that radius in at least 99 % of them, with no contact.

Nothing here assumes a separation: every configuration is simulated.

**Configurations.**  The physics is invariant under translations by whole
coils and under the eight symmetries of the square (the coils are square,
the magnet is a disc), and nothing but the driven coils, the two magnets
and the oil enters.  So the outcome of "move ``m`` with a neighbour held at
waypoint ``w``" depends only on ``m``'s pattern (its driven coils relative
to its start, their currents and phase lengths), ``w - start`` and ``w``'s
hold pattern, all up to one common symmetry.  :func:`configuration_keys`
writes each configuration in a canonical frame (the lexicographically
smallest of the eight images); a board's ~90 000 (move, neighbour) pairs
within :data:`RADIUS` reduce to a few hundred configurations, and the ten
*move types* are the interior and edge kinds of
:func:`~coilbot.actuation.verify.representative_moves`.

**The criteria.**  Each configuration is rolled out (``rollouts`` times,
nominal noise) from the two robots' waypoints for ``max(move duration,
SETTLE)`` seconds, the neighbour held throughout and the mover held on its
target after its pattern ends (the lock-step phase: a shorter move keeps its
last phase).  A robot is placed when it ends within the success radius of
its target waypoint (the neighbour's is its own).

**Holdable waypoints.**  Every move type and hold is first rolled out alone
(:attr:`SeparationTable.mover_alone`, :attr:`SeparationTable.hold_alone`).
A board-edge corner cannot be held within the radius even alone (with coils
on one side only the robot settles about 1.1 mm beyond the edge, see
:mod:`coilbot.actuation.patterns`), and the moves onto one miss the bar
alone too, so no separation lets them meet it beside another robot: the
rule refuses every move that starts or ends at a waypoint whose hold misses
the bar, and every move beside a robot held there, at any distance.  One
robot alone may still use them.  Configurations are simulated for the
rest: moves that meet the bar alone, between holdable waypoints, beside a
neighbour at a holdable waypoint within :data:`RADIUS` of the start;
farther neighbours are tolerated (the derivation reports the farthest
refused one, which stays inside).

**The rule for two moves** (:class:`BoardSeparation`): moves ``a`` from
``u`` to ``v`` and ``b`` from ``x`` to ``y`` may share a phase when they
share no coil at different currents, and ``a`` tolerates a neighbour held at
``x`` and at ``y`` and ``b`` one held at ``u`` and at ``v`` (a moving robot
is somewhere between its two waypoints).  The experiment
:mod:`coilbot.experiments.multi_robot` checks pairs of moving robots at the
tightest spacings this allows.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from functools import cached_property
from pathlib import Path

import numpy as np

from coilbot.actuation.paths import REST_TIME
from coilbot.actuation.patterns import (
    DEFAULT_PARAMS,
    SUCCESS_RADIUS,
    PatternParams,
    pattern_for_move,
)
from coilbot.errors import BadInput, CoilbotError
from coilbot.files import write_npz
from coilbot.layout import STEPS, WAYPOINT_ACTIONS, CoilArray
from coilbot.physics.multi import board_currents, run_robots
from coilbot.physics.pairs import pair_table
from coilbot.physics.simulator import NOMINAL_NOISE, Noise, Simulator
from coilbot.physics.table import cached_table, geometry_hash

#: Bump when the derivation changes for the same parameters.
SEPARATION_VERSION = 1

#: Neighbours within this distance of the mover's start are simulated, lattice units (25.2 mm on the paper's board).
RADIUS = 10

#: Every configuration runs at least this long, s: a held robot reaches its displaced equilibrium.
SETTLE = REST_TIME

#: The 99 % bar of both robots.
SUCCESS_RATE = 0.99

#: Board sizes whose configurations the shipped table covers.
SHIPPED_SIZES = (4, 5, 6, 8, 11)

#: The eight symmetries of the square acting on lattice offsets (dr, dc), identity first.
D4 = np.array([
    [[1, 0], [0, 1]], [[0, -1], [1, 0]], [[-1, 0], [0, -1]], [[0, 1], [-1, 0]],
    [[1, 0], [0, -1]], [[-1, 0], [0, 1]], [[0, 1], [1, 0]], [[0, -1], [-1, 0]],
], dtype=np.int64)


# -- canonical frames ------------------------------------------------------------------


def _micro(values) -> tuple[int, ...]:
    # currents in nA and durations in ns, so that equal patterns compare equal exactly
    return tuple(int(round(float(v) * 1e9)) for v in values)


def _coil_terms(pattern, origin) -> list[tuple[np.ndarray, tuple[int, ...]]]:
    """(lattice offset of each driven coil from ``origin``, its current in every phase)."""
    r0, c0 = origin
    return [(np.array([2 * i - 1 - r0, 2 * j - 1 - c0]), _micro(col))
            for (i, j), col in zip(pattern.coils, pattern.currents.T)]


def _image(terms, g) -> tuple:
    return tuple(sorted((tuple(int(v) for v in g @ off), cur) for off, cur in terms))


def move_frames(pattern) -> tuple[str, np.ndarray]:
    """A move's type and the symmetries that put it in its canonical frame.

    Parameters
    ----------
    pattern : ActuationPattern

    Returns
    -------
    type : str
        JSON of the canonical image: driven coils (offsets from the start),
        their currents (nA), the phase lengths (ns) and the target offset.
    frames : ndarray of bool, shape (8,)
        Which of :data:`D4` map the move onto that image (more than one when
        the move is symmetric: a hold has eight, an interior diagonal move two).
    """
    terms = _coil_terms(pattern, pattern.start)
    step = np.subtract(pattern.target, pattern.start)
    images = [(_image(terms, g), _micro(pattern.durations), tuple(int(v) for v in g @ step)) for g in D4]
    best = min(images)
    doc = {"coils": [[*o, list(c)] for o, c in best[0]], "durations_ns": list(best[1]), "target": list(best[2])}
    return json.dumps(doc, separators=(",", ":")), np.array([im == best for im in images])


def hold_images(pattern) -> list[str]:
    """The hold pattern of a waypoint under each of :data:`D4`: JSON of its driven coils (offsets, nA)."""
    terms = _coil_terms(pattern, pattern.start)
    return [json.dumps([[*o, list(c)] for o, c in _image(terms, g)], separators=(",", ":")) for g in D4]


@dataclass(frozen=True, eq=False)
class BoardMoves:
    """Every waypoint move of one board with its type, frames and hold images.

    Moves are numbered ``A * k + a``: waypoint ``k`` (paper order, 0-based)
    and action ``a``, its index in :data:`~coilbot.layout.WAYPOINT_ACTIONS`
    (``A`` of them).
    """

    board: CoilArray
    params: PatternParams = DEFAULT_PARAMS

    @cached_property
    def points(self) -> np.ndarray:
        """Lattice point of every waypoint, shape (W, 2)."""
        return np.asarray(self.board.lattice.waypoints)

    @cached_property
    def patterns(self) -> list:
        """Pattern of each move (None where the target is off the lattice), length 5 W."""
        lat = self.board.lattice
        out = []
        for r, c in self.points:
            for a in WAYPOINT_ACTIONS:
                ok = lat.contains(*lat.step(int(r), int(c), a))
                out.append(pattern_for_move(self.board, (int(r), int(c)), a, params=self.params) if ok else None)
        return out

    @cached_property
    def frames(self) -> tuple[list, np.ndarray]:
        """``(type of each move or None, frames (5 W, 8) bool)``."""
        types, frames = [], np.zeros((len(self.patterns), 8), dtype=bool)
        for m, pat in enumerate(self.patterns):
            if pat is None:
                types.append(None)
                continue
            t, f = move_frames(pat)
            types.append(t)
            frames[m] = f
        return types, frames

    @cached_property
    def holds(self) -> list[list[str]]:
        """Hold image of every waypoint under each symmetry, (W, 8)."""
        return [hold_images(self.hold(k)) for k in range(len(self.points))]

    def move_id(self, k, action) -> np.ndarray:
        """Move number of waypoint index ``k`` and action (name or index)."""
        a = WAYPOINT_ACTIONS.index(action) if isinstance(action, str) else np.asarray(action)
        return len(WAYPOINT_ACTIONS) * np.asarray(k) + a

    @staticmethod
    def waypoint(moves) -> np.ndarray:
        """Start waypoint index of move numbers."""
        return np.asarray(moves) // len(WAYPOINT_ACTIONS)

    @staticmethod
    def is_hold(moves) -> np.ndarray:
        """Whether move numbers are holds (STAY)."""
        return np.asarray(moves) % len(WAYPOINT_ACTIONS) == WAYPOINT_ACTIONS.index("STAY")

    def hold(self, k: int):
        """The hold pattern of waypoint ``k``."""
        return self.patterns[int(self.move_id(k, "STAY"))]


def configuration_keys(moves: BoardMoves, usable: np.ndarray, holdable: np.ndarray,
                       radius: float = RADIUS) -> dict[tuple, tuple[int, int]]:
    """Every (move, held neighbour) configuration of a board within ``radius``, canonical, with one example.

    Parameters
    ----------
    moves : BoardMoves
    usable : ndarray of bool, shape (5 W,)
        Moves to cover (those that meet the bar alone, between holdable waypoints).
    holdable : ndarray of bool, shape (W,)
        Waypoints a neighbour may be held at.
    radius : float
        Lattice units.

    Returns
    -------
    dict
        ``(move type, dr, dc, neighbour hold image) -> (move number, neighbour waypoint index)``;
        ``(dr, dc)`` is the neighbour's offset from the mover's start in the canonical frame.
    """
    types, frames = moves.frames
    pts = moves.points
    out: dict[tuple, tuple[int, int]] = {}
    for m in np.flatnonzero(usable):
        rel = pts - pts[moves.waypoint(m)]
        near = np.flatnonzero((np.sum(rel * rel, axis=1) <= radius * radius) & np.any(rel != 0, axis=1) & holdable)
        for w in near:
            key = min((types[m], *(int(v) for v in D4[g] @ rel[w]), moves.holds[w][g])
                      for g in np.flatnonzero(frames[m]))
            out.setdefault(key, (int(m), int(w)))
    return out


# -- the table -----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SeparationTable:
    """Simulated outcome of every configuration: a move with a held neighbour.

    Attributes
    ----------
    move_types, hold_types : ndarray of str, shapes (T,), (H,)
        Canonical move types (:func:`move_frames`) and hold images (:func:`hold_images`), sorted.
    mover, dr, dc, hold : ndarray of int, shape (K,)
        Each configuration: move type index, neighbour offset (canonical frame,
        lattice units), neighbour hold index.
    clash : ndarray of bool, shape (K,)
        The two patterns drive a coil with different currents (not simulated).
    mover_rate, neighbour_rate : ndarray, shape (K,)
        Fraction of rollouts in which the mover ended within the success
        radius of its target waypoint, and the neighbour within it of its own.
    mover_p99, neighbour_p99 : ndarray, shape (K,)
        99th percentile of those distances, m.
    contacts : ndarray of int, shape (K,)
        Rollouts with a contact.
    allowed : ndarray of bool, shape (K,)
        The verdict.
    mover_alone, hold_alone : ndarray, shapes (T,), (H,)
        Rate of each move type alone, and of each hold alone.
    example_move, example_neighbour : ndarray of int, shape (K,)
        Where the configuration was simulated: move number and neighbour waypoint index on ``example_n``.
    example_n : ndarray of int, shape (K,)
        Board size of the example.
    rollouts : int
    radius : float
        Lattice units.
    key : str
        Hash of everything the outcomes depend on.
    """

    move_types: np.ndarray
    hold_types: np.ndarray
    mover: np.ndarray
    dr: np.ndarray
    dc: np.ndarray
    hold: np.ndarray
    clash: np.ndarray
    mover_rate: np.ndarray
    neighbour_rate: np.ndarray
    mover_p99: np.ndarray
    neighbour_p99: np.ndarray
    contacts: np.ndarray
    allowed: np.ndarray
    mover_alone: np.ndarray
    hold_alone: np.ndarray
    example_move: np.ndarray
    example_neighbour: np.ndarray
    example_n: np.ndarray
    rollouts: int
    radius: float
    key: str

    @cached_property
    def index(self) -> dict[tuple, int]:
        """``(move type, dr, dc, hold image) -> row``."""
        return {(str(self.move_types[t]), int(a), int(b), str(self.hold_types[h])): k
                for k, (t, a, b, h) in enumerate(zip(self.mover, self.dr, self.dc, self.hold))}

    def save(self, path) -> Path:
        """Write the table as ``.npz`` atomically (no pickle)."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays["key"] = np.str_(self.key)
        return write_npz(path, **arrays)

    @classmethod
    def load(cls, path, key: str | None = None) -> "SeparationTable":
        """Read a table written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            vals = {f.name: z[f.name] for f in fields(cls)}
        vals["rollouts"], vals["radius"], vals["key"] = int(vals["rollouts"]), float(vals["radius"]), str(vals["key"])
        if key is not None and vals["key"] != key:
            raise CoilbotError(f"separation table {path} has key {vals['key']}, expected {key}; delete it to rebuild")
        return cls(**vals)


def table_key(sim: Simulator, params: PatternParams, noise: Noise) -> str:
    """Hash of everything the outcomes depend on: coils, magnet, drag, step, patterns, noise, criteria."""
    geom = {
        "version": SEPARATION_VERSION,
        "coil_table": sim.table.key,
        "pair_table": pair_table(sim.robot.magnet).key,
        "motion": [sim.drag, sim.friction, sim.dt, sim.robot.moment, sim.robot.weight],
        "params": [repr(getattr(params, f.name)) for f in fields(params)],
        "noise": [noise.start_sigma, noise.current_sigma, noise.moment_sigma, noise.diffusion],
        "criteria": [RADIUS, SETTLE, SUCCESS_RATE, SUCCESS_RADIUS],
    }
    return geometry_hash(geom)


# -- simulating configurations ---------------------------------------------------------


def _seed(seed: int, key: tuple) -> np.random.Generator:
    # One stream per configuration, from its key: outcomes do not depend on which boards are covered.
    digest = geometry_hash({"key": list(key)})
    return np.random.default_rng([int(seed), int(digest[:8], 16), int(digest[8:], 16)])


def lockstep(board: CoilArray, patterns):
    """Board currents of patterns run together for ``max(longest, SETTLE)`` s (a shorter one keeps its last phase).

    Returns
    -------
    currents : ndarray, shape (P, C)
    durations : ndarray, shape (P,)

    Raises
    ------
    BadInput
        When two patterns drive a coil with different currents at the same time.
    """
    T = max(max(p.duration for p in patterns), SETTLE)
    idx = [[board.coil_index(*c) for c in p.coils] for p in patterns]
    return board_currents(board.n_coils, idx, [p.currents for p in patterns],
                          [np.append(p.durations[:-1], p.durations[-1] + T - p.duration) for p in patterns])


def _errors(sim: Simulator, patterns, rollouts: int, noise: Noise, rng) -> tuple[np.ndarray, int]:
    """Distance of each robot's end from its target waypoint, (N, K) m, and rollouts with a contact."""
    lat = sim.coils.lattice
    cur, dur = lockstep(sim.coils, patterns)
    start = np.array([lat.position(*p.start) for p in patterns])
    goal = np.array([lat.position(*p.target) for p in patterns])
    roll = run_robots(sim, start, cur, dur, rollouts=rollouts, noise=noise, seed=rng)
    return np.linalg.norm(roll.final - goal, axis=-1), int(np.count_nonzero(roll.contacts))


def simulate_configuration(sim: Simulator, move, neighbour, *, rollouts: int, noise: Noise = NOMINAL_NOISE,
                           rng=None) -> dict:
    """Roll out one move (an ActuationPattern) with a neighbour held by its hold pattern ``neighbour``.

    Both start on their waypoints (plus the start noise) and run for
    ``max(move duration, SETTLE)`` seconds (:func:`lockstep`).

    Returns
    -------
    dict
        ``clash`` (bool), ``mover_rate`` and ``neighbour_rate`` (fraction of
        rollouts ending within the success radius of the target waypoint),
        ``mover_p99`` and ``neighbour_p99`` (99th percentile of that distance,
        m), ``contacts`` (rollouts with a contact) and ``allowed``.
    """
    try:
        dist, contacts = _errors(sim, [move, neighbour], rollouts, noise, rng)
    except BadInput as exc:
        if "cannot share a phase" not in str(exc):
            raise
        return {"clash": True, "mover_rate": 0.0, "neighbour_rate": 0.0, "mover_p99": np.inf,
                "neighbour_p99": np.inf, "contacts": 0, "allowed": False}
    rate = np.mean(dist < SUCCESS_RADIUS, axis=0)
    p99 = np.percentile(dist, 99, axis=0)
    return {"clash": False, "mover_rate": float(rate[0]), "neighbour_rate": float(rate[1]),
            "mover_p99": float(p99[0]), "neighbour_p99": float(p99[1]), "contacts": contacts,
            "allowed": bool(contacts == 0 and min(rate) >= SUCCESS_RATE)}


def _types(boards: dict) -> dict:
    """One example of every move type and hold image: ``{("move"|"hold", text): (n, pattern)}``."""
    out = {}
    for n, moves in boards.items():
        types, _ = moves.frames
        for m, t in enumerate(types):
            if t is not None:
                out.setdefault(("move", t), (n, moves.patterns[m]))
        for k, images in enumerate(moves.holds):
            out.setdefault(("hold", images[0]), (n, moves.hold(k)))
    return out


def _alone(sims: dict, examples: dict, rollouts: int, noise: Noise, seed: int) -> dict:
    """Success rate of every move type and hold image alone."""
    return {key: float(np.mean(_errors(sims[n], [pat], rollouts, noise, _seed(seed, key))[0] < SUCCESS_RADIUS))
            for key, (n, pat) in examples.items()}


def usable_moves(moves: BoardMoves, move_rate: dict, hold_rate: dict) -> tuple[np.ndarray, np.ndarray]:
    """``(usable moves (5 W,), holdable waypoints (W,))`` from the rates alone (type text -> rate).

    A waypoint is holdable when its hold meets the bar alone; a move is usable
    when it meets the bar alone and leaves and reaches holdable waypoints.
    """
    holdable = np.array([hold_rate.get(h[0], 0.0) >= SUCCESS_RATE for h in moves.holds])
    types, _ = moves.frames
    lat = moves.board.lattice
    usable = np.zeros(len(types), dtype=bool)
    for m, (t, pat) in enumerate(zip(types, moves.patterns)):
        if t is not None and move_rate.get(t, 0.0) >= SUCCESS_RATE:
            usable[m] = holdable[moves.waypoint(m)] and holdable[lat.waypoint_number(*pat.target) - 1]
    return usable, holdable


def derive_separation(sizes=SHIPPED_SIZES, *, rollouts: int = 1000, noise: Noise = NOMINAL_NOISE, seed: int = 0,
                      params: PatternParams = DEFAULT_PARAMS, progress=None) -> SeparationTable:
    """Simulate every configuration of the given board sizes (see the module docstring).

    Parameters
    ----------
    sizes : iterable of int
        Boards (coils per side) whose configurations to cover.
    rollouts : int
        Noisy rollouts per configuration (1000 for the shipped table).
    noise : Noise
        Disturbances of both robots.
    seed : int
        Seeds every configuration's own stream (from its key).
    params : PatternParams
        The patterns.
    progress : callable, optional
        ``progress(done, total)`` after each configuration.

    Returns
    -------
    SeparationTable
    """
    boards = {n: BoardMoves(CoilArray(n), params) for n in sorted({int(s) for s in sizes}, reverse=True)}
    sims = {n: Simulator(b.board) for n, b in boards.items()}
    examples = _types(boards)
    alone = _alone(sims, examples, rollouts, noise, seed)
    move_rate = {t: r for (what, t), r in alone.items() if what == "move"}
    hold_rate = {t: r for (what, t), r in alone.items() if what == "hold"}
    keys: dict[tuple, tuple[int, int, int]] = {}
    for n, moves in boards.items():  # largest board first: its examples have the most room
        for key, (m, w) in configuration_keys(moves, *usable_moves(moves, move_rate, hold_rate)).items():
            keys.setdefault(key, (n, m, w))
    order = sorted(keys)
    rows = []
    for done, key in enumerate(order, 1):
        n, m, w = keys[key]
        hold = boards[n].hold(w)
        rows.append(simulate_configuration(sims[n], boards[n].patterns[m], hold, rollouts=rollouts, noise=noise,
                                           rng=_seed(seed, key)))
        if progress is not None:
            progress(done, len(order))
    return _table(order, rows, keys, move_rate, hold_rate, rollouts, table_key(sims[max(sims)], params, noise))


def _table(order, rows, keys, move_rate, hold_rate, rollouts, key) -> SeparationTable:
    move_types, hold_types = sorted(move_rate), sorted(set(hold_rate) | {k[3] for k in order})
    col = {name: np.array([r[name] for r in rows]) for name in rows[0]} if rows else {}
    ints = {name: np.array(v, dtype=np.int64).reshape(-1) for name, v in {
        "mover": [move_types.index(k[0]) for k in order], "dr": [k[1] for k in order], "dc": [k[2] for k in order],
        "hold": [hold_types.index(k[3]) for k in order], "example_move": [keys[k][1] for k in order],
        "example_neighbour": [keys[k][2] for k in order], "example_n": [keys[k][0] for k in order]}.items()}
    return SeparationTable(
        move_types=np.array(move_types), hold_types=np.array(hold_types), **ints,
        clash=col["clash"].astype(bool), mover_rate=col["mover_rate"], neighbour_rate=col["neighbour_rate"],
        mover_p99=col["mover_p99"], neighbour_p99=col["neighbour_p99"], contacts=col["contacts"].astype(np.int64),
        allowed=col["allowed"].astype(bool), mover_alone=np.array([move_rate[t] for t in move_types]),
        hold_alone=np.array([hold_rate.get(h, np.nan) for h in hold_types]), rollouts=int(rollouts),
        radius=float(RADIUS),
        key=key)


_MEMO: dict[str, SeparationTable] = {}


def separation_table(params: PatternParams = DEFAULT_PARAMS, noise: Noise = NOMINAL_NOISE, *,
                     cache: bool = True) -> SeparationTable:
    """The separation table of the default physics: shipped, cached, or derived (about an hour on 2 cores)."""
    key = table_key(Simulator(CoilArray(max(SHIPPED_SIZES))), params, noise)
    return cached_table(f"separation_table_{key}.npz", key, _MEMO, SeparationTable.load,
                        lambda: derive_separation(params=params, noise=noise), lambda t, p: t.save(p), cache=cache)


# -- the rule on one board -----------------------------------------------------------


def _coil_functions(pattern) -> dict[int, tuple]:
    """Each driven coil's current against time, normalised (equal values merged; the last value holds on)."""
    ends = _micro(np.cumsum(pattern.durations))
    out = {}
    for (i, j), col in zip(pattern.coils, pattern.currents.T):
        segs: list[tuple[int, int]] = []
        for end, amps in zip(ends, _micro(col)):
            if segs and segs[-1][1] == amps:
                segs[-1] = (end, amps)
            else:
                segs.append((end, amps))
        out[(i, j)] = tuple(segs[:-1]) + (segs[-1][1],)
    return out


@dataclass(frozen=True, eq=False)
class BoardSeparation:
    """The derived rule on one board, vectorised over moves (numbered as :class:`BoardMoves`).

    Parameters
    ----------
    table : SeparationTable
    n : int
        Coils per side.
    params : PatternParams
        The patterns (the table's).
    """

    table: SeparationTable
    n: int
    params: PatternParams = DEFAULT_PARAMS

    @cached_property
    def moves(self) -> BoardMoves:
        """The board's waypoint moves under this table's pattern numbers."""
        return BoardMoves(CoilArray(self.n), self.params)

    @cached_property
    def _lookup(self) -> tuple:
        # move type index per move (-1: not in the table, -2: no pattern), frames, hold index per (waypoint, g),
        # target waypoint per move, the table row of every [type, dr + R, dc + R, hold] (-1: none),
        # usable moves and holdable waypoints
        tab, R = self.table, int(self.table.radius)
        types, frames = self.moves.frames
        t_of = {str(t): k for k, t in enumerate(tab.move_types)}
        h_of = {str(h): k for k, h in enumerate(tab.hold_types)}
        mtype = np.array([-2 if t is None else t_of.get(t, -1) for t in types], dtype=np.int64)
        hold = np.array([[h_of.get(h, -1) for h in row] for row in self.moves.holds], dtype=np.int64)
        row = np.full((len(tab.move_types), 2 * R + 1, 2 * R + 1, len(tab.hold_types)), -1, dtype=np.int64)
        row[tab.mover, tab.dr + R, tab.dc + R, tab.hold] = np.arange(len(tab.mover))
        lat = self.moves.board.lattice
        target = np.array([-1 if p is None else lat.waypoint_number(*p.target) - 1 for p in self.moves.patterns])
        rates = ({str(t): float(r) for t, r in zip(tab.move_types, tab.mover_alone)},
                 {str(h): float(r) for h, r in zip(tab.hold_types, tab.hold_alone)})
        usable, holdable = usable_moves(self.moves, *rates)
        return mtype, frames, hold, target, row, usable, holdable

    def target(self, moves) -> np.ndarray:
        """Target waypoint index of each move (-1 where it has no pattern)."""
        return self._lookup[3][np.asarray(moves, dtype=np.int64)]

    @property
    def usable(self) -> np.ndarray:
        """Moves that meet the bar alone between holdable waypoints, shape (5 W,)."""
        return self._lookup[5]

    @property
    def holdable(self) -> np.ndarray:
        """Waypoints whose hold meets the bar alone (not the edge corners), shape (W,)."""
        return self._lookup[6]

    def rows(self, moves, neighbours) -> np.ndarray:
        """Table row of each (move, neighbour waypoint) pair.

        Negative values: -1 beyond the radius, -2 on the mover's start, -3 a
        move that is not usable or a neighbour waypoint that is not holdable
        (no configuration is simulated for them: they are refused).

        Raises
        ------
        CoilbotError
            When the table lacks a configuration of this board (derive it with :func:`derive_separation`).
        """
        mtype, frames, hold, _, row, usable, holdable = self._lookup
        R, H = int(self.table.radius), len(self.table.hold_types)
        m = np.asarray(moves, dtype=np.int64).reshape(-1)
        w = np.asarray(neighbours, dtype=np.int64).reshape(-1)
        if np.any(mtype[m] == -2):
            raise BadInput(f"move {int(m[mtype[m] == -2][0])} leaves the {self.n}x{self.n} board: it has no pattern")
        pts = self.moves.points
        rel = pts[w] - pts[self.moves.waypoint(m)]
        d2 = np.sum(rel * rel, axis=1)
        out = np.where(d2 == 0, -2, np.where(usable[m] & holdable[w], -1, -3))
        near = np.flatnonzero((d2 <= R * R) & (out == -1))
        if not len(near):
            return out
        mn, wn, rn = m[near], w[near], rel[near]
        best = np.full(len(mn), np.iinfo(np.int64).max)
        for g in range(8):  # the canonical frame: smallest (dr, dc, hold) among the move's own frames
            go = rn @ D4[g].T
            code = ((go[:, 0] + R) * (2 * R + 1) + go[:, 1] + R) * (H + 1) + hold[wn, g] + 1
            best = np.where(frames[mn, g] & (code < best), code, best)
        cell, h = np.divmod(best, H + 1)
        found = np.where((mtype[mn] >= 0) & (h > 0), row[mtype[mn], cell // (2 * R + 1), cell % (2 * R + 1), h - 1], -1)
        if np.any(found < 0):
            k = int(np.flatnonzero(found < 0)[0])
            raise CoilbotError(
                f"the separation table has no entry for move {int(mn[k])} with a neighbour at waypoint "
                f"{int(wn[k]) + 1} on the {self.n}x{self.n} board; derive one with "
                f"coilbot.actuation.separation.derive_separation(sizes=({self.n},))")
        out[near] = found
        return out

    def tolerates(self, moves, neighbours) -> np.ndarray:
        """Whether each move may run with a robot held at each neighbour waypoint (paired arrays of indices)."""
        r = self.rows(moves, neighbours)
        return np.where(r >= 0, self.table.allowed[np.maximum(r, 0)], r == -1)

    @cached_property
    def _coils(self) -> tuple[np.ndarray, np.ndarray]:
        # (M, S) coil index and function id of every move's driven coils, padded with -1
        fid: dict[tuple, int] = {}
        rows = []
        for pat in self.moves.patterns:
            funcs = {} if pat is None else _coil_functions(pat)
            rows.append([((i - 1) * self.n + j - 1, fid.setdefault(f, len(fid))) for (i, j), f in funcs.items()])
        width = max(len(r) for r in rows)
        coil = np.full((len(rows), width), -1, dtype=np.int64)
        func = np.full((len(rows), width), -1, dtype=np.int64)
        for k, r in enumerate(rows):
            if r:
                coil[k, :len(r)], func[k, :len(r)] = np.array(r).T
        return coil, func

    def clash(self, move_a, move_b) -> np.ndarray:
        """Whether two moves drive one coil with different currents at some time (paired arrays)."""
        coil, func = self._coils
        a = np.asarray(move_a, dtype=np.int64).reshape(-1)
        b = np.asarray(move_b, dtype=np.int64).reshape(-1)
        same = (coil[a][:, :, None] == coil[b][:, None, :]) & (coil[a][:, :, None] >= 0)
        return np.any(same & (func[a][:, :, None] != func[b][:, None, :]), axis=(1, 2))

    def compatible(self, move_a, move_b) -> np.ndarray:
        """Whether two robots' moves may share a phase (paired arrays of move numbers); see the module docstring."""
        a = np.asarray(move_a, dtype=np.int64).reshape(-1)
        b = np.asarray(move_b, dtype=np.int64).reshape(-1)
        u, v, x, y = self.moves.waypoint(a), self.target(a), self.moves.waypoint(b), self.target(b)
        ok = (v != y) & ~((u == y) & (v == x)) & (u != x)
        for m, w in ((a, x), (a, y), (b, u), (b, v)):
            ok &= self.tolerates(m, w)
        return ok & ~self.clash(a, b)


def refusal(table: SeparationTable, row: int) -> str:
    """Why a configuration is refused: ``"clash"``, ``"contact"``, ``"mover"``, ``"neighbour"`` (``""``: allowed)."""
    if table.allowed[row]:
        return ""
    if table.clash[row]:
        return "clash"
    if table.contacts[row]:
        return "contact"
    if table.mover_rate[row] < SUCCESS_RATE:
        return "mover"
    return "neighbour"


#: Compass directions of the rays of :func:`ray_summary`, each one lattice step.
RAY_DIRECTIONS = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")


def ray_summary(sep: BoardSeparation, start, action: str) -> list[dict]:
    """Which held neighbours a move tolerates along each compass direction from its start.

    Axis rays step two lattice units (waypoints keep the parity), diagonal
    rays one; a ray ends at the board or at the table's radius (farther
    neighbours are tolerated by the rule) and skips waypoints no robot can be
    held at beside another (the edge corners).

    Returns
    -------
    list of dict, one per direction of :data:`RAY_DIRECTIONS`
        ``direction``; ``distance_mm``, ``verdict`` (``""`` tolerated, else
        :func:`refusal`'s reason) and table ``row`` (-1: beyond the radius) of
        each neighbour on the ray, nearest first; ``min_mm``: the smallest
        distance from which every farther neighbour on the ray is tolerated
        (``None`` for an empty ray).
    """
    lat = sep.moves.board.lattice
    r0, c0 = (int(v) for v in start)
    m = int(sep.moves.move_id(lat.waypoint_number(r0, c0) - 1, action))
    R = sep.table.radius
    out = []
    for name in RAY_DIRECTIONS:
        dr, dc = STEPS[name]
        k = 2 if dr == 0 or dc == 0 else 1
        pts = [(r0 + dr * j, c0 + dc * j) for j in range(k, int(R) + 1, k)]
        pts = [p for p in pts if lat.contains(*p) and (p[0] - r0) ** 2 + (p[1] - c0) ** 2 <= R * R
               and sep.holdable[lat.waypoint_number(*p) - 1]]
        rows = sep.rows(np.full(len(pts), m), [lat.waypoint_number(*p) - 1 for p in pts]) if pts else []
        verdict = [refusal(sep.table, int(r)) if r >= 0 else "" for r in rows]
        dist = [float(np.hypot(p[0] - r0, p[1] - c0) * lat.pitch / 2 * 1e3) for p in pts]
        refused = [d for d, v in zip(dist, verdict) if v]
        farther = [d for d in dist if not refused or d > max(refused)]
        step_mm = k * np.hypot(dr, dc) * lat.pitch / 2 * 1e3
        min_mm = None if not dist else (farther[0] if farther else max(refused) + step_mm)
        out.append({"direction": name, "distance_mm": dist, "verdict": verdict, "row": [int(r) for r in rows],
                    "min_mm": min_mm})
    return out


_BOARDS: dict[tuple, BoardSeparation] = {}


def board_separation(n: int, table: SeparationTable | None = None,
                     params: PatternParams = DEFAULT_PARAMS) -> BoardSeparation:
    """The derived rule on an ``n``×``n`` board (default: the shipped table), built once per board."""
    table = separation_table(params) if table is None else table
    key = (int(n), table.key, id(table))
    if key not in _BOARDS:
        _BOARDS[key] = BoardSeparation(table, int(n), params)
    return _BOARDS[key]
