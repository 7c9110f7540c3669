"""Compiled (numba) Bellman backups over the (S*A, S) CSR transition layout.

Every kernel reads the CSR arrays of :class:`~coilbot.mdp.model.TabularMDP`
directly: ``indptr`` (S*A+1,), ``indices`` (nnz,), ``data`` (nnz,), and the
expected rewards ``R`` flattened to (S*A,).  Synchronous kernels come in a
serial and a threaded loop over states around one per-state backup, and for
large MDPs in a cache-blocked layout
(:class:`~coilbot.planning._kernels.SyncBackup` picks); every state's backup
is independent and every row sums its terms in column order, so all three
give identical results and the thread count never changes them.  In-place
kernels are Gauss-Seidel sweeps in state order, then action order, as the
lecture computes them by hand.

Import this module only through :mod:`coilbot.planning._kernels`: loading
numba and these kernels costs more than solving a small MDP.
"""

from __future__ import annotations

import numpy as np
from llvmlite import binding as _llvm
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

_PREFETCH = "llvm.prefetch.p0" if _llvm.llvm_version_info >= (15,) else "llvm.prefetch.p0i8"


@intrinsic
def _prefetch(typingctx, arr, idx):
    """Hint the CPU to fetch ``arr[idx]`` into cache (no effect on results)."""
    sig = types.void(arr, idx)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [args[1]], wraparound=False)
        i8p = builder.bitcast(ptr, ir.IntType(8).as_pointer())
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p.type, i32, i32, i32]),
                                            _PREFETCH)
        # read, high temporal locality, data cache
        builder.call(fn, [i8p, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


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


@njit(cache=True)
def blocked_layout(indptr, indices, data, S, A, tile_states, block_states):
    """Regroup CSR entries by (row tile, column block) for :class:`~coilbot.planning._kernels.SyncBackup`.

    Parameters
    ----------
    indptr, indices, data : ndarray
        Canonical CSR of the (S*A, S) transition matrix.
    S, A : int
    tile_states, block_states : int
        States per row tile (``tile_states * A <= 2**16``) and per column
        block (``<= 2**16``).

    Returns
    -------
    ptr : ndarray of int64, shape (n_tiles * n_blocks + 1,)
        Entries of tile ``t``, block ``b`` are ``ptr[t*n_blocks+b]:ptr[t*n_blocks+b+1]``.
    row_local, col_local : ndarray of uint16, shape (nnz,)
        Row within the tile, column within the block.
    p : ndarray of float64, shape (nnz,)
        Probabilities.  Inside a (tile, block) entries keep CSR order (row,
        then column), so each row still sums its terms in column order.
    """
    n_tiles = (S + tile_states - 1) // tile_states
    n_blocks = (S + block_states - 1) // block_states
    tile_rows = tile_states * A
    ptr = np.zeros(n_tiles * n_blocks + 1, dtype=np.int64)
    for row in range(S * A):
        t = row // tile_rows
        for k in range(indptr[row], indptr[row + 1]):
            ptr[t * n_blocks + indices[k] // block_states + 1] += 1
    for i in range(1, ptr.shape[0]):
        ptr[i] += ptr[i - 1]
    fill = ptr[:-1].copy()
    nnz = indices.shape[0]
    row_local = np.empty(nnz, dtype=np.uint16)
    col_local = np.empty(nnz, dtype=np.uint16)
    p = np.empty(nnz, dtype=np.float64)
    for row in range(S * A):
        t = row // tile_rows
        for k in range(indptr[row], indptr[row + 1]):
            b = indices[k] // block_states
            j = fill[t * n_blocks + b]
            fill[t * n_blocks + b] = j + 1
            row_local[j] = row - t * tile_rows
            col_local[j] = indices[k] - b * block_states
            p[j] = data[k]
    return ptr, row_local, col_local, p


@njit(cache=True, inline="always")
def _tile_row_values(ptr, row_local, col_local, p, t, n_rows, block_states, V):
    """``(P V)`` for the ``n_rows`` rows of tile ``t``, block by block (each block of V prefetched first)."""
    S = V.shape[0]
    n_blocks = (S + block_states - 1) // block_states
    acc = np.zeros(n_rows)
    for b in range(n_blocks):
        c0 = b * block_states
        # One touch per 64-byte line: the block arrives in cache as a stream
        # instead of as thousands of scattered misses.
        for j in range(c0, min(S, c0 + block_states), 8):
            _prefetch(V, j)
        for e in range(ptr[t * n_blocks + b], ptr[t * n_blocks + b + 1]):
            acc[row_local[e]] += p[e] * V[c0 + col_local[e]]
    return acc


@njit(cache=True, parallel=True)
def _max_sync_blocked(ptr, row_local, col_local, p, tile_states, block_states, R, terminal, V, gamma, V_out, arg_out):
    S = V.shape[0]
    A = R.shape[0] // S
    n_tiles = (S + tile_states - 1) // tile_states
    for t in prange(n_tiles):
        s0 = t * tile_states
        s1 = min(S, s0 + tile_states)
        acc = _tile_row_values(ptr, row_local, col_local, p, t, (s1 - s0) * A, block_states, V)
        for s in range(s0, s1):
            if terminal[s]:
                V_out[s], arg_out[s] = 0.0, 0
                continue
            best = -np.inf
            best_a = 0
            for a in range(A):
                q = R[s * A + a] + gamma * acc[(s - s0) * A + a]
                if q > best:
                    best = q
                    best_a = a
            V_out[s], arg_out[s] = best, best_a


@njit(cache=True, parallel=True)
def _policy_sync_blocked(ptr, row_local, col_local, p, tile_states, block_states, R, terminal, pi, V, gamma, V_out):
    S = V.shape[0]
    A = R.shape[0] // S
    n_tiles = (S + tile_states - 1) // tile_states
    for t in prange(n_tiles):
        s0 = t * tile_states
        s1 = min(S, s0 + tile_states)
        acc = _tile_row_values(ptr, row_local, col_local, p, t, (s1 - s0) * A, block_states, V)
        for s in range(s0, s1):
            v = 0.0
            if not terminal[s]:
                for a in range(A):
                    w = pi[s, a]
                    if w != 0.0:
                        v += w * (R[s * A + a] + gamma * acc[(s - s0) * A + a])
            V_out[s] = v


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
