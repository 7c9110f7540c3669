"""Compiled inner loops of the multi-robot tabular learners (numba, cached).

Twins of readable code, kept in step by hand and tested equal bit for bit:

* :func:`phase` is :func:`coilbot.envs.multi_core.joint_step` (conflict
  resolution in the same loop order, rewards added in the same order);
* :func:`independent_td_many` is
  :func:`coilbot.tabular.multi.independent_td_reference`, drawing from the
  counter-based stream of :mod:`coilbot.tabular.rng` through the single-robot
  kernels' helpers (:mod:`coilbot.tabular._kernels`).

Method codes as :mod:`coilbot.tabular._kernels`: 0 SARSA, 1 Q-learning.
Conflict modes 0 hold, 1 penalise, 2 end; cost 0 makespan, 1 sum.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from coilbot.tabular._kernels import _ONE, _eps_greedy, _pick, _u

SARSA, Q_LEARNING = 0, 1
HOLD, PENALISE, END = 0, 1, 2
STAY = 4


@njit(cache=True, inline="always")
def _refuses(ptr, ids, a, b):  # pragma: no cover - compiled
    # b in the sorted row ids[ptr[a]:ptr[a+1]] (ConflictTable.incompatible)
    lo = ptr[a]
    hi = ptr[a + 1]
    end = hi
    while lo < hi:
        mid = (lo + hi) // 2
        if ids[mid] < b:
            lo = mid + 1
        else:
            hi = mid
    return lo < end and ids[lo] == b


@njit(cache=True)
def phase(target, move_id, ptr, ids, mode, rew, src, act, goals, dst, reward, refused, lost):  # pragma: no cover
    """One phase of ``R`` robots; fills ``dst``, ``reward``, ``refused``, ``lost`` (R,).

    Returns ``(success, terminated, violations)``.  ``rew`` is
    :attr:`coilbot.envs.multi_core.Rewards.as_array`.
    """
    R = src.shape[0]
    mid = np.empty(R, dtype=np.int64)
    for k in range(R):
        t = target[src[k], act[k]]
        lost[k] = t < 0
        refused[k] = False
        dst[k] = src[k] if t < 0 else t
        mid[k] = move_id[src[k], STAY] if t < 0 else move_id[src[k], act[k]]
    changed = True
    while changed:
        changed = False
        for i in range(R):
            for j in range(i + 1, R):
                if mode == PENALISE:
                    clash = dst[i] == dst[j] or (src[i] == dst[j] and dst[i] == src[j] and src[i] != dst[i])
                else:
                    clash = _refuses(ptr, ids, mid[i], mid[j])
                if not clash:
                    continue
                if dst[i] != src[i]:
                    dst[i] = src[i]
                    mid[i] = move_id[src[i], STAY]
                    refused[i] = True
                    changed = True
                if dst[j] != src[j]:
                    dst[j] = src[j]
                    mid[j] = move_id[src[j], STAY]
                    refused[j] = True
                    changed = True
    violations = 0
    for i in range(R):
        for j in range(i + 1, R):
            if _refuses(ptr, ids, mid[i], mid[j]):
                violations += 1
                if mode == PENALISE:
                    refused[i] = True
                    refused[j] = True
    success = True
    any_lost = False
    for k in range(R):
        if dst[k] != goals[k]:
            success = False
        if lost[k]:
            any_lost = True
    success = success and not any_lost
    step, goal, edge, conflict, cost = rew[0], rew[1], rew[2], rew[3], rew[4]
    for k in range(R):
        if cost == 0:
            r = 0.0 if success else step
        else:
            r = 0.0 if dst[k] == goals[k] else step
        r = r + (conflict if refused[k] else 0.0)
        r = r + (edge if lost[k] else 0.0)
        if success:
            r = r + goal
        reward[k] = r
    terminated = success or any_lost
    if mode == END:
        for k in range(R):
            if refused[k]:
                terminated = True
    return success, terminated, violations


@njit(cache=True, inline="always")
def encode(nodes, i, V, joint):  # pragma: no cover - compiled
    """State index of robot ``i``: own node, then (``joint``) the others' in robot order, base ``V``."""
    s = nodes[i]
    if joint:
        w = V
        for j in range(nodes.shape[0]):
            if j != i:
                s += nodes[j] * w
                w *= V
    return s


@njit(cache=True)
def _independent_one(key, world, method, joint, alpha_ep, eps_ep, gamma, max_steps, Q, returns, lengths,
                     success):  # pragma: no cover - compiled
    target, move_id, ptr, ids, mode, rew, goals, starts, start_cum = world
    E = alpha_ep.shape[0]
    R, S, A = Q.shape
    V = target.shape[0]
    K = starts.shape[0]
    src = np.empty(R, dtype=np.int64)
    dst = np.empty(R, dtype=np.int64)
    act = np.empty(R, dtype=np.int64)
    act2 = np.empty(R, dtype=np.int64)
    s = np.empty(R, dtype=np.int64)
    s2 = np.empty(R, dtype=np.int64)
    reward = np.empty(R)
    refused = np.empty(R, dtype=np.bool_)
    lost = np.empty(R, dtype=np.bool_)
    ctr = np.uint64(0)
    for e in range(E):
        eps = eps_ep[e]
        alpha = alpha_ep[e]
        k0 = _pick(start_cum, 0, K, _u(key, ctr))
        ctr += _ONE
        for i in range(R):
            src[i] = starts[k0, i]
        for i in range(R):
            s[i] = encode(src, i, V, joint)
        if method == SARSA:
            for i in range(R):
                act[i], ctr = _eps_greedy(Q[i], s[i], A, eps, key, ctr)
        G = 0.0
        t = 0
        ok = False
        while t < max_steps:
            if method == Q_LEARNING:
                for i in range(R):
                    act[i], ctr = _eps_greedy(Q[i], s[i], A, eps, key, ctr)
            ok, done, _ = phase(target, move_id, ptr, ids, mode, rew, src, act, goals, dst, reward, refused, lost)
            for i in range(R):
                s2[i] = encode(dst, i, V, joint)
            if method == SARSA and not done:
                for i in range(R):
                    act2[i], ctr = _eps_greedy(Q[i], s2[i], A, eps, key, ctr)
            disc = 0.0 if done else gamma
            for i in range(R):
                G += reward[i]
                if method == SARSA:
                    q_next = Q[i, s2[i], act2[i]] if not done else Q[i, s2[i], 0]
                else:
                    q_next = Q[i, s2[i], 0]
                    for b in range(1, A):
                        if Q[i, s2[i], b] > q_next:
                            q_next = Q[i, s2[i], b]
                q = Q[i, s[i], act[i]]
                Q[i, s[i], act[i]] = q + alpha * (reward[i] + disc * q_next - q)
            t += 1
            for i in range(R):
                src[i] = dst[i]
                s[i] = s2[i]
                if method == SARSA:
                    act[i] = act2[i]
            if done:
                break
        returns[e] = G
        lengths[e] = t
        success[e] = ok


@njit(cache=True, parallel=True)
def independent_td_many(keys, world, method, joint, alpha_ep, eps_ep, gamma, max_steps, Q, returns, lengths,
                        success):  # pragma: no cover - compiled
    """Independent SARSA / Q-learning of every robot, for every seed.

    ``world`` = ``(target, move_id, ptr, ids, mode, rew, goals, starts, start_cum)``;
    ``Q`` (K, R, S, A) holds the initial values on entry and the learned
    ones on exit; ``returns`` (K, E), ``lengths`` (K, E), ``success`` (K, E) are filled.
    """
    for k in prange(keys.shape[0]):
        _independent_one(keys[k], world, method, joint, alpha_ep, eps_ep, gamma, max_steps, Q[k], returns[k],
                         lengths[k], success[k])


@njit(cache=True)
def fill_joint(target, move_id, ptr, ids, mode, rew, goals, nxt, reward_sum):  # pragma: no cover - compiled
    """Successor and summed reward of every (joint state, joint action) of two robots.

    ``nxt`` (V*V + 2, 25) and ``reward_sum`` (same shape) are filled for the
    first ``V*V`` rows: state ``u + V v``, action ``5 a0 + a1``; success goes
    to row ``V*V``, any other episode end to ``V*V + 1``.
    """
    V = target.shape[0]
    A1 = target.shape[1]
    done_s = V * V
    src = np.empty(2, dtype=np.int64)
    act = np.empty(2, dtype=np.int64)
    dst = np.empty(2, dtype=np.int64)
    reward = np.empty(2)
    refused = np.empty(2, dtype=np.bool_)
    lost = np.empty(2, dtype=np.bool_)
    for v in range(V):
        for u in range(V):
            s = u + V * v
            for a0 in range(A1):
                for a1 in range(A1):
                    src[0] = u
                    src[1] = v
                    act[0] = a0
                    act[1] = a1
                    ok, done, _ = phase(target, move_id, ptr, ids, mode, rew, src, act, goals, dst, reward, refused,
                                        lost)
                    a = a0 * A1 + a1
                    reward_sum[s, a] = reward[0] + reward[1]
                    if ok:
                        nxt[s, a] = done_s
                    elif done:
                        nxt[s, a] = done_s + 1
                    else:
                        nxt[s, a] = dst[0] + V * dst[1]
