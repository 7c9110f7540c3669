"""How reliably each waypoint move succeeds, estimated from physics rollouts.

The paper had to guess how reliably a move succeeds; here every move's
actuation pattern (:mod:`coilbot.actuation.patterns`) is rolled out under the
nominal noise, and each rollout is classified by the waypoint it ends nearest
to (or "off" when the robot left the board).  The result is plain statistics
(:class:`MoveOutcomes`: counts, probabilities, Wilson intervals); the MDP
layer turns it into the physics-estimated waypoint MDP
(:func:`coilbot.mdp.physics.physics_mdp`).

**Translation symmetry.**  All coils are identical, so two moves with the
same action from the same kind of waypoint (centre or corner) whose
surroundings hold the same coils are the same physics up to a translation.
Moves are grouped by that neighbourhood — the action, the kind of start and
which coils exist within 2.5 pitches of the start (the robot never travels
farther) — and each group is rolled out once, from its first member; its
outcome *offsets* ``(dr, dc)`` apply to every member.  On an 11×11 board
this turns 1,325 moves into 318 groups (one per distinct edge distance);
every interior move shares one group per action.  Groups whose patterns
share a phase schedule are simulated together in one vectorised run (each
robot with its own coils, :func:`~coilbot.actuation.patterns.batch_patterns`),
one child seed per schedule.

Moves whose target lies off the lattice have no coil pattern and are not
simulated: they keep the paper's rule, the robot is lost (``"off"``,
probability 1, no counts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.actuation.paths import rest_positions
from coilbot.actuation.patterns import (
    DEFAULT_PARAMS,
    ActuationPattern,
    PatternParams,
    batch_patterns,
    check_board,
    coil_array,
    pattern_for_move,
)
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, Lattice
from coilbot.physics.simulator import NOMINAL_NOISE, Noise, Simulator
from coilbot.progress import Task

#: Coils within this many lattice steps (Chebyshev) of the start define a move's neighbourhood.
WINDOW = 5


def wilson_interval(k, n, confidence_level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % by default).

    Each distinct ``(k, n)`` pair is computed once by
    :meth:`scipy.stats.binomtest(k, n).proportion_ci(method="wilson")
    <scipy.stats._result_classes.BinomTestResult.proportion_ci>`; a table of
    outcome counts has few distinct pairs (``k`` runs over ``0..n`` for a
    handful of ``n``), so this stays cheap on 10**5 entries.  Entries with
    ``n == 0`` get the interval ``[0, 1]``.

    Parameters
    ----------
    k, n : array_like of int
        Successes and trials (broadcast together), ``0 <= k <= n``.
    confidence_level : float
        Two-sided confidence level.

    Returns
    -------
    low, high : ndarray of float, the broadcast shape of ``k`` and ``n``
    """
    from scipy.stats import binomtest

    k, n = np.broadcast_arrays(np.asarray(k), np.asarray(n))
    ki, ni = k.astype(np.int64), n.astype(np.int64)
    if np.any(ki != k) or np.any(ni != n) or np.any((ki < 0) | (ki > ni)):
        raise BadInput("Wilson interval needs integer counts 0 <= k <= n; got non-integer or out-of-range counts")
    low, high = np.zeros(k.shape), np.ones(k.shape)
    tried = ni > 0
    pairs, where = np.unique(np.stack([ki[tried], ni[tried]]), axis=1, return_inverse=True)
    bounds = [binomtest(int(a), int(b)).proportion_ci(confidence_level, method="wilson") for a, b in pairs.T]
    where = where.reshape(-1)
    low[tried] = np.array([ci.low for ci in bounds])[where] if bounds else 0.0
    high[tried] = np.array([ci.high for ci in bounds])[where] if bounds else 1.0
    return low, high


@dataclass(frozen=True, eq=False)
class MoveOutcomes:
    """Where every waypoint move ends, counted over Monte Carlo rollouts of the physics.

    Outcome index ``s2`` is a waypoint's paper number minus one, ``0..W-1``,
    and ``W`` is "off" (the robot left the board); ``S = W + 1``.

    Attributes
    ----------
    lattice : Lattice
        The board's lattice.
    counts : ndarray of int, shape (S, A, S)
        ``counts[s, a, s2]``: rollouts of action ``a`` (``WAYPOINT_ACTIONS``) from
        waypoint ``s`` that ended nearest waypoint ``s2``.  Row ``[s, a]`` is
        zero when the move was not simulated; row ``W`` ("off") is always zero.
    trials : ndarray of int, shape (S, A)
        Rollouts behind each row (0 where not simulated).
    ci_low, ci_high : ndarray, shape (S, A, S)
        95 % Wilson interval of each probability; ``[p, p]`` where the row is a
        rule rather than an estimate.
    simulated : ndarray of bool, shape (S, A)
        Whether the row was estimated (False: target off the lattice, lost by rule;
        and the "off" row).
    groups : int
        Distinct neighbourhoods rolled out.
    """

    lattice: Lattice
    counts: np.ndarray
    trials: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    simulated: np.ndarray
    groups: int

    @property
    def probabilities(self) -> np.ndarray:
        """Estimated ``p(s2 | s, a)``, shape (S, A, S) (rule rows included; "off" row empty)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            p = self.counts / np.maximum(self.trials, 1)[:, :, None]
        return p + _rule_rows(self.simulated)

    def distribution(self, r: int, c: int, action: str) -> list:
        """Outcomes of one move as ``[(waypoint (r2, c2) or None for off, probability), ...]``.

        In paper order, "off" last; a move that was not simulated is lost by
        rule, ``[(None, 1.0)]``.  This is the outcome model that
        :func:`coilbot.mdp.builders.waypoint_mdp` takes.
        """
        s, a = self.lattice.waypoint_number(r, c) - 1, WAYPOINT_ACTIONS.index(action)
        if not self.simulated[s, a]:
            return [(None, 1.0)]
        W = self.lattice.n_waypoints
        row, total = self.counts[s, a], int(self.trials[s, a])
        return [
            (None if k == W else self.lattice.waypoint_point(k + 1), int(row[k]) / total) for k in np.flatnonzero(row)
        ]


def _rule_rows(simulated: np.ndarray) -> np.ndarray:
    # (S, A, S): probability 1 of "off" (the last index) for every move lost by rule
    S, A = simulated.shape
    out = np.zeros((S, A, S))
    rule = ~simulated
    rule[S - 1] = False
    out[rule, S - 1] = 1.0
    return out


def _neighbourhood(lat: Lattice, r: int, c: int, action: str) -> tuple:
    # coils (i, j) whose centres lie within WINDOW lattice steps: presence mask
    mask = []
    for dr in range(-WINDOW, WINDOW + 1):
        for dc in range(-WINDOW, WINDOW + 1):
            rr, cc = r + dr, c + dc
            if rr % 2 == 1 and cc % 2 == 1:
                mask.append(0 < rr < 2 * lat.rows and 0 < cc < 2 * lat.cols)
    return (action, r % 2, tuple(mask))


def _group_of(lat: Lattice, r: int, c: int, action: str) -> str:
    if action == "STAY":
        return "stay-centre" if lat.is_centre(r, c) else "stay-corner"
    return "centre-corner" if lat.is_centre(r, c) else "corner-centre"


def _roll_batch(
    sim: Simulator, patterns: list[ActuationPattern], durations: np.ndarray, *, rollouts: int, noise: Noise,
    rng: np.random.Generator, rest: np.ndarray | None,
) -> list[dict]:
    # One simulator run for patterns sharing a phase schedule, `rollouts` robots each; per pattern
    # a histogram of outcome offsets (dr, dc) from its start, None for lost.
    lat = sim.coils.lattice
    xy, amps = batch_patterns(sim.coils, patterns)
    starts = [lat.position(*p.start) if rest is None else rest[k] for k, p in enumerate(patterns)]
    # robot k * rollouts + m is rollout m of pattern k
    roll = sim.run(
        np.repeat(starts, rollouts, axis=0), np.repeat(xy, rollouts, axis=0), np.repeat(amps, rollouts, axis=1),
        durations, noise=noise, seed=rng,
    )
    hists = []
    for k, pat in enumerate(patterns):
        r, c = pat.start
        sl = slice(k * rollouts, (k + 1) * rollouts)
        hist: dict = {}
        for xy_end, lost in zip(roll.final[sl], roll.lost[sl]):
            if lost:
                off = None
            else:
                r2, c2 = lat.nearest_waypoint(xy_end)
                off = (r2 - r, c2 - c)
            hist[off] = hist.get(off, 0) + 1
        hists.append(hist)
    return hists


def move_outcome_counts(
    board, *, rollouts: int = 200, seed=0, noise: Noise = NOMINAL_NOISE, sim: Simulator | None = None,
    params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
) -> tuple[dict, int]:
    """Roll out every distinct move neighbourhood; count where the robot ends.

    Each rollout starts (before the start offset) where the start
    waypoint's hold pattern leaves the robot (``from_rest``, see
    :func:`coilbot.actuation.paths.rest_positions`): on the waypoint in the
    interior, about 1 mm beyond the board at edge corners.

    Returns
    -------
    outcomes : dict
        ``(r, c, action) -> {(r2, c2) or None: count}`` for every waypoint and
        action whose target is on the lattice.
    groups : int
        Distinct neighbourhoods simulated.
    """
    arr = coil_array(board)
    lat = arr.lattice
    sim = sim if sim is not None else Simulator(arr)
    _checks.positive_int(rollouts, "rollouts")
    check_board(sim, arr)
    members: dict[tuple, list] = {}
    for r, c in lat.waypoints:
        r, c = int(r), int(c)
        for a in WAYPOINT_ACTIONS:
            if lat.contains(*lat.step(r, c, a)):
                members.setdefault(_neighbourhood(lat, r, c, a), []).append((r, c, a))
    # Batch the neighbourhoods whose patterns share a phase schedule (one simulator run each), in a
    # fixed order, each batch with its own child seed.
    patterns = {key: pattern_for_move(arr, mem[0][:2], mem[0][2], params=params, polarity=sim.robot.polarity)
                for key, mem in members.items()}
    batches: dict[tuple, list] = {}
    for key in members:
        sched = (_group_of(lat, *members[key][0]), tuple(np.round(patterns[key].durations, 12)))
        batches.setdefault(sched, []).append(key)
    order = sorted(batches)
    offsets: dict[tuple, dict] = {}
    task = Task(f"physics rollouts ({rollouts} per move)", len(members))
    for sched, b_seed in zip(order, np.random.SeedSequence(seed).spawn(len(order))):
        keys = batches[sched]
        pats = [patterns[key] for key in keys]
        rest = rest_positions(sim, [p.start for p in pats], params=params) if from_rest else None
        hists = _roll_batch(
            sim, pats, np.array(sched[1]), rollouts=rollouts, noise=noise, rng=np.random.default_rng(b_seed), rest=rest
        )
        offsets.update(zip(keys, hists))
        task.advance(len(keys))
    task.close()
    out = {}
    for key, mem in members.items():
        for r, c, a in mem:
            out[(r, c, a)] = {
                (None if off is None else (r + off[0], c + off[1])): n for off, n in offsets[key].items()
            }
    return out, len(members)


def estimate_outcomes(
    board, *, rollouts: int = 200, seed=0, noise: Noise = NOMINAL_NOISE, sim: Simulator | None = None,
    params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
) -> MoveOutcomes:
    """Outcome counts, probabilities and Wilson intervals of every waypoint move.

    Parameters
    ----------
    board : CoilArray or Lattice
        The board.
    rollouts : int
        Noisy rollouts per distinct move neighbourhood.
    seed : int or SeedSequence entropy
        Randomness; the same seed gives the same counts.
    noise : Noise
        Disturbances (default: nominal).
    sim : Simulator, optional
        Physics (default: the default simulator for ``board``).
    params : PatternParams
        Actuation pattern numbers.
    from_rest : bool
        Start each rollout where the start waypoint's hold leaves the robot.

    Returns
    -------
    MoveOutcomes
    """
    lat = coil_array(board).lattice
    counts_by_move, groups = move_outcome_counts(
        board, rollouts=rollouts, seed=seed, noise=noise, sim=sim, params=params, from_rest=from_rest
    )
    W = lat.n_waypoints
    S, A = W + 1, len(WAYPOINT_ACTIONS)
    counts = np.zeros((S, A, S), dtype=np.int64)
    simulated = np.zeros((S, A), dtype=bool)
    for (r, c, a), hist in counts_by_move.items():
        s = lat.waypoint_number(r, c) - 1
        ai = WAYPOINT_ACTIONS.index(a)
        simulated[s, ai] = True
        for pt, cnt in hist.items():
            counts[s, ai, W if pt is None else lat.waypoint_number(*pt) - 1] += cnt
    trials = counts.sum(axis=2)
    low, high = wilson_interval(counts, trials[:, :, None])
    rule = _rule_rows(simulated)
    rule_rows = rule.any(axis=2)
    low = np.where(rule_rows[:, :, None], rule, low)
    high = np.where(rule_rows[:, :, None], rule, high)
    return MoveOutcomes(
        lattice=lat, counts=counts, trials=trials, ci_low=low, ci_high=high, simulated=simulated, groups=groups
    )
