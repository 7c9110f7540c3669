"""Temporal-difference learning: TD(0) prediction, SARSA, Q-learning, Expected SARSA, the paper's SARSA.

The update rules are small pure functions in rlax's style: ``q_tm1`` are the
action values (A,) of the state the step left, ``a_tm1`` the action taken
there, ``r_t`` the reward, ``discount_t`` the discount (0 on entering a
terminal state), ``q_t`` the action values of the state reached.  Each
returns the TD error δ; a learner then moves ``Q[s, a] += α δ``.

The learners run either the readable reference loop in this module
(``engine="reference"``, the one to read) or its compiled twin in
:mod:`coilbot.tabular._kernels` (the default).  Both draw the same random
numbers in the same order, so they return the same Q tables bit for bit.

Random draws, per episode: one for the start state; per action choice two
(explore or not, then which action / which of the tied greedy actions);
one per transition for the next state.  The paper's SARSA also draws one per
state each time it refreshes its behaviour table (greedy tie-breaks).
"""

from __future__ import annotations

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.mdp.model import sample_index
from coilbot.tabular import _kernels as K
from coilbot.tabular.common import (
    DEFAULT_MAX_STEPS,
    check_engine,
    check_run,
    make_result,
    reference_world,
    resolve,
    seed_keys,
)
from coilbot.tabular.rng import CounterStream
from coilbot.tabular.schedules import (
    MODE_EPISODE,
    MODE_INVERSE_STEP,
    MODE_INVERSE_VISITS,
    Schedule,
    argmax_random,
    as_schedule,
    epsilon_greedy,
    paper_alpha,
    paper_epsilon,
)

METHODS = {"sarsa": K.SARSA, "q-learning": K.Q_LEARNING, "expected-sarsa": K.EXPECTED_SARSA,
           "paper-sarsa": K.PAPER_SARSA}
#: What the paper SARSA's policy-update window W counts.
WINDOW_UNITS = ("episodes", "steps")


# -- update rules ---------------------------------------------------------------


def td0_error(v_tm1: float, r_t: float, discount_t: float, v_t: float) -> float:
    """TD(0) error ``r_t + discount_t * v_t - v_tm1``."""
    return r_t + discount_t * v_t - v_tm1


def sarsa_error(q_tm1: np.ndarray, a_tm1: int, r_t: float, discount_t: float, q_t: np.ndarray, a_t: int) -> float:
    """SARSA error ``r_t + discount_t * q_t[a_t] - q_tm1[a_tm1]`` (on-policy)."""
    return r_t + discount_t * q_t[a_t] - q_tm1[a_tm1]


def q_learning_error(q_tm1: np.ndarray, a_tm1: int, r_t: float, discount_t: float, q_t: np.ndarray) -> float:
    """Q-learning error ``r_t + discount_t * max_a q_t[a] - q_tm1[a_tm1]`` (off-policy)."""
    return r_t + discount_t * max(q_t) - q_tm1[a_tm1]


def expected_sarsa_error(q_tm1: np.ndarray, a_tm1: int, r_t: float, discount_t: float, q_t: np.ndarray,
                         epsilon_t: float) -> float:
    """Expected SARSA error under the ε-greedy policy of ``q_t``.

    ``E_π[q_t] = (1 - ε) max_a q_t[a] + ε mean_a q_t[a]``: the greedy mass
    goes to actions that all have the maximal value, however ties are split.
    """
    q_sum = 0.0
    for q in q_t:
        q_sum += q
    expected = (1.0 - epsilon_t) * max(q_t) + epsilon_t * (q_sum / len(q_t))
    return r_t + discount_t * expected - q_tm1[a_tm1]


# -- the readable loops --------------------------------------------------------------


def _step_size(alpha: Schedule, alpha_ep: np.ndarray, e: int, t: int, visits: np.ndarray, s: int, a) -> float:
    if alpha.mode == MODE_EPISODE:
        return float(alpha_ep[e])
    if alpha.mode == MODE_INVERSE_STEP:
        return 1.0 / max(t, 1)
    if a is None:
        visits[s] += 1
        return 1.0 / visits[s]
    visits[s, a] += 1
    return 1.0 / visits[s, a]


def td_control_reference(model, method: str, Q: np.ndarray, *, alpha: Schedule, epsilon: np.ndarray, gamma: float,
                         max_steps: int, window: int, key: int, snap_at=(), window_unit: str = "episodes") -> tuple:
    """The reference TD control loop on one seed; ``Q`` (S, A) is updated in place.

    Parameters
    ----------
    model : MDPModel or EnvModel
        ``reset(u) -> s`` and ``step(s, a, u) -> (s', r, terminated, truncated)``.
    method : str
        ``"sarsa"``, ``"q-learning"``, ``"expected-sarsa"`` or ``"paper-sarsa"``.
    epsilon : ndarray, shape (E,)
        ε of each episode.
    window, window_unit : int, {"episodes", "steps"}
        The paper SARSA's policy-update window W and what it counts (see
        :func:`paper_sarsa`).

    Returns
    -------
    returns (E,), lengths (E,), snapshots {episode count: Q copy}
    """
    S, A = Q.shape
    E = len(epsilon)
    alpha_ep = alpha.per_episode(E)
    rng = CounterStream(key)
    visits = np.zeros((S, A), dtype=np.int64)
    behaviour = np.zeros(S, dtype=np.int64)
    returns, lengths, snaps = np.zeros(E), np.zeros(E, dtype=np.int64), {}
    on_policy = method in ("sarsa", "paper-sarsa")
    in_steps = window_unit == "steps"
    since = window  # transitions since the last refresh: a window in steps refreshes at the first choice

    def refresh() -> None:
        for s in range(S):
            behaviour[s] = argmax_random(Q[s], rng.uniform())

    def act(s: int, eps: float) -> int:
        nonlocal since
        if method == "paper-sarsa":  # explore around the frozen greedy table
            if in_steps and since >= window:
                refresh()
                since = 0
            u_explore, u_pick = rng.uniform(), rng.uniform()
            return int(u_pick * A) if u_explore < eps else int(behaviour[s])
        return epsilon_greedy(Q[s], eps, rng.uniform(), rng.uniform())

    for e in range(E):
        eps = float(epsilon[e])
        if method == "paper-sarsa" and not in_steps and e % window == 0:
            refresh()
        s = model.reset(rng.uniform())
        a = act(s, eps) if on_policy else None
        G, t = 0.0, 0
        while t < max_steps:
            if not on_policy:
                a = act(s, eps)
            s2, r, terminated, truncated = model.step(s, a, rng.uniform())
            G += r
            since += 1
            step = _step_size(alpha, alpha_ep, e, t, visits, s, a)
            discount = 0.0 if terminated else gamma
            if on_policy:
                a2 = act(s2, eps) if not terminated else 0
                delta = sarsa_error(Q[s], a, r, discount, Q[s2], a2)
            elif method == "q-learning":
                delta = q_learning_error(Q[s], a, r, discount, Q[s2])
            else:
                delta = expected_sarsa_error(Q[s], a, r, discount, Q[s2], eps)
            Q[s, a] += step * delta
            t += 1
            s = s2
            if on_policy:
                a = a2
            if terminated or truncated:
                break
        returns[e], lengths[e] = G, t
        if e + 1 in snap_at:
            snaps[e + 1] = Q.copy()
    return returns, lengths, snaps


def td0_reference(model, pi: np.ndarray, V: np.ndarray, *, alpha: Schedule, n_episodes: int, gamma: float,
                  max_steps: int, key: int) -> tuple:
    """The reference TD(0) prediction loop on one seed; ``V`` (S,) is updated in place."""
    S, A = pi.shape
    pi_cum = np.cumsum(pi, axis=1)
    alpha_ep = alpha.per_episode(n_episodes)
    rng = CounterStream(key)
    visits = np.zeros(S, dtype=np.int64)
    returns, lengths = np.zeros(n_episodes), np.zeros(n_episodes, dtype=np.int64)
    for e in range(n_episodes):
        s = model.reset(rng.uniform())
        G, t = 0.0, 0
        while t < max_steps:
            a = sample_index(pi_cum[s], 0, A, rng.uniform())
            s2, r, terminated, truncated = model.step(s, a, rng.uniform())
            G += r
            step = _step_size(alpha, alpha_ep, e, t, visits, s, None)
            V[s] += step * td0_error(V[s], r, 0.0 if terminated else gamma, V[s2])
            t += 1
            s = s2
            if terminated or truncated:
                break
        returns[e], lengths[e] = G, t
    return returns, lengths


# -- public learners -------------------------------------------------------------------


def _q_init(q_init, S, A, terminal) -> np.ndarray:
    Q = np.array(np.broadcast_to(np.asarray(q_init, dtype=np.float64), (S, A)))
    if not np.all(np.isfinite(Q)):
        raise BadInput("q_init must be finite")
    Q[terminal] = 0.0  # terminal states have value 0 by definition
    return Q


def _td_control(algo, problem, *, episodes, alpha, epsilon, gamma, start, max_steps, q_init, seed, seeds, snapshots,
                engine, window=1, window_unit="episodes"):
    E, max_steps = check_run(episodes, max_steps)
    prob = resolve(problem, gamma=gamma, start=start)
    engine = check_engine(engine, prob)
    alpha = as_schedule(alpha, "alpha")
    eps_ep = as_schedule(epsilon, "epsilon", allow_step=False).per_episode(E)
    window = _checks.positive_int(window, "window")
    _checks.choice(window_unit, "window_unit", WINDOW_UNITS)
    plain, keys = seed_keys(seed, seeds)
    S, A = prob.n_states, prob.n_actions
    snap_at = np.array(sorted({m for m in (_checks.positive_int(m, "snapshot episode") for m in snapshots) if m <= E}),
                       dtype=np.int64)
    Q0 = _q_init(q_init, S, A, prob.terminal)
    results = []
    if engine == "compiled":
        mdp = prob.mdp
        P = mdp.transitions
        K_ = len(keys)
        Q = np.repeat(Q0[None], K_, axis=0)
        returns = np.zeros((K_, E))
        lengths = np.zeros((K_, E), dtype=np.int64)
        Q_snap = np.zeros((K_, len(snap_at), S, A))
        K.td_control_many(keys, P.indptr, P.indices, mdp.cumprob, mdp.rewards, mdp.terminal, S, A,
                          METHODS[algo], alpha.mode, alpha.per_episode(E), eps_ep, float(prob.gamma), max_steps,
                          window, window_unit == "steps", prob.start_cum, Q, returns, lengths, snap_at, Q_snap)
        for k, sd in enumerate(plain):
            snaps = {int(m): Q_snap[k, i] for i, m in enumerate(snap_at)}
            results.append(make_result(algo, Q[k], None, returns[k], lengths[k], sd, prob, snaps))
    else:
        for k, sd in enumerate(plain):
            model = reference_world(prob, sd, keys[k])
            Q = Q0.copy()
            rets, lens, snaps = td_control_reference(model, algo, Q, alpha=alpha, epsilon=eps_ep, gamma=prob.gamma,
                                                     max_steps=max_steps, window=window, key=int(keys[k]),
                                                     snap_at=set(int(m) for m in snap_at), window_unit=window_unit)
            results.append(make_result(algo, Q, None, rets, lens, sd, prob, snaps))
    return tuple(results) if seeds is not None else results[0]


_DOC_PARAMS = """
    Parameters
    ----------
    problem : TabularMDP, str or gymnasium.Env
        The MDP, or a Gymnasium id / env with discrete spaces.
    episodes : int
        Number of episodes E.
    alpha, epsilon : float or Schedule
        Step size and exploration rate (constants or schedules).
    gamma : float, optional
        Discount; default the MDP's (1.0 for a Gymnasium env).
    start : state label or (S,) distribution, optional
        Start rule (default: the env's initial distribution, else uniform
        over non-terminal states).
    max_steps : int
        Step cap per episode.
    q_init : float or ndarray (S, A)
        Initial action values (terminal states are kept at 0).
    seed : int or numpy.random.Generator
        Seed of a single run.
    seeds : sequence of int, optional
        Run these seeds side by side instead; returns a tuple of results.
    snapshots : sequence of int
        Keep Q after these episode counts (``result.snapshots``).
    engine : "auto", "compiled" or "reference"
        Compiled kernels (default for MDPs) or the readable loop.

    Returns
    -------
    LearnResult, or tuple of LearnResult when ``seeds`` is given.
"""


def sarsa(problem, *, episodes: int, alpha=0.5, epsilon=0.1, gamma=None, start=None, max_steps=DEFAULT_MAX_STEPS,
          q_init=0.0, seed=0, seeds=None, snapshots=(), engine="auto"):
    """SARSA: on-policy TD control with an ε-greedy policy of the current Q."""
    return _td_control("sarsa", problem, episodes=episodes, alpha=alpha, epsilon=epsilon, gamma=gamma, start=start,
                       max_steps=max_steps, q_init=q_init, seed=seed, seeds=seeds, snapshots=snapshots, engine=engine)


def q_learning(problem, *, episodes: int, alpha=0.5, epsilon=0.1, gamma=None, start=None, max_steps=DEFAULT_MAX_STEPS,
               q_init=0.0, seed=0, seeds=None, snapshots=(), engine="auto"):
    """Q-learning: off-policy TD control, bootstrapping on ``max_a Q(s', a)``."""
    return _td_control("q-learning", problem, episodes=episodes, alpha=alpha, epsilon=epsilon, gamma=gamma,
                       start=start, max_steps=max_steps, q_init=q_init, seed=seed, seeds=seeds, snapshots=snapshots,
                       engine=engine)


def expected_sarsa(problem, *, episodes: int, alpha=0.5, epsilon=0.1, gamma=None, start=None,
                   max_steps=DEFAULT_MAX_STEPS, q_init=0.0, seed=0, seeds=None, snapshots=(), engine="auto"):
    """Expected SARSA: bootstraps on the ε-greedy expectation of ``Q(s', ·)``."""
    return _td_control("expected-sarsa", problem, episodes=episodes, alpha=alpha, epsilon=epsilon, gamma=gamma,
                       start=start, max_steps=max_steps, q_init=q_init, seed=seed, seeds=seeds, snapshots=snapshots,
                       engine=engine)


def paper_sarsa(problem, *, episodes: int = 500, window: int = 5, window_unit: str = "episodes", alpha=None,
                epsilon=None, gamma=None, start=None, max_steps=DEFAULT_MAX_STEPS, q_init=0.0, seed=0, seeds=None,
                snapshots=(), engine="auto"):
    """The paper's SARSA (its section IV.C).

    Q is updated at every step as in SARSA, but the behaviour policy is a
    greedy table (ties broken at random) frozen for a window of W and
    refreshed from Q; actions are ε-greedy around that table.  The paper
    gives "policy update window = 5" without a unit, so both readings exist:

    * ``window_unit="episodes"``: refreshed at the start of episodes
      1, W+1, 2W+1, ...;
    * ``window_unit="steps"``: refreshed before the first action choice of
      the run and then before the first choice after each W transitions
      (counted over the whole run, across episode ends).  With W = 1 the
      table is refreshed before every choice, which is SARSA with ε-greedy
      exploration of the current Q (it draws its tie-breaks differently).

    Defaults: ε = exp(-3 e/E), α = exp(-4 e/E), W = 5 episodes.  Other
    parameters as for :func:`sarsa`.
    """
    alpha = paper_alpha() if alpha is None else alpha
    epsilon = paper_epsilon() if epsilon is None else epsilon
    return _td_control("paper-sarsa", problem, episodes=episodes, alpha=alpha, epsilon=epsilon, gamma=gamma,
                       start=start, max_steps=max_steps, q_init=q_init, seed=seed, seeds=seeds, snapshots=snapshots,
                       engine=engine, window=window, window_unit=window_unit)


for _f in (sarsa, q_learning, expected_sarsa):
    _f.__doc__ += _DOC_PARAMS


def td0_prediction(problem, policy, *, episodes: int, alpha=0.1, gamma=None, start=None, max_steps=DEFAULT_MAX_STEPS,
                   v_init=0.0, seed=0, seeds=None, engine="auto"):
    """TD(0) prediction of ``policy``: ``V(s) += α (r + γ V(s') - V(s))``.

    ``policy`` is an (S, A) probability array, an (S,) array of action
    indices, or ``{state: action | {action: probability}}``.  The result's
    ``V`` holds the estimate (``Q`` is None).  Other parameters as for
    :func:`sarsa`.
    """
    E, max_steps = check_run(episodes, max_steps)
    prob = resolve(problem, gamma=gamma, start=start)
    engine = check_engine(engine, prob)
    alpha = as_schedule(alpha, "alpha")
    pi = prob.policy_matrix(policy)
    plain, keys = seed_keys(seed, seeds)
    S, A = prob.n_states, prob.n_actions
    V0 = np.array(np.broadcast_to(np.asarray(v_init, dtype=np.float64), (S,)))
    V0[prob.terminal] = 0.0
    results = []
    if engine == "compiled":
        mdp = prob.mdp
        P = mdp.transitions
        V = np.repeat(V0[None], len(keys), axis=0)
        returns = np.zeros((len(keys), E))
        lengths = np.zeros((len(keys), E), dtype=np.int64)
        K.td0_many(keys, P.indptr, P.indices, mdp.cumprob, mdp.rewards, mdp.terminal, S, A, np.cumsum(pi, axis=1),
                   alpha.mode, alpha.per_episode(E), float(prob.gamma), max_steps, prob.start_cum, V, returns, lengths)
        for k, sd in enumerate(plain):
            results.append(make_result("td0", None, V[k], returns[k], lengths[k], sd, prob))
    else:
        for k, sd in enumerate(plain):
            model = reference_world(prob, sd, keys[k])
            V = V0.copy()
            rets, lens = td0_reference(model, pi, V, alpha=alpha, n_episodes=E, gamma=prob.gamma, max_steps=max_steps,
                                       key=int(keys[k]))
            results.append(make_result("td0", None, V, rets, lens, sd, prob))
    return tuple(results) if seeds is not None else results[0]


def replay(episodes, Q: np.ndarray, *, rule: str = "q-learning", alpha=None, gamma: float, epsilon: float = 0.0):
    """Apply TD control updates to transitions given as data (no sampling).

    The lecture's worked Q-learning example assumes the action sequence of
    each episode "as if observed"; this replays such episodes.

    Parameters
    ----------
    episodes : sequence of sequences of (s, a, r, s_next, terminated)
        State and action indices, reward, next-state index, end flag.
    Q : ndarray, shape (S, A)
        Updated in place (and returned).
    rule : {"q-learning", "sarsa", "expected-sarsa"}
        Update rule; SARSA bootstraps on the next transition's action.
    alpha : float or Schedule
        Step size; default the lecture's ``1/k`` by step index
        (:func:`~coilbot.tabular.schedules.inverse_step`).
    gamma : float
        Discount.
    epsilon : float
        ε of the policy Expected SARSA averages over.

    Returns
    -------
    Q, visits : ndarray (S, A), ndarray of int (S, A)
        The updated values and the cumulative visit counts N(s, a).
    """
    from coilbot.tabular.schedules import inverse_step

    _checks.choice(rule, "rule", ("q-learning", "sarsa", "expected-sarsa"))
    alpha = as_schedule(inverse_step() if alpha is None else alpha, "alpha")
    episodes = [list(ep) for ep in episodes]
    alpha_ep = alpha.per_episode(max(len(episodes), 1))
    visits = np.zeros(Q.shape, dtype=np.int64)
    for e, ep in enumerate(episodes):
        for t, step in enumerate(ep):
            if len(step) != 5:
                raise BadInput(f"episode {e} step {t} must be (s, a, r, s_next, terminated), got {step!r}")
            s, a, r, s2, done = step
            step_size = _step_size(alpha, alpha_ep, e, t, visits, s, a)
            if alpha.mode != MODE_INVERSE_VISITS:  # counted there already
                visits[s, a] += 1
            discount = 0.0 if done else gamma
            if rule == "q-learning":
                delta = q_learning_error(Q[s], a, r, discount, Q[s2])
            elif rule == "expected-sarsa":
                delta = expected_sarsa_error(Q[s], a, r, discount, Q[s2], epsilon)
            else:
                a2 = ep[t + 1][1] if t + 1 < len(ep) else 0
                delta = sarsa_error(Q[s], a, r, discount, Q[s2], a2)
            Q[s, a] += step_size * delta
    return Q, visits
