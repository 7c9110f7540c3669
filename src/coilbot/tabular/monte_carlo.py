"""Monte Carlo prediction and control (the lecture's Monte Carlo chapter).

An episode is a list of steps ``(S_t, A_t, R_{t+1})``, t = 0..T-1, as the
lecture writes it; returns are computed looking back,
``G_t = R_{t+1} + γ G_{t+1}`` with ``G_T = 0``.

* :func:`episode_returns`, :func:`visit_returns`,
  :func:`mc_prediction_from_episodes`: prediction from episodes given as
  data (the lecture's worked lists ``g_s^j``).
* :func:`mc_prediction`: first- or every-visit prediction of a policy from
  generated episodes.
* :func:`mc_exploring_starts`, :func:`mc_on_policy`, :func:`mc_off_policy`:
  control with exploring starts, with an on-policy first-visit ε-soft
  (ε-greedy) policy, and off-policy with weighted importance sampling
  (Sutton & Barto §5.3, §5.4, §5.7).

As in :mod:`coilbot.tabular.td`, each learner has a readable reference loop
here and a compiled twin in :mod:`coilbot.tabular._kernels` drawing the same
random numbers, so both give the same tables bit for bit.  Sample averages
are kept incrementally, ``Q += (G - Q) / N``.  Episodes that hit the step
cap are used as they are (their returns are truncated): with a greedy
policy MC ES can otherwise loop forever.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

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
from coilbot.tabular.schedules import argmax_random, as_schedule, epsilon_greedy, epsilon_greedy_probs

# -- episodes as data -------------------------------------------------------------


def episode_returns(rewards: Sequence[float], gamma: float) -> np.ndarray:
    """Returns ``G_t`` (T,) of an episode with rewards ``R_1..R_T``, looking back from ``G_T = 0``."""
    G = np.zeros(len(rewards))
    g = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + gamma * g
        G[t] = g
    return G


def _check_episode(episode, j) -> list:
    steps = list(episode)
    for t, step in enumerate(steps):
        if not isinstance(step, (tuple, list)) or len(step) != 3:
            raise BadInput(f"episode {j} step {t} must be (state, action, reward), got {step!r}")
    return steps


def visit_returns(episode: Sequence[tuple], gamma: float, *, first_visit: bool) -> dict[Hashable, list[float]]:
    """The lecture's lists ``g_s^j``: returns of each visit to each state in one episode.

    Parameters
    ----------
    episode : sequence of (state, action, reward)
        Steps ``(S_t, A_t, R_{t+1})``.
    first_visit : bool
        Keep only the first visit to each state (else every visit).

    Returns
    -------
    dict
        ``{state: [G_t of its visits in time order]}``.
    """
    steps = _check_episode(episode, 0)
    G = episode_returns([float(r) for _, _, r in steps], gamma)
    out: dict = {}
    for t, (s, _, _) in enumerate(steps):
        if first_visit and s in out:
            continue
        out.setdefault(s, []).append(float(G[t]))
    return out


@dataclass(frozen=True)
class MCPrediction:
    """Monte Carlo prediction from data: ``V`` and the return lists ``g_s``."""

    V: dict
    returns: dict


def mc_prediction_from_episodes(episodes: Sequence[Sequence[tuple]], *, gamma: float,
                                first_visit: bool = True) -> MCPrediction:
    """``V(s)`` = average of the returns of the (first) visits to ``s`` over all episodes.

    ``episodes`` is a sequence of episodes, each a sequence of
    ``(S_t, A_t, R_{t+1})``.  States never visited are absent.
    """
    gamma = _checks.in_range(gamma, "discount gamma", 0.0, 1.0)
    lists: dict = {}
    for j, ep in enumerate(episodes):
        _check_episode(ep, j)
        for s, g in visit_returns(ep, gamma, first_visit=first_visit).items():
            lists.setdefault(s, []).extend(g)
    V = {s: sum(g) / len(g) for s, g in lists.items()}
    return MCPrediction(V, lists)


# -- the readable loops ----------------------------------------------------------------


def generate_episode(model, choose, rng: CounterStream, max_steps: int, s0=None, a0=None) -> list:
    """Run one episode; ``choose(s, t) -> a``.  Returns steps ``(s, a, r)``.

    ``s0``/``a0`` force the first state/action (exploring starts); else the
    model's start rule draws the state.
    """
    s = model.reset(rng.uniform()) if s0 is None else s0
    steps = []
    while len(steps) < max_steps:
        a = a0 if (a0 is not None and not steps) else choose(s, len(steps))
        s2, r, terminated, truncated = model.step(s, a, rng.uniform())
        steps.append((s, a, r))
        s = s2
        if terminated or truncated:
            break
    return steps


def mc_prediction_reference(model, pi: np.ndarray, V: np.ndarray, *, n_episodes, first_visit, gamma, max_steps, key):
    """Reference first/every-visit prediction on one seed; ``V`` (S,) updated in place."""
    S, A = pi.shape
    pi_cum = np.cumsum(pi, axis=1)
    rng = CounterStream(key)
    N = np.zeros(S, dtype=np.int64)
    returns, lengths = np.zeros(n_episodes), np.zeros(n_episodes, dtype=np.int64)

    def choose(s, t):
        return sample_index(pi_cum[s], 0, A, rng.uniform())

    for e in range(n_episodes):
        steps = generate_episode(model, choose, rng, max_steps)
        first = {}
        for t, (s, _, _) in enumerate(steps):
            first.setdefault(s, t)
        G = 0.0
        for t in range(len(steps) - 1, -1, -1):
            s, _, r = steps[t]
            G = gamma * G + r
            if first_visit and first[s] != t:
                continue
            N[s] += 1
            V[s] += (G - V[s]) / N[s]
        returns[e] = sum_rewards(steps)
        lengths[e] = len(steps)
    return returns, lengths


def sum_rewards(steps) -> float:
    """Undiscounted return of an episode, summed in time order."""
    g = 0.0
    for _, _, r in steps:
        g += r
    return g


def mc_control_reference(model, method: str, Q: np.ndarray, *, epsilon: np.ndarray, gamma, max_steps, key,
                         nonterminal: np.ndarray):
    """Reference Monte Carlo control on one seed; ``Q`` (S, A) updated in place.

    ``method`` is ``"mc-es"``, ``"mc-soft"`` or ``"mc-off-policy"``.
    """
    S, A = Q.shape
    E = len(epsilon)
    rng = CounterStream(key)
    N = np.zeros((S, A), dtype=np.int64)
    C = np.zeros((S, A))
    policy = np.zeros(S, dtype=np.int64)  # π(s) arbitrary at first: action 0
    returns, lengths = np.zeros(E), np.zeros(E, dtype=np.int64)
    for e in range(E):
        eps = float(epsilon[e])
        behaviour_p = []  # b(A_t | S_t), off-policy only

        def choose(s, t):
            if method == "mc-es":
                return int(policy[s])
            # choose() runs within this episode only: eps and behaviour_p are this episode's
            a = epsilon_greedy(Q[s], eps, rng.uniform(), rng.uniform())  # noqa: B023
            if method == "mc-off-policy":
                behaviour_p.append(epsilon_greedy_probs(Q[s], eps)[a])  # noqa: B023
            return a

        if method == "mc-es":  # every (s, a) may start an episode
            s0 = int(nonterminal[rng.below(len(nonterminal))])
            a0 = rng.below(A)
            steps = generate_episode(model, choose, rng, max_steps, s0=s0, a0=a0)
        else:
            steps = generate_episode(model, choose, rng, max_steps)
        first = {}
        for t, (s, a, _) in enumerate(steps):
            first.setdefault((s, a), t)
        G, W = 0.0, 1.0
        for t in range(len(steps) - 1, -1, -1):
            s, a, r = steps[t]
            G = gamma * G + r
            if method == "mc-off-policy":
                C[s, a] += W
                Q[s, a] += (W / C[s, a]) * (G - Q[s, a])
                policy[s] = int(np.argmax(Q[s]))
                if a != policy[s]:
                    break  # the greedy target policy would not have taken a
                W = W / behaviour_p[t]
                continue
            if first[(s, a)] != t:
                continue  # first visit only
            N[s, a] += 1
            Q[s, a] += (G - Q[s, a]) / N[s, a]
            if method == "mc-es":
                policy[s] = argmax_random(Q[s], rng.uniform())
        returns[e] = sum_rewards(steps)
        lengths[e] = len(steps)
    return returns, lengths


# -- public learners -------------------------------------------------------------------


def mc_prediction(problem, policy, *, episodes: int, first_visit: bool = True, gamma=None, start=None,
                  max_steps=DEFAULT_MAX_STEPS, seed=0, seeds=None, engine="auto"):
    """First- or every-visit Monte Carlo prediction of ``policy`` from generated episodes.

    Parameters
    ----------
    problem : TabularMDP, str or gymnasium.Env
        What to sample episodes from.
    policy : (S, A) probabilities, (S,) action indices, or dict
        The policy evaluated.
    episodes : int
        Number of episodes.
    first_visit : bool
        First-visit (default) or every-visit averaging.
    gamma, start, max_steps, seed, seeds, engine
        As for :func:`coilbot.tabular.td.sarsa`.

    Returns
    -------
    LearnResult (``V`` holds the estimate, ``Q`` is None), or a tuple for ``seeds``.
    """
    E, max_steps = check_run(episodes, max_steps)
    prob = resolve(problem, gamma=gamma, start=start)
    engine = check_engine(engine, prob)
    pi = prob.policy_matrix(policy)
    plain, keys = seed_keys(seed, seeds)
    S, A = prob.n_states, prob.n_actions
    algo = "mc-first-visit" if first_visit else "mc-every-visit"
    results = []
    if engine == "compiled":
        mdp = prob.mdp
        P = mdp.transitions
        V = np.zeros((len(keys), S))
        returns = np.zeros((len(keys), E))
        lengths = np.zeros((len(keys), E), dtype=np.int64)
        K.mc_prediction_many(keys, P.indptr, P.indices, mdp.cumprob, mdp.rewards, mdp.terminal, S, A,
                             np.cumsum(pi, axis=1), bool(first_visit), E, float(prob.gamma), max_steps,
                             prob.start_cum, V, returns, lengths)
        for k, sd in enumerate(plain):
            results.append(make_result(algo, None, V[k], returns[k], lengths[k], sd, prob))
    else:
        for k, sd in enumerate(plain):
            model = reference_world(prob, sd, keys[k])
            V = np.zeros(S)
            rets, lens = mc_prediction_reference(model, pi, V, n_episodes=E, first_visit=bool(first_visit),
                                                 gamma=prob.gamma, max_steps=max_steps, key=int(keys[k]))
            results.append(make_result(algo, None, V, rets, lens, sd, prob))
    return tuple(results) if seeds is not None else results[0]


_MC_METHODS = {"mc-es": K.MC_ES, "mc-soft": K.MC_SOFT, "mc-off-policy": K.MC_OFF_POLICY}


def _mc_control(algo, problem, *, episodes, epsilon, gamma, start, max_steps, seed, seeds, engine):
    E, max_steps = check_run(episodes, max_steps)
    prob = resolve(problem, gamma=gamma, start=start)
    engine = check_engine(engine, prob)
    eps_ep = as_schedule(epsilon, "epsilon", allow_step=False).per_episode(E)
    plain, keys = seed_keys(seed, seeds)
    S, A = prob.n_states, prob.n_actions
    nonterminal = np.flatnonzero(~prob.terminal).astype(np.int64)
    if algo == "mc-es" and prob.mdp is None:
        raise BadInput("exploring starts need to start in any state: give a TabularMDP or an env with a table P")
    if nonterminal.size == 0:
        raise BadInput("every state is terminal: there is nothing to learn")
    results = []
    if engine == "compiled":
        mdp = prob.mdp
        P = mdp.transitions
        Q = np.zeros((len(keys), S, A))
        returns = np.zeros((len(keys), E))
        lengths = np.zeros((len(keys), E), dtype=np.int64)
        K.mc_control_many(keys, P.indptr, P.indices, mdp.cumprob, mdp.rewards, mdp.terminal, S, A,
                          _MC_METHODS[algo], eps_ep, float(prob.gamma), max_steps, prob.start_cum, nonterminal, Q,
                          returns, lengths)
        for k, sd in enumerate(plain):
            results.append(make_result(algo, Q[k], None, returns[k], lengths[k], sd, prob))
    else:
        for k, sd in enumerate(plain):
            model = reference_world(prob, sd, keys[k])
            Q = np.zeros((S, A))
            rets, lens = mc_control_reference(model, algo, Q, epsilon=eps_ep, gamma=prob.gamma, max_steps=max_steps,
                                              key=int(keys[k]), nonterminal=nonterminal)
            results.append(make_result(algo, Q, None, rets, lens, sd, prob))
    return tuple(results) if seeds is not None else results[0]


def mc_exploring_starts(problem, *, episodes: int, gamma=None, max_steps=1_000, seed=0, seeds=None, engine="auto"):
    """Monte Carlo ES: every episode starts from a uniformly random non-terminal (s, a), then follows greedy π.

    Step cap default 1000: a greedy policy can cycle, and a capped episode's
    truncated returns steer π away from the cycle.  Other parameters as for
    :func:`mc_prediction`.
    """
    return _mc_control("mc-es", problem, episodes=episodes, epsilon=0.0, gamma=gamma, start=None,
                       max_steps=max_steps, seed=seed, seeds=seeds, engine=engine)


def mc_on_policy(problem, *, episodes: int, epsilon=0.1, gamma=None, start=None, max_steps=DEFAULT_MAX_STEPS, seed=0,
                 seeds=None, engine="auto"):
    """On-policy first-visit Monte Carlo control with the ε-greedy (ε-soft) policy of Q."""
    return _mc_control("mc-soft", problem, episodes=episodes, epsilon=epsilon, gamma=gamma, start=start,
                       max_steps=max_steps, seed=seed, seeds=seeds, engine=engine)


def mc_off_policy(problem, *, episodes: int, epsilon=0.5, gamma=None, start=None, max_steps=DEFAULT_MAX_STEPS, seed=0,
                  seeds=None, engine="auto"):
    """Off-policy Monte Carlo control with weighted importance sampling.

    Behaviour: ε-greedy in the current Q (soft, so it covers every action);
    target: greedy in Q (first action on ties).  Each episode's tail is used
    back to the last step where the behaviour left the target policy.
    """
    return _mc_control("mc-off-policy", problem, episodes=episodes, epsilon=epsilon, gamma=gamma, start=start,
                       max_steps=max_steps, seed=seed, seeds=seeds, engine=engine)
