"""TD update rules by hand, the lecture's worked Q-learning episodes, and cliff walking (S&B Example 6.6)."""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.examples import CLIFF_START, cliff_walking, q_learning_grid_3x3
from coilbot.tabular import (
    expected_sarsa,
    expected_sarsa_error,
    inverse_step,
    linear,
    q_learning,
    q_learning_error,
    replay,
    sarsa,
    sarsa_error,
    td0_error,
    td0_prediction,
)


def test_update_rules_by_hand():
    q_tm1, q_t = np.array([1.0, 2.0]), np.array([3.0, 4.0])
    assert sarsa_error(q_tm1, 1, 0.5, 0.9, q_t, 0) == pytest.approx(0.5 + 0.9 * 3 - 2)
    assert q_learning_error(q_tm1, 1, 0.5, 0.9, q_t) == pytest.approx(0.5 + 0.9 * 4 - 2)
    # eps-greedy expectation with eps = 0.2: 0.8 * 4 + 0.2 * mean(3, 4) = 3.9
    assert expected_sarsa_error(q_tm1, 1, 0.5, 0.9, q_t, 0.2) == pytest.approx(0.5 + 0.9 * 3.9 - 2)
    assert td0_error(1.0, 0.5, 0.9, 2.0) == pytest.approx(1.3)
    # A terminal transition bootstraps on nothing.
    assert q_learning_error(q_tm1, 0, 7.0, 0.0, q_t) == 6.0


def _episode(mdp, start, moves):
    """Transitions (s, a, r, s', done) of the deterministic 3x3 grid for a list of lecture actions."""
    steps, s = [], start
    for lab in moves:
        a = mdp.action_index(lab)
        nxt, _, r = mdp.successors(s, a)
        s2 = int(nxt[0])
        steps.append((s, a, float(r[0]), s2, bool(mdp.terminal[s2])))
        s = s2
    return steps


# Lecture actions on the 3x3 grid: 1 up, 2 right, 3 down, 4 left.
UP, RIGHT, DOWN, LEFT = 1, 2, 3, 4


def test_lecture_q_learning_episodes_on_the_3x3_grid():
    mdp = q_learning_grid_3x3()
    R, D = mdp.action_index(RIGHT), mdp.action_index(DOWN)
    # Episode 1: 0 -> 1 -> 2 -> 5 -> 8 (the slide's Q_1(0, 2) ... Q_4(5, 3)), alpha_k = 1/k, alpha_0 = 1.
    ep1 = _episode(mdp, 0, [RIGHT, RIGHT, DOWN, DOWN])
    Q = np.zeros((9, 4))
    Q, N = replay([ep1], Q, rule="q-learning", alpha=inverse_step(), gamma=0.9)
    expected = np.zeros((9, 4))
    expected[5, D] = 1 / 3  # Q_4(5, 3) = 0 + (1/3)(1 + 0.9 * 0 - 0) = 0.333
    np.testing.assert_array_equal(Q, expected)
    assert N[0, R] == N[1, R] == N[2, D] == N[5, D] == 1 and N.sum() == 4
    # Episode 2: six steps, reaching 2 at step k = 4 and 8 at k = 5 (the figure only survives
    # as its two non-zero values; any detour through states whose values are all 0 gives them):
    # Q(2, 3) = 0 + (1/4)(0 + 0.9 * 1/3) = 0.075;  Q(5, 3) = 1/3 + (1/5)(1 - 1/3) = 7/15
    # (the slide prints 0.466, truncated).
    ep2 = _episode(mdp, 0, [DOWN, UP, RIGHT, RIGHT, DOWN, DOWN])
    Q, N = replay([ep1, ep2], np.zeros((9, 4)), rule="q-learning", gamma=0.9)
    expected[2, D] = 0.075
    expected[5, D] = 7 / 15
    np.testing.assert_allclose(Q, expected, rtol=0, atol=1e-15)
    assert N[2, D] == N[5, D] == N[0, R] == N[1, R] == 2 and N.sum() == 10


def test_replay_rejects_bad_steps():
    with pytest.raises(BadInput, match="s_next"):
        replay([[(0, 1, 0.0)]], np.zeros((2, 2)), gamma=0.9)


def test_td0_prediction_of_the_random_walk():
    from coilbot.planning import evaluate_exact

    mdp = q_learning_grid_3x3()
    pi = np.full((9, 4), 0.25)
    # A step size decaying from 0.05 to 0.0005 averages the noise out (constant 0.02 stays
    # about 0.03 off in the states far from the goal).
    res = td0_prediction(mdp, pi, episodes=20_000, alpha=linear(0.05, 0.0005), seed=3)
    np.testing.assert_allclose(res.V, evaluate_exact(mdp, pi).V, atol=0.025)


# -- cliff walking, Sutton & Barto Example 6.6 (eps = 0.1, alpha = 0.5, gamma = 1) ----------

SEEDS = range(30)


def _greedy_path(mdp, policy, s=CLIFF_START, cap=100):
    path = [s]
    while not mdp.terminal[s] and len(path) <= cap:
        nxt, p, _ = mdp.successors(s, int(policy[s]))
        s = int(nxt[np.argmax(p)])
        path.append(s)
    return path


@pytest.fixture(scope="module")
def cliff_runs():
    mdp = cliff_walking()
    kw = dict(episodes=500, alpha=0.5, epsilon=0.1, start=CLIFF_START, seeds=SEEDS)
    return mdp, sarsa(mdp, **kw), q_learning(mdp, **kw)


def test_cliff_online_returns(cliff_runs):
    _, s_runs, q_runs = cliff_runs
    # Mean online return over episodes 101..500 and 30 seeds; S&B Figure 6.4 shows SARSA
    # near -25 and Q-learning near -50.  Measured: SARSA -27.8, Q-learning -49.5.
    s_mean = np.mean([r.returns[100:] for r in s_runs])
    q_mean = np.mean([r.returns[100:] for r in q_runs])
    assert -32 < s_mean < -22
    assert -55 < q_mean < -45
    assert s_mean > q_mean + 15


def test_cliff_greedy_paths(cliff_runs):
    mdp, s_runs, q_runs = cliff_runs
    # Q-learning's greedy path runs along the cliff edge: up, 11 x right, down = 13 steps.
    edge = [36, 24] + list(range(25, 36)) + [47]
    for r in q_runs:
        assert _greedy_path(mdp, r.policy) == edge
    # SARSA's is the safe one through the upper part of the grid (S&B's figure): every
    # greedy path climbs to the top row, and most are the 17 steps of the shortest such
    # path (measured: 23 of 30; constant alpha = 0.5 leaves 3 greedy tables cycling up
    # there and 4 detouring by 2-4 steps).
    paths = [_greedy_path(mdp, r.policy) for r in s_runs]
    assert all(min(p) < 12 for p in paths)
    assert sum(len(p) - 1 == 17 for p in paths) >= 0.6 * len(paths)


def test_expected_sarsa_beats_both_online(cliff_runs):
    # S&B Figure 6.3: Expected SARSA's online return is above SARSA's at alpha = 0.5.
    mdp, s_runs, _ = cliff_runs
    e_runs = expected_sarsa(mdp, episodes=500, alpha=0.5, epsilon=0.1, start=CLIFF_START, seeds=SEEDS)
    assert np.mean([r.returns[100:] for r in e_runs]) > np.mean([r.returns[100:] for r in s_runs])


def test_gymnasium_id_gives_the_same_run_as_the_model():
    a = q_learning("CliffWalking-v1", episodes=50, seed=4)
    b = q_learning(cliff_walking(), episodes=50, seed=4, start=CLIFF_START)
    np.testing.assert_array_equal(a.Q[:47], b.Q[:47])
    np.testing.assert_array_equal(a.lengths, b.lengths)


class _Corridor:
    """A Gymnasium env with Discrete spaces and no transition table: 5 cells, +1 at the right end."""

    def __new__(cls):
        import gymnasium

        class Corridor(gymnasium.Env):
            observation_space = gymnasium.spaces.Discrete(5)
            action_space = gymnasium.spaces.Discrete(2)  # 0 left, 1 right

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                self.s = 0
                return self.s, {}

            def step(self, a):
                self.s = max(0, self.s - 1) if a == 0 else self.s + 1
                done = self.s == 4
                return self.s, (1.0 if done else 0.0), done, False, {}

        return Corridor()


def test_env_without_a_table_is_stepped():
    res = q_learning(_Corridor(), episodes=200, alpha=0.5, epsilon=0.2, gamma=0.9, seed=1)
    assert list(res.policy[:4]) == [1, 1, 1, 1]
    # Q-learning's fixed point: Q(3, right) = 1, Q(2, right) = 0.9, ...
    np.testing.assert_allclose(res.Q[:4, 1], [0.729, 0.81, 0.9, 1.0], atol=0.02)
    again = q_learning(_Corridor(), episodes=200, alpha=0.5, epsilon=0.2, gamma=0.9, seed=1)
    np.testing.assert_array_equal(res.Q, again.Q)
    with pytest.raises(BadInput, match="engine='reference'"):
        q_learning(_Corridor(), episodes=5, engine="compiled")


def test_paper_sarsa_freezes_its_behaviour_for_a_window():
    from coilbot.mdp.builders import waypoint_mdp
    from coilbot.tabular import paper_sarsa

    mdp = waypoint_mdp(2)  # deterministic: a frozen greedy table and eps = 0 repeat one episode
    frozen = paper_sarsa(mdp, episodes=40, window=40, epsilon=0.0, alpha=0.5, start=10, max_steps=50, seed=3)
    assert len(set(frozen.lengths.tolist())) == 1
    # Q still learns every step: the repeated episode's first (s, a) moves towards its target.
    assert np.count_nonzero(frozen.Q) > 0
    # Refreshing every episode instead lets the table follow Q: the episodes change.
    moving = paper_sarsa(mdp, episodes=40, window=1, epsilon=0.0, alpha=0.5, start=10, max_steps=50, seed=3)
    assert len(set(moving.lengths.tolist())) > 1
