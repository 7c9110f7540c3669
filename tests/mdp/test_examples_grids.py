"""Structure of the example MDPs, and the lecture's episodes replayed on them.

The episodes come from the lecture's Monte Carlo chapter (4×3 grid world)
and its Q-learning walk-through (3×3 grid): they check that the MDPs carry
the lecture's rewards and moves, and the returns the slides compute.
"""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.examples import EXIT, cleaning_robot, grid_world_4x3, grid_world_4x4, q_learning_grid_3x3
from coilbot.planning import value_iteration


def _step(mdp, s, a):
    """(next state label, reward) of a deterministic (s, a); labels in, labels out."""
    nxt, p, r = mdp.successors(mdp.state_index(s), mdp.action_index(a))
    assert p.tolist() == [1.0], (s, a)
    return mdp.states[nxt[0]], float(r[0])


def _reward_of(mdp, s, a, s2):
    """r(s, a, s') of a transition that must have positive probability."""
    nxt, p, r = mdp.successors(mdp.state_index(s), mdp.action_index(a))
    k = list(nxt).index(mdp.state_index(s2))
    assert p[k] > 0
    return float(r[k])


def _returns(rewards, gamma):
    """G_t for every t, by G_t = R_{t+1} + γ G_{t+1} backwards from G_T = 0."""
    G, out = 0.0, []
    for r in reversed(rewards):
        G = r + gamma * G
        out.append(G)
    return out[::-1]


# -- cleaning robot ----------------------------------------------------------------


def test_cleaning_robot_labels_and_terminals():
    for stochastic in (False, True):
        mdp = cleaning_robot(stochastic)
        assert mdp.states == (0, 1, 2, 3, 4, 5) and mdp.actions == (-1, 1) and mdp.gamma == 0.5
        assert np.flatnonzero(mdp.terminal).tolist() == [0, 5]
        assert mdp.action_index(-1) == 0 and mdp.action_index(+1) == 1


def test_cleaning_robot_parameters():
    mdp = cleaning_robot(True, gamma=0.9, p_intended=0.7, p_stay=0.2, p_back=0.1, can_reward=10)
    assert mdp.gamma == 0.9
    assert mdp.R[4, 1] == pytest.approx(0.7 * 10)
    assert mdp.R[4, 0] == pytest.approx(0.1 * 10)
    with pytest.raises(BadInput, match="must be 1"):
        cleaning_robot(True, p_intended=0.7)
    with pytest.raises(BadInput, match="p_back"):
        cleaning_robot(True, p_intended=0.9, p_stay=0.15, p_back=-0.05)


# -- 4×4 grid world ------------------------------------------------------------------


def test_grid_4x4_moves():
    mdp = grid_world_4x4()
    assert _step(mdp, 5, "up") == (1, -1.0) and _step(mdp, 5, "right") == (6, -1.0)
    assert _step(mdp, 5, "down") == (9, -1.0) and _step(mdp, 5, "left") == (4, -1.0)
    assert _step(mdp, 3, "up") == (3, -1.0) and _step(mdp, 3, "right") == (3, -1.0)  # off the grid
    assert _step(mdp, 1, "left") == (0, -1.0) and _step(mdp, 14, "right") == (15, -1.0)


# -- 4×3 grid world ------------------------------------------------------------------


def test_grid_4x3_layout():
    mdp = grid_world_4x3()
    assert mdp.states == (1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12, EXIT)
    assert mdp.actions == ("up", "right", "down", "left")
    assert [mdp.states[s] for s in np.flatnonzero(mdp.terminal)] == [EXIT]
    # Up from 1 (bottom-left): 0.8 to 5, 0.1 left into the edge (stays), 0.1 right to 2.
    nxt, p, r = mdp.successors(mdp.state_index(1), mdp.action_index("up"))
    assert dict(zip([mdp.states[n] for n in nxt], p.tolist())) == pytest.approx({1: 0.1, 2: 0.1, 5: 0.8})
    # Right from 5 runs into the wall (cell 6): 0.8 stays, 0.1 up to 9, 0.1 down to 1.
    nxt, p, r = mdp.successors(mdp.state_index(5), mdp.action_index("right"))
    assert dict(zip([mdp.states[n] for n in nxt], p.tolist())) == pytest.approx({1: 0.1, 5: 0.8, 9: 0.1})
    # Exit cells: every action leaves with ±1.
    for a in mdp.actions:
        assert _step(mdp, 12, a) == (EXIT, 1.0) and _step(mdp, 8, a) == (EXIT, -1.0)
    with pytest.raises(BadInput, match="noise"):
        grid_world_4x3(noise=1.5)


def test_grid_4x3_entering_rewards_scale_the_exit_values_by_one_over_gamma():
    # No living reward: every return is ±γ^T with the exit convention and ±γ^(T-1) when the
    # ±1 is paid on entering, so V_enter = V_exit / γ at every non-terminal cell.
    exit_form = grid_world_4x3()
    enter_form = grid_world_4x3(exit_action=False)
    assert [enter_form.states[s] for s in np.flatnonzero(enter_form.terminal)] == [8, 12]
    v_exit = value_iteration(exit_form, theta=1e-13).V
    v_enter = value_iteration(enter_form, theta=1e-13).V
    for cell in (1, 2, 3, 4, 5, 7, 9, 10, 11):
        assert v_enter[enter_form.state_index(cell)] == pytest.approx(
            v_exit[exit_form.state_index(cell)] / 0.9, abs=1e-10)


MC = dict(exit_action=False, step_reward=-0.04, gamma=0.9)


def test_monte_carlo_episode_1_returns():
    # MC chapter, Episode 1: 3 -up-> 7 -up-> 11 -right-> 12, rewards -0.04, -0.04, +1;
    # G_2 = 1, G_1 = 0.86, G_0 = 0.73 (exactly 0.734).
    mdp = grid_world_4x3(**MC)
    episode = [(3, "up", 7), (7, "up", 11), (11, "right", 12)]
    rewards = [_reward_of(mdp, *step) for step in episode]
    assert rewards == [-0.04, -0.04, 1.0]
    np.testing.assert_allclose(_returns(rewards, 0.9), [0.734, 0.86, 1.0], atol=1e-12)
    # The slide's V after Episode 1 prints V(7) = -0.86; it is +0.86 (= G_1).


def test_monte_carlo_episode_3_returns():
    # MC chapter, Episode 3 (T = 7): 1 up 5 up 9 down 5 up 9 right 10 right 11 right (+1).
    # The slide's backward recursion slips at G_4: "-0.04 + 0.9 × 0.86 = 0.82" (it is 0.734:
    # 0.82 = -0.04 + 0.86, the γ left out), and carries the error on: slide G_3..G_0 =
    # 0.70, 0.59, 0.49, 0.40 and g_5^3 = [0.49, 0.70].  The slide's own closed form
    # Σ_{k<6} 0.9^k (-0.04) + 0.9^6 gives G_0 = 0.344.
    mdp = grid_world_4x3(**MC)
    episode = [(1, "up", 5), (5, "up", 9), (9, "down", 5), (5, "up", 9), (9, "right", 10),
               (10, "right", 11), (11, "right", 12)]
    rewards = [_reward_of(mdp, *step) for step in episode]
    assert rewards == [-0.04] * 6 + [1.0]
    G = _returns(rewards, 0.9)
    assert G[6] == 1.0 and G[5] == pytest.approx(0.86, abs=1e-12)
    assert G[4] == pytest.approx(0.734, abs=1e-12)
    np.testing.assert_allclose(np.round(G, 2), [0.34, 0.43, 0.52, 0.62, 0.73, 0.86, 1.0], atol=1e-12)
    closed = sum(0.9**k * -0.04 for k in range(6)) + 0.9**6
    assert G[0] == pytest.approx(closed, abs=1e-12) and G[0] == pytest.approx(0.3440174, abs=1e-7)
    # Every-visit list of state 5 (visited at t = 1 and t = 3): [G_1, G_3].
    np.testing.assert_allclose([G[1], G[3]], [0.426686, 0.6206], atol=1e-12)


# -- 3×3 Q-learning grid -----------------------------------------------------------------


def test_q_learning_grid_layout():
    mdp = q_learning_grid_3x3()
    assert mdp.states == tuple(range(9)) and mdp.actions == (1, 2, 3, 4) and mdp.gamma == 0.9
    assert np.flatnonzero(mdp.terminal).tolist() == [8]
    # ρ(0, 2, 1) = 0 and ρ(5, 3, 8) = 1 from the sample updates; 2 = right, 3 = down.
    assert _step(mdp, 0, 2) == (1, 0.0) and _step(mdp, 5, 3) == (8, 1.0)
    assert _step(mdp, 4, 1) == (1, 0.0) and _step(mdp, 4, 4) == (3, 0.0)  # 1 = up, 4 = left
    assert _step(mdp, 7, 2) == (8, 1.0) and _step(mdp, 0, 1) == (0, 0.0)


def _q_learning_episode(mdp, Q, steps, alphas):
    """Replay Q-learning updates Q ← Q + α [r + γ max Q(s', ·) - Q] along given (s, a)."""
    for (s, a), alpha in zip(steps, alphas):
        si, ai = mdp.state_index(s), mdp.action_index(a)
        s2, r = _step(mdp, s, a)
        target = r + mdp.gamma * (0.0 if mdp.terminal[mdp.state_index(s2)] else Q[mdp.state_index(s2)].max())
        Q[si, ai] += alpha * (target - Q[si, ai])
    return Q


def test_q_learning_walkthrough_episodes_1_and_2():
    # Episode 1: 0 -2-> 1 -2-> 2 -3-> 5 -3-> 8 with α_k = 1/k, α_0 = 1 (α = 1, 1, 1/2, 1/3):
    # Q_1(0, 2) = 0 + 1·(0 + 0.9·0 - 0) = 0, ..., Q_4(5, 3) = 0 + (1/3)(1 + 0 - 0) = 0.333.
    mdp = q_learning_grid_3x3()
    Q = np.zeros((9, 4))
    Q = _q_learning_episode(mdp, Q, [(0, 2), (1, 2), (2, 3), (5, 3)], [1, 1, 1 / 2, 1 / 3])
    expected = np.zeros((9, 4))
    expected[5, mdp.action_index(3)] = 1 / 3
    np.testing.assert_allclose(Q, expected, atol=1e-15)
    # Episode 2 (its diagram is lost): the slide's end table has Q(2, 3) = 0.075 and
    # Q(5, 3) = 0.466, which are the last two of six steps ending 2 -3-> 5 -3-> 8 with
    # α_4 = 1/4 and α_5 = 1/5: 0.25·0.9·(1/3) = 0.075 and 1/3 + 0.2·(1 - 1/3) = 0.4667
    # (the slide truncates it to 0.466).  The first four steps, here 0 -3-> 3 -2-> 4 -1-> 1
    # -2-> 2, leave every other entry 0.
    Q = _q_learning_episode(mdp, Q, [(0, 3), (3, 2), (4, 1), (1, 2), (2, 3), (5, 3)],
                            [1, 1, 1 / 2, 1 / 3, 1 / 4, 1 / 5])
    assert Q[2, mdp.action_index(3)] == pytest.approx(0.075, abs=1e-15)
    assert Q[5, mdp.action_index(3)] == pytest.approx(7 / 15, abs=1e-15)
    assert np.count_nonzero(Q) == 2


def test_q_learning_grid_optimal_values():
    # q* = 0.9^(d - 1) where d is the number of steps to 8 after the move: V*(s) = 0.9^(d(s) - 1).
    mdp = q_learning_grid_3x3()
    V = value_iteration(mdp, theta=1e-13).V
    r, c = np.divmod(np.arange(9), 3)
    d = (2 - r) + (2 - c)
    np.testing.assert_allclose(V[:8], 0.9 ** (d[:8] - 1), atol=1e-12)
    assert V[8] == 0.0
