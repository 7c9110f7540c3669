"""Policy evaluation (iterative and exact) and greedy policy improvement.

Stopping rule of the iterative evaluation, as the lecture writes it: stop
after the first sweep whose largest change ``Δ = max_s |V_new(s) - V(s)|`` is
below ``θ``.  ``max_iter`` bounds the number of sweeps (then
``converged`` is False unless Δ < θ happened to hold).
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.policy import as_policy_matrix, greedy_from_q
from coilbot.planning import _kernels
from coilbot.planning.result import (
    PlanningResult,
    SweepGuard,
    check_max_iter,
    check_sweep,
    check_terminates,
    initial_values,
    iterate_sweeps,
    q_from_v,
    stopping_rule,
)


def _arrays(mdp: TabularMDP):
    T = mdp.transitions
    return T.indptr, T.indices, T.data, np.ascontiguousarray(mdp.R.reshape(-1)), mdp.terminal


def _sweeper(mdp: TabularMDP, sweep: str, max_iter: int | None, sync, in_place):
    """``sweep_once(V) -> (V, change)`` for :func:`~coilbot.planning.result.iterate_sweeps`.

    ``sync(backup, V, out)`` writes one synchronous sweep of ``V`` into
    ``out`` with a :class:`~coilbot.planning._kernels.SyncBackup`;
    ``in_place(arrays, V)`` updates ``V`` in state order (Gauss-Seidel).
    """
    arrays = _arrays(mdp)
    backup = _kernels.SyncBackup(*arrays, sweeps=max_iter) if sweep == "sync" else None
    V_new = np.empty(mdp.n_states)

    def sweep_once(V):
        if sweep == "sync":
            sync(backup, V, V_new)
            return V_new.copy(), V_new - V
        V_old = V.copy()
        in_place(arrays, V)
        return V, V - V_old

    return sweep_once


def policy_evaluation(
    mdp: TabularMDP,
    policy,
    *,
    theta: float = 1e-10,
    sweep: str = "sync",
    max_iter: int | None = None,
    V0=None,
    trace: bool = False,
) -> PlanningResult:
    """Iterative policy evaluation: ``V ← Σ_a π(a|s) [R(s,a) + γ Σ_s' P V(s')]``.

    Parameters
    ----------
    mdp : TabularMDP
    policy : array_like, shape (S,) of int or (S, A) of float
        Deterministic action indices or action probabilities.
    theta : float
        Stop when a sweep changes no value by ``θ`` or more.
    sweep : {"sync", "in-place"}
        Synchronous (Jacobi) sweeps, or in-place (Gauss-Seidel) sweeps in
        state order that use each new value at once.
    max_iter : int, optional
        Stop after this many sweeps at most (``converged`` False if the rule
        was not met).  Without it, a run that has not converged after
        :data:`coilbot.limits.SWEEPS` sweeps raises BadInput, as do
        non-finite values (:class:`~coilbot.planning.result.SweepGuard`).
        Required with γ = 1 when the policy may never terminate.
    V0 : array_like, shape (S,), optional
        Initial values (default 0).
    trace : bool
        Keep the values after every sweep in ``result.trace``.
    """
    pi = as_policy_matrix(policy, mdp)
    sweep, max_iter = check_sweep(sweep), check_max_iter(max_iter)
    if mdp.gamma == 1.0 and max_iter is None:
        check_terminates(mdp, pi, "the policy")
    sweep_once = _sweeper(mdp, sweep, max_iter, lambda backup, V, out: backup.policy(pi, V, mdp.gamma, out),
                          lambda arrays, V: _kernels.bellman_policy_inplace(*arrays, pi, V, mdp.gamma))
    V, deltas, converged, history = iterate_sweeps(
        initial_values(mdp, V0), sweep_once, stopping_rule(mdp, theta, None),
        SweepGuard(mdp, max_iter, "policy evaluation"), trace,
    )
    Q = q_from_v(mdp, V)
    _, ties = greedy_from_q(Q, mdp.terminal)
    evaluated = np.argmax(pi, axis=1)
    evaluated[mdp.terminal] = 0
    return PlanningResult(f"policy-evaluation ({sweep})", V, Q, evaluated, ties, len(deltas), deltas, converged,
                          history)


def evaluate_exact(mdp: TabularMDP, policy) -> PlanningResult:
    """Exact policy evaluation: solve ``(I - γ P_π) V = R_π`` (sparse LU).

    Terminal states are fixed at 0 and removed from the system.  With γ = 1
    the policy must reach a terminal state from every state (else the system
    is singular and a BadInput says where).
    """
    pi = as_policy_matrix(policy, mdp)
    if mdp.gamma == 1.0:
        check_terminates(mdp, pi, "the policy")
    S, A = mdp.n_states, mdp.n_actions
    # P_π = Σ_a diag(π[:, a]) P[a]: scale each (s, a) row by π(a|s), then sum rows of a state.
    T = mdp.transitions
    weights = pi.reshape(-1)
    agg = sp.csr_array((weights, np.arange(S * A), np.arange(0, S * A + 1, A)), shape=(S, S * A))
    P_pi = (agg @ T).tocsr()
    R_pi = (pi * mdp.R).sum(axis=1)
    live = np.flatnonzero(~mdp.terminal)
    M = sp.identity(len(live), format="csc") - mdp.gamma * P_pi[live][:, live].tocsc()
    V = np.zeros(S)
    if len(live):
        from scipy.sparse.linalg import spsolve  # loads LAPACK: only for the solvers that need it

        with warnings.catch_warnings(), np.errstate(all="ignore"):  # a singular system is reported below, in one line
            warnings.simplefilter("ignore")
            V[live] = np.atleast_1d(spsolve(M, R_pi[live]))
    if not np.all(np.isfinite(V)):
        raise BadInput("exact evaluation gave NaN or infinite values: the policy's Bellman system is singular, or "
                       f"rewards up to {np.max(np.abs(mdp.rewards), initial=0.0):.3g} overflow float64; use "
                       "gamma < 1, a policy that terminates, or smaller rewards")
    Q = q_from_v(mdp, V)
    _, ties = greedy_from_q(Q, mdp.terminal)
    evaluated = np.argmax(pi, axis=1)
    evaluated[mdp.terminal] = 0
    return PlanningResult("exact-evaluation", V, Q, evaluated, ties, 1, np.zeros(0), True)


def greedy_policy(mdp: TabularMDP, V) -> PlanningResult:
    """Greedy improvement: ``π'(s) = argmax_a R(s,a) + γ Σ_s' P V(s')``.

    Returns the greedy policy (first action on ties), the full tie mask and
    ``Q`` computed from the given ``V``; ``V`` in the result is the given one.
    """
    V = initial_values(mdp, V)
    Q = q_from_v(mdp, V)
    policy, ties = greedy_from_q(Q, mdp.terminal)
    return PlanningResult("greedy-improvement", V, Q, policy, ties, 0, np.zeros(0), True)
