"""The cache-blocked sweep layout against plain CSR: bit-identical backups."""

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st

from coilbot.mdp.model import TabularMDP
from coilbot.planning import _kernels, value_iteration


def random_csr_mdp(seed, S, A, max_k, terminal_frac=0.1):
    """A random MDP with 1..max_k successors per row and some terminal states."""
    rng = np.random.default_rng(seed)
    s, a, s2, p = [], [], [], []
    for st_ in range(S):
        for ac in range(A):
            k = int(rng.integers(1, min(max_k, S) + 1))
            succ = rng.choice(S, k, replace=False)
            w = rng.random(k) + 0.05
            s += [st_] * k
            a += [ac] * k
            s2 += list(succ)
            p += list(w / w.sum())
    terminal = np.flatnonzero(rng.random(S) < terminal_frac)
    r = rng.normal(size=len(p))
    return TabularMDP.from_transitions(S, A, s, a, s2, p, r, gamma=0.9, terminal=terminal)


def csr_arrays(m):
    T = m.transitions
    return T.indptr, T.indices, T.data, np.ascontiguousarray(m.R.reshape(-1)), m.terminal


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 60), st.integers(1, 4), st.integers(1, 6),
       st.integers(1, 9), st.integers(1, 17))
def test_blocked_backups_equal_csr_bit_for_bit(seed, S, A, max_k, tile_states, block_states):
    """Many tiles and blocks on small MDPs: every tile/block boundary case of the regrouping."""
    m = random_csr_mdp(seed, S, A, max_k)
    indptr, indices, data, R, terminal = csr_arrays(m)
    rng = np.random.default_rng(seed + 1)
    V = rng.normal(size=S)
    pi = rng.random((S, A)) * (rng.random((S, A)) < 0.7)  # some zero weights, as a deterministic policy has
    layout = _kernels.blocked_layout(indptr, indices, data, S, A, tile_states, block_states)
    ptr, row_local, col_local, p = layout
    assert ptr[-1] == len(data) and sorted(p) == sorted(data)
    blocked = (*layout, tile_states, block_states, R, terminal)

    v_csr, a_csr = np.empty(S), np.empty(S, dtype=np.int64)
    v_blk, a_blk = np.empty(S), np.empty(S, dtype=np.int64)
    _kernels._max_sync_serial(indptr, indices, data, R, terminal, V, m.gamma, v_csr, a_csr)
    _kernels._max_sync_blocked(*blocked, V, m.gamma, v_blk, a_blk)
    assert np.array_equal(v_blk, v_csr) and np.array_equal(a_blk, a_csr)
    # Against a dense reference: the backup really is max_a R + γ P V.
    q = (R + m.gamma * (m.transitions @ V)).reshape(S, A)
    np.testing.assert_allclose(v_blk, np.where(terminal, 0.0, q.max(axis=1)), rtol=0, atol=1e-12)

    _kernels._policy_sync_serial(indptr, indices, data, R, terminal, pi, V, m.gamma, v_csr)
    _kernels._policy_sync_blocked(*blocked, pi, V, m.gamma, v_blk)
    assert np.array_equal(v_blk, v_csr)
    np.testing.assert_allclose(v_blk, np.where(terminal, 0.0, (pi * q).sum(axis=1)), rtol=0, atol=1e-12)


def test_sync_backup_picks_blocked_for_large_mdps_and_agrees():
    """At 2**17 + 3 states (three column blocks, a partial last tile) the default layout is blocked."""
    S, A, k = _kernels.BLOCKED_MIN_STATES + 3, 2, 3
    rng = np.random.default_rng(7)
    # k increasing successors per row: positive gaps below S/k never wrap past S.
    indices = np.cumsum(rng.integers(1, S // k, size=(S * A, k)), axis=1).reshape(-1)
    p = np.full(S * A * k, 1.0 / k)
    P = sp.csr_array((p, indices, np.arange(0, S * A * k + 1, k)), shape=(S * A, S))
    m = TabularMDP(P, rng.normal(size=P.nnz), np.zeros(S, dtype=bool), 0.9)
    arrays = csr_arrays(m)
    fast, plain = _kernels.SyncBackup(*arrays), _kernels.SyncBackup(*arrays, blocked=False)
    assert fast.blocked is not None and plain.blocked is None
    # A few sweeps (modified policy iteration's evaluation rounds) would not repay the regrouping.
    assert _kernels.SyncBackup(*arrays, sweeps=_kernels.BLOCKED_MIN_SWEEPS - 1).blocked is None
    V = rng.normal(size=S)
    out = [np.empty(S), np.empty(S, dtype=np.int64), np.empty(S), np.empty(S, dtype=np.int64)]
    fast.max(V, m.gamma, out[0], out[1])
    plain.max(V, m.gamma, out[2], out[3])
    assert np.array_equal(out[0], out[2]) and np.array_equal(out[1], out[3])
    # And value iteration on it converges to a fixed point of the Bellman optimality operator.
    res = value_iteration(m, theta=1e-9)
    np.testing.assert_allclose(res.V, res.Q.max(axis=1), atol=1e-8)
