"""Value iteration (V and Q forms), policy iteration, modified policy iteration.

Stopping rules
--------------
Two rules are offered, chosen by the caller:

* ``theta`` (the lecture's): stop after the first sweep whose largest
  change ``Δ = max_s |V_k(s) - V_{k-1}(s)|`` is below ``θ``.
* ``epsilon`` (MDPtoolbox's): stop when the span of the change,
  ``max_s ΔV(s) - min_s ΔV(s)``, falls below ``ε (1 - γ) / γ`` (or ``ε``
  when γ = 1).  By Puterman's Proposition 6.6.5 the greedy policy of the
  last ``V`` is then ε-optimal.  Passing ``epsilon`` selects this rule and
  ``theta`` is ignored.

``max_iter`` bounds the number of sweeps under either rule; ``converged``
in the result says whether the rule was met.  Without ``max_iter`` every
method stops after :data:`coilbot.limits.SWEEPS` sweeps (or rounds) with
BadInput, and every method refuses values that become NaN or infinite, or
that grow without bound with γ = 1
(:class:`~coilbot.planning.result.SweepGuard`).
"""

from __future__ import annotations

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.policy import as_policy_matrix, greedy_from_q
from coilbot.planning import _kernels
from coilbot.planning.evaluation import _arrays, _sweeper, evaluate_exact, policy_evaluation
from coilbot.planning.result import (
    PlanningResult,
    SweepGuard,
    check_max_iter,
    check_sweep,
    check_terminates,
    initial_values,
    iterate_sweeps,
    proper_policy,
    q_from_v,
    stopping_rule,
)


def _guard_undiscounted(mdp: TabularMDP, max_iter: int | None) -> None:
    if mdp.gamma == 1.0 and max_iter is None:
        check_terminates(mdp, None, "no choice of actions")


def value_iteration(
    mdp: TabularMDP,
    *,
    theta: float = 1e-10,
    epsilon: float | None = None,
    sweep: str = "sync",
    max_iter: int | None = None,
    V0=None,
    trace: bool = False,
) -> PlanningResult:
    """Value iteration in V form: ``V(s) ← max_a [R(s,a) + γ Σ_s' P V(s')]``.

    Parameters
    ----------
    mdp : TabularMDP
    theta, epsilon : float
        Stopping rule (see the module docstring).
    sweep : {"sync", "in-place"}
        Synchronous sweeps (all states from the previous ``V``), or in-place
        Gauss-Seidel sweeps in state order.
    max_iter : int, optional
        Upper bound on sweeps.
    V0 : array_like, shape (S,), optional
        Initial values (default 0).
    trace : bool
        Keep ``V`` before the first and after every sweep.

    Returns
    -------
    PlanningResult
        ``V``, ``Q = R + γ P V`` of the final ``V``, its greedy policy and ties.
    """
    sweep, max_iter = check_sweep(sweep), check_max_iter(max_iter)
    done = stopping_rule(mdp, theta, epsilon)
    _guard_undiscounted(mdp, max_iter)
    arg = np.empty(mdp.n_states, dtype=np.int64)
    sweep_once = _sweeper(mdp, sweep, max_iter, lambda backup, V, out: backup.max(V, mdp.gamma, out, arg),
                          lambda arrays, V: _kernels.bellman_max_inplace(*arrays, V, mdp.gamma))
    guard = SweepGuard(mdp, max_iter, "value iteration")
    V, deltas, converged, history = iterate_sweeps(initial_values(mdp, V0), sweep_once, done, guard, trace)
    Q = q_from_v(mdp, V)
    policy, ties = greedy_from_q(Q, mdp.terminal)
    return PlanningResult(f"value-iteration ({sweep})", V, Q, policy, ties, len(deltas), deltas, converged, history)


def q_value_iteration(
    mdp: TabularMDP,
    *,
    theta: float = 1e-10,
    epsilon: float | None = None,
    sweep: str = "sync",
    max_iter: int | None = None,
    Q0=None,
    trace: bool = False,
) -> PlanningResult:
    """Value iteration in Q form: ``Q(s,a) ← R(s,a) + γ Σ_s' P max_a' Q(s',a')``.

    With ``sweep="in-place"`` the entries are updated one at a time in state
    order, then action order, each update using the newest table: the order
    in which the lecture fills its Q tables by hand.  The change measured by
    the stopping rule is that of the Q table.

    ``trace`` keeps the table before the first and after every sweep,
    shape (iterations + 1, S, A).
    """
    sweep, max_iter = check_sweep(sweep), check_max_iter(max_iter)
    done = stopping_rule(mdp, theta, epsilon)
    _guard_undiscounted(mdp, max_iter)
    S, A = mdp.n_states, mdp.n_actions
    indptr, indices, data, R, terminal = _arrays(mdp)
    if Q0 is None:
        Q = np.zeros((S, A))
    else:
        Q = np.array(Q0, dtype=np.float64)
        if Q.shape != (S, A):
            raise BadInput(f"initial Q must have shape (S, A) = ({S}, {A}), got {Q.shape}")
    Q[mdp.terminal] = 0.0

    def sweep_once(Q):
        Q_old = Q.copy()
        if sweep == "sync":
            Q = q_from_v(mdp, Q.max(axis=1))
        else:
            _kernels.q_backup_inplace(indptr, indices, data, R, terminal, Q, mdp.gamma)
        return Q, (Q - Q_old).reshape(-1)

    Q, deltas, converged, history = iterate_sweeps(Q, sweep_once, done, SweepGuard(mdp, max_iter, "Q iteration"), trace)
    V = Q.max(axis=1)
    V[mdp.terminal] = 0.0
    policy, ties = greedy_from_q(Q, mdp.terminal)
    return PlanningResult(f"q-value-iteration ({sweep})", V, Q, policy, ties, len(deltas), deltas, converged, history)


def _improve(Q: np.ndarray, terminal: np.ndarray, current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy policy that keeps the current action when it is among the ties.

    Keeping a tied incumbent is what makes policy iteration stop instead of
    cycling between equally good policies.
    """
    policy, ties = greedy_from_q(Q, terminal)
    keep = ties[np.arange(len(current)), current]
    return np.where(keep, current, policy), ties


def policy_iteration(
    mdp: TabularMDP,
    *,
    policy0=None,
    evaluation: str = "exact",
    theta: float = 1e-10,
    max_iter: int | None = None,
) -> PlanningResult:
    """Policy iteration: evaluate the policy, improve it greedily, repeat until stable.

    Parameters
    ----------
    policy0 : array_like, shape (S,) of int or (S, A) of float, optional
        Initial policy (a stochastic one is evaluated as given).  Default: greedy with respect to ``V = 0`` (the best
        immediate reward), as MDPtoolbox starts; with γ = 1 a policy that
        surely terminates (:func:`~coilbot.planning.result.proper_policy`),
        since an improper start has no finite value.
    evaluation : {"exact", "iterative"}
        Sparse linear solve, or synchronous sweeps to ``θ``.
    max_iter : int, optional
        Upper bound on improvement steps.

    Returns
    -------
    PlanningResult
        ``iterations`` counts evaluate-improve rounds; ``deltas`` the
        max-norm change of ``V`` between rounds.  ``V`` and ``Q`` are those of
        the final policy, which is greedy with respect to its own ``Q``.
    """
    max_iter = check_max_iter(max_iter)
    _checks.choice(evaluation, "evaluation", ("exact", "iterative"))
    if policy0 is None and mdp.gamma == 1.0:
        evaluated = proper_policy(mdp)
    elif policy0 is None:
        evaluated = greedy_from_q(q_from_v(mdp, np.zeros(mdp.n_states)), mdp.terminal)[0]
    else:
        # A stochastic start (e.g. Sutton & Barto's equiprobable policy) is
        # evaluated as given in the first round; improvement makes it greedy.
        evaluated = as_policy_matrix(policy0, mdp)
        if np.ndim(policy0) == 1:
            evaluated = np.argmax(evaluated, axis=1)
    policy = evaluated if evaluated.ndim == 1 else np.argmax(evaluated, axis=1)
    V_prev = np.zeros(mdp.n_states)
    guard = SweepGuard(mdp, max_iter, "policy iteration", sweeps=False)
    converged = False
    while True:
        if evaluation == "exact":
            V = evaluate_exact(mdp, evaluated).V
        else:
            V = policy_evaluation(mdp, evaluated, theta=theta, V0=V_prev).V
        guard.after(V - V_prev)
        V_prev = V
        Q = q_from_v(mdp, V)
        new_policy, ties = _improve(Q, mdp.terminal, policy)
        if np.array_equal(new_policy, policy) and evaluated.ndim == 1:
            converged = True
            break
        policy = evaluated = new_policy
        if not guard.more():
            break
    return PlanningResult("policy-iteration", V, Q, policy, ties, len(guard.deltas), np.array(guard.deltas),
                          converged)


def modified_policy_iteration(
    mdp: TabularMDP,
    *,
    m: int = 5,
    theta: float = 1e-10,
    epsilon: float | None = None,
    max_iter: int | None = None,
    V0=None,
) -> PlanningResult:
    """Modified policy iteration (Puterman 6.5): improve, then ``m`` evaluation sweeps.

    Each round applies one optimality backup (which yields the greedy policy
    and tests the stopping rule on its change), then ``m`` synchronous
    evaluation sweeps of that policy.  ``m = 0`` is value iteration; large
    ``m`` approaches policy iteration.
    """
    max_iter = check_max_iter(max_iter)
    m = _checks.non_negative_int(m, "m (evaluation sweeps per round)")
    done = stopping_rule(mdp, theta, epsilon)
    _guard_undiscounted(mdp, max_iter)
    backup = _kernels.SyncBackup(*_arrays(mdp), sweeps=max_iter)
    V = initial_values(mdp, V0)
    V_new = np.empty_like(V)
    arg = np.empty(mdp.n_states, dtype=np.int64)
    guard = SweepGuard(mdp, max_iter, "modified policy iteration")
    converged = False
    with np.errstate(over="ignore", invalid="ignore"):  # the guard reports non-finite values in one line
        while guard.more():
            backup.max(V, mdp.gamma, V_new, arg)
            change = V_new - V
            V, V_new = V_new, V
            guard.after(change)
            if done(change):
                converged = True
                break
            if m:
                V = policy_evaluation(mdp, arg, max_iter=int(m), V0=V, theta=np.finfo(float).tiny).V
    Q = q_from_v(mdp, V)
    policy, ties = greedy_from_q(Q, mdp.terminal)
    return PlanningResult("modified-policy-iteration", V, Q, policy, ties, len(guard.deltas), np.array(guard.deltas),
                          converged)
