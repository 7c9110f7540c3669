"""Bellman backups over the (S*A, S) CSR transition layout: NumPy for small MDPs, numba for the rest.

The solvers call this module only.  Small MDPs are swept here in NumPy (or,
for in-place sweeps, plain Python) with the same floating-point operations
in the same order as the compiled kernels of
:mod:`coilbot.planning._compiled`, so both give bit-identical results
(tested); larger ones use the compiled kernels.  The point is start-up:
importing numba and loading the cached kernels takes longer (0.2–0.5 s) than
the whole solve of an MDP with a few thousand transitions, and a
``coilbot solve`` on such a file should not pay for it.

Order of operations that both paths keep: a row's ``Σ_s' P V`` is summed in
column order from 0.0; ``q = R + γ·sum``; the best action is the first with
the largest ``q`` (strictly greater replaces); a policy backup adds
``π(a|s)·q`` over actions in order from 0.0, skipping zero weights;
terminal states get 0 (and action 0).
"""

from __future__ import annotations

import numpy as np

# Threads pay off only on large MDPs: on a few hundred states their
# start-up cost is larger than the sweep itself.
PARALLEL_MIN_ROWS = 20_000

# The blocked layout (see :class:`SyncBackup`).  A column block of 65,536
# states is 512 KiB of V and a row tile's partial sums another 512 KiB, so
# both stay in a core's L2 while the tile's entries stream past; 2**16 also
# lets local row and column numbers be uint16, so an entry is 12 bytes
# (uint16 row, uint16 column, float64 p), as in CSR (int32 column, float64 p).
BLOCK_STATES = 1 << 16
TILE_ROWS = 1 << 16
# Below this V fits in L2 next to the streams and plain CSR is as fast.
BLOCKED_MIN_STATES = 1 << 17
# Building the layout costs about seven CSR sweeps at 10**6 states and
# saves about half of one per sweep, so it pays back after ~14 sweeps.
BLOCKED_MIN_SWEEPS = 16

# NumPy sweeps up to this many cells of the padded (rows × longest row)
# table: about 1 ms a sweep at the limit (measured on a busy 2-core
# machine), so a few hundred sweeps stay near what loading the compiled
# kernels costs.  The paper's 11×11 waypoint MDP has 5,320 cells.
NUMPY_MAX_CELLS = 1 << 16
# Plain-Python in-place sweeps up to this many stored transitions: about
# 1 µs an entry, so ~1 ms a sweep at the limit (the 4×4 waypoint MDP has 646).
PYTHON_MAX_ENTRIES = 1 << 10


def _compiled():
    from coilbot.planning import _compiled

    return _compiled


class _PaddedRows:
    """The CSR rows as a dense (rows, longest row) table padded with zero probabilities.

    ``values(V)`` sums each row's ``P V`` column by column from 0.0, the
    order the compiled ``_row_value`` uses; a padded cell adds ``0·V[0]``,
    which leaves a sum unchanged (the sum starts at +0.0, so it is never
    -0.0, and ``x + ±0.0 == x`` for every other ``x``).
    """

    def __init__(self, indptr, indices, data):
        lengths = np.diff(indptr)
        n_rows, width = len(lengths), int(lengths.max(initial=0))
        rows = np.repeat(np.arange(n_rows), lengths)
        cols = np.arange(len(indices)) - np.repeat(indptr[:-1], lengths)
        self.p = np.zeros((n_rows, width))
        self.col = np.zeros((n_rows, width), dtype=np.int64)
        self.p[rows, cols] = data
        self.col[rows, cols] = indices

    @property
    def cells(self) -> int:
        return self.p.size

    def values(self, V: np.ndarray) -> np.ndarray:
        terms = self.p * V[self.col]
        acc = np.zeros(terms.shape[0])
        for j in range(terms.shape[1]):
            acc += terms[:, j]
        return acc


def _numpy_cells(indptr) -> int:
    return (len(indptr) - 1) * int(np.diff(indptr).max(initial=0))


class SyncBackup:
    """Synchronous Bellman backups of one MDP, on the layout fastest for its size.

    Small MDPs (at most :data:`NUMPY_MAX_CELLS` cells of the padded row
    table) are swept in NumPy.  Larger ones sweep their CSR arrays with the
    compiled kernels (serially below :data:`PARALLEL_MIN_ROWS` rows).  From
    :data:`BLOCKED_MIN_STATES` states on, ``V`` no longer fits in a core's
    L2 and a CSR sweep spends most of its time on scattered reads of ``V``;
    the entries are then regrouped once (``blocked_layout``, O(nnz)) into
    row tiles × column blocks, so each tile reads one 512 KiB block of ``V``
    at a time from L2.  Every row still sums its terms in column order, so
    all layouts give bit-identical values (tested).

    Parameters
    ----------
    indptr, indices, data : ndarray
        Canonical CSR of the (S*A, S) transition matrix.
    R : ndarray, shape (S*A,)
        Expected rewards.
    terminal : ndarray of bool, shape (S,)
    sweeps : int, optional
        Most sweeps the caller will run (None: unknown, possibly many).
        Fewer than :data:`BLOCKED_MIN_SWEEPS` keep CSR: the regrouping
        would not pay for itself.
    blocked : bool, optional
        Force (True) or forbid (False) the blocked layout; default by size
        and ``sweeps``.
    compiled : bool, optional
        Force (True) or forbid (False) the compiled kernels; default by size.
        ``compiled=False`` cannot be combined with ``blocked=True``.
    """

    def __init__(self, indptr, indices, data, R, terminal, *, sweeps: int | None = None,
                 blocked: bool | None = None, compiled: bool | None = None):
        S = terminal.shape[0]
        A = R.shape[0] // S
        if compiled is None:
            compiled = bool(blocked) or _numpy_cells(indptr) > NUMPY_MAX_CELLS
        if blocked and not compiled:
            raise ValueError("the blocked layout exists only for the compiled kernels")
        if blocked is None:
            many = sweeps is None or sweeps >= BLOCKED_MIN_SWEEPS
            blocked = compiled and many and S >= BLOCKED_MIN_STATES and A <= TILE_ROWS
        self.csr = (indptr, indices, data, R, terminal)
        self.shape = (S, A)
        self.padded = None if compiled else _PaddedRows(indptr, indices, data)
        self.parallel = R.shape[0] >= PARALLEL_MIN_ROWS
        self.blocked = None
        if blocked and A > TILE_ROWS:
            raise ValueError(f"the blocked layout needs at most {TILE_ROWS} actions per state, got {A}")
        if blocked:
            tile_states = TILE_ROWS // A
            layout = _compiled().blocked_layout(indptr, indices, data, S, A, tile_states, BLOCK_STATES)
            self.blocked = (*layout, tile_states, BLOCK_STATES, R, terminal)

    def _q(self, V, gamma) -> np.ndarray:
        R = self.csr[3]
        return (R + gamma * self.padded.values(V)).reshape(self.shape)

    def max(self, V, gamma, V_out, arg_out) -> None:
        """``V_out = max_a R + γ P V``; the maximising action (first on ties) into ``arg_out``."""
        if self.padded is not None:
            q, terminal = self._q(V, gamma), self.csr[4]
            arg = np.argmax(q, axis=1)
            V_out[:] = np.where(terminal, 0.0, q[np.arange(len(arg)), arg])
            arg_out[:] = np.where(terminal, 0, arg)
        elif self.blocked is not None:
            _compiled()._max_sync_blocked(*self.blocked, V, gamma, V_out, arg_out)
        else:
            k = _compiled()
            kernel = k._max_sync_parallel if self.parallel else k._max_sync_serial
            kernel(*self.csr, V, gamma, V_out, arg_out)

    def policy(self, pi, V, gamma, V_out) -> None:
        """``V_out = Σ_a π(a|s) (R + γ P V)``; ``pi`` of shape (S, A)."""
        if self.padded is not None:
            q, terminal = self._q(V, gamma), self.csr[4]
            v = np.zeros(self.shape[0])
            for a in range(self.shape[1]):
                w = pi[:, a]
                v += np.where(w != 0.0, w * q[:, a], 0.0)
            V_out[:] = np.where(terminal, 0.0, v)
        elif self.blocked is not None:
            _compiled()._policy_sync_blocked(*self.blocked, pi, V, gamma, V_out)
        else:
            k = _compiled()
            kernel = k._policy_sync_parallel if self.parallel else k._policy_sync_serial
            kernel(*self.csr, pi, V, gamma, V_out)


def _row_value(indptr, indices, data, V, row) -> float:
    acc = 0.0
    for k in range(indptr[row], indptr[row + 1]):
        acc += data[k] * V[indices[k]]
    return acc


def _as_lists(indptr, indices, data, R, terminal):
    return indptr.tolist(), indices.tolist(), data.tolist(), R.tolist(), terminal.tolist()


def bellman_max_inplace(indptr, indices, data, R, terminal, V, gamma) -> float:
    """One Gauss-Seidel optimality sweep over ``V`` in place; returns max |ΔV|."""
    small = len(indices) <= PYTHON_MAX_ENTRIES
    kernel = _max_inplace_python if small else _compiled().bellman_max_inplace
    return kernel(indptr, indices, data, R, terminal, V, gamma)


def bellman_policy_inplace(indptr, indices, data, R, terminal, pi, V, gamma) -> float:
    """One Gauss-Seidel evaluation sweep over ``V`` in place; returns max |ΔV|."""
    small = len(indices) <= PYTHON_MAX_ENTRIES
    kernel = _policy_inplace_python if small else _compiled().bellman_policy_inplace
    return kernel(indptr, indices, data, R, terminal, pi, V, gamma)


def q_backup_inplace(indptr, indices, data, R, terminal, Q, gamma) -> float:
    """One in-place Q-value sweep, state order then action order.

    ``Q(s, a) ← R(s, a) + γ Σ_s' P(s'|s, a) max_a' Q(s', a')`` using the
    newest entries of ``Q`` as soon as they are written.  Returns max |ΔQ|.
    """
    small = len(indices) <= PYTHON_MAX_ENTRIES
    kernel = _q_inplace_python if small else _compiled().q_backup_inplace
    return kernel(indptr, indices, data, R, terminal, Q, gamma)


def _max_inplace_python(indptr, indices, data, R, terminal, V, gamma) -> float:
    indptr, indices, data, R, terminal = _as_lists(indptr, indices, data, R, terminal)
    v, A = V.tolist(), len(R) // len(V)
    delta = 0.0
    for s, done in enumerate(terminal):
        if done:
            continue
        best = -np.inf
        for row in range(s * A, s * A + A):
            best = max(best, R[row] + gamma * _row_value(indptr, indices, data, v, row))
        delta = max(delta, abs(best - v[s]))
        v[s] = best
    V[:] = v
    return delta


def _policy_inplace_python(indptr, indices, data, R, terminal, pi, V, gamma) -> float:
    indptr, indices, data, R, terminal = _as_lists(indptr, indices, data, R, terminal)
    v, weights, A = V.tolist(), pi.tolist(), len(R) // len(V)
    delta = 0.0
    for s, done in enumerate(terminal):
        if done:
            continue
        new = 0.0
        for a, w in enumerate(weights[s]):
            if w != 0.0:
                row = s * A + a
                new += w * (R[row] + gamma * _row_value(indptr, indices, data, v, row))
        delta = max(delta, abs(new - v[s]))
        v[s] = new
    V[:] = v
    return delta


def _q_inplace_python(indptr, indices, data, R, terminal, Q, gamma) -> float:
    indptr, indices, data, R, terminal = _as_lists(indptr, indices, data, R, terminal)
    q, A = Q.tolist(), Q.shape[1]
    delta = 0.0
    for s, done in enumerate(terminal):
        if done:
            continue
        for a in range(A):
            row = s * A + a
            acc = 0.0
            for k in range(indptr[row], indptr[row + 1]):
                acc += data[k] * max(q[indices[k]])
            new = R[row] + gamma * acc
            delta = max(delta, abs(new - q[s][a]))
            q[s][a] = new
    Q[:] = q
    return delta
