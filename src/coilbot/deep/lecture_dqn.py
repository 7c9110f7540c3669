"""The lecture's DQN: Q-learning with the Q-table replaced by an MLP (NumPy only).

Lecture, last chapter ("Approximating Q-table"):

* at ``s_i`` take action ``a_j``, observe ``s'`` and reward ``r``;
* generate the network output ``y_nn = g(s_i, W)``;
* compute ``Q_hat(s_i, a_j) = r + gamma max_a' Q(s', a')`` (``= r`` when
  ``s'`` is terminal; ``Q(s', ·)`` is the same network's output);
* replace the ``j``-th element of ``y_nn`` by ``Q_hat`` to get the desired
  output ``y_hat``;
* run one error-backpropagation step with ``y_hat`` as desired output;
* repeat until the weights converge.

No replay memory and no target network: this is what the paper's
section V.D adds.  States enter the network one-hot, the output layer is
linear (Q-values are signed), the hidden layers sigmoid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot import _checks
from coilbot.deep.mlp import MLP
from coilbot.errors import BadInput


def lecture_target(y_nn: np.ndarray, a_j: int, r: float, q_next: np.ndarray, gamma: float,
                   terminal: bool) -> np.ndarray:
    """Desired output ``y_hat``: ``y_nn`` with entry ``a_j`` replaced by ``r + gamma max q_next``."""
    y_hat = np.array(y_nn, dtype=float)
    y_hat[a_j] = r if terminal else r + gamma * float(np.max(q_next))
    return y_hat


@dataclass
class LectureDQNResult:
    """The trained network and per-episode history."""

    net: MLP
    returns: np.ndarray
    lengths: np.ndarray
    successes: np.ndarray

    def q_table(self, n_states: int) -> np.ndarray:
        """``Q(s, ·)`` for every state, shape (S, A)."""
        return self.net(np.eye(n_states))

    def greedy_policy(self, n_states: int) -> np.ndarray:
        """Greedy action of every state, shape (S,)."""
        return self.q_table(n_states).argmax(axis=1)


def train_lecture_dqn(
    env,
    *,
    episodes: int,
    hidden: tuple[int, ...] = (16,),
    eta: float = 0.1,
    eta_end: float | None = None,
    gamma: float = 0.9,
    eps_start: float = 1.0,
    eps_end: float = 0.05,
    reward_scale: float = 1.0,
    seed=None,
) -> LectureDQNResult:
    """Train the lecture's DQN on a Gymnasium env with ``Discrete`` states and actions.

    Parameters
    ----------
    env : gymnasium.Env
        ``observation_space`` and ``action_space`` both ``Discrete``.
    episodes : int
    hidden : tuple of int
        Sigmoid hidden layer widths.
    eta : float
        Learning rate of the delta rule.
    eta_end : float, optional
        If given, the learning rate decays exponentially from ``eta`` to
        ``eta_end`` over the episodes (as the paper decays its α); without
        a target network the online updates keep chasing their own targets,
        and a fixed rate leaves the greedy policy flickering.
    gamma : float
    eps_start, eps_end : float
        ε-greedy exploration, decayed exponentially from start to end over the episodes.
    reward_scale : float
        Positive factor on every reward before learning (keeps targets of
        order 1 for the sigmoid hidden layer; a positive scale does not
        change which policy is optimal).
    seed : int or Generator
        Seeds the weights, the exploration and the env resets.
    """
    from gymnasium import spaces

    if not isinstance(env.observation_space, spaces.Discrete) or not isinstance(env.action_space, spaces.Discrete):
        raise BadInput("the lecture DQN needs Discrete observation and action spaces (a tabular env)")
    _checks.positive_float(reward_scale, "reward_scale")
    rng = _checks.rng(seed)
    S, A = int(env.observation_space.n), int(env.action_space.n)
    sizes = (S, *hidden, A)
    acts = [("sigmoid", 1.0)] * len(hidden) + [("linear", 1.0)]
    net = MLP.random(sizes, acts, seed=rng)
    eye = np.eye(S)
    returns, lengths, successes = np.zeros(episodes), np.zeros(episodes, dtype=int), np.zeros(episodes, dtype=bool)
    env_seed = int(rng.integers(2**31))
    for e in range(episodes):
        frac = e / max(1, episodes - 1)
        eta_e = eta if eta_end is None else eta * (eta_end / eta) ** frac
        eps = eps_start * (eps_end / eps_start) ** frac if eps_start > 0 else 0.0
        s, _ = env.reset(seed=env_seed + e)
        done = False
        while not done:
            y_nn = net(eye[s])
            a = int(rng.integers(A)) if rng.random() < eps else int(np.argmax(y_nn))
            s2, r, terminated, truncated, info = env.step(a)
            y_hat = lecture_target(y_nn, a, reward_scale * float(r), net(eye[s2]), gamma, terminated)
            net.update(eye[s], y_hat, eta_e)
            returns[e] += float(r)
            lengths[e] += 1
            s = s2
            done = terminated or truncated
        successes[e] = bool(info.get("is_success", False))
    return LectureDQNResult(net, returns, lengths, successes)
