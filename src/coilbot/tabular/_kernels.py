"""Compiled inner loops of the tabular learners (numba, cached).

Each kernel is the flat twin of a readable reference loop in
:mod:`coilbot.tabular.td` or :mod:`coilbot.tabular.monte_carlo`: same
arithmetic in the same order, the same random draws from the counter-based
stream of :mod:`coilbot.tabular.rng`, so both give the same Q tables and
episode lengths bit for bit.  Keep the two in step when editing either.

Next states are sampled straight from the MDP's CSR rows: ``cum`` holds the
cumulative probabilities of each row, and one uniform ``u`` picks the first
entry with ``u < cum`` (the row's last entry if rounding leaves ``u`` above
the final sum).  Seeds run side by side with ``prange``; every seed owns its
stream, so results do not depend on the number of threads.

Method codes: TD control 0 SARSA, 1 Q-learning, 2 Expected SARSA,
3 paper SARSA; Monte Carlo 0 exploring starts, 1 on-policy ε-soft,
2 off-policy weighted importance sampling.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_ONE = np.uint64(1)
_TWO = np.uint64(2)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV_2_53 = 1.0 / 9007199254740992.0

SARSA, Q_LEARNING, EXPECTED_SARSA, PAPER_SARSA = 0, 1, 2, 3
MC_ES, MC_SOFT, MC_OFF_POLICY = 0, 1, 2


@njit(cache=True, inline="always")
def _u(key, k):
    z = key + (k + _ONE) * _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    z = z ^ (z >> _S31)
    return np.float64(z >> _S11) * _INV_2_53


@njit(cache=True, inline="always")
def _pick(cum, lo, hi, u):
    j = lo
    while j < hi - 1 and u >= cum[j]:
        j += 1
    return j


@njit(cache=True, inline="always")
def _argmax_random(Q, s, A, u):
    best = Q[s, 0]
    n = 1
    for a in range(1, A):
        q = Q[s, a]
        if q > best:
            best = q
            n = 1
        elif q == best:
            n += 1
    k = int(u * n)
    for a in range(A):
        if Q[s, a] == best:
            if k == 0:
                return a
            k -= 1
    return A - 1


@njit(cache=True, inline="always")
def _argmax_first(Q, s, A):
    best = Q[s, 0]
    arg = 0
    for a in range(1, A):
        if Q[s, a] > best:
            best = Q[s, a]
            arg = a
    return arg


@njit(cache=True, inline="always")
def _eps_greedy(Q, s, A, eps, key, ctr):
    u1 = _u(key, ctr)
    u2 = _u(key, ctr + _ONE)
    if u1 < eps:
        return int(u2 * A), ctr + _TWO
    return _argmax_random(Q, s, A, u2), ctr + _TWO


@njit(cache=True, inline="always")
def _refresh(Q, behaviour, S, A, key, ctr):
    # The paper's SARSA: the frozen greedy table is rebuilt from Q, one tie-break draw per state.
    for s in range(S):
        behaviour[s] = _argmax_random(Q, s, A, _u(key, ctr))
        ctr += _ONE
    return ctr


@njit(cache=True, inline="always")
def _behaviour_action(Q, behaviour, method, s, S, A, eps, key, ctr, window_steps, window, since):
    # The paper's SARSA explores around a frozen greedy table (refreshed here
    # first when the window counts steps and W transitions have passed since
    # the last refresh); the others around the current Q.
    if method == PAPER_SARSA:
        if window_steps and since >= window:
            ctr = _refresh(Q, behaviour, S, A, key, ctr)
            since = 0
        u1 = _u(key, ctr)
        u2 = _u(key, ctr + _ONE)
        if u1 < eps:
            return int(u2 * A), ctr + _TWO, since
        return behaviour[s], ctr + _TWO, since
    a, ctr = _eps_greedy(Q, s, A, eps, key, ctr)
    return a, ctr, since


@njit(cache=True)
def _td_control_one(key, indptr, indices, cum, rewards, terminal, S, A, method, alpha_mode, alpha_ep,
                    eps_ep, gamma, max_steps, window, window_steps, start_cum, Q, returns, lengths, snap_at,
                    Q_snap):
    E = alpha_ep.shape[0]
    N = np.zeros((S, A), dtype=np.int64)
    behaviour = np.zeros(S, dtype=np.int64)
    ctr = np.uint64(0)
    since = window  # transitions since the last refresh (a window in steps refreshes at the first choice)
    for e in range(E):
        eps = eps_ep[e]
        if method == PAPER_SARSA and not window_steps and e % window == 0:
            ctr = _refresh(Q, behaviour, S, A, key, ctr)
        s = _pick(start_cum, 0, S, _u(key, ctr))
        ctr += _ONE
        a = 0
        if method == SARSA or method == PAPER_SARSA:
            a, ctr, since = _behaviour_action(Q, behaviour, method, s, S, A, eps, key, ctr, window_steps, window,
                                              since)
        G = 0.0
        t = 0
        while t < max_steps:
            if method == Q_LEARNING or method == EXPECTED_SARSA:
                a, ctr = _eps_greedy(Q, s, A, eps, key, ctr)
            row = s * A + a
            j = _pick(cum, indptr[row], indptr[row + 1], _u(key, ctr))
            ctr += _ONE
            s2 = indices[j]
            r = rewards[j]
            done = terminal[s2]
            G += r
            since += 1
            if alpha_mode == 0:
                alpha = alpha_ep[e]
            elif alpha_mode == 1:
                alpha = 1.0 / max(t, 1)
            else:
                N[s, a] += 1
                alpha = 1.0 / N[s, a]
            disc = 0.0 if done else gamma
            a2 = 0
            if method == SARSA or method == PAPER_SARSA:
                if not done:
                    a2, ctr, since = _behaviour_action(Q, behaviour, method, s2, S, A, eps, key, ctr, window_steps,
                                                       window, since)
                q_next = Q[s2, a2]
            elif method == Q_LEARNING:
                q_next = Q[s2, 0]
                for b in range(1, A):
                    if Q[s2, b] > q_next:
                        q_next = Q[s2, b]
            else:
                q_max = Q[s2, 0]
                q_sum = 0.0
                for b in range(A):
                    q_sum += Q[s2, b]
                    if Q[s2, b] > q_max:
                        q_max = Q[s2, b]
                q_next = (1.0 - eps) * q_max + eps * (q_sum / A)
            target = r + disc * q_next
            Q[s, a] = Q[s, a] + alpha * (target - Q[s, a])
            t += 1
            s = s2
            a = a2
            if done:
                break
        returns[e] = G
        lengths[e] = t
        for m in range(snap_at.shape[0]):
            if snap_at[m] == e + 1:
                Q_snap[m, :, :] = Q


@njit(cache=True, parallel=True)
def td_control_many(keys, indptr, indices, cum, rewards, terminal, S, A, method, alpha_mode, alpha_ep, eps_ep,
                    gamma, max_steps, window, window_steps, start_cum, Q, returns, lengths, snap_at, Q_snap):
    """SARSA / Q-learning / Expected SARSA / paper SARSA for every seed.

    ``Q`` (K, S, A) holds the initial values on entry and the learned ones
    on exit; ``returns`` (K, E) float and ``lengths`` (K, E) int are filled;
    ``Q_snap`` (K, M, S, A) receives Q after episode ``snap_at[m]``.  The
    paper SARSA's ``window`` counts episodes, or transitions when
    ``window_steps`` is true.
    """
    for k in prange(keys.shape[0]):
        _td_control_one(keys[k], indptr, indices, cum, rewards, terminal, S, A, method, alpha_mode, alpha_ep,
                        eps_ep, gamma, max_steps, window, window_steps, start_cum, Q[k], returns[k], lengths[k],
                        snap_at, Q_snap[k])


@njit(cache=True)
def _td0_one(key, indptr, indices, cum, rewards, terminal, S, A, pi_cum, alpha_mode, alpha_ep, gamma,
             max_steps, start_cum, V, returns, lengths):
    E = alpha_ep.shape[0]
    N = np.zeros(S, dtype=np.int64)
    ctr = np.uint64(0)
    for e in range(E):
        s = _pick(start_cum, 0, S, _u(key, ctr))
        ctr += _ONE
        G = 0.0
        t = 0
        while t < max_steps:
            a = _pick(pi_cum[s], 0, A, _u(key, ctr))
            ctr += _ONE
            row = s * A + a
            j = _pick(cum, indptr[row], indptr[row + 1], _u(key, ctr))
            ctr += _ONE
            s2 = indices[j]
            r = rewards[j]
            done = terminal[s2]
            G += r
            if alpha_mode == 0:
                alpha = alpha_ep[e]
            elif alpha_mode == 1:
                alpha = 1.0 / max(t, 1)
            else:
                N[s] += 1
                alpha = 1.0 / N[s]
            disc = 0.0 if done else gamma
            target = r + disc * V[s2]
            V[s] = V[s] + alpha * (target - V[s])
            t += 1
            s = s2
            if done:
                break
        returns[e] = G
        lengths[e] = t


@njit(cache=True, parallel=True)
def td0_many(keys, indptr, indices, cum, rewards, terminal, S, A, pi_cum, alpha_mode, alpha_ep, gamma,
             max_steps, start_cum, V, returns, lengths):
    """TD(0) prediction of a fixed policy (cumulative probabilities ``pi_cum`` (S, A)) for every seed."""
    for k in prange(keys.shape[0]):
        _td0_one(keys[k], indptr, indices, cum, rewards, terminal, S, A, pi_cum, alpha_mode, alpha_ep, gamma,
                 max_steps, start_cum, V[k], returns[k], lengths[k])


@njit(cache=True)
def _mc_prediction_one(key, indptr, indices, cum, rewards, terminal, S, A, pi_cum, first_visit, n_episodes,
                       gamma, max_steps, start_cum, V, returns, lengths):
    N = np.zeros(S, dtype=np.int64)
    ep_s = np.zeros(max_steps, dtype=np.int64)
    ep_r = np.zeros(max_steps)
    first = np.full(S, -1, dtype=np.int64)
    ctr = np.uint64(0)
    for e in range(n_episodes):
        s = _pick(start_cum, 0, S, _u(key, ctr))
        ctr += _ONE
        T = 0
        G = 0.0
        while T < max_steps:
            a = _pick(pi_cum[s], 0, A, _u(key, ctr))
            ctr += _ONE
            row = s * A + a
            j = _pick(cum, indptr[row], indptr[row + 1], _u(key, ctr))
            ctr += _ONE
            ep_s[T] = s
            ep_r[T] = rewards[j]
            G += rewards[j]
            if first[s] < 0:
                first[s] = T
            T += 1
            s = indices[j]
            if terminal[s]:
                break
        ret = 0.0
        for t in range(T - 1, -1, -1):
            ret = gamma * ret + ep_r[t]
            st = ep_s[t]
            if first_visit and first[st] != t:
                continue
            N[st] += 1
            V[st] = V[st] + (ret - V[st]) / N[st]
        for t in range(T):
            first[ep_s[t]] = -1
        returns[e] = G
        lengths[e] = T


@njit(cache=True, parallel=True)
def mc_prediction_many(keys, indptr, indices, cum, rewards, terminal, S, A, pi_cum, first_visit, n_episodes,
                       gamma, max_steps, start_cum, V, returns, lengths):
    """First- or every-visit Monte Carlo prediction of a fixed policy for every seed."""
    for k in prange(keys.shape[0]):
        _mc_prediction_one(keys[k], indptr, indices, cum, rewards, terminal, S, A, pi_cum, first_visit, n_episodes,
                           gamma, max_steps, start_cum, V[k], returns[k], lengths[k])


@njit(cache=True)
def _mc_control_one(key, indptr, indices, cum, rewards, terminal, S, A, method, eps_ep, gamma, max_steps,
                    start_cum, nonterminal, Q, returns, lengths):
    E = eps_ep.shape[0]
    N = np.zeros((S, A), dtype=np.int64)
    C = np.zeros((S, A))
    policy = np.zeros(S, dtype=np.int64)
    ep_s = np.zeros(max_steps, dtype=np.int64)
    ep_a = np.zeros(max_steps, dtype=np.int64)
    ep_r = np.zeros(max_steps)
    ep_b = np.zeros(max_steps)
    first = np.full(S * A, -1, dtype=np.int64)
    ctr = np.uint64(0)
    for e in range(E):
        eps = eps_ep[e]
        if method == MC_ES:
            s = nonterminal[int(_u(key, ctr) * nonterminal.shape[0])]
            a = int(_u(key, ctr + _ONE) * A)
            ctr += _TWO
        else:
            s = _pick(start_cum, 0, S, _u(key, ctr))
            ctr += _ONE
            a = 0
        T = 0
        G = 0.0
        while T < max_steps:
            if method == MC_ES:
                if T > 0:
                    a = policy[s]
            else:
                a, ctr = _eps_greedy(Q, s, A, eps, key, ctr)
                if method == MC_OFF_POLICY:
                    # b(a|s) of the ε-greedy behaviour, for the importance weights.
                    best = Q[s, 0]
                    for b in range(1, A):
                        if Q[s, b] > best:
                            best = Q[s, b]
                    n_ties = 0
                    for b in range(A):
                        if Q[s, b] == best:
                            n_ties += 1
                    prob = eps / A
                    if Q[s, a] == best:
                        prob += (1.0 - eps) / n_ties
                    ep_b[T] = prob
            row = s * A + a
            j = _pick(cum, indptr[row], indptr[row + 1], _u(key, ctr))
            ctr += _ONE
            ep_s[T] = s
            ep_a[T] = a
            ep_r[T] = rewards[j]
            G += rewards[j]
            if first[row] < 0:
                first[row] = T
            T += 1
            s = indices[j]
            if terminal[s]:
                break
        ret = 0.0
        W = 1.0
        for t in range(T - 1, -1, -1):
            ret = gamma * ret + ep_r[t]
            st = ep_s[t]
            at = ep_a[t]
            if method == MC_OFF_POLICY:
                C[st, at] += W
                Q[st, at] = Q[st, at] + (W / C[st, at]) * (ret - Q[st, at])
                policy[st] = _argmax_first(Q, st, A)
                if at != policy[st]:
                    break
                W = W / ep_b[t]
                continue
            if first[st * A + at] != t:
                continue
            N[st, at] += 1
            Q[st, at] = Q[st, at] + (ret - Q[st, at]) / N[st, at]
            if method == MC_ES:
                policy[st] = _argmax_random(Q, st, A, _u(key, ctr))
                ctr += _ONE
        for t in range(T):
            first[ep_s[t] * A + ep_a[t]] = -1
        returns[e] = G
        lengths[e] = T


@njit(cache=True, parallel=True)
def mc_control_many(keys, indptr, indices, cum, rewards, terminal, S, A, method, eps_ep, gamma, max_steps,
                    start_cum, nonterminal, Q, returns, lengths):
    """Monte Carlo control (exploring starts, ε-soft, off-policy weighted IS) for every seed."""
    for k in prange(keys.shape[0]):
        _mc_control_one(keys[k], indptr, indices, cum, rewards, terminal, S, A, method, eps_ep, gamma, max_steps,
                        start_cum, nonterminal, Q[k], returns[k], lengths[k])
