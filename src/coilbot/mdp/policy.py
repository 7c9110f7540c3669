"""Policies of a TabularMDP: coercion to one form, greedy actions, the greedy path.

Every solver and learner takes a policy in one of the forms
:func:`as_policy_matrix` accepts and works on the (S, A) probability matrix
it returns.  Greedy policies come from :func:`greedy_from_q`, whose tie rule
is an explicit argument: planners compare action values with a tolerance
(values computed two ways that agree to rounding are a tie), learners take
the exact first maximum of their learned table.
"""

from __future__ import annotations

import numpy as np

from coilbot.errors import BadInput
from coilbot.mdp.model import ROW_SUM_TOL, TabularMDP

#: Two action values closer than this (relative to their size) are a tie for the planners.
TIE_TOL = 1e-9


def greedy_from_q(Q: np.ndarray, terminal: np.ndarray | None = None, *, tol: float = TIE_TOL):
    """Greedy policy of an action-value table and the mask of tied best actions.

    Parameters
    ----------
    Q : ndarray, shape (S, A)
        Action values.
    terminal : ndarray of bool, shape (S,), optional
        Terminal states: action 0 and no ties there.
    tol : float
        Relative tie tolerance: ``Q[s, a]`` ties the best value ``b`` when
        ``Q[s, a] >= b - tol * max(1, |b|)``.  The planners use
        :data:`TIE_TOL`; ``tol=0`` takes exact maxima only (the learners,
        whose greedy action is ``np.argmax`` of the learned row).

    Returns
    -------
    policy : ndarray of int, shape (S,)
        The first tied action in label order per state.
    ties : ndarray of bool, shape (S, A)
        Every action tying the best one (all False at terminal states).
    """
    best = Q.max(axis=1, keepdims=True)
    ties = Q >= best - tol * np.maximum(1.0, np.abs(best))
    if terminal is not None:
        ties[terminal] = False
    policy = np.argmax(ties, axis=1)
    if terminal is not None:
        policy[terminal] = 0
    return policy, ties


def as_policy_matrix(policy, mdp: TabularMDP | tuple[int, int]) -> np.ndarray:
    """A policy as an (S, A) matrix of action probabilities (a new float array).

    Parameters
    ----------
    policy : array_like or dict
        Action indices, shape (S,) (integers, or floats with integer
        values); probabilities, shape (S, A); or, with an MDP, a dict
        ``{state label: action label | {action label: probability}}``
        in which a state left out takes action 0.
    mdp : TabularMDP or (int, int)
        The MDP (labels for a dict, and its terminal rows, which are never
        used, need not sum to 1), or only the shape ``(S, A)`` of an
        environment without a model (then every row must sum to 1).

    Raises
    ------
    BadInput
        On a wrong shape, an action index out of range, or a row of
        probabilities that is negative, not finite or does not sum to 1
        (within :data:`~coilbot.mdp.model.ROW_SUM_TOL`).
    """
    model = mdp if isinstance(mdp, TabularMDP) else None
    S, A = (model.n_states, model.n_actions) if model is not None else (int(mdp[0]), int(mdp[1]))
    if isinstance(policy, dict):
        if model is None:
            raise BadInput("a policy given as a dict needs an MDP with labels; give action indices (S,) instead")
        policy = _dict_policy(policy, model)
    pol = np.asarray(policy)
    if pol.shape == (S,):
        return _one_hot(pol, S, A)
    if pol.shape != (S, A) or pol.dtype.kind not in "iuf":
        raise BadInput(
            f"policy must be {S} action indices (S,), ({S}, {A}) probabilities (S, A) or a dict, got shape {pol.shape}"
        )
    pi = pol.astype(np.float64)
    if not np.all(np.isfinite(pi)) or np.any(pi < 0):
        raise BadInput("policy probabilities must be finite and non-negative")
    sums = pi.sum(axis=1)
    live = ~model.terminal if model is not None else np.ones(S, dtype=bool)
    bad = np.flatnonzero((np.abs(sums - 1.0) > ROW_SUM_TOL) & live)
    if bad.size:
        label = model.states[bad[0]] if model is not None else int(bad[0])
        raise BadInput(f"policy probabilities at state {label!r} sum to {sums[bad[0]]:.12g}, expected 1")
    return pi


def _one_hot(pol: np.ndarray, S: int, A: int) -> np.ndarray:
    if pol.dtype.kind not in "iuf":
        raise BadInput(f"a deterministic policy must give an action index in 0..{A - 1} per state, got dtype "
                       f"{pol.dtype}")
    idx = pol.astype(np.int64)
    if np.any(idx != pol) or np.any((idx < 0) | (idx >= A)):
        raise BadInput(f"a deterministic policy must give an action index in 0..{A - 1} per state")
    pi = np.zeros((S, A))
    pi[np.arange(S), idx] = 1.0
    return pi


def _dict_policy(policy: dict, mdp: TabularMDP) -> np.ndarray:
    pi = np.zeros((mdp.n_states, mdp.n_actions))
    pi[:, 0] = 1.0
    for label, act in policy.items():
        s = mdp.state_index(label)
        pi[s] = 0.0
        if isinstance(act, dict):
            for a_label, p in act.items():
                pi[s, mdp.action_index(a_label)] = float(p)
        else:
            pi[s, mdp.action_index(act)] = 1.0
    return pi


def greedy_path(mdp: TabularMDP, policy: np.ndarray, start: int, cap: int = 200) -> tuple[list[int], bool]:
    """Follow ``policy`` (S,) from state index ``start`` along each action's most likely successor.

    Ties between equally likely successors go to the lowest state index.

    Returns
    -------
    path : list of int
        The visited state indices, ``start`` first; it ends at a terminal
        state, at the first state visited twice, or after ``cap`` moves.
    reached : bool
        Whether the path ends at a terminal state.
    """
    s = int(start)
    path, seen = [s], {s}
    while not mdp.terminal[s] and len(path) <= cap:
        nxt, p, _ = mdp.successors(s, int(policy[s]))
        s = int(nxt[np.argmax(p)])
        path.append(s)
        if s in seen and not mdp.terminal[s]:
            return path, False
        seen.add(s)
    return path, bool(mdp.terminal[s])
