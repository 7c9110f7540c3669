"""Every sweep path gives the same bits: cache-blocked and plain CSR, NumPy/Python and compiled."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from coilbot.mdp.model import TabularMDP
from coilbot.planning import _compiled, _kernels, policy_evaluation, q_value_iteration, value_iteration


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
    layout = _compiled.blocked_layout(indptr, indices, data, S, A, tile_states, block_states)
    ptr, row_local, col_local, p = layout
    assert ptr[-1] == len(data) and sorted(p) == sorted(data)
    blocked = (*layout, tile_states, block_states, R, terminal)

    v_csr, a_csr = np.empty(S), np.empty(S, dtype=np.int64)
    v_blk, a_blk = np.empty(S), np.empty(S, dtype=np.int64)
    _compiled._max_sync_serial(indptr, indices, data, R, terminal, V, m.gamma, v_csr, a_csr)
    _compiled._max_sync_blocked(*blocked, V, m.gamma, v_blk, a_blk)
    assert np.array_equal(v_blk, v_csr) and np.array_equal(a_blk, a_csr)
    # Against a dense reference: the backup really is max_a R + γ P V.
    q = (R + m.gamma * (m.transitions @ V)).reshape(S, A)
    np.testing.assert_allclose(v_blk, np.where(terminal, 0.0, q.max(axis=1)), rtol=0, atol=1e-12)

    _compiled._policy_sync_serial(indptr, indices, data, R, terminal, pi, V, m.gamma, v_csr)
    _compiled._policy_sync_blocked(*blocked, pi, V, m.gamma, v_blk)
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


def _ties_mdp(seed, S, A, max_k):
    """A random MDP whose rewards and probabilities are small dyadic numbers, so actions tie exactly."""
    rng = np.random.default_rng(seed)
    s, a, s2, p = [], [], [], []
    for st_ in range(S):
        for ac in range(A):
            k = int(rng.integers(1, min(max_k, S) + 1))
            succ = np.sort(rng.choice(S, k, replace=False))
            w = rng.integers(1, 4, size=k).astype(float)
            s += [st_] * k
            a += [ac] * k
            s2 += list(succ)
            p += list(w / w.sum())
    r = rng.integers(-2, 3, size=len(p)).astype(float)
    terminal = np.flatnonzero(rng.random(S) < 0.15)
    return TabularMDP.from_transitions(S, A, s, a, s2, p, r, gamma=0.75, terminal=terminal)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 40), st.integers(1, 5), st.integers(1, 8), st.booleans())
def test_numpy_and_python_sweeps_equal_the_compiled_kernels_bit_for_bit(seed, S, A, max_k, ties):
    m = _ties_mdp(seed, S, A, max_k) if ties else random_csr_mdp(seed, S, A, max_k)
    arrays = csr_arrays(m)
    rng = np.random.default_rng(seed + 2)
    V = rng.integers(-2, 3, size=S).astype(float) if ties else rng.normal(size=S)
    pi = rng.random((S, A)) * (rng.random((S, A)) < 0.7)
    small, fast = _kernels.SyncBackup(*arrays, compiled=False), _kernels.SyncBackup(*arrays, compiled=True)
    assert small.padded is not None and fast.padded is None
    out = [np.empty(S), np.empty(S, dtype=np.int64), np.empty(S), np.empty(S, dtype=np.int64)]
    small.max(V, m.gamma, out[0], out[1])
    fast.max(V, m.gamma, out[2], out[3])
    assert np.array_equal(out[0], out[2]) and np.array_equal(out[1], out[3])
    q = (arrays[3] + m.gamma * (m.transitions @ V)).reshape(S, A)
    np.testing.assert_allclose(out[0], np.where(m.terminal, 0.0, q.max(axis=1)), rtol=0, atol=1e-12)
    small.policy(pi, V, m.gamma, out[0])
    fast.policy(pi, V, m.gamma, out[2])
    assert np.array_equal(out[0], out[2])
    # In-place (Gauss-Seidel) sweeps: plain Python here, numba there.
    for py, jit, extra in ((_kernels._max_inplace_python, _compiled.bellman_max_inplace, ()),
                           (_kernels._policy_inplace_python, _compiled.bellman_policy_inplace, (pi,))):
        V1, V2 = V.copy(), V.copy()
        d1, d2 = py(*arrays, *extra, V1, m.gamma), jit(*arrays, *extra, V2, m.gamma)
        assert d1 == d2 and np.array_equal(V1, V2)
    Q1 = np.tile(V[:, None], (1, A)) - np.arange(A)
    Q2 = Q1.copy()
    assert _kernels._q_inplace_python(*arrays, Q1, m.gamma) == _compiled.q_backup_inplace(*arrays, Q2, m.gamma)
    assert np.array_equal(Q1, Q2)


@pytest.mark.parametrize("sweep", ["sync", "in-place"])
def test_small_solves_equal_the_compiled_solves(monkeypatch, sweep):
    from coilbot.mdp.builders import waypoint_mdp

    m = waypoint_mdp(4, case="stochastic")
    assert _kernels.SyncBackup(*csr_arrays(m)).padded is not None  # the default path is NumPy here
    assert m.transitions.nnz <= _kernels.PYTHON_MAX_ENTRIES
    pi = np.full((m.n_states, m.n_actions), 1.0 / m.n_actions)
    solvers = (lambda: value_iteration(m, sweep=sweep), lambda: q_value_iteration(m, sweep=sweep),
               lambda: policy_evaluation(m, pi, sweep=sweep), lambda: value_iteration(m, epsilon=0.01, sweep=sweep))
    small = [f() for f in solvers]
    monkeypatch.setattr(_kernels, "NUMPY_MAX_CELLS", -1)
    monkeypatch.setattr(_kernels, "PYTHON_MAX_ENTRIES", -1)
    compiled = [f() for f in solvers]
    for a, b in zip(small, compiled):
        assert a.iterations == b.iterations > 10
        for field in ("V", "Q", "policy", "deltas"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field


def test_a_small_solve_never_loads_numba():
    import subprocess
    import sys

    code = (
        "import sys; from coilbot.mdp.builders import waypoint_mdp; from coilbot import planning; "
        "m = waypoint_mdp(4); planning.value_iteration(m); planning.value_iteration(m, sweep='in-place'); "
        "planning.q_value_iteration(m, sweep='in-place'); planning.policy_iteration(m); "
        "print('numba' in sys.modules, 'coilbot.planning._compiled' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]
