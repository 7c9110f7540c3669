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
within :data:`RADIUS` reduce to under a thousand configurations, and the
ten *move types* are the interior and edge kinds of
:func:`~coilbot.actuation.verify.representative_moves`.

**The criteria.**  Each configuration is rolled out (``rollouts`` times,
nominal noise) from the two robots' rest positions (:func:`rest_positions`)
for ``max(move duration, SETTLE)`` seconds, the neighbour held throughout
and the mover held on its target after its pattern ends (the lock-step
phase: a shorter move keeps its last phase).  A robot counts as placed when
it ends within the success radius of its rest position on its target.  At
the board edge some moves and holds miss 99 % even alone (an edge corner's
hold is weak, a board corner's weaker); for those the bar is their rate
alone minus one point, measured once per type (:attr:`SeparationTable.mover_alone`,
:attr:`SeparationTable.hold_alone`).  Neighbours farther than
:data:`RADIUS` from the mover's start are not simulated; the derivation
reports the farthest refused one, which stays well inside.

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

from coilbot.actuation.paths import REST_TIME, rest_positions
from coilbot.actuation.patterns import DEFAULT_PARAMS, SUCCESS_RADIUS, PatternParams, coil_array, pattern_for_move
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

#: Types that miss the bar alone must do no worse than alone minus this.
ALONE_MARGIN = 0.01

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

    Moves are numbered ``5 * k + a``: waypoint ``k`` (paper order, 0-based)
    and action ``a`` (:data:`~coilbot.layout.WAYPOINT_ACTIONS`).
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
        return [hold_images(self.patterns[5 * k + WAYPOINT_ACTIONS.index("STAY")]) for k in range(len(self.points))]

    def move_id(self, k, action) -> np.ndarray:
        """Move number of waypoint index ``k`` and action (name or index)."""
        a = WAYPOINT_ACTIONS.index(action) if isinstance(action, str) else np.asarray(action)
        return 5 * np.asarray(k) + a


def configuration_keys(moves: BoardMoves, radius: float = RADIUS) -> dict[tuple, tuple[int, int]]:
    """Every (move, held neighbour) configuration of a board within ``radius``, canonical, with one example.

    Returns
    -------
    dict
        ``(move type, dr, dc, neighbour hold image) -> (move number, neighbour waypoint index)``;
        ``(dr, dc)`` is the neighbour's offset from the mover's start in the canonical frame.
    """
    types, frames = moves.frames
    pts = moves.points
    out: dict[tuple, tuple[int, int]] = {}
    for m, t in enumerate(types):
        if t is None:
            continue
        rel = pts - pts[m // 5]
        near = np.flatnonzero((np.sum(rel * rel, axis=1) <= radius * radius) & np.any(rel != 0, axis=1))
        for w in near:
            key = min((t, *(int(v) for v in D4[g] @ rel[w]), moves.holds[w][g]) for g in np.flatnonzero(frames[m]))
            out.setdefault(key, (m, int(w)))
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
        radius of its target's rest position, and the neighbour within it of its own.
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
        "criteria": [RADIUS, SETTLE, SUCCESS_RATE, ALONE_MARGIN, SUCCESS_RADIUS],
    }
    return geometry_hash(geom)


# -- simulating configurations ---------------------------------------------------------


def _seed(seed: int, key: tuple) -> np.random.Generator:
    # One stream per configuration, from its key: outcomes do not depend on which boards are covered.
    digest = geometry_hash({"key": list(key)})
    return np.random.default_rng([int(seed), int(digest[:8], 16), int(digest[8:], 16)])


def _schedule(board: CoilArray, patterns, durations):
    idx = [[board.coil_index(*c) for c in p.coils] for p in patterns]
    return board_currents(board.n_coils, idx, [p.currents for p in patterns], durations)


def _lockstep(board: CoilArray, patterns):
    """Board currents of patterns run together for ``max(longest, SETTLE)`` s; BadInput when they clash."""
    T = max(max(p.duration for p in patterns), SETTLE)
    return _schedule(board, patterns, [np.append(p.durations[:-1], p.durations[-1] + T - p.duration)
                                       for p in patterns])


def _placed(sim: Simulator, patterns, schedule, rollouts: int, noise: Noise, rng, rest=None) -> tuple[np.ndarray, int]:
    """Distance of each robot's end from its target's rest position, (N, K) m, and rollouts with a contact.

    ``rest`` (W, 2) holds the rest position of every waypoint of the board (default: computed here).
    """
    cur, dur = schedule
    lat = sim.coils.lattice
    if rest is None:
        rest = rest_positions(sim, lat.waypoints)

    def at(point):
        return rest[lat.waypoint_number(*point) - 1]

    start = np.array([at(p.start) for p in patterns])
    goal = np.array([at(p.target) for p in patterns])
    roll = run_robots(sim, start, cur, dur, rollouts=rollouts, noise=noise, seed=rng)
    return np.linalg.norm(roll.final - goal, axis=-1), int(np.count_nonzero(roll.contacts))


def _bar(alone: float) -> float:
    return SUCCESS_RATE if alone >= SUCCESS_RATE else alone - ALONE_MARGIN


def simulate_configuration(sim: Simulator, move, neighbour, *, rollouts: int, noise: Noise = NOMINAL_NOISE,
                           rng=None, rest=None) -> dict:
    """Roll out one move (an ActuationPattern) with a neighbour held by its hold pattern ``neighbour``.

    ``rest``: rest positions of the board's waypoints, (W, 2) m (:func:`rest_positions`; default computed).

    Returns
    -------
    dict
        ``clash`` (bool), and unless it clashes ``mover_rate``, ``neighbour_rate``,
        ``mover_p99``, ``neighbour_p99`` (m) and ``contacts``.
    """
    try:
        schedule = _lockstep(sim.coils, [move, neighbour])
    except BadInput:
        return {"clash": True, "mover_rate": 0.0, "neighbour_rate": 0.0, "mover_p99": np.inf,
                "neighbour_p99": np.inf, "contacts": 0}
    dist, contacts = _placed(sim, [move, neighbour], schedule, rollouts, noise, rng, rest)
    rate = np.mean(dist < SUCCESS_RADIUS, axis=0)
    p99 = np.percentile(dist, 99, axis=0)
    return {"clash": False, "mover_rate": float(rate[0]), "neighbour_rate": float(rate[1]),
            "mover_p99": float(p99[0]), "neighbour_p99": float(p99[1]), "contacts": contacts}


def _alone_rates(sims: dict, rests: dict, examples: dict, rollouts: int, noise: Noise, seed: int) -> dict:
    """Rate of each move type and each hold image alone: ``{("move"|"hold", text): rate}``."""
    out = {}
    for (what, text), (n, pattern) in examples.items():
        dist, _ = _placed(sims[n], [pattern], _lockstep(sims[n].coils, [pattern]), rollouts, noise,
                          _seed(seed, (what, text)), rests[n])
        out[(what, text)] = float(np.mean(dist[:, 0] < SUCCESS_RADIUS))
    return out


def _collect(sizes, params: PatternParams):
    """Configurations of every board size (largest board first for the examples) and the type examples."""
    keys: dict[tuple, tuple[int, int, int]] = {}
    alone: dict[tuple, tuple[int, object]] = {}
    boards = {}
    for n in sorted(set(int(s) for s in sizes), reverse=True):
        moves = boards[n] = BoardMoves(CoilArray(n), params)
        for key, (m, w) in configuration_keys(moves).items():
            keys.setdefault(key, (n, m, w))
            alone.setdefault(("move", key[0]), (n, moves.patterns[m]))
            alone.setdefault(("hold", key[3]), (n, moves.patterns[5 * w + WAYPOINT_ACTIONS.index("STAY")]))
    return keys, alone, boards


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
    keys, examples, boards = _collect(sizes, params)
    sims = {n: Simulator(b.board) for n, b in boards.items()}
    rests = {n: rest_positions(sim, sim.coils.lattice.waypoints, params=params) for n, sim in sims.items()}
    alone = _alone_rates(sims, rests, examples, rollouts, noise, seed)
    order = sorted(keys)
    move_types = sorted({k[0] for k in order})
    hold_types = sorted({k[3] for k in order})
    rows = []
    for done, key in enumerate(order, 1):
        n, m, w = keys[key]
        moves = boards[n]
        hold = moves.patterns[5 * w + WAYPOINT_ACTIONS.index("STAY")]
        out = simulate_configuration(sims[n], moves.patterns[m], hold, rollouts=rollouts, noise=noise,
                                     rng=_seed(seed, key), rest=rests[n])
        out["allowed"] = (not out["clash"] and out["contacts"] == 0
                          and out["mover_rate"] >= _bar(alone[("move", key[0])])
                          and out["neighbour_rate"] >= _bar(alone[("hold", key[3])]))
        rows.append(out)
        if progress is not None:
            progress(done, len(order))
    col = {name: np.array([r[name] for r in rows]) for name in rows[0]} if rows else {}
    return SeparationTable(
        move_types=np.array(move_types), hold_types=np.array(hold_types),
        mover=np.array([move_types.index(k[0]) for k in order], dtype=np.int64),
        dr=np.array([k[1] for k in order], dtype=np.int64), dc=np.array([k[2] for k in order], dtype=np.int64),
        hold=np.array([hold_types.index(k[3]) for k in order], dtype=np.int64),
        clash=col["clash"].astype(bool), mover_rate=col["mover_rate"], neighbour_rate=col["neighbour_rate"],
        mover_p99=col["mover_p99"], neighbour_p99=col["neighbour_p99"], contacts=col["contacts"].astype(np.int64),
        allowed=col["allowed"].astype(bool),
        mover_alone=np.array([alone[("move", t)] for t in move_types]),
        hold_alone=np.array([alone[("hold", h)] for h in hold_types]),
        example_move=np.array([keys[k][1] for k in order], dtype=np.int64),
        example_neighbour=np.array([keys[k][2] for k in order], dtype=np.int64),
        example_n=np.array([keys[k][0] for k in order], dtype=np.int64),
        rollouts=int(rollouts), radius=float(RADIUS), key=table_key(sims[max(sims)], params, noise),
    )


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
        return BoardMoves(CoilArray(self.n), self.params)

    @cached_property
    def _lookup(self) -> tuple:
        # move type index per move (-1: not in the table, -2: no pattern), frames, hold index per (waypoint, g),
        # target waypoint per move, and the dense verdicts [type, dr + R, dc + R, hold] (1, 0; -1 missing)
        tab, R = self.table, int(self.table.radius)
        types, frames = self.moves.frames
        t_of = {str(t): k for k, t in enumerate(tab.move_types)}
        h_of = {str(h): k for k, h in enumerate(tab.hold_types)}
        mtype = np.array([-2 if t is None else t_of.get(t, -1) for t in types], dtype=np.int64)
        hold = np.array([[h_of.get(h, -1) for h in row] for row in self.moves.holds], dtype=np.int64)
        verdict = np.full((len(tab.move_types), 2 * R + 1, 2 * R + 1, len(tab.hold_types)), -1, dtype=np.int8)
        verdict[tab.mover, tab.dr + R, tab.dc + R, tab.hold] = tab.allowed
        lat = self.moves.board.lattice
        target = np.full(len(types), -1, dtype=np.int64)
        for m, pat in enumerate(self.moves.patterns):
            if pat is not None:
                target[m] = lat.waypoint_number(*pat.target) - 1
        return mtype, frames, hold, target, verdict

    def target(self, moves) -> np.ndarray:
        """Target waypoint index of each move (-1 where it has no pattern)."""
        return self._lookup[3][np.asarray(moves, dtype=np.int64)]

    def tolerates(self, moves, neighbours) -> np.ndarray:
        """Whether each move may run with a robot held at each neighbour waypoint (paired arrays of indices)."""
        mtype, frames, hold, _, verdict = self._lookup
        R = int(self.table.radius)
        m = np.asarray(moves, dtype=np.int64).reshape(-1)
        w = np.asarray(neighbours, dtype=np.int64).reshape(-1)
        if np.any(mtype[m] == -2):
            raise BadInput(f"move {int(m[mtype[m] == -2][0])} leaves the {self.n}x{self.n} board: it has no pattern")
        pts = self.moves.points
        rel = pts[w] - pts[m // 5]
        d2 = np.sum(rel * rel, axis=1)
        near = (d2 <= R * R) & (d2 > 0)
        out = d2 > R * R
        if not near.any():
            return out
        mn, wn, rn = m[near], w[near], rel[near]
        best = np.full(len(mn), np.iinfo(np.int64).max)
        for g in range(8):
            go = rn @ D4[g].T
            code = ((go[:, 0] + R) * (2 * R + 1) + go[:, 1] + R) * (len(self.table.hold_types) + 1) + hold[wn, g] + 1
            best = np.where(frames[mn, g] & (code < best), code, best)
        cell, h = np.divmod(best, len(self.table.hold_types) + 1)
        v = verdict[mtype[mn], cell // (2 * R + 1), cell % (2 * R + 1), h - 1]
        bad = (mtype[mn] < 0) | (h == 0) | (v < 0)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise CoilbotError(
                f"the separation table has no entry for move {int(mn[k])} with a neighbour at waypoint "
                f"{int(wn[k]) + 1} on the {self.n}x{self.n} board; derive one with "
                f"coilbot.actuation.separation.derive_separation(sizes=({self.n},))")
        out[near] = v == 1
        return out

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
        u, v, x, y = a // 5, self.target(a), b // 5, self.target(b)
        ok = (v != y) & ~((u == y) & (v == x)) & (u != x)
        for m, w in ((a, x), (a, y), (b, u), (b, v)):
            ok &= self.tolerates(m, w)
        return ok & ~self.clash(a, b)


_BOARDS: dict[tuple, BoardSeparation] = {}


def board_separation(n: int, table: SeparationTable | None = None,
                     params: PatternParams = DEFAULT_PARAMS) -> BoardSeparation:
    """The derived rule on an ``n``×``n`` board (default: the shipped table), built once per board."""
    table = separation_table(params) if table is None else table
    key = (int(n), table.key, id(table))
    if key not in _BOARDS:
        _BOARDS[key] = BoardSeparation(table, int(n), params)
    return _BOARDS[key]
