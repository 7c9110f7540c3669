"""Compiled inner loops of the joint planners (numba, cached).

Everything here works on plain arrays: the graph's move numbering
(``move_ptr`` (V+1,), ``move_dst`` (M,)), a rule's conflict table in CSR form
(``conf_ptr`` (M+1,), ``conf_ids`` sorted per row) and per-time tables of
shape ``(T + 1, M)`` whose last row holds for every time ``t >= T``.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

#: Constraint kinds: forbidden-move kinds (see :func:`forbidden_moves`), then
#: the robot is on node ``item`` at time ``t``; its cost is at most ``t`` (on
#: its goal from ``t`` on); its cost is more than ``t``.
NOT_MOVE, NOT_AT, AVOID_MOVE, AVOID_ARRIVAL, AVOID_MOVE_FROM = 0, 1, 2, 3, 4
AT, FINISH_BY, FINISH_AFTER = 10, 11, 12

#: Low-level outcomes.
FOUND, NO_PATH, LIMIT = 0, 1, 2


@njit(cache=True)
def contains(ids, lo, hi, x):
    """Whether sorted ``ids[lo:hi]`` holds ``x`` (binary search)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        v = ids[mid]
        if v < x:
            lo = mid + 1
        elif v > x:
            hi = mid
        else:
            return True
    return False


@njit(cache=True)
def mark_moves(table, t, ids, lo, hi, delta):
    """Add ``delta`` to ``table[t, m]`` for every move ``m`` in ``ids[lo:hi]``."""
    for k in range(lo, hi):
        table[t, ids[k]] += delta


@njit(cache=True)
def forbidden_moves(T, M, kinds, times, items, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids):
    """Forbidden-move table of one robot from its constraints.

    Parameters
    ----------
    T, M : int
        Table rows ``0..T`` (row ``T`` stands for every time from ``T`` on)
        and number of moves.
    kinds, times, items : ndarray of int64, shape (n,)
        One constraint each: ``NOT_MOVE`` forbids move ``items`` at time
        ``times``; ``NOT_AT`` forbids being on node ``items`` at time
        ``times`` (every move into it at ``times - 1``); ``AVOID_MOVE``
        forbids every move incompatible with move ``items`` at ``times``;
        ``AVOID_ARRIVAL`` every move incompatible with all moves into node
        ``items`` at ``times``; ``AVOID_MOVE_FROM`` every move incompatible
        with move ``items`` at every time from ``times`` on (row ``T`` included).

    Returns
    -------
    ndarray of int16, shape (T + 1, M)
        Nonzero where a move is forbidden.
    """
    out = np.zeros((T + 1, M), dtype=np.int16)
    for k in range(len(kinds)):
        kind, t, x = kinds[k], times[k], items[k]
        if kind == NOT_MOVE:
            out[t, x] += 1
        elif kind == NOT_AT:
            if t >= 1:
                mark_moves(out, t - 1, into_ids, into_ptr[x], into_ptr[x + 1], 1)
        elif kind == AVOID_MOVE:
            mark_moves(out, t, conf_ids, conf_ptr[x], conf_ptr[x + 1], 1)
        elif kind == AVOID_MOVE_FROM:
            for t2 in range(t, T + 1):
                mark_moves(out, t2, conf_ids, conf_ptr[x], conf_ptr[x + 1], 1)
        else:
            mark_moves(out, t, arr_ids, arr_ptr[x], arr_ptr[x + 1], 1)
    return out


@njit(cache=True)
def mark_path(table, moves, park, conf_ptr, conf_ids, delta):
    """Add a robot's conflicts to a per-time table.

    ``moves`` (n,) are its move ids at times ``0..n-1``; from time ``n`` on it
    makes ``park`` (its hold at the goal), which fills rows ``n..T`` of
    ``table`` (T + 1, M), the last row standing for all later times.
    """
    T = table.shape[0] - 1
    for t in range(T + 1):
        m = moves[t] if t < len(moves) else park
        mark_moves(table, t, conf_ids, conf_ptr[m], conf_ptr[m + 1], delta)


@njit(cache=True)
def goal_free_from(move_ptr, goal, forbid, req, finish_after):
    """Earliest arrival time from which a robot may stay on ``goal`` for ever.

    Holding on the goal must be allowed at every later phase, no later time
    may require another node, and the arrival must not come before
    ``finish_after``.  Returns −1 when no arrival time works (the for-ever
    row forbids holding there).
    """
    T = forbid.shape[0] - 1
    hold_goal = move_ptr[goal]
    if forbid[T, hold_goal] != 0:
        return -1
    free_from = finish_after
    for t in range(T):
        if forbid[t, hold_goal] != 0 or (req[t] >= 0 and req[t] != goal):
            free_from = max(free_from, t + 1)
    return free_from


@njit(cache=True)
def space_time_astar(move_ptr, move_dst, h, start, goal, forbid, req, cat, finish_after, max_expansions):
    """Fastest path of one robot under time-indexed constraints (space-time A*).

    States are ``(node, min(t, T))``: from time ``T`` on the constraints no
    longer change, so later times collapse onto the last layer.  Ties in
    ``f = t + h`` go to fewer conflicts with the other robots (``cat``), then
    to deeper states.  A path is complete when the robot *enters* its goal
    (or starts there) at a time from which it may hold there for ever
    (:func:`goal_free_from`); its cost is that time.

    Parameters
    ----------
    move_ptr, move_dst : ndarray of int64
        The graph's moves (holds first within a node).
    h : ndarray of int64, shape (V,)
        Hop distance to ``goal`` (−1 where unreachable); admissible, consistent.
    start, goal : int
        Node ids.
    forbid : ndarray of int16, shape (T + 1, M)
        Nonzero where move ``m`` is forbidden at time ``t`` (row ``T``: all ``t >= T``).
    req : ndarray of int64, shape (T,)
        Node the robot must be on at time ``t`` (−1: any).
    cat : ndarray of int16, shape (T + 1, M) or (0, 0)
        Conflicts each move would have with the other robots' paths (tie-break only).
    finish_after : int
        Earliest allowed cost (0: none).
    max_expansions : int
        Give up (``LIMIT``) after this many expansions.

    Returns
    -------
    path : ndarray of int64, shape (cost + 1,)
        Node ids from ``start`` to the arrival at ``goal`` (empty if none).
    status : int
        ``FOUND``, ``NO_PATH`` or ``LIMIT``.
    expansions : int
    """
    V = len(move_ptr) - 1
    T = forbid.shape[0] - 1
    use_cat = cat.shape[0] == T + 1
    empty = np.zeros(0, dtype=np.int64)
    free_from = goal_free_from(move_ptr, goal, forbid, req, finish_after)
    if free_from < 0 or h[start] < 0 or (T > 0 and req[0] >= 0 and req[0] != start):
        return empty, NO_PATH, 0
    if start == goal and free_from == 0:
        return np.full(1, start, dtype=np.int64), FOUND, 0
    n_states = (T + 1) * V
    accept = n_states  # virtual state: entered the goal for good
    closed = np.zeros(n_states + 1, dtype=np.uint8)
    parent = np.empty(n_states + 1, dtype=np.int64)
    heap = [(h[start], np.int64(0), np.int64(0), np.int64(start), np.int64(-1))]
    expansions = 0
    while len(heap) > 0:
        f, c, neg_g, s, p = heapq.heappop(heap)
        if closed[s]:
            continue
        closed[s] = 1
        parent[s] = p
        g = -neg_g
        if s == accept:
            path = np.empty(g + 1, dtype=np.int64)
            path[g] = goal
            k = p
            for i in range(g - 1, -1, -1):
                path[i] = k % V
                k = parent[k]
            return path, FOUND, expansions
        expansions += 1
        if expansions > max_expansions:
            return empty, LIMIT, expansions
        u = s % V
        tau = min(g, T)
        tau2 = min(g + 1, T)
        need = req[g + 1] if g + 1 < T else -1
        for m in range(move_ptr[u], move_ptr[u + 1]):
            if forbid[tau, m] != 0:
                continue
            v = move_dst[m]
            if h[v] < 0 or (need >= 0 and v != need):
                continue
            c2 = c + (cat[tau, m] if use_cat else 0)
            if v == goal and u != goal and g + 1 >= free_from:
                heapq.heappush(heap, (g + 1, c2, -(g + 1), np.int64(accept), s))
            s2 = tau2 * V + v
            if not closed[s2]:
                heapq.heappush(heap, (g + 1 + h[v], c2, -(g + 1), s2, s))
    return empty, NO_PATH, expansions


@njit(cache=True)
def bfs_distances(move_ptr, move_dst, blocked, source):
    """Hop distance of every node from ``source`` over moves with ``blocked[m] == 0`` (−1: unreachable).

    The graph is undirected, so these are also the distances *to* ``source``.
    """
    V = len(move_ptr) - 1
    dist = np.full(V, -1, dtype=np.int64)
    queue = np.empty(V, dtype=np.int64)
    dist[source] = 0
    queue[0] = source
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        for m in range(move_ptr[u] + 1, move_ptr[u + 1]):  # the hold comes first: skip it
            v = move_dst[m]
            if blocked[m] == 0 and dist[v] < 0:
                dist[v] = dist[u] + 1
                queue[tail] = v
                tail += 1
    return dist


@njit(cache=True)
def path_moves(move_ptr, move_dst, path):
    """Move ids along a path of node ids, shape (len(path) - 1,); −1 for a step that is not a move."""
    out = np.empty(max(len(path) - 1, 0), dtype=np.int64)
    for t in range(len(path) - 1):
        u, v = path[t], path[t + 1]
        out[t] = -1
        for m in range(move_ptr[u], move_ptr[u + 1]):
            if move_dst[m] == v:
                out[t] = m
                break
    return out


@njit(cache=True)
def mdd_layers(move_ptr, move_dst, h, start, goal, forbid, req, cost):
    """The multi-valued decision diagram of one robot, as its node layers.

    The MDD holds, at each time ``t <= cost``, the nodes that some path
    entering its goal at exactly ``cost`` (under the same constraints as
    :func:`space_time_astar`, which found ``cost`` optimal) visits at ``t``.

    Returns
    -------
    ndarray of uint8, shape (cost + 1, V)
        Nonzero where node ``u`` is in layer ``t``.
    """
    V = len(move_ptr) - 1
    T = forbid.shape[0] - 1
    C = cost
    fwd = np.zeros((C + 1, V), dtype=np.uint8)
    fwd[0, start] = 1
    for t in range(C):
        tau = min(t, T)
        need = req[t + 1] if t + 1 < T else -1
        for u in range(V):
            if fwd[t, u] == 0:
                continue
            for m in range(move_ptr[u], move_ptr[u + 1]):
                if forbid[tau, m] != 0:
                    continue
                v = move_dst[m]
                if h[v] < 0 or t + 1 + h[v] > C or (need >= 0 and v != need):
                    continue
                fwd[t + 1, v] = 1
    back = np.zeros((C + 1, V), dtype=np.uint8)
    back[C, goal] = fwd[C, goal]
    for t in range(C - 1, -1, -1):
        tau = min(t, T)
        for u in range(V):
            if fwd[t, u] == 0 or (t == C - 1 and u == goal):  # the cost is the time of entry
                continue
            for m in range(move_ptr[u], move_ptr[u + 1]):
                if forbid[tau, m] == 0 and back[t + 1, move_dst[m]] != 0:
                    back[t, u] = 1
                    break
    return back


@njit(cache=True)
def mdd_singletons(layers):
    """Where every optimal path must be: shape (cost + 1,), the node of each one-node layer, else −1."""
    C1, V = layers.shape
    out = np.full(C1, -1, dtype=np.int64)
    for t in range(C1):
        count = 0
        last = -1
        for u in range(V):
            if layers[t, u] != 0:
                count += 1
                last = u
        if count == 1:
            out[t] = last
    return out


@njit(cache=True)
def layer_moves(move_ptr, move_dst, layers, t):
    """Moves from a node of MDD layer ``t`` to a node of layer ``t + 1`` (a superset of the MDD's moves at ``t``)."""
    V = layers.shape[1]
    out = []
    for u in range(V):
        if layers[t, u] != 0:
            for m in range(move_ptr[u], move_ptr[u + 1]):
                if layers[t + 1, move_dst[m]] != 0:
                    out.append(m)
    return np.array(out, dtype=np.int64)


@njit(cache=True)
def _common_conflicts(conf_ptr, conf_ids, move_src, rows, dist, t):
    """Moves incompatible with every move in ``rows`` whose start node is within ``t`` hops (``dist``)."""
    M = len(move_src)
    count = np.zeros(M, dtype=np.int32)
    for y in rows:
        for k in range(conf_ptr[y], conf_ptr[y + 1]):
            count[conf_ids[k]] += 1
    n = len(rows)
    out = []
    for m in range(M):
        d = dist[move_src[m]]
        if count[m] == n and 0 <= d <= t:
            out.append(m)
    return np.array(out, dtype=np.int64)


@njit(cache=True)
def mutual_conflict_sets(conf_ptr, conf_ids, move_src, seed, candidates, dist_a, dist_b, t):
    """Move sets ``X`` ∋ ``seed`` of robot a and ``Y`` of robot b, each move of X incompatible with each of Y.

    ``Y`` starts as the ``candidates`` (robot b's MDD moves at ``t``)
    incompatible with ``seed`` (a's move); ``X`` is every move incompatible
    with all of them, and ``Y`` then every move incompatible with all of
    ``X``.  Only moves a robot can make at ``t`` are kept: those leaving a
    node within ``t`` hops of its start (``dist_a``, ``dist_b``), which
    leaves the other set room to grow.  No plan has robot a in ``X`` and
    robot b in ``Y`` at ``t``.
    """
    first = []
    for y in candidates:
        if contains(conf_ids, conf_ptr[seed], conf_ptr[seed + 1], y):
            first.append(y)
    if len(first) == 0:
        return np.full(1, seed, dtype=np.int64), np.zeros(0, dtype=np.int64)
    xs = _common_conflicts(conf_ptr, conf_ids, move_src, np.array(first, dtype=np.int64), dist_a, t)
    return xs, _common_conflicts(conf_ptr, conf_ids, move_src, xs, dist_b, t)


@njit(cache=True)
def _covers(sorted_ids, moves):
    """Whether every move of ``moves`` is in ``sorted_ids``."""
    for m in moves:
        if not contains(sorted_ids, 0, len(sorted_ids), m):
            return False
    return True


@njit(cache=True)
def _mdd_moves(move_ptr, move_dst, layers, move, t):
    """A robot's MDD moves at ``t``; its own ``move`` alone when it has no MDD (an empty ``layers``)."""
    if layers.shape[0] <= t + 1:
        return np.full(1, move, dtype=np.int64)
    return layer_moves(move_ptr, move_dst, layers, t)


@njit(cache=True)
def conflict_sets(conf_ptr, conf_ids, move_ptr, move_dst, move_src, move_a, move_b, layers_a, layers_b,
                  dist_a, dist_b, t):
    """The split of a conflict at ``t``: the better of :func:`mutual_conflict_sets` seeded from either robot.

    Parameters
    ----------
    move_a, move_b : int
        The robots' moves at ``t``.
    layers_a, layers_b : ndarray of uint8, shape (cost + 1, V) or (0, 0)
        Their MDDs (empty: unknown, for a merged robot).
    dist_a, dist_b : ndarray of int64, shape (V,)
        Hop distances from their starts.

    Returns
    -------
    cardinality : int
        How many robots (0-2) have every MDD move at ``t`` in their set (a
        robot without an MDD never counts).
    swapped : bool
        Whether the sets were seeded from robot b (then ``X`` is b's).
    xs, ys : ndarray of int64
        The first robot's set and the other's (a's and b's unless swapped).
    """
    cand_a = _mdd_moves(move_ptr, move_dst, layers_a, move_a, t)
    cand_b = _mdd_moves(move_ptr, move_dst, layers_b, move_b, t)
    has_a, has_b = layers_a.shape[0] > t + 1, layers_b.shape[0] > t + 1
    xa, ya = mutual_conflict_sets(conf_ptr, conf_ids, move_src, move_a, cand_b, dist_a, dist_b, t)
    card_1 = int(has_a and _covers(xa, cand_a)) + int(has_b and _covers(ya, cand_b))
    xb, yb = mutual_conflict_sets(conf_ptr, conf_ids, move_src, move_b, cand_a, dist_b, dist_a, t)
    card_2 = int(has_b and _covers(xb, cand_b)) + int(has_a and _covers(yb, cand_a))
    if card_2 > card_1 or (card_2 == card_1 and len(xb) + len(yb) > len(xa) + len(ya)):
        return card_2, True, xb, yb
    return card_1, False, xa, ya


@njit(cache=True)
def constraint_tables(M, cons, T, goal, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids):
    """Forbidden moves, required nodes and earliest cost of one robot from its constraint rows.

    Parameters
    ----------
    M : int
        Number of moves.
    cons : ndarray of int64, shape (n, 3)
        Rows ``(kind, t, item)``: the kinds of :func:`forbidden_moves`, or
        ``AT`` (on node ``item`` at time ``t``), ``FINISH_BY`` (cost at most
        ``t``), ``FINISH_AFTER`` (cost more than ``t``).
    T : int
        Table length; must exceed every ``t``.
    goal : int

    Returns
    -------
    forbid : ndarray of int16, shape (T + 1, M)
    req : ndarray of int64, shape (T,)
    finish_after : int
    ok : bool
        False when the constraints contradict each other (two places at once).
    """
    n = cons.shape[0]
    neg = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        neg[k] = cons[k, 0] < AT
    forbid = forbidden_moves(T, M, cons[neg, 0], cons[neg, 1], cons[neg, 2], conf_ptr, conf_ids,
                             into_ptr, into_ids, arr_ptr, arr_ids)
    req = np.full(T, -1, dtype=np.int64)
    finish_after = 0
    ok = True
    for k in range(n):
        kind, t, v = cons[k, 0], cons[k, 1], cons[k, 2]
        if kind == AT:
            if req[t] >= 0 and req[t] != v:
                ok = False
            req[t] = v
        elif kind == FINISH_AFTER:
            finish_after = max(finish_after, t + 1)
    for k in range(n):
        if cons[k, 0] == FINISH_BY:
            for t2 in range(cons[k, 1], T):
                if req[t2] >= 0 and req[t2] != goal:
                    ok = False
                req[t2] = goal
    return forbid, req, finish_after, ok


@njit(cache=True)
def others_conflicts(T, M, moves_all, lengths, park, skip_a, skip_b, conf_ptr, conf_ids):
    """Tie-break table (T + 1, M): how many other robots' moves each move conflicts with.

    Rows of ``moves_all`` (R, P) other than ``skip_a`` and ``skip_b`` count;
    each robot holds its ``park`` move after its ``lengths`` moves.
    """
    cat = np.zeros((T + 1, M), dtype=np.int16)
    for q in range(moves_all.shape[0]):
        if q != skip_a and q != skip_b:
            for t in range(T + 1):
                m = moves_all[q, t] if t < lengths[q] else park[q]
                mark_moves(cat, t, conf_ids, conf_ptr[m], conf_ptr[m + 1], 1)
    return cat


@njit(cache=True)
def replan_pair(move_ptr, move_dst, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids,
                h_a, h_b, start_a, start_b, goal_a, goal_b, cons_a, cons_b, moves_all, lengths, park, a, b,
                use_sum, max_expansions):
    """The CBS low level of a merged pair ``a``, ``b``: both robots' tables, tie-breaks, :func:`pair_astar`.

    Returns ``(path_a, path_b, status, expansions)``.
    """
    M = len(move_dst)
    T = 1
    for cons in (cons_a, cons_b):
        for k in range(cons.shape[0]):
            T = max(T, cons[k, 1] + 1)
    for q in range(moves_all.shape[0]):
        if q != a and q != b:
            T = max(T, lengths[q])
    fa, ra, aa, ok_a = constraint_tables(M, cons_a, T, goal_a, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids)
    fb, rb, ab, ok_b = constraint_tables(M, cons_b, T, goal_b, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids)
    empty = np.zeros(0, dtype=np.int64)
    if not (ok_a and ok_b):
        return empty, empty, NO_PATH, 0
    cat = others_conflicts(T, M, moves_all, lengths, park, a, b, conf_ptr, conf_ids)
    return pair_astar(move_ptr, move_dst, conf_ptr, conf_ids, h_a, h_b, start_a, start_b, goal_a, goal_b,
                      fa, ra, aa, fb, rb, ab, cat, cat, use_sum, max_expansions)


@njit(cache=True)
def replan_robot(move_ptr, move_dst, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids,
                 h, start, goal, cons, moves_all, lengths, park, robot, max_expansions):
    """One CBS low-level call: constraint tables, tie-breaks, space-time A*, MDD.

    Parameters
    ----------
    cons : ndarray of int64, shape (n, 3)
        The robot's constraints (see :func:`constraint_tables`).
    moves_all : ndarray of int64, shape (R, P)
        Every robot's moves, each row padded with its ``park`` move.
    lengths : ndarray of int64, shape (R,)
        Each robot's number of moves before it parks (its cost).
    robot : int
        The row being replanned; the other rows steer the tie-breaks.

    Returns
    -------
    moves : ndarray of int64, shape (cost,)
    layers : ndarray of uint8, shape (cost + 1, V)
        The robot's MDD (:func:`mdd_layers`).
    status, expansions : int
    """
    M = len(move_dst)
    R = moves_all.shape[0]
    T = 1
    for k in range(cons.shape[0]):
        T = max(T, cons[k, 1] + 1)
    for q in range(R):
        if q != robot:
            T = max(T, lengths[q])
    forbid, req, finish_after, ok = constraint_tables(M, cons, T, goal, conf_ptr, conf_ids,
                                                      into_ptr, into_ids, arr_ptr, arr_ids)
    empty = np.zeros(0, dtype=np.int64)
    no_layers = np.zeros((0, 0), dtype=np.uint8)
    if not ok:
        return empty, no_layers, NO_PATH, 0
    cat = others_conflicts(T, M, moves_all, lengths, park, robot, robot, conf_ptr, conf_ids)
    path, status, n = space_time_astar(move_ptr, move_dst, h, start, goal, forbid, req, cat, finish_after,
                                       max_expansions)
    if status != FOUND:
        return empty, no_layers, status, n
    moves = path_moves(move_ptr, move_dst, path)
    layers = mdd_layers(move_ptr, move_dst, h, start, goal, forbid, req, len(path) - 1)
    return moves, layers, FOUND, n


@njit(cache=True)
def robot_mdd(move_ptr, move_dst, conf_ptr, conf_ids, into_ptr, into_ids, arr_ptr, arr_ids, h, start, goal, cons,
              cost):
    """The MDD layers (:func:`mdd_layers`) of one robot whose optimal cost under ``cons`` is ``cost``."""
    T = cost + 1
    for k in range(cons.shape[0]):
        T = max(T, cons[k, 1] + 1)
    forbid, req, _, _ = constraint_tables(len(move_dst), cons, T, goal, conf_ptr, conf_ids,
                                          into_ptr, into_ids, arr_ptr, arr_ids)
    return mdd_layers(move_ptr, move_dst, h, start, goal, forbid, req, cost)


@njit(cache=True)
def conflict_row(moves_all, lengths, park, robot, conf_ptr, conf_ids, out):
    """First conflict time of ``robot`` with every other robot into ``out`` (R,) (−1: none)."""
    R = moves_all.shape[0]
    for q in range(R):
        if q == robot:
            out[q] = -1
            continue
        n = max(lengths[robot], lengths[q])
        out[q] = -1
        for t in range(n):
            a = moves_all[robot, t] if t < lengths[robot] else park[robot]
            b = moves_all[q, t] if t < lengths[q] else park[q]
            if contains(conf_ids, conf_ptr[a], conf_ptr[a + 1], b):
                out[q] = t
                break


@njit(cache=True)
def path_allowed(forbid, moves, park):
    """Whether a robot's moves, then holding ``park`` for ever, avoid every forbidden move."""
    T = forbid.shape[0] - 1
    for t in range(max(len(moves), T) + 1):
        m = moves[t] if t < len(moves) else park
        if forbid[min(t, T), m] != 0:
            return False
    return True


@njit(cache=True)
def _intervals(held, u, T, starts, ends):
    """Presence intervals of node ``u`` into ``starts[u]``/``ends[u]``; returns their number.

    ``held[u, t]`` is nonzero when holding on ``u`` is forbidden at phase ``t``
    (row ``T``: every later phase).  A robot may stay on the node from time
    ``a`` to ``b`` when holding is allowed at every phase ``a .. b-1``; the
    intervals are the maximal such runs of times.  The last one is open (end
    −1) when holding is allowed for ever; otherwise every time from ``T + 1``
    on is its own interval, represented by one *transit* interval (end −2)
    that is entered and left in the same instant.
    """
    n = 0
    s = 0
    for t in range(T):
        if held[u, t] != 0:
            starts[u, n] = s
            ends[u, n] = t
            n += 1
            s = t + 1
    if held[u, T] == 0:
        starts[u, n] = s
        ends[u, n] = -1
        n += 1
    else:
        starts[u, n] = s
        ends[u, n] = T
        starts[u, n + 1] = T + 1
        ends[u, n + 1] = -2
        n += 2
    return n


@njit(cache=True)
def sipp(move_ptr, move_dst, h, start, goal, forbid, max_expansions):
    """Fastest path of one robot by safe-interval path planning (SIPP).

    Same problem as :func:`space_time_astar` without required nodes,
    earliest cost or tie-break table (what prioritized planning needs):
    states are ``(node, presence interval)`` (see :func:`_intervals`) with the
    earliest arrival time, so waiting costs no expansions.  The robot is
    done when it enters its goal's open last interval (it may hold there for
    ever).  Returns ``(path, status, expansions)`` as :func:`space_time_astar`.
    """
    V = len(move_ptr) - 1
    T = forbid.shape[0] - 1
    empty = np.zeros(0, dtype=np.int64)
    W = T + 2
    count = np.full(V, -1, dtype=np.int64)
    starts = np.empty((V, W), dtype=np.int64)
    ends = np.empty((V, W), dtype=np.int64)
    closed = np.zeros(V * W, dtype=np.uint8)
    parent = np.empty(V * W, dtype=np.int64)
    arrival = np.empty(V * W, dtype=np.int64)
    if h[start] < 0:
        return empty, NO_PATH, 0
    held = np.empty((V, T + 1), dtype=np.uint8)  # hold column of every node, contiguous per node
    for t in range(T + 1):
        for u in range(V):
            held[u, t] = forbid[t, move_ptr[u]] != 0
    count[start] = _intervals(held, start, T, starts, ends)
    heap = [(h[start], np.int64(0), np.int64(start * W), np.int64(-1))]  # (f, -arrival, state, parent)
    expansions = 0
    while len(heap) > 0:
        f, neg_g, s, p = heapq.heappop(heap)
        if closed[s]:
            continue
        closed[s] = 1
        parent[s] = p
        g = -neg_g
        arrival[s] = g
        u, k = s // W, s % W
        end = ends[u, k]
        if u == goal and end == -1:
            path = np.empty(g + 1, dtype=np.int64)
            q = s
            t = g
            while q >= 0:
                path[arrival[q]:t + 1] = q // W
                t = arrival[q] - 1
                q = parent[q]
            return path, FOUND, expansions
        expansions += 1
        if expansions > max_expansions:
            return empty, LIMIT, expansions
        last = g if end == -2 else (np.int64(1) << 60 if end == -1 else end)  # latest departure
        for m in range(move_ptr[u] + 1, move_ptr[u + 1]):
            v = move_dst[m]
            if h[v] < 0:
                continue
            if count[v] < 0:
                count[v] = _intervals(held, v, T, starts, ends)
            for j in range(count[v]):
                if closed[v * W + j]:
                    continue
                a2, e2 = starts[v, j], ends[v, j]
                lo = max(g, a2 - 1)
                hi = last if e2 < 0 else min(last, e2 - 1)
                t = lo
                while t <= hi:
                    if forbid[min(t, T), m] == 0:
                        break
                    if t >= T:
                        t = hi + 1  # the for-ever row forbids it at every later time too
                        break
                    t += 1
                if t > hi:
                    continue
                heapq.heappush(heap, (t + 1 + h[v], -(t + 1), np.int64(v * W + j), s))
    return empty, NO_PATH, expansions


@njit(cache=True)
def pair_astar(move_ptr, move_dst, conf_ptr, conf_ids, h_a, h_b, start_a, start_b, goal_a, goal_b,
               forbid_a, req_a, after_a, forbid_b, req_b, after_b, cat_a, cat_b, use_sum, max_expansions):
    """Optimal joint path of two robots under their own constraints (the low level of a merged pair).

    A* over ``(node_a, node_b, done_a, done_b, min(t, T))``.  Each phase the
    robots make one move each, allowed by their own tables (same ``T``) and
    compatible with each other.  A robot *done* holds on its goal for ever at
    no cost; it may become done only on entering its goal at a time from
    which it may stay there (:func:`goal_free_from`), or at time 0 on a start
    that is its goal.  A phase costs the number of robots not done
    (``use_sum``) or 1 while either is not done (makespan); the heuristic is
    the sum (or the larger) of the hop distances of the robots not done.
    Ties go to fewer conflicts with the other robots (``cat_a``/``cat_b``,
    shape (T + 1, M) or (0, 0)), then to later times.

    Returns
    -------
    path_a, path_b : ndarray of int64, shape (n,)
        Positions at times 0..n-1 (the last on both goals).
    status, expansions : int
    """
    V = len(move_ptr) - 1
    T = forbid_a.shape[0] - 1
    use_cat = cat_a.shape[0] == T + 1
    empty = np.zeros(0, dtype=np.int64)
    ff_a = goal_free_from(move_ptr, goal_a, forbid_a, req_a, after_a)
    ff_b = goal_free_from(move_ptr, goal_b, forbid_b, req_b, after_b)
    if ff_a < 0 or ff_b < 0 or h_a[start_a] < 0 or h_b[start_b] < 0:
        return empty, empty, NO_PATH, 0
    if T > 0 and ((req_a[0] >= 0 and req_a[0] != start_a) or (req_b[0] >= 0 and req_b[0] != start_b)):
        return empty, empty, NO_PATH, 0
    parent = {np.int64(0): np.int64(0)}
    when = {np.int64(0): np.int64(0)}
    parent.clear()
    when.clear()
    zero = np.int64(0)
    heap = [(zero, zero, zero, zero, zero, zero)]  # (f, conflicts, -time, cost, state, parent)
    heap.clear()
    for da in range(2 if (start_a == goal_a and ff_a == 0) else 1):
        for db in range(2 if (start_b == goal_b and ff_b == 0) else 1):
            s = (np.int64(start_a) * V + start_b) * 4 + da * 2 + db
            h = _pair_h(h_a, h_b, start_a, start_b, da, db, use_sum)
            heapq.heappush(heap, (np.int64(h), zero, zero, zero, s, np.int64(-1)))
    expansions = 0
    layer = np.int64(V) * V * 4
    while len(heap) > 0:
        f, c, neg_t, G, s, p = heapq.heappop(heap)
        if s in parent:
            continue
        parent[s] = p
        t = -neg_t
        when[s] = t
        flags = s % 4
        da, db = flags // 2, flags % 2
        rest = (s // 4) % (V * V)
        u, x = rest // V, rest % V
        if da == 1 and db == 1:
            pa = np.empty(t + 1, dtype=np.int64)
            pb = np.empty(t + 1, dtype=np.int64)
            k = s
            for i in range(t, -1, -1):
                r = (k // 4) % (V * V)
                pa[i] = r // V
                pb[i] = r % V
                k = parent[k]
            return pa, pb, FOUND, expansions
        expansions += 1
        if expansions > max_expansions:
            return empty, empty, LIMIT, expansions
        tau = min(t, T)
        tau2 = min(t + 1, T)
        need_a = req_a[t + 1] if t + 1 < T else -1
        need_b = req_b[t + 1] if t + 1 < T else -1
        G2 = G + ((2 - da - db) if use_sum else 1)
        hi_a = move_ptr[u] + 1 if da == 1 else move_ptr[u + 1]
        hi_b = move_ptr[x] + 1 if db == 1 else move_ptr[x + 1]
        for ma in range(move_ptr[u], hi_a):
            if forbid_a[tau, ma] != 0:
                continue
            v = move_dst[ma]
            if h_a[v] < 0 or (da == 0 and need_a >= 0 and v != need_a):
                continue
            for mb in range(move_ptr[x], hi_b):
                if forbid_b[tau, mb] != 0:
                    continue
                y = move_dst[mb]
                if h_b[y] < 0 or (db == 0 and need_b >= 0 and y != need_b):
                    continue
                if contains(conf_ids, conf_ptr[ma], conf_ptr[ma + 1], mb):
                    continue
                c2 = c + ((cat_a[tau, ma] + cat_b[tau, mb]) if use_cat else 0)
                can_a = da == 0 and v == goal_a and u != goal_a and t + 1 >= ff_a
                can_b = db == 0 and y == goal_b and x != goal_b and t + 1 >= ff_b
                for na in range(da, 2 if can_a else da + 1):
                    for nb in range(db, 2 if can_b else db + 1):
                        s2 = tau2 * layer + (np.int64(v) * V + y) * 4 + na * 2 + nb
                        if s2 in parent:
                            continue
                        h2 = _pair_h(h_a, h_b, v, y, na, nb, use_sum)
                        heapq.heappush(heap, (G2 + h2, c2, -(t + 1), G2, s2, s))
    return empty, empty, NO_PATH, expansions


@njit(cache=True)
def _pair_h(h_a, h_b, u, x, da, db, use_sum):
    ha = 0 if da == 1 else h_a[u]
    hb = 0 if db == 1 else h_b[x]
    return ha + hb if use_sum else max(ha, hb)
