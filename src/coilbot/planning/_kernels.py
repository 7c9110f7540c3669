"""Compiled Bellman backups over the (S*A, S) CSR transition layout.

Every kernel reads the CSR arrays of :class:`~coilbot.mdp.model.TabularMDP`
directly: ``indptr`` (S*A+1,), ``indices`` (nnz,), ``data`` (nnz,), and the
expected rewards ``R`` flattened to (S*A,).  Synchronous kernels come in a
serial and a threaded loop over states around one per-state backup; every
state's backup is independent, so both give identical results and the
thread count never changes them.  In-place kernels are Gauss-Seidel sweeps
in state order, then action order, as the lecture computes them by hand.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# Threads pay off only on large MDPs: on a few hundred states their
# start-up cost is larger than the sweep itself.
PARALLEL_MIN_ROWS = 20_000


@njit(cache=True, inline="always")
def _row_value(indptr, indices, data, V, row):
    acc = 0.0
    for k in range(indptr[row], indptr[row + 1]):
        acc += data[k] * V[indices[k]]
    return acc


@njit(cache=True, inline="always")
def _max_backup(indptr, indices, data, R, V, gamma, s, A):
    best = -np.inf
    best_a = 0
    for a in range(A):
        row = s * A + a
        q = R[row] + gamma * _row_value(indptr, indices, data, V, row)
        if q > best:
            best = q
            best_a = a
    return best, best_a


@njit(cache=True, inline="always")
def _policy_backup(indptr, indices, data, R, pi, V, gamma, s, A):
    v = 0.0
    for a in range(A):
        w = pi[s, a]
        if w != 0.0:
            row = s * A + a
            v += w * (R[row] + gamma * _row_value(indptr, indices, data, V, row))
    return v


@njit(cache=True)
def _max_sync_serial(indptr, indices, data, R, terminal, V, gamma, V_out, arg_out):
    S = V.shape[0]
    A = R.shape[0] // S
    for s in range(S):
        if terminal[s]:
            V_out[s], arg_out[s] = 0.0, 0
        else:
            V_out[s], arg_out[s] = _max_backup(indptr, indices, data, R, V, gamma, s, A)


@njit(cache=True, parallel=True)
def _max_sync_parallel(indptr, indices, data, R, terminal, V, gamma, V_out, arg_out):
    S = V.shape[0]
    A = R.shape[0] // S
    for s in prange(S):
        if terminal[s]:
            V_out[s], arg_out[s] = 0.0, 0
        else:
            V_out[s], arg_out[s] = _max_backup(indptr, indices, data, R, V, gamma, s, A)


@njit(cache=True)
def _policy_sync_serial(indptr, indices, data, R, terminal, pi, V, gamma, V_out):
    S = V.shape[0]
    A = R.shape[0] // S
    for s in range(S):
        V_out[s] = 0.0 if terminal[s] else _policy_backup(indptr, indices, data, R, pi, V, gamma, s, A)


@njit(cache=True, parallel=True)
def _policy_sync_parallel(indptr, indices, data, R, terminal, pi, V, gamma, V_out):
    S = V.shape[0]
    A = R.shape[0] // S
    for s in prange(S):
        V_out[s] = 0.0 if terminal[s] else _policy_backup(indptr, indices, data, R, pi, V, gamma, s, A)


def bellman_max_sync(indptr, indices, data, R, terminal, V, gamma, V_out, arg_out):
    """One synchronous optimality backup ``V_out = max_a R + γ P V``.

    Writes the maximising action (first in order on ties) to ``arg_out``.
    """
    kernel = _max_sync_parallel if R.shape[0] >= PARALLEL_MIN_ROWS else _max_sync_serial
    kernel(indptr, indices, data, R, terminal, V, gamma, V_out, arg_out)


def bellman_policy_sync(indptr, indices, data, R, terminal, pi, V, gamma, V_out):
    """One synchronous evaluation backup ``V_out = Σ_a π(a|s) (R + γ P V)``."""
    kernel = _policy_sync_parallel if R.shape[0] >= PARALLEL_MIN_ROWS else _policy_sync_serial
    kernel(indptr, indices, data, R, terminal, pi, V, gamma, V_out)


@njit(cache=True)
def bellman_max_inplace(indptr, indices, data, R, terminal, V, gamma):
    """One Gauss-Seidel optimality sweep over ``V`` in place; returns max |ΔV|."""
    S = V.shape[0]
    A = R.shape[0] // S
    delta = 0.0
    for s in range(S):
        if terminal[s]:
            continue
        best, _ = _max_backup(indptr, indices, data, R, V, gamma, s, A)
        delta = max(delta, abs(best - V[s]))
        V[s] = best
    return delta


@njit(cache=True)
def bellman_policy_inplace(indptr, indices, data, R, terminal, pi, V, gamma):
    """One Gauss-Seidel evaluation sweep over ``V`` in place; returns max |ΔV|."""
    S = V.shape[0]
    A = R.shape[0] // S
    delta = 0.0
    for s in range(S):
        if terminal[s]:
            continue
        v = _policy_backup(indptr, indices, data, R, pi, V, gamma, s, A)
        delta = max(delta, abs(v - V[s]))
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
