"""Results of the planning algorithms and the helpers they share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP


@dataclass(frozen=True, eq=False)
class PlanningResult:
    """What every infinite-horizon planner returns.

    Attributes
    ----------
    method : str
        Which algorithm produced it.
    V : ndarray, shape (S,)
        State values (0 at terminal states).
    Q : ndarray, shape (S, A)
        Action values ``R + γ P V`` of the final ``V`` (0 at terminal states).
    policy : ndarray of int, shape (S,)
        Greedy action index per state, the first action in label order on a
        tie; 0 at terminal states.  For policy evaluation it is the evaluated
        policy (its most probable action).
    ties : ndarray of bool, shape (S, A)
        Every action whose value ties the best one (all False at terminals).
    iterations : int
        Sweeps (or improvement steps, for policy iteration) performed.
    deltas : ndarray, shape (iterations,)
        Max-norm change of the value function in each sweep.
    converged : bool
        Whether the stopping rule was met (False when ``max_iter`` cut it).
    trace : ndarray or None
        With ``trace=True``: values before the first and after every sweep,
        shape (iterations + 1, S), or (iterations + 1, S, A) for Q iteration.
    """

    method: str
    V: np.ndarray
    Q: np.ndarray
    policy: np.ndarray
    ties: np.ndarray
    iterations: int
    deltas: np.ndarray
    converged: bool
    trace: np.ndarray | None = None

    def tied_actions(self, s: int) -> tuple[int, ...]:
        """Indices of every action tied for best at state ``s``."""
        return tuple(int(a) for a in np.flatnonzero(self.ties[s]))


def q_from_v(mdp: TabularMDP, V: np.ndarray) -> np.ndarray:
    """Action values ``Q = R + γ P V``, shape (S, A), 0 at terminal states."""
    Q = mdp.R + mdp.gamma * (mdp.transitions @ V).reshape(mdp.n_states, mdp.n_actions)
    Q[mdp.terminal] = 0.0
    return Q


def states_not_terminating(mdp: TabularMDP, pi: np.ndarray | None = None) -> np.ndarray:
    """Non-terminal states from which no terminal state can be reached.

    Under policy ``pi`` (S, A) if given, else under any choice of actions.
    A finite chain ends with probability 1 exactly when this is empty.
    """
    A = mdp.n_actions
    T = mdp.transitions.tocoo()
    s_from = T.row // A
    if pi is not None:
        keep = pi[s_from, T.row % A] > 0
        s_from, s_to = s_from[keep], T.col[keep]
    else:
        s_to = T.col
    reach = mdp.terminal.copy()
    # Backward reachability: repeatedly mark states with an edge into the set.
    while True:
        new = reach.copy()
        new[s_from[reach[s_to]]] = True
        if np.array_equal(new, reach):
            break
        reach = new
    return np.flatnonzero(~reach)


def proper_policy(mdp: TabularMDP) -> np.ndarray:
    """A policy that reaches a terminal state with probability 1, shape (S,).

    Each state takes the first action with a positive chance of moving one
    hop closer (in the transition graph) to the terminal states, so every
    state keeps a positive chance of finishing: policy iteration with γ = 1
    must start from such a policy.
    """
    check_terminates(mdp, None, "no choice of actions")
    S, A = mdp.n_states, mdp.n_actions
    T = mdp.transitions.tocoo()
    s_from, a_from, s_to = T.row // A, T.row % A, T.col
    hops = np.where(mdp.terminal, 0, -1)
    frontier, d = mdp.terminal.copy(), 0
    while frontier.any():
        d += 1
        nxt = np.zeros(S, dtype=bool)
        nxt[s_from[frontier[s_to]]] = True
        nxt &= hops < 0
        hops[nxt] = d
        frontier = nxt
    closer = hops[s_to] == hops[s_from] - 1
    policy = np.full(S, A, dtype=np.int64)
    np.minimum.at(policy, s_from[closer], a_from[closer])  # first such action in label order
    policy[mdp.terminal] = 0
    return policy


def check_terminates(mdp: TabularMDP, pi: np.ndarray | None, what: str) -> None:
    """With γ = 1, refuse an unbounded computation that would never converge."""
    stuck = states_not_terminating(mdp, pi)
    if stuck.size:
        raise BadInput(
            f"gamma = 1 but {what} never reaches a terminal state from state {mdp.states[stuck[0]]!r} "
            f"({stuck.size} such state(s)); use gamma < 1 or bound the sweeps with max_iter"
        )


def check_sweep(sweep: str) -> str:
    """``sweep`` if it is ``sync`` or ``in-place``, else a one-line error."""
    return _checks.choice(sweep, "sweep", ("sync", "in-place"))


def check_max_iter(max_iter: int | None) -> int | None:
    """``max_iter`` as a non-negative int, or ``None`` (no limit)."""
    return None if max_iter is None else _checks.non_negative_int(max_iter, "max_iter")


def stopping_rule(mdp: TabularMDP, theta: float, epsilon: float | None):
    """Return ``done(change) -> bool`` for the chosen rule (``change`` is an array).

    Without ``epsilon``: max |change| < θ.  With it: MDPtoolbox's span rule,
    span(change) < ε (1 - γ) / γ (or ε when γ = 1 or 0).
    """
    if epsilon is None:
        theta = _checks.positive_float(theta, "threshold theta")
        return lambda change: float(np.max(np.abs(change))) < theta
    epsilon = _checks.positive_float(epsilon, "epsilon")
    g = mdp.gamma
    thresh = epsilon * (1 - g) / g if 0 < g < 1 else epsilon
    return lambda change: float(np.max(change) - np.min(change)) < thresh


def iterate_sweeps(x: np.ndarray, sweep_once, done, max_iter: int | None, trace: bool):
    """Repeat ``x, change = sweep_once(x)`` until ``done(change)`` or ``max_iter`` sweeps.

    Returns
    -------
    x : ndarray
        The values after the last sweep.
    deltas : ndarray, shape (K,)
        max |change| of each sweep.
    converged : bool
        Whether ``done`` held at the last sweep.
    history : ndarray or None
        With ``trace``: ``x`` before the first and after every sweep, (K + 1, ...).
    """
    history = [x.copy()] if trace else None
    deltas: list[float] = []
    converged = False
    while max_iter is None or len(deltas) < max_iter:
        x, change = sweep_once(x)
        deltas.append(float(np.max(np.abs(change))))
        if trace:
            history.append(x.copy())
        if done(change):
            converged = True
            break
    return x, np.array(deltas), converged, (np.array(history) if trace else None)


def initial_values(mdp: TabularMDP, V0) -> np.ndarray:
    """Starting values (n_states,): zeros, or ``V0`` checked for shape and finiteness."""
    if V0 is None:
        return np.zeros(mdp.n_states)
    V = np.array(V0, dtype=np.float64).reshape(-1)
    if V.shape != (mdp.n_states,):
        raise BadInput(f"initial values must have one entry per state ({mdp.n_states}), got {V.shape[0]}")
    V[mdp.terminal] = 0.0
    return V
