"""Finite-horizon backward induction with terminal values (costs)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.policy import greedy_from_q


@dataclass(frozen=True, eq=False)
class FiniteHorizonResult:
    """Optimal values and policy of a finite-horizon problem.

    Attributes
    ----------
    V : ndarray, shape (T + 1, S)
        ``V[t, s]``: best expected total reward from state ``s`` with
        ``T - t`` decisions left; ``V[T]`` are the terminal values.
    Q : ndarray, shape (T, S, A)
        ``Q[t, s, a] = R(s, a) + γ Σ_s' P(s'|s,a) V[t+1, s']``.
    policy : ndarray of int, shape (T, S)
        Optimal decision at each stage (first action on ties).
    ties : ndarray of bool, shape (T, S, A)
        All optimal decisions at each stage.
    """

    V: np.ndarray
    Q: np.ndarray
    policy: np.ndarray
    ties: np.ndarray

    @property
    def horizon(self) -> int:
        """Number of decision stages T."""
        return self.policy.shape[0]


def backward_induction(mdp: TabularMDP, horizon: int, *, terminal_values=None) -> FiniteHorizonResult:
    """Solve a T-stage problem by backward recursion.

    ``V[T] = terminal_values`` and, for ``t = T-1, …, 0``,
    ``V[t] = max_a R + γ P V[t+1]``.  Terminal (absorbing) states of the MDP
    keep value 0 at every stage.  A terminal *cost* ``c`` is the terminal
    value ``-c``; ``-inf`` forbids ending in a state.

    Parameters
    ----------
    mdp : TabularMDP
    horizon : int
        Number of decisions T ≥ 0.
    terminal_values : array_like, shape (S,), optional
        Values of the non-terminal states after the last decision (default 0).
    """
    T = _checks.non_negative_int(horizon, "horizon (number of decision stages)")
    S, A = mdp.n_states, mdp.n_actions
    V = np.zeros((T + 1, S))
    if terminal_values is not None:
        tv = np.asarray(terminal_values, dtype=np.float64).reshape(-1)
        if tv.shape != (S,):
            raise BadInput(f"terminal values must have one entry per state ({S}), got {tv.shape[0]}")
        if np.any(np.isnan(tv)) or np.any(tv == np.inf):
            raise BadInput("terminal values must be finite or -inf")
        V[T] = tv
    V[T, mdp.terminal] = 0.0
    Q = np.zeros((T, S, A))
    policy = np.zeros((T, S), dtype=np.int64)
    ties = np.zeros((T, S, A), dtype=bool)
    T_mat = mdp.transitions
    for t in range(T - 1, -1, -1):
        nxt = V[t + 1]
        with np.errstate(invalid="ignore"):
            Qt = mdp.R + mdp.gamma * (T_mat @ nxt).reshape(S, A)
        Qt[mdp.terminal] = 0.0
        Q[t] = Qt
        V[t] = Qt.max(axis=1)
        policy[t], ties[t] = greedy_from_q(Qt, mdp.terminal)
    return FiniteHorizonResult(V, Q, policy, ties)
