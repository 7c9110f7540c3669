"""The lecture's and the textbooks' small MDPs, as :class:`TabularMDP` objects.

Each builder reproduces one worked example of the lecture (seed
``000_...txt``, ME5406 Part I, chapters "Markov Decision Processes" and
"Dynamic Programming") or of Sutton & Barto (2nd ed.), with the lecture's
state numbering and action names as labels and its parameters as defaults:

* :func:`cleaning_robot` — the 1-D cleaning robot, states 0..5, actions
  -1 / +1, deterministic or stochastic (0.8 / 0.15 / 0.05), γ = 0.5.
* :func:`grid_world_4x4` — Sutton & Barto Example 4.1 / Figure 4.1, the
  lecture's policy-evaluation and policy-improvement example.
* :func:`grid_world_4x3` — the 4×3 grid world whose action values the
  lecture shows when it introduces q_π and optimal policies (and whose
  episodes the Monte Carlo chapter replays), Russell & Norvig's layout.
* :func:`q_learning_grid_3x3` — the 3×3 grid of the lecture's Q-learning
  walk-through (states 0..8, goal 8).
* :func:`cliff_walking` — Sutton & Barto Example 6.6 (4×12), numbered and
  ordered as Gymnasium's ``CliffWalking-v1``.

All builders return fresh immutable MDPs; nothing here solves anything.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP

#: Grid moves in the lecture's order a1..a4 (clockwise from up), as (dr, dc)
#: with r growing downwards.  Gymnasium's CliffWalking uses the same order.
GRID_ACTIONS: tuple[str, ...] = ("up", "right", "down", "left")
_DELTA = {"up": (-1, 0), "right": (0, 1), "down": (1, 0), "left": (0, -1)}
# Perpendicular slips of each move (the two neighbours in the clockwise ring).
_PERP = {"up": ("left", "right"), "right": ("up", "down"), "down": ("right", "left"), "left": ("down", "up")}


def _build(
    n_states: int,
    n_actions: int,
    outcomes: dict[tuple[int, int, int], list[float]],
    *,
    gamma: float,
    terminal: Sequence[int],
    states: Sequence[Hashable],
    actions: Sequence[Hashable],
    name: str,
) -> TabularMDP:
    """Assemble an MDP from ``{(s, a, s'): [p, p * r]}``.

    Outcomes of one action that land in the same state are merged with their
    probabilities added and their rewards averaged by probability, which keeps
    ``R(s, a)`` and the Bellman backup exact (Gymnasium's toy-text lists such
    outcomes separately; :meth:`TabularMDP.from_gymnasium` merges them the
    same way).
    """
    keys = [k for k, (p, _) in outcomes.items() if p > 0]
    s = np.array([k[0] for k in keys], dtype=np.int64)
    a = np.array([k[1] for k in keys], dtype=np.int64)
    s2 = np.array([k[2] for k in keys], dtype=np.int64)
    p = np.array([outcomes[k][0] for k in keys])
    r = np.array([outcomes[k][1] / outcomes[k][0] for k in keys])
    return TabularMDP.from_transitions(
        n_states, n_actions, s, a, s2, p, r,
        gamma=gamma, terminal=list(terminal), states=states, actions=actions, name=name,
    )


def _add(outcomes: dict, s: int, a: int, s2: int, p: float, r: float) -> None:
    acc = outcomes.setdefault((s, a, s2), [0.0, 0.0])
    acc[0] += p
    acc[1] += p * r


# -- the cleaning robot --------------------------------------------------------


def cleaning_robot(
    stochastic: bool = False,
    *,
    gamma: float = 0.5,
    p_intended: float = 0.8,
    p_stay: float = 0.15,
    p_back: float = 0.05,
    can_reward: float = 5.0,
    charger_reward: float = 1.0,
) -> TabularMDP:
    """The lecture's cleaning robot on a corridor of six cells.

    Lecture, chapter "Markov Decision Processes" (slides "Elements": the
    transition function f̄(s, a) and reward function ρ̄(s, a, s'); "Value
    Functions": the return from state 2; "Bellman": the stochastic
    transition table and the linear system for q_π) and chapter "Dynamic
    Programming" (the two Q-value-iteration tables, deterministic and
    stochastic, γ = 0.5).

    States are labelled 0..5 (index = label).  State 0 (the charger) and
    state 5 (the can) are terminal: f̄(0, ±1) = 0, f̄(5, ±1) = 5 with reward
    0, and the lecture sets q(0, ±1) = q(5, ±1) = 0.  Actions are labelled
    ``-1`` (left) and ``+1`` (right), in that order (index 0 = -1).

    Deterministic: f̄(s, a) = s + a for 1 ≤ s ≤ 4.  Stochastic (the table
    f(s, a, s') of the Bellman and value-iteration slides): the intended
    cell s + a with ``p_intended`` (0.8), no motion with ``p_stay`` (0.15),
    the opposite cell s − a with ``p_back`` (0.05).

    Rewards ρ̄(s, a, s'): ``can_reward`` (5) for entering 5 from s ≠ 5,
    ``charger_reward`` (1) for entering 0 from s ≠ 0, 0 otherwise.

    Parameters
    ----------
    stochastic : bool
        Use the 0.8 / 0.15 / 0.05 transition model instead of f̄.
    gamma : float
        Discount; the lecture uses 0.5 throughout.
    p_intended, p_stay, p_back : float
        Stochastic model; must sum to 1.
    can_reward, charger_reward : float
        Rewards for reaching state 5 and state 0.
    """
    if stochastic:
        probs = [_checks.probability(x, n) for x, n in ((p_intended, "p_intended"), (p_stay, "p_stay"),
                                                        (p_back, "p_back"))]
        if abs(sum(probs) - 1.0) > 1e-12:
            raise BadInput(f"p_intended + p_stay + p_back must be 1, got {sum(probs):.12g}; adjust one of them")
    else:
        probs = [1.0, 0.0, 0.0]
    actions = (-1, +1)

    def rho(s: int, s2: int) -> float:
        if s != 5 and s2 == 5:
            return float(can_reward)
        if s != 0 and s2 == 0:
            return float(charger_reward)
        return 0.0

    out: dict = {}
    for s in range(6):
        for ai, a in enumerate(actions):
            if s in (0, 5):
                _add(out, s, ai, s, 1.0, 0.0)
                continue
            for s2, p in zip((s + a, s, s - a), probs):
                if p > 0:
                    _add(out, s, ai, s2, p, rho(s, s2))
    kind = "stochastic" if stochastic else "deterministic"
    return _build(6, 2, out, gamma=gamma, terminal=(0, 5), states=tuple(range(6)), actions=actions,
                  name=f"cleaning robot ({kind})")


# -- grid worlds ---------------------------------------------------------------


def grid_world_4x4(*, gamma: float = 1.0, step_reward: float = -1.0) -> TabularMDP:
    """Sutton & Barto's 4×4 grid world (Example 4.1, Figure 4.1).

    The lecture's chapter "Dynamic Programming" uses it for iterative policy
    evaluation of the equiprobable random policy (the V_k tables, the worked
    V_1(5), V_2(5), V_3(5)) and for the greedy improvement at state 5.

    States 0..15 row by row from the top-left, as in the lecture's k = 0
    grid; 0 and 15 are the terminal corners.  Actions, in this order:
    ``"up", "right", "down", "left"`` (the lecture's clockwise a1..a4).
    Every move costs ``step_reward`` (−1); a move off the grid leaves the
    state unchanged (and still costs −1).  γ = 1 (undiscounted, episodic).
    """
    out: dict = {}
    for s in range(16):
        r, c = divmod(s, 4)
        for ai, name in enumerate(GRID_ACTIONS):
            if s in (0, 15):
                _add(out, s, ai, s, 1.0, 0.0)
                continue
            dr, dc = _DELTA[name]
            r2, c2 = r + dr, c + dc
            s2 = r2 * 4 + c2 if 0 <= r2 < 4 and 0 <= c2 < 4 else s
            _add(out, s, ai, s2, 1.0, float(step_reward))
    return _build(16, 4, out, gamma=gamma, terminal=(0, 15), states=tuple(range(16)), actions=GRID_ACTIONS,
                  name="grid world 4x4 (Sutton & Barto 4.1)")


#: Cells of the 4×3 grid world, lecture numbering (1 = bottom-left, row by
#: row upwards); 6 is the wall.  Maps label -> (row from top, column).
_GRID43 = {lab: (2 - (lab - 1) // 4, (lab - 1) % 4) for lab in range(1, 13) if lab != 6}
EXIT = "exit"


def grid_world_4x3(
    *,
    gamma: float = 0.9,
    noise: float = 0.2,
    step_reward: float = 0.0,
    goal_reward: float = 1.0,
    pit_reward: float = -1.0,
    exit_action: bool = True,
) -> TabularMDP:
    """The 4×3 grid world (Russell & Norvig's layout).

    The lecture, chapter "Markov Decision Processes" (slides "Value
    Functions" and "Optimality"), draws its action values: 12 cells numbered
    1..12 from the bottom-left, row by row upwards, 6 a wall, +1 in 12 and
    −1 in 8, values 1.0 and −1.0 written in the two exit cells, and q
    values such as q(11, a2) = 0.85.  Those figures are q* of the grid with
    γ = 0.9, 20 % noise (intended move 0.8, each perpendicular move 0.1), no
    living reward, and the ±1 collected by leaving the exit cell (the
    UC Berkeley CS188 convention): the defaults here.  Russell & Norvig's
    utilities (0.812, 0.868, 0.918, ...) are this MDP with
    ``step_reward=-0.04, gamma=1``.

    State labels are the lecture's cell numbers 1, 2, 3, 4, 5, 7, ..., 12 (no
    6) in increasing order, then, when ``exit_action`` is true, one terminal
    state ``"exit"``.  Actions ``"up", "right", "down", "left"`` are the
    lecture's a1, a2, a3, a4.  A move into the wall or off the grid leaves
    the robot where it was.

    Parameters
    ----------
    gamma : float
        Discount.
    noise : float
        Probability of slipping to one of the two perpendicular moves
        (half each).
    step_reward : float
        Reward of every move that does not end the episode.
    goal_reward, pit_reward : float
        Rewards of cell 12 and cell 8.
    exit_action : bool
        True: cells 12 and 8 are ordinary states whose every action leads to
        the terminal ``"exit"`` with reward ``goal_reward`` / ``pit_reward``,
        so V(12) = +1 and V(8) = −1 as the lecture draws them.  False: cells
        12 and 8 are terminal and the reward is paid on entering them
        instead of ``step_reward`` (the Monte Carlo chapter's episodes:
        −0.04 a step, +1 on the step into 12, γ = 0.9).
    """
    noise = _checks.probability(noise, "noise")
    labels: list = sorted(_GRID43)
    if exit_action:
        labels.append(EXIT)
    index = {lab: k for k, lab in enumerate(labels)}
    S = len(labels)
    special = {12: float(goal_reward), 8: float(pit_reward)}
    out = _grid43_moves(index, noise, float(step_reward), special, exit_action)
    if exit_action:
        _add(out, index[EXIT], 0, index[EXIT], 1.0, 0.0)
        terminal = (index[EXIT],)
    else:
        terminal = (index[8], index[12])
    for s in terminal:
        for ai in range(4):
            out.setdefault((s, ai, s), [1.0, 0.0])
    return _build(S, 4, out, gamma=gamma, terminal=terminal, states=labels, actions=GRID_ACTIONS,
                  name="grid world 4x3")


def _grid43_moves(index: dict, noise: float, step_reward: float, special: dict, exit_action: bool) -> dict:
    """Transitions ``(s, a, s') -> [p, r]`` of every cell of the 4x3 grid (see :func:`grid_world_4x3`)."""
    cell_of = {v: k for k, v in _GRID43.items()}
    out: dict = {}
    for lab in sorted(_GRID43):
        s = index[lab]
        r, c = _GRID43[lab]
        for ai, name in enumerate(GRID_ACTIONS):
            if lab in special:
                if exit_action:
                    _add(out, s, ai, index[EXIT], 1.0, special[lab])
                else:
                    _add(out, s, ai, s, 1.0, 0.0)
                continue
            for move, p in ((name, 1.0 - noise), (_PERP[name][0], noise / 2), (_PERP[name][1], noise / 2)):
                if p == 0:
                    continue
                dr, dc = _DELTA[move]
                dest = cell_of.get((r + dr, c + dc), lab)  # wall and edges bounce back
                reward = special[dest] if (dest in special and not exit_action) else step_reward
                _add(out, s, ai, index[dest], p, reward)
    return out


def q_learning_grid_3x3(*, gamma: float = 0.9, goal_reward: float = 1.0, step_reward: float = 0.0) -> TabularMDP:
    """The 3×3 grid of the lecture's Q-learning walk-through.

    Lecture, chapter "Temporal Difference Learning", slides "SARSA and Q":
    states 0..8 row by row from the top-left, the episode ends in state 8,
    γ = 0.9, and the sample updates Q_1(0, 2) (ρ(0, 2, 1) = 0) and
    Q_4(5, 3) (ρ(5, 3, 8) = 1).  Actions are labelled by the lecture's
    numbers ``1, 2, 3, 4``; the sample updates fix 2 = right (0 → 1) and
    3 = down (5 → 8), and 1 = up, 4 = left completes the clockwise
    numbering a1..a4 the lecture uses in its 4×3 grid world.

    Rewards: ``goal_reward`` (1) for entering 8, ``step_reward`` (0)
    otherwise.  A move off the grid leaves the robot where it was.
    """
    actions = (1, 2, 3, 4)
    out: dict = {}
    for s in range(9):
        r, c = divmod(s, 3)
        for ai, name in enumerate(GRID_ACTIONS):
            if s == 8:
                _add(out, s, ai, s, 1.0, 0.0)
                continue
            dr, dc = _DELTA[name]
            r2, c2 = r + dr, c + dc
            s2 = r2 * 3 + c2 if 0 <= r2 < 3 and 0 <= c2 < 3 else s
            _add(out, s, ai, s2, 1.0, float(goal_reward) if s2 == 8 else float(step_reward))
    return _build(9, 4, out, gamma=gamma, terminal=(8,), states=tuple(range(9)), actions=actions,
                  name="Q-learning grid 3x3")


#: Cliff walking layout (Sutton & Barto Example 6.6, Gymnasium numbering).
CLIFF_SHAPE = (4, 12)
CLIFF_START = 36
CLIFF_GOAL = 47
CLIFF_CELLS = tuple(range(37, 47))


def cliff_walking(
    *,
    gamma: float = 1.0,
    step_reward: float = -1.0,
    cliff_reward: float = -100.0,
    slippery: bool = False,
) -> TabularMDP:
    """Sutton & Barto's cliff walking (Example 6.6), as Gymnasium numbers it.

    A 4×12 grid, states 0..47 row by row from the top-left (state =
    row * 12 + column), start 36 (bottom-left), goal 47 (bottom-right,
    terminal), cliff 37..46 between them.  Actions ``"up", "right", "down",
    "left"`` (Gymnasium's 0..3).  Every move costs ``step_reward`` (−1),
    entering the goal included; a move into the cliff costs
    ``cliff_reward`` (−100) and puts the agent back at the start without
    ending the episode; a move off the grid leaves it in place.  γ = 1
    (undiscounted, episodic).

    ``slippery=True`` is Gymnasium v1's ``is_slippery``: the intended move
    and each perpendicular move with probability 1/3 each.

    Differences from ``gymnasium.make("CliffWalking-v1").unwrapped.P``
    (checked in ``tests/test_examples_cliff.py``):

    * the cliff cells 37..46 are states here as in Gymnasium (so the
      numbering matches) and get the same rows Gymnasium gives them, though
      the agent can never stand on them;
    * the goal 47 is terminal here with a reward-free self-loop; Gymnasium's
      ``P[47]`` lists ordinary moves out of the goal, which
      :meth:`TabularMDP.from_gymnasium` keeps but every solver ignores
      because it marks 47 terminal;
    * Gymnasium lists coinciding outcomes of one slippery action separately
      (from 36, "right" falls into the cliff, −100, and "down" bumps into the
      edge, −1, both landing in 36); here they are one transition with the
      probability-weighted reward, as ``from_gymnasium`` merges them.
    """
    rows, cols = CLIFF_SHAPE
    out: dict = {}
    for s in range(rows * cols):
        r, c = divmod(s, cols)
        for ai, name in enumerate(GRID_ACTIONS):
            if s == CLIFF_GOAL:
                _add(out, s, ai, s, 1.0, 0.0)
                continue
            moves = (name, *_PERP[name]) if slippery else (name,)
            for move in moves:
                dr, dc = _DELTA[move]
                r2 = min(max(r + dr, 0), rows - 1)
                c2 = min(max(c + dc, 0), cols - 1)
                s2 = r2 * cols + c2
                p = 1.0 / len(moves)
                if s2 in CLIFF_CELLS:
                    _add(out, s, ai, CLIFF_START, p, float(cliff_reward))
                else:
                    _add(out, s, ai, s2, p, float(step_reward))
    return _build(rows * cols, 4, out, gamma=gamma, terminal=(CLIFF_GOAL,), states=tuple(range(rows * cols)),
                  actions=GRID_ACTIONS, name="cliff walking" + (" (slippery)" if slippery else ""))
