"""TabularMDP: the one representation every solver and learner takes.

Transitions are stored as one CSR matrix with a row per state-action pair,
row ``s * A + a`` holding the distribution over next states ``s'``.  The
reward of each stored transition, ``r(s, a, s')``, sits in an array aligned
with the matrix's data.  This layout serves everything:

* per-action matrices ``P[a]`` (S×S) are strided row views of it;
* a Bellman backup of all state-action pairs is one sparse mat-vec;
* a learner samples ``s'`` straight from the row's slice of the arrays.

Terminal states have value 0.  Their rows are ignored by solvers and, when
the caller gives none, filled with a reward-free self-loop.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from coilbot import _checks, limits
from coilbot.errors import BadInput

#: Rows of P must sum to 1 within this tolerance.
ROW_SUM_TOL = 1e-9


def label_text(label) -> str:
    """The text form of a label: a string as it is, an integer in decimal (its JSON form).

    Results written as JSON key states and actions by this text, so two labels with the
    same text (``1`` and ``"1"``) are refused by :func:`label_table`.
    """
    return label if isinstance(label, str) else str(int(label))


def label_table(labels: Sequence[Hashable], what: str) -> dict:
    """``{label: position}`` of state or action labels, each a string or an integer, no two with the same text.

    The text (:func:`label_text`) is what JSON output keys a label by, so ``1`` and ``"1"``
    in one list would collapse into one key: they are refused like a label given twice.
    """
    table: dict = {}
    texts: dict[str, int] = {}
    for k, lab in enumerate(labels):
        if not (isinstance(lab, str) or _checks.is_integer(lab)):
            _checks.fail(f"{what} label at position {k}", "a string or an integer", lab)
        text = label_text(lab)
        if text in texts:
            first = labels[texts[text]]
            if lab in table:
                raise BadInput(f"duplicate {what} label {lab!r} at positions {texts[text]} and {k}")
            raise BadInput(f"{what} labels {first!r} (position {texts[text]}) and {lab!r} (position {k}) have the same "
                           f"text {text!r}, so results keyed by label would merge them; rename one")
        table[lab] = k
        texts[text] = k
    return table


def _check_labels(labels: Sequence[Hashable], what: str, n: int) -> tuple:
    labels = tuple(labels)
    if len(labels) != n:
        raise BadInput(f"expected {n} {what} labels, got {len(labels)}")
    label_table(labels, what)
    return tuple(int(x) if isinstance(x, np.integer) else x for x in labels)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class TabularMDP:
    """A finite MDP with sparse transitions and rewards on transitions.

    Build one with :meth:`from_transitions`, :meth:`from_dense`,
    :meth:`from_gymnasium` or the readers in :mod:`coilbot.mdp.io`; the
    direct constructor takes the internal arrays and validates them.

    Parameters
    ----------
    transitions : scipy.sparse.csr_array, shape (S * A, S)
        Row ``s * A + a`` is the distribution of ``s'`` after action ``a``
        in state ``s``.  Canonical form (sorted, no duplicates) is enforced;
        the stored copy has int32 indices unless the size needs int64.
    rewards : ndarray, shape (nnz,)
        ``r(s, a, s')`` for every stored entry of ``transitions``, aligned
        with ``transitions.data``.
    terminal : ndarray of bool, shape (S,)
        Terminal (absorbing, value 0) states.
    gamma : float
        Discount factor in [0, 1].
    states, actions : tuple of str or int
        Labels, echoed back in results.
    name : str
        Free-form name.
    """

    transitions: sp.csr_array
    rewards: np.ndarray
    terminal: np.ndarray
    gamma: float
    states: tuple = field(default=())
    actions: tuple = field(default=())
    name: str = "mdp"

    def __post_init__(self) -> None:
        P = self.transitions
        if not sp.issparse(P) or P.format != "csr":
            raise BadInput("transitions must be a scipy.sparse CSR matrix with one row per (state, action)")
        n_sa, S = P.shape
        terminal = np.asarray(self.terminal, dtype=bool).reshape(-1)
        if terminal.shape != (S,):
            raise BadInput(f"terminal mask must have one entry per state ({S}), got {terminal.shape[0]}")
        states = self.states or tuple(range(S))
        states = _check_labels(states, "state", S)
        A = n_sa // S if S else 0
        actions = self.actions or tuple(range(A))
        A = len(actions)
        if A == 0 or S == 0 or n_sa != S * A:
            raise BadInput(f"transitions must have shape (S*A, S) with S, A >= 1, got {P.shape} with {A} actions")
        actions = _check_labels(actions, "action", A)
        gamma = _checks.in_range(self.gamma, "discount gamma", 0.0, 1.0)

        rewards = np.asarray(self.rewards, dtype=np.float64).reshape(-1)
        if rewards.shape != P.data.shape:
            raise BadInput(f"rewards must align with the {P.nnz} stored transitions, got {rewards.shape[0]}")
        if not P.has_canonical_format:
            raise BadInput("transitions must be in canonical CSR form (sorted indices, no duplicates)")
        P = _compact(P)
        if not np.all(np.isfinite(P.data)) or not np.all(np.isfinite(rewards)):
            raise BadInput("probabilities and rewards must be finite numbers")
        bad = np.flatnonzero(P.data < 0)
        if bad.size:
            row = int(np.searchsorted(P.indptr, bad[0], side="right") - 1)
            s, a = divmod(row, A)
            raise BadInput(
                f"negative probability {P.data[bad[0]]:g} for state {states[s]!r}, action {actions[a]!r} "
                f"-> {states[P.indices[bad[0]]]!r}"
            )
        sums = _row_sums(P, P.data)
        off = np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOL)
        # Terminal rows are never used; fill missing ones with self-loops.
        term_rows = np.repeat(terminal, A)
        empty_term = np.flatnonzero(term_rows & (np.diff(P.indptr) == 0))
        off = np.setdiff1d(off, empty_term)
        if off.size:
            s, a = divmod(int(off[0]), A)
            raise BadInput(
                f"probabilities for state {states[s]!r}, action {actions[a]!r} sum to {sums[off[0]]:.12g}, "
                f"expected 1 (within {ROW_SUM_TOL:g}); {off.size} state-action pair(s) are off"
            )
        if empty_term.size:
            P, rewards = _add_self_loops(P, rewards, empty_term, A)
            P = _compact(P)
        _frozen(P.data), _frozen(P.indices), _frozen(P.indptr), _frozen(rewards)
        object.__setattr__(self, "transitions", P)
        object.__setattr__(self, "rewards", rewards)
        object.__setattr__(self, "terminal", _frozen(terminal.copy()))
        object.__setattr__(self, "gamma", gamma)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "actions", actions)

    # -- sizes and derived quantities ----------------------------------------

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return self.transitions.shape[1]

    @property
    def n_actions(self) -> int:
        """Number of actions A."""
        return len(self.actions)

    @cached_property
    def R(self) -> np.ndarray:
        """Expected reward ``R(s, a) = Σ_s' P(s'|s,a) r(s,a,s')``, shape (S, A)."""
        P = self.transitions
        out = _row_sums(P, P.data * self.rewards).reshape(self.n_states, self.n_actions)
        out[self.terminal] = 0.0
        return _frozen(out)

    @cached_property
    def P(self) -> tuple[sp.csr_array, ...]:
        """Per-action transition matrices ``P[a]``, each S×S CSR."""
        A = self.n_actions
        return tuple(self.transitions[a::A] for a in range(A))

    def dense_P(self) -> np.ndarray:
        """Transition probabilities as a dense array, shape (A, S, S)."""
        return np.stack([Pa.toarray() for Pa in self.P])

    def dense_rewards(self) -> np.ndarray:
        """Transition rewards ``r(s, a, s')`` as a dense array, shape (A, S, S).

        Entries with zero probability are 0.
        """
        S, A = self.n_states, self.n_actions
        out = np.zeros((A, S, S))
        s, a = np.divmod(_entry_rows(self.transitions), A)
        out[a, s, self.transitions.indices] = self.rewards
        return out

    def successors(self, s: int, a: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Next states, probabilities and rewards of ``(s, a)``: three (k,) arrays."""
        row = s * self.n_actions + a
        lo, hi = self.transitions.indptr[row], self.transitions.indptr[row + 1]
        return self.transitions.indices[lo:hi], self.transitions.data[lo:hi], self.rewards[lo:hi]

    # -- sampling ----------------------------------------------------------------

    @cached_property
    def cumprob(self) -> np.ndarray:
        """Cumulative probability within each row of ``transitions``, shape (nnz,), read-only.

        Aligned with ``transitions.data``: entry ``j`` of row ``s * A + a`` is
        ``P(s_0|s,a) + ... + P(s_j|s,a)``, summed left to right as
        ``np.cumsum`` sums a row, so every sampler (the reference loops, the
        compiled kernels, the environments) sees the same numbers.
        """
        P = self.transitions
        out = np.array(P.data, dtype=np.float64)
        pos = np.arange(P.nnz) - np.repeat(P.indptr[:-1], np.diff(P.indptr))  # position within the row
        # Position by position, each entry adds its row's running sum so far:
        # the same additions in the same order as a per-row cumsum.
        for k in range(1, int(pos.max(initial=0)) + 1):
            at = np.flatnonzero(pos == k)
            out[at] = out[at - 1] + out[at]
        return _frozen(out)

    def sample(self, s: int, a: int, u: float) -> tuple[int, float]:
        """Next state and reward of ``(s, a)`` for one uniform draw ``u`` in [0, 1)."""
        row = s * self.n_actions + a
        indptr = self.transitions.indptr
        j = sample_index(self.cumprob, indptr[row], indptr[row + 1], u)
        return int(self.transitions.indices[j]), float(self.rewards[j])

    def state_index(self, label) -> int:
        """Index of a state label (str labels also match int labels by text)."""
        return _index_of(self._state_lookup, label, "state")

    def action_index(self, label) -> int:
        """Index of an action label."""
        return _index_of(self._action_lookup, label, "action")

    @cached_property
    def _state_lookup(self) -> dict:
        return _lookup(self.states)

    @cached_property
    def _action_lookup(self) -> dict:
        return _lookup(self.actions)

    def with_gamma(self, gamma: float) -> "TabularMDP":
        """The same MDP with another discount factor."""
        return TabularMDP(self.transitions, self.rewards, self.terminal, gamma, self.states, self.actions, self.name)

    def without_action(self, label) -> "TabularMDP":
        """The same MDP without action ``label``: its rows removed, later actions renumbered down by one."""
        A, k = self.n_actions, self.action_index(label)
        if A == 1:
            raise BadInput(f"cannot remove action {label!r}: it is the MDP's only action")
        T = self.transitions
        s, a = np.divmod(_entry_rows(T), A)
        keep = a != k
        return TabularMDP.from_transitions(
            self.n_states, A - 1, s[keep], a[keep] - (a[keep] > k), T.indices[keep], T.data[keep],
            self.rewards[keep], gamma=self.gamma, terminal=self.terminal, states=self.states,
            actions=[x for i, x in enumerate(self.actions) if i != k], name=f"{self.name} without {label}",
        )

    # -- constructors ----------------------------------------------------------

    @classmethod
    def from_transitions(
        cls,
        n_states: int,
        n_actions: int,
        s,
        a,
        s_next,
        p,
        r,
        *,
        gamma: float,
        terminal=None,
        states: Sequence | None = None,
        actions: Sequence | None = None,
        name: str = "mdp",
    ) -> "TabularMDP":
        """Build from a list of transitions ``(s, a, s', p, r)`` given as arrays.

        Parameters
        ----------
        n_states, n_actions : int
            S and A.
        s, a, s_next : array_like of int, shape (n,)
            Indices of state, action and next state of each transition.
        p, r : array_like of float, shape (n,)
            Probability and reward of each transition.  Repeated
            ``(s, a, s')`` triples are an error.
        gamma : float
            Discount factor.
        terminal : array_like, optional
            Boolean mask (S,) or list of terminal state indices.
        """
        S = _checks.integer(n_states, "number of states", minimum=1, fix="an MDP needs at least one state")
        A = _checks.integer(n_actions, "number of actions", minimum=1, fix="an MDP needs at least one action")
        limits.STATE_ACTIONS.check(S * A, f"states x actions ({S:,} x {A:,})")
        s, a, s_next = (np.asarray(x, dtype=np.int64).reshape(-1) for x in (s, a, s_next))
        p = np.asarray(p, dtype=np.float64).reshape(-1)
        r = np.asarray(r, dtype=np.float64).reshape(-1)
        if not (len(s) == len(a) == len(s_next) == len(p) == len(r)):
            raise BadInput("transition arrays s, a, s_next, p, r must have equal lengths")
        for arr, hi, what in ((s, S, "state"), (a, A, "action"), (s_next, S, "next-state")):
            bad = np.flatnonzero((arr < 0) | (arr >= hi))
            if bad.size:
                raise BadInput(f"{what} index {arr[bad[0]]} of transition {bad[0]} is outside 0..{hi - 1}")
        row = s * A + a
        order = np.lexsort((s_next, row))
        row, s_next, p, r = row[order], s_next[order], p[order], r[order]
        dup = np.flatnonzero((np.diff(row) == 0) & (np.diff(s_next) == 0))
        if dup.size:
            k = dup[0]
            si, ai = divmod(int(row[k]), A)
            lab_s = states[si] if states else si
            lab_a = actions[ai] if actions else ai
            lab_n = states[s_next[k]] if states else int(s_next[k])
            raise BadInput(f"transition ({lab_s!r}, {lab_a!r}, {lab_n!r}) is given more than once; give each once")
        indptr = np.zeros(S * A + 1, dtype=np.int64)
        np.cumsum(np.bincount(row, minlength=S * A), out=indptr[1:])
        P = sp.csr_array((p, s_next, indptr), shape=(S * A, S))
        return cls(P, r, _terminal_mask(terminal, S), gamma, tuple(states or ()), tuple(actions or ()), name)

    @classmethod
    def from_dense(
        cls,
        P,
        R,
        *,
        gamma: float,
        terminal=None,
        states: Sequence | None = None,
        actions: Sequence | None = None,
        name: str = "mdp",
    ) -> "TabularMDP":
        """Build from dense arrays, MDPtoolbox style.

        Parameters
        ----------
        P : array_like, shape (A, S, S)
            ``P[a, s, s']``.
        R : array_like, shape (A, S, S) or (S, A)
            Transition rewards ``r(s, a, s')`` as ``R[a, s, s']``, or
            expected rewards ``R[s, a]`` (then ``r(s, a, s') = R[s, a]``).
        """
        P = np.asarray(P, dtype=np.float64)
        if P.ndim != 3 or P.shape[1] != P.shape[2]:
            raise BadInput(f"dense P must have shape (A, S, S), got {P.shape}")
        A, S, _ = P.shape
        R = np.asarray(R, dtype=np.float64)
        if R.shape == (A, S, S):
            R3 = R
        elif R.shape == (S, A):
            R3 = np.broadcast_to(R.T[:, :, None], (A, S, S))
        else:
            raise BadInput(f"dense R must have shape (A, S, S) = {(A, S, S)} or (S, A) = {(S, A)}, got {R.shape}")
        a, s, s_next = np.nonzero(P)
        return cls.from_transitions(
            S, A, s, a, s_next, P[a, s, s_next], R3[a, s, s_next],
            gamma=gamma, terminal=terminal, states=states, actions=actions, name=name,
        )

    @classmethod
    def from_gymnasium(cls, P: dict, *, gamma: float, name: str = "gymnasium") -> "TabularMDP":
        """Build from Gymnasium toy-text's ``env.unwrapped.P``.

        ``P[s][a]`` is a list of ``(probability, s_next, reward, terminated)``.
        A transition with ``terminated=True`` enters a state that is marked
        terminal (Gymnasium ends the episode there).
        """
        if not isinstance(P, dict) or not P:
            raise BadInput("expected Gymnasium's env.unwrapped.P: a dict "
                           "{state: {action: [(p, s_next, r, done), ...]}}")
        S = len(P)
        if sorted(P) != list(range(S)):
            raise BadInput(f"Gymnasium P must have states 0..{S - 1} as keys")
        A = len(P[0])
        rows: dict[tuple[int, int, int], list[float]] = {}
        terminal = np.zeros(S, dtype=bool)
        for s in range(S):
            if sorted(P[s]) != list(range(A)):
                raise BadInput(f"Gymnasium P[{s}] must have actions 0..{A - 1} as keys")
            for a in range(A):
                for item in P[s][a]:
                    if len(item) != 4:
                        raise BadInput(f"Gymnasium P[{s}][{a}] entries must be (p, s_next, reward, terminated), got "
                                       f"{item!r}")
                    p, s2, r, done = item
                    key = (s, a, int(s2))
                    if key in rows:  # toy-text may list a next state twice
                        q, rr = rows[key]
                        rows[key] = [q + p, (q * rr + p * r) / (q + p) if q + p > 0 else rr]
                    else:
                        rows[key] = [float(p), float(r)]
                    if done:
                        terminal[int(s2)] = True
        keys = np.array(list(rows), dtype=np.int64).reshape(-1, 3)
        vals = np.array(list(rows.values()), dtype=np.float64).reshape(-1, 2)
        keep = vals[:, 0] > 0
        return cls.from_transitions(
            S, A, keys[keep, 0], keys[keep, 1], keys[keep, 2], vals[keep, 0], vals[keep, 1],
            gamma=gamma, terminal=terminal, name=name,
        )

    def to_gymnasium(self) -> dict:
        """Gymnasium toy-text ``P``: ``{s: {a: [(p, s_next, r, terminated)]}}``.

        Transitions out of terminal states are self-loops with reward 0, as in
        toy-text.
        """
        out: dict = {}
        for s in range(self.n_states):
            out[s] = {}
            for a in range(self.n_actions):
                if self.terminal[s]:
                    out[s][a] = [(1.0, s, 0.0, True)]
                    continue
                nxt, p, r = self.successors(s, a)
                out[s][a] = [(float(pp), int(n), float(rr), bool(self.terminal[n])) for n, pp, rr in zip(nxt, p, r)]
        return out


def _compact(P: sp.csr_array) -> sp.csr_array:
    """Own copy of ``P`` with float64 data and the narrowest index type that fits.

    int32 indices (scipy's own default) cut the bytes a Bellman sweep reads
    by a quarter; int64 only when the matrix is too large for them.
    """
    small = max(P.nnz, P.shape[0] + 1, P.shape[1]) < np.iinfo(np.int32).max
    itype = np.int32 if small else np.int64
    return sp.csr_array(
        (np.array(P.data, np.float64), np.array(P.indices, itype), np.array(P.indptr, itype)), shape=P.shape
    )


def sample_index(cum: np.ndarray, lo: int, hi: int, u: float) -> int:
    """The entry a uniform draw ``u`` picks from the cumulative probabilities ``cum[lo:hi]``.

    The first ``j`` in ``lo..hi-1`` with ``u < cum[j]``, or ``hi - 1`` when
    rounding leaves ``u`` at or above the row's last sum.  Every Python-side
    sampler uses this (rows of :attr:`TabularMDP.cumprob`, start
    distributions, policy rows); the compiled kernels inline the same loop.
    """
    j = lo
    while j < hi - 1 and u >= cum[j]:
        j += 1
    return j


def _entry_rows(P: sp.csr_array) -> np.ndarray:
    """Row index of every stored entry of ``P``, shape (nnz,)."""
    return np.repeat(np.arange(P.shape[0]), np.diff(P.indptr))


def _row_sums(P: sp.csr_array, values: np.ndarray) -> np.ndarray:
    """Sum of ``values`` (aligned with ``P.data``) over each row of ``P``."""
    return np.bincount(_entry_rows(P), weights=values, minlength=P.shape[0])


def _terminal_mask(terminal, S: int) -> np.ndarray:
    if terminal is None:
        return np.zeros(S, dtype=bool)
    t = np.asarray(terminal)
    if t.dtype == bool:
        if t.shape != (S,):
            raise BadInput(f"terminal mask must have {S} entries, got {t.shape}")
        return t
    idx = t.astype(np.int64).reshape(-1)
    bad = idx[(idx < 0) | (idx >= S)]
    if bad.size:
        raise BadInput(f"terminal state index {bad[0]} is outside 0..{S - 1}")
    mask = np.zeros(S, dtype=bool)
    mask[idx] = True
    return mask


def _add_self_loops(P: sp.csr_array, rewards: np.ndarray, rows: np.ndarray, A: int):
    coo = P.tocoo()
    s_loop = rows // A
    r_all = np.concatenate([coo.row, rows])
    c_all = np.concatenate([coo.col, s_loop])
    d_all = np.concatenate([coo.data, np.ones(len(rows))])
    w_all = np.concatenate([rewards, np.zeros(len(rows))])
    order = np.lexsort((c_all, r_all))
    r_all, c_all, d_all, w_all = r_all[order], c_all[order], d_all[order], w_all[order]
    indptr = np.zeros(P.shape[0] + 1, dtype=np.int64)
    np.cumsum(np.bincount(r_all, minlength=P.shape[0]), out=indptr[1:])
    return sp.csr_array((d_all, c_all.astype(np.int64), indptr), shape=P.shape), w_all


def _lookup(labels: tuple) -> dict:
    table = {lab: k for k, lab in enumerate(labels)}
    for k, lab in enumerate(labels):
        table.setdefault(str(lab), k)
    return table


def _index_of(table: dict, label, what: str) -> int:
    if isinstance(label, np.integer):
        label = int(label)
    if not (isinstance(label, str) or _checks.is_integer(label)):
        raise BadInput(f"a {what} label is a string or an integer, got {type(label).__name__} {label!r:.60}")
    k = table.get(label)
    if k is None and not isinstance(label, str):
        k = table.get(str(label))
    if k is None:
        some = ", ".join(repr(x) for x in list(table)[:6])
        raise BadInput(f"unknown {what} label {label!r}; known labels include {some}")
    return k
