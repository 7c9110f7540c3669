"""Results of the planning algorithms and the helpers they share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks, limits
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


class SweepGuard:
    """Stops an iterative planner that cannot finish: values that are not finite, or grow without bound.

    Every iterative method (policy evaluation, value iteration in V and Q form, policy
    iteration, modified policy iteration) calls :meth:`after` once per sweep (or round) with
    the sweep's changes, which costs a max and a min over an array the method computes anyway;
    the compiled kernels are untouched.  It raises :class:`~coilbot.errors.BadInput` when

    * a value is NaN or ±inf (rewards near the float64 range: inf - inf = NaN, and NaN < θ is
      never true, so the stopping rule alone would never end the loop);
    * with γ = 1, the largest change has not shrunk at all over the last ``window`` sweeps
      and is an increase: values grow by a fixed amount per sweep, the sign of a cycle with
      positive reward from which a terminal state is still reachable (the optimal value is
      unbounded).  Each sweep is a non-expansion in the max norm, so the largest change never
      grows; a run that converges makes it shrink within ``window`` = S + 1 sweeps (more than
      the longest path without a cycle).  Not for policy iteration (``sweeps=False``), whose
      rounds are not sweeps: an unbounded policy is refused by its exact evaluation;
    * no ``max_iter`` was given and :data:`coilbot.limits.SWEEPS` sweeps did not meet the
      stopping rule (with ``max_iter`` the method stops there and reports ``converged`` False).
    """

    def __init__(self, mdp: TabularMDP, max_iter: int | None, method: str, *, sweeps: bool = True):
        self.method = method
        self.sweeps = sweeps
        self.explicit = max_iter is not None
        self.limit = max_iter if max_iter is not None else limits.SWEEPS.value()
        self.undiscounted = mdp.gamma == 1.0
        self.window = max(mdp.n_states + 1, 100)
        self.max_reward = float(np.max(np.abs(mdp.rewards), initial=0.0))
        self.deltas: list[float] = []

    def more(self) -> bool:
        """Whether another sweep may run; BadInput when the default limit is used up."""
        if len(self.deltas) < self.limit:
            return True
        if not self.explicit:
            raise BadInput(f"{self.method} did not converge within {self.limit:,} "
                           f"{'sweeps' if self.sweeps else 'rounds'} (the default limit; the last "
                           f"sweep changed a value by {self.deltas[-1]:.3g}); pass max_iter (--max-iter N) to allow "
                           f"more, or "
                           f"{limits.SWEEPS.fix()}")
        return False

    def after(self, change: np.ndarray) -> float:
        """Record one sweep's changes; return the largest absolute change, or raise when the run cannot finish."""
        hi, lo = float(np.max(change)), float(np.min(change))
        delta = max(abs(hi), abs(lo))
        k = len(self.deltas)
        self.deltas.append(delta)
        if not np.isfinite(delta):
            raise BadInput(f"{self.method}: values became NaN or infinite at sweep {k + 1} (rewards up to "
                           f"{self.max_reward:.3g} overflow float64 here); scale the rewards down")
        if (self.sweeps and self.undiscounted and k >= self.window and delta > 0 and hi == delta
                and delta >= self.deltas[k - self.window]):
            raise BadInput(f"{self.method}: gamma = 1 and values still grow by {delta:.3g} per sweep after {k + 1} "
                           "sweeps: a cycle with positive reward makes the optimal value unbounded; use gamma < 1 "
                           "or bound the sweeps with max_iter (--max-iter)")
        return delta


def iterate_sweeps(x: np.ndarray, sweep_once, done, guard: SweepGuard, trace: bool):
    """Repeat ``x, change = sweep_once(x)`` until ``done(change)``, or the sweeps ``guard`` allows run out.

    ``guard`` (a :class:`SweepGuard`) refuses non-finite or diverging values and bounds the
    sweeps by ``max_iter`` or, without one, by :data:`coilbot.limits.SWEEPS`.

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
    converged = False
    with np.errstate(over="ignore", invalid="ignore"):  # the guard reports non-finite values in one line
        while guard.more():
            x, change = sweep_once(x)
            guard.after(change)
            if trace:
                history.append(x.copy())
            if done(change):
                converged = True
                break
    return x, np.array(guard.deltas), converged, (np.array(history) if trace else None)


def initial_values(mdp: TabularMDP, V0) -> np.ndarray:
    """Starting values (n_states,): zeros, or ``V0`` checked for shape and finiteness."""
    if V0 is None:
        return np.zeros(mdp.n_states)
    V = np.array(V0, dtype=np.float64).reshape(-1)
    if V.shape != (mdp.n_states,):
        raise BadInput(f"initial values must have one entry per state ({mdp.n_states}), got {V.shape[0]}")
    V[mdp.terminal] = 0.0
    return V
