"""The waypoint MDP with transition probabilities estimated from the physics.

The paper had to guess how reliably a move succeeds; here every move's
actuation pattern (:mod:`coilbot.actuation`) is rolled out under the nominal
noise, and each rollout is classified by the waypoint it ends nearest to
(or "off" when the robot left the board).  The counts become the outcome
model of :func:`coilbot.mdp.builders.waypoint_mdp`.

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
robot with its own coils), one child seed per schedule.

Moves whose target lies off the lattice have no coil pattern and are not
simulated: they keep the paper's rule, the robot is lost (``"off"``,
probability 1, no counts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot.actuation import DEFAULT_PARAMS, PatternParams, pattern_slots, rest_positions
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, Lattice
from coilbot.mdp.builders import OFF, waypoint_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.physics.simulator import NOMINAL_NOISE, Noise, Simulator

#: Coils within this many lattice steps (Chebyshev) of the start define a move's neighbourhood.
WINDOW = 5


def wilson_interval(k, n, z: float = 1.959963984540054) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % by default).

    Entries with ``n == 0`` get the interval ``[0, 1]``.

    Parameters
    ----------
    k, n : array_like
        Successes and trials (broadcast together).
    z : float
        Normal quantile.

    Returns
    -------
    low, high : ndarray
    """
    k = np.asarray(k, dtype=float)
    n = np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(n > 0, k / np.maximum(n, 1), 0.0)
        denom = 1 + z**2 / np.maximum(n, 1)
        centre = (p + z**2 / (2 * np.maximum(n, 1))) / denom
        half = z / denom * np.sqrt(p * (1 - p) / np.maximum(n, 1) + z**2 / (4 * np.maximum(n, 1) ** 2))
    low = np.where(n > 0, np.clip(centre - half, 0, 1), 0.0)
    high = np.where(n > 0, np.clip(centre + half, 0, 1), 1.0)
    return low, high


@dataclass(frozen=True, eq=False)
class EstimatedMDP:
    """A waypoint MDP whose transitions come from Monte Carlo rollouts of the physics.

    Attributes
    ----------
    mdp : TabularMDP
        The MDP (states: paper numbers ``1..W`` then ``"off"``; actions
        ``WAYPOINT_ACTIONS``), built by :func:`~coilbot.mdp.builders.waypoint_mdp`
        with the estimated outcomes; goal, obstacles and "off" are terminal.
    counts : ndarray of int, shape (S, A, S)
        ``counts[s, a, s2]``: rollouts of action ``a`` from waypoint ``s``
        that ended nearest waypoint ``s2`` (index ``W`` = off).  Pure physics:
        every waypoint has counts, the task's goal and obstacles do not enter.
        Row ``[s, a]`` is zero when the move was not simulated.
    trials : ndarray of int, shape (S, A)
        Rollouts behind each row (0 where not simulated).
    ci_low, ci_high : ndarray, shape (S, A, S)
        95 % Wilson interval of each probability; ``[p, p]`` where the row is a
        rule rather than an estimate.
    simulated : ndarray of bool, shape (S, A)
        Whether the row was estimated (False: target off the lattice, lost by rule;
        and the "off" state's row).
    groups : int
        Distinct neighbourhoods rolled out.
    """

    mdp: TabularMDP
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
        return p + self._rule_rows

    @property
    def _rule_rows(self) -> np.ndarray:
        S, A = self.trials.shape
        out = np.zeros((S, A, S))
        rule = ~self.simulated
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
                mask.append(0 < rr < 2 * lat.n and 0 < cc < 2 * lat.n)
    return (action, r % 2, tuple(mask))


def _group_of(lat: Lattice, r: int, c: int, action: str) -> str:
    if action == "STAY":
        return "stay-centre" if lat.is_centre(r, c) else "stay-corner"
    return "centre-corner" if lat.is_centre(r, c) else "corner-centre"


def move_outcome_counts(
    board, *, rollouts: int = 200, seed=0, noise: Noise = NOMINAL_NOISE, sim: Simulator | None = None,
    params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
) -> tuple[dict, int]:
    """Roll out every distinct move neighbourhood; count where the robot ends.

    Each rollout starts (before the start offset) where the start
    waypoint's hold pattern leaves the robot (``from_rest``, see
    :func:`coilbot.actuation.rest_positions`): on the waypoint in the
    interior, about 1 mm beyond the board at edge corners.

    Returns
    -------
    outcomes : dict
        ``(r, c, action) -> {(r2, c2) or None: count}`` for every waypoint and
        action whose target is on the lattice.
    groups : int
        Distinct neighbourhoods simulated.
    """
    arr = board if isinstance(board, CoilArray) else CoilArray(board.n, board.pitch)
    lat = arr.lattice
    sim = sim if sim is not None else Simulator(arr)
    if not isinstance(rollouts, (int, np.integer)) or rollouts < 1:
        raise BadInput(f"rollouts must be a positive integer, got {rollouts!r}")
    members: dict[tuple, list] = {}
    for r, c in lat.waypoints:
        r, c = int(r), int(c)
        for a in WAYPOINT_ACTIONS:
            if lat.contains(*lat.step(r, c, a)):
                members.setdefault(_neighbourhood(lat, r, c, a), []).append((r, c, a))
    # Batch the neighbourhoods whose patterns share a phase schedule (one simulator run each), in a
    # fixed order, each batch with its own child seed.
    slots = {key: pattern_slots(arr, mem[0][:2], mem[0][2], params=params) for key, mem in members.items()}
    batches: dict[tuple, list] = {}
    for key in members:
        sched = (_group_of(lat, *members[key][0]), tuple(np.round(slots[key][3], 12)))
        batches.setdefault(sched, []).append(key)
    order = sorted(batches)
    seeds = np.random.SeedSequence(seed).spawn(len(order))
    offsets: dict[tuple, dict] = {}
    for sched, b_seed in zip(order, seeds):
        keys = batches[sched]
        durations = np.array(sched[1])
        starts, coil_xy, cur = [], [], []
        J = max(len(slots[key][1]) for key in keys)  # pad every pattern to J coils with idle ones
        rest = rest_positions(sim, [members[key][0][:2] for key in keys], params=params) if from_rest else None
        for k, key in enumerate(keys):
            r, c, _ = members[key][0]
            _, coils, rows, _, _ = slots[key]
            xy = np.zeros((J, 2))
            xy[: len(coils)] = [lat.position(2 * i - 1, 2 * j - 1) for i, j in coils]
            amps = np.zeros((rows.shape[0], J))
            present = np.array([1 <= i <= arr.n and 1 <= j <= arr.n for i, j in coils], dtype=float)
            amps[:, : len(coils)] = rows * present
            starts.append(np.broadcast_to(lat.position(r, c) if rest is None else rest[k], (rollouts, 2)))
            coil_xy.append(np.broadcast_to(xy, (rollouts, J, 2)))
            cur.append(np.broadcast_to(amps[:, None, :], (amps.shape[0], rollouts, J)))
        roll = sim.run(
            np.concatenate(starts), np.concatenate(coil_xy), np.concatenate(cur, axis=1), durations,
            noise=noise, seed=np.random.default_rng(b_seed),
        )
        for k, key in enumerate(keys):
            r, c, a = members[key][0]
            sl = slice(k * rollouts, (k + 1) * rollouts)
            hist: dict = {}
            for xy, lost in zip(roll.final[sl], roll.lost[sl]):
                if lost:
                    off = None
                else:
                    r2, c2 = lat.nearest_waypoint(xy)
                    off = (r2 - r, c2 - c)
                hist[off] = hist.get(off, 0) + 1
            offsets[key] = hist

    out = {}
    for key, mem in members.items():
        for r, c, a in mem:
            out[(r, c, a)] = {
                (None if off is None else (r + off[0], c + off[1])): n for off, n in offsets[key].items()
            }
    return out, len(members)


def physics_mdp(
    n: int, *, rollouts: int = 200, seed=0, step_reward: float = -5.0, gamma: float = 0.9, goal=None,
    obstacles=(), goal_reward: float = 500.0, edge_reward: float = -500.0, noise: Noise = NOMINAL_NOISE,
    sim: Simulator | None = None, params: PatternParams = DEFAULT_PARAMS, from_rest: bool = True,
) -> EstimatedMDP:
    """The waypoint MDP with transition probabilities estimated from physics rollouts.

    Parameters
    ----------
    n : int
        Coils per side.
    rollouts : int
        Noisy rollouts per distinct move neighbourhood.
    seed : int or SeedSequence entropy
        Randomness; the same seed gives the same counts.
    step_reward, gamma, goal, obstacles, goal_reward, edge_reward
        Task, as in :func:`coilbot.mdp.builders.waypoint_mdp`.
    noise : Noise
        Disturbances (default: nominal).
    sim : Simulator, optional
        Physics (default: the default simulator for an ``n``×``n`` board).
    params : PatternParams
        Actuation pattern numbers.
    from_rest : bool
        Start each rollout where the start waypoint's hold leaves the robot.

    Returns
    -------
    EstimatedMDP
    """
    arr = CoilArray(n)
    lat = arr.lattice
    counts_by_move, groups = move_outcome_counts(
        arr, rollouts=rollouts, seed=seed, noise=noise, sim=sim, params=params, from_rest=from_rest
    )

    def outcomes(r, c, action):
        hist = counts_by_move.get((r, c, action))
        if hist is None:
            return [(None, 1.0)]
        total = sum(hist.values())
        return [(pt, cnt / total) for pt, cnt in sorted(hist.items(), key=lambda kv: (kv[0] is None, kv[0] or (0, 0)))]

    mdp = waypoint_mdp(
        n, "deterministic", step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward, gamma=gamma,
        goal=goal, obstacles=obstacles, outcomes=outcomes,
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
    rule = np.zeros((S, A, S))
    rule_rows = ~simulated
    rule_rows[W] = False
    rule[rule_rows, W] = 1.0
    low = np.where(rule_rows[:, :, None], rule, low)
    high = np.where(rule_rows[:, :, None], rule, high)
    if mdp.states[-1] != OFF or mdp.n_states != S:
        raise BadInput(f"waypoint_mdp returned {mdp.n_states} states ending {mdp.states[-1]!r}; expected {S} ending 'off'")
    return EstimatedMDP(mdp=mdp, counts=counts, trials=trials, ci_low=low, ci_high=high, simulated=simulated, groups=groups)
