"""Compiled Bellman backups over the (S*A, S) CSR transition layout.

Every kernel reads the CSR arrays of :class:`~coilbot.mdp.model.TabularMDP`
directly: ``indptr`` (S*A+1,), ``indices`` (nnz,), ``data`` (nnz,), and the
expected rewards ``R`` flattened to (S*A,).  Synchronous kernels run in
parallel over states (each state's backup is independent, so results do not
depend on the thread count); in-place kernels are Gauss-Seidel sweeps in
state order, then action order, as the lecture computes them by hand.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def bellman_max_sync(indptr, indices, data, R, terminal, V, gamma, V_out, arg_out):
    """One synchronous optimality backup ``V_out = max_a R + γ P V``.

    Writes the maximising action (first in order on ties) to ``arg_out``.
    """
    S = V.shape[0]
    A = R.shape[0] // S
    for s in prange(S):
        if terminal[s]:
            V_out[s] = 0.0
            arg_out[s] = 0
            continue
        best = -np.inf
        best_a = 0
        for a in range(A):
            row = s * A + a
            acc = 0.0
            for k in range(indptr[row], indptr[row + 1]):
                acc += data[k] * V[indices[k]]
            q = R[row] + gamma * acc
            if q > best:
                best = q
                best_a = a
        V_out[s] = best
        arg_out[s] = best_a


@njit(cache=True)
def bellman_max_inplace(indptr, indices, data, R, terminal, V, gamma):
    """One Gauss-Seidel optimality sweep over ``V`` in place; returns max |ΔV|."""
    S = V.shape[0]
    A = R.shape[0] // S
    delta = 0.0
    for s in range(S):
        if terminal[s]:
            continue
        best = -np.inf
        for a in range(A):
            row = s * A + a
            acc = 0.0
            for k in range(indptr[row], indptr[row + 1]):
                acc += data[k] * V[indices[k]]
            q = R[row] + gamma * acc
            if q > best:
                best = q
        d = abs(best - V[s])
        if d > delta:
            delta = d
        V[s] = best
    return delta


@njit(cache=True, parallel=True)
def bellman_policy_sync(indptr, indices, data, R, terminal, pi, V, gamma, V_out):
    """One synchronous evaluation backup ``V_out = Σ_a π(a|s) (R + γ P V)``."""
    S = V.shape[0]
    A = R.shape[0] // S
    for s in prange(S):
        if terminal[s]:
            V_out[s] = 0.0
            continue
        v = 0.0
        for a in range(A):
            w = pi[s, a]
            if w == 0.0:
                continue
            row = s * A + a
            acc = 0.0
            for k in range(indptr[row], indptr[row + 1]):
                acc += data[k] * V[indices[k]]
            v += w * (R[row] + gamma * acc)
        V_out[s] = v


@njit(cache=True)
def bellman_policy_inplace(indptr, indices, data, R, terminal, pi, V, gamma):
    """One Gauss-Seidel evaluation sweep over ``V`` in place; returns max |ΔV|."""
    S = V.shape[0]
    A = R.shape[0] // S
    delta = 0.0
    for s in range(S):
        if terminal[s]:
            continue
        v = 0.0
        for a in range(A):
            w = pi[s, a]
            if w == 0.0:
                continue
            row = s * A + a
            acc = 0.0
            for k in range(indptr[row], indptr[row + 1]):
                acc += data[k] * V[indices[k]]
            v += w * (R[row] + gamma * acc)
        d = abs(v - V[s])
        if d > delta:
            delta = d
        V[s] = v
    return delta


@njit(cache=True)
def q_backup_inplace(indptr, indices, data, R, terminal, Q, gamma):
    """One in-place Q-value sweep, state order then action order.

    ``Q(s, a) ← R(s, a) + γ Σ_s' P(s'|s, a) max_a' Q(s', a')`` using the
    newest entries of ``Q`` as soon as they are written.  Returns max |ΔQ|.
    """
    S, A = Q.shape
    delta = 0.0
    for s in range(S):
        if terminal[s]:
            continue
        for a in range(A):
            row = s * A + a
            acc = 0.0
            for k in range(indptr[row], indptr[row + 1]):
                s2 = indices[k]
                m = Q[s2, 0]
                for a2 in range(1, A):
                    if Q[s2, a2] > m:
                        m = Q[s2, a2]
                acc += data[k] * m
            q = R[row] + gamma * acc
            d = abs(q - Q[s, a])
            if d > delta:
                delta = d
            Q[s, a] = q
    return delta
