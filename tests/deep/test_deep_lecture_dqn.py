"""The lecture's DQN (MLP + replaced-target backprop, no replay, no target network)."""

import numpy as np
import pytest

from coilbot.deep.lecture_dqn import lecture_target, train_lecture_dqn
from coilbot.envs.discrete import TabularEnv
from coilbot.envs.waypoint import WaypointEnv
from coilbot.layout import Lattice
from coilbot.mdp.examples import q_learning_grid_3x3


def _greedy_path_lengths(env, policy, max_t=50):
    """Steps to the goal from every non-terminal state (None if the greedy policy never gets there)."""
    out = {}
    for s0 in np.flatnonzero(~env.mdp.terminal):
        s = int(s0)
        for t in range(1, max_t + 1):  # noqa: B007 - t is the step count read after the loop
            s = env.mdp.sample(s, int(policy[s]), 0.0)[0]
            if env.mdp.terminal[s]:
                break
        out[int(s0)] = t if s in env.success else None
    return out


def test_lecture_target_replaces_only_the_taken_action():
    y = np.array([0.2, 1.6, -0.3])
    y_hat = lecture_target(y, 1, r=-0.01, q_next=np.array([0.5, 0.9, 0.1]), gamma=0.9, terminal=False)
    assert np.allclose(y_hat, [0.2, -0.01 + 0.9 * 0.9, -0.3])
    assert np.allclose(lecture_target(y, 2, r=1.0, q_next=np.array([5.0, 5.0, 5.0]), gamma=0.9, terminal=True),
                       [0.2, 1.6, 1.0])
    assert np.array_equal(y, [0.2, 1.6, -0.3])


def test_learns_the_lecture_3x3_grid():
    mdp = q_learning_grid_3x3()
    env = TabularEnv(mdp, np.zeros((0, 2), int), 1, start="random", success=[8], max_steps=30)
    res = train_lecture_dqn(env, episodes=300, hidden=(10,), eta=0.2, seed=0)
    lengths = _greedy_path_lengths(env, res.greedy_policy(9))
    # Optimal: the Manhattan distance to the bottom-right corner, from every state.
    assert lengths == {s: (2 - s // 3) + (2 - s % 3) for s in range(8)}
    # Q of the last step into the goal approaches rho = 1.
    assert res.q_table(9)[5].max() == pytest.approx(1.0, abs=0.05)


def test_learns_the_4x4_waypoint_board():
    env = WaypointEnv(4, start="random", max_steps=50)
    res = train_lecture_dqn(env, episodes=3000, hidden=(16,), eta=0.2, reward_scale=1 / 500, seed=1)
    lengths = _greedy_path_lengths(env, res.greedy_policy(env.observation_space.n))
    assert all(v is not None for v in lengths.values())  # every waypoint reaches the goal greedily
    # From the paper start, centre of coil (4, 4) = lattice (7, 7), to (1, 1): 6 diagonal steps.
    assert lengths[Lattice(4).waypoint_number(7, 7) - 1] == 6
    assert res.successes[-300:].mean() > 0.9
