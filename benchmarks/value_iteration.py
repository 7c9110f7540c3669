"""Value iteration: coilbot against pymdptoolbox, and against the memory-traffic bound.

Random sparse MDPs with S states, 5 actions and 5 distinct successors per
state-action pair.  At S = 10^4 both tools solve the same MDP, end to end
(construction + solve), with MDPtoolbox's stopping rule (span of the change
below ε(1-γ)/γ, ε = 0.01) and the same sweep cap, and the ratio is printed.
At every size coilbot's time per synchronous sweep is printed next to the
memory-traffic bound: the bytes of transition data one sweep must read
(probabilities, next-state indices, row pointers, expected rewards) divided
by the bandwidth a NumPy copy of an array of that size reaches here (best of
five copies against best of ten sweeps).  The bytes are those of the
canonical CSR arrays whichever layout the sweep runs on; the blocked layout
used from 2**17 states holds the same 12 bytes per entry (uint16 row and
column within a tile, float64 probability) plus a small tile index.

Run: ``.venv/bin/python benchmarks/value_iteration.py [--sizes 10000 100000 1000000]``
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import scipy.sparse as sp

from coilbot.mdp.model import TabularMDP
from coilbot.planning import _kernels, value_iteration

A, K, GAMMA, EPSILON = 5, 5, 0.95, 0.01


def random_arrays(S: int, seed: int = 0):
    """CSR arrays of a random MDP: (indptr, indices, probabilities, rewards)."""
    rng = np.random.default_rng(seed)
    n_rows = S * A
    # K distinct successors per row: a random start plus K-1 positive gaps whose sum stays below S.
    gaps = rng.integers(1, max(2, S // K), size=(n_rows, K))
    gaps[:, 0] = rng.integers(0, S, size=n_rows)
    succ = np.sort(np.cumsum(gaps, axis=1) % S, axis=1)
    p = rng.random((n_rows, K)) + 0.01
    p /= p.sum(axis=1, keepdims=True)
    r = rng.normal(size=(n_rows, K))
    indptr = np.arange(0, n_rows * K + 1, K, dtype=np.int64)
    return indptr, succ.reshape(-1).astype(np.int64), p.reshape(-1), r.reshape(-1)


def build_coilbot(S, indptr, indices, p, r) -> TabularMDP:
    P = sp.csr_array((p, indices, indptr), shape=(S * A, S))
    return TabularMDP(P, r, np.zeros(S, dtype=bool), GAMMA)


def build_toolbox_inputs(S, indptr, indices, p, r):
    """MDPtoolbox's inputs: a list of A sparse S×S matrices and R of shape (S, A)."""
    rows = np.repeat(np.arange(S * A), K)
    s, a = np.divmod(rows, A)
    P = [sp.csr_matrix((p[a == k], (s[a == k], indices[a == k])), shape=(S, S)) for k in range(A)]
    R = (p * r).reshape(S * A, K).sum(axis=1).reshape(S, A)
    return P, R


def copy_bandwidth(n_bytes: int, repeats: int = 5) -> float:
    """Bytes per second that ``np.copyto`` moves for an array of ``n_bytes`` (best of ``repeats``)."""
    src = np.ones(n_bytes // 8)
    dst = np.empty_like(src)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t)
    return src.nbytes / best


def time_per_sweep(mdp: TabularMDP, sweeps: int = 10) -> tuple[float, str]:
    """Best time of one synchronous optimality sweep (the one value_iteration runs) and its layout."""
    T = mdp.transitions
    R = np.ascontiguousarray(mdp.R.reshape(-1))
    V = np.zeros(mdp.n_states)
    V_out = np.empty_like(V)
    arg = np.empty(mdp.n_states, dtype=np.int64)
    backup = _kernels.SyncBackup(T.indptr, T.indices, T.data, R, mdp.terminal)
    backup.max(V, mdp.gamma, V_out, arg)  # compile / warm caches
    times = []
    for _ in range(sweeps):
        t = time.perf_counter()
        backup.max(V, mdp.gamma, V_out, arg)
        times.append(time.perf_counter() - t)
        V, V_out = V_out, V
    layout = "blocked" if backup.blocked is not None else "CSR"
    return float(np.min(times)), layout  # best of N, like the copy: both as free of noise as we can get


def compare_with_toolbox(S: int) -> None:
    import mdptoolbox.mdp

    arrays = random_arrays(S)
    P, R = build_toolbox_inputs(S, *arrays)
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tb = mdptoolbox.mdp.ValueIteration(P, R, GAMMA, epsilon=EPSILON, max_iter=10_000)
        tb.run()
    t_tb = time.perf_counter() - t

    value_iteration(build_coilbot(S, *arrays), epsilon=EPSILON, max_iter=tb.max_iter)  # JIT warm-up (cached on disk)
    t = time.perf_counter()
    mdp = build_coilbot(S, *arrays)
    ours = value_iteration(mdp, epsilon=EPSILON, max_iter=tb.max_iter)
    t_ours = time.perf_counter() - t
    print(f"S = {S:>9,}  pymdptoolbox ValueIteration: {t_tb:8.3f} s ({tb.iter} sweeps, cap {tb.max_iter})")
    print(f"{'':15}coilbot value_iteration:     {t_ours:8.3f} s ({ours.iterations} sweeps)")
    same = np.array_equal(np.asarray(tb.policy), ours.policy)
    print(f"{'':15}max |V diff| = {np.max(np.abs(np.asarray(tb.V) - ours.V)):.2e}, same policy: {same}")
    print(f"{'':15}speed-up (end to end, construction + solve): {t_tb / t_ours:.1f}x")


def sweep_vs_bound(S: int) -> None:
    arrays = random_arrays(S)
    mdp = build_coilbot(S, *arrays)
    T = mdp.transitions
    n_bytes = T.data.nbytes + T.indices.nbytes + T.indptr.nbytes + mdp.R.nbytes
    bw = copy_bandwidth(n_bytes)
    bound = n_bytes / bw
    t, layout = time_per_sweep(mdp)
    print(
        f"S = {S:>9,}  sweep {t * 1e3:8.2f} ms ({layout:7s})  bound {bound * 1e3:8.2f} ms "
        f"({n_bytes / 1e6:7.1f} MB at {bw / 1e9:5.1f} GB/s copy)   ratio {t / bound:4.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--toolbox-size", type=int, default=10_000)
    args = parser.parse_args()
    print(f"Random sparse MDPs: {A} actions, {K} successors, gamma = {GAMMA}, epsilon = {EPSILON}")
    if args.toolbox_size:
        compare_with_toolbox(args.toolbox_size)
    print("Time per synchronous sweep against the memory-traffic bound:")
    for S in args.sizes:
        sweep_vs_bound(S)


if __name__ == "__main__":
    main()
