"""Monte Carlo prediction and control against the lecture's worked numbers and exact values."""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.examples import q_learning_grid_3x3
from coilbot.planning import evaluate_exact
from coilbot.tabular import (
    episode_returns,
    mc_exploring_starts,
    mc_off_policy,
    mc_on_policy,
    mc_prediction,
    mc_prediction_from_episodes,
    visit_returns,
)

# The lecture's 4x3 grid-world episodes (Monte Carlo chapter): -0.04 a step,
# +1 on the step into the terminal 12, gamma = 0.9.  Steps are (S_t, A_t, R_{t+1}).
EPISODE_1 = [(3, "up", -0.04), (7, "up", -0.04), (11, "right", 1.0)]
EPISODE_3 = [(1, "up", -0.04), (5, "up", -0.04), (9, "down", -0.04), (5, "up", -0.04), (9, "right", -0.04),
             (10, "right", -0.04), (11, "right", 1.0)]

# Hand computation, G_t = R_{t+1} + 0.9 G_{t+1} from G_7 = 0:
# G6 = 1, G5 = 0.86, G4 = 0.734, G3 = 0.6206, G2 = 0.51854, G1 = 0.426686, G0 = 0.3440174.
G_EPISODE_3 = [0.3440174, 0.426686, 0.51854, 0.6206, 0.734, 0.86, 1.0]


def test_episode_3_returns_by_hand():
    G = episode_returns([r for _, _, r in EPISODE_3], 0.9)
    np.testing.assert_allclose(G, G_EPISODE_3, rtol=0, atol=1e-12)
    # The slide's closed form sum_k 0.9^k R_{k+1} agrees with the look-back recursion:
    closed = sum(-0.04 * 0.9**k for k in range(6)) + 0.9**6
    assert G[0] == pytest.approx(closed, abs=1e-12)


def test_slide_dropped_gamma_in_one_step():
    # The slide prints G4 = -0.04 + 0.9 x 0.86 = 0.82, which is -0.04 + 0.86 (gamma dropped);
    # everything before inherits the error: 0.70, 0.59, 0.49, 0.40.  The correct chain
    # (tested above) is 0.734, 0.6206, 0.5185, 0.4267, 0.3440.
    slide = [1.0, 0.86, -0.04 + 0.86]
    for _ in range(4):
        slide.append(-0.04 + 0.9 * slide[-1])
    np.testing.assert_allclose(np.round(slide[::-1], 2), [0.40, 0.49, 0.59, 0.70, 0.82, 0.86, 1.0])
    assert not np.allclose(np.round(G_EPISODE_3, 2), np.round(slide[::-1], 2))


def test_first_and_every_visit_lists_for_episode_3():
    every = visit_returns(EPISODE_3, 0.9, first_visit=False)
    first = visit_returns(EPISODE_3, 0.9, first_visit=True)
    # State 5 is visited at t = 1 and t = 3 (slide: g_5^3 = [0.49, 0.70], from its dropped gamma).
    np.testing.assert_allclose(every[5], [0.426686, 0.6206], atol=1e-12)
    np.testing.assert_allclose(first[5], [0.426686], atol=1e-12)
    np.testing.assert_allclose(every[9], [0.51854, 0.734], atol=1e-12)
    np.testing.assert_allclose(first[9], [0.51854], atol=1e-12)
    assert first[1] == every[1] == [pytest.approx(0.3440174, abs=1e-12)]
    assert sorted(first) == [1, 5, 9, 10, 11]


def test_episode_1_values():
    # Slide: g_3 = [0.73], g_7 = [0.86], g_11 = [1]; it prints V(7) as -0.86, a lost sign.
    pred = mc_prediction_from_episodes([EPISODE_1], gamma=0.9)
    assert pred.V == {3: pytest.approx(0.734), 7: pytest.approx(0.86), 11: pytest.approx(1.0)}


def test_prediction_over_episodes_1_and_3():
    first = mc_prediction_from_episodes([EPISODE_1, EPISODE_3], gamma=0.9, first_visit=True)
    every = mc_prediction_from_episodes([EPISODE_1, EPISODE_3], gamma=0.9, first_visit=False)
    assert first.returns[11] == [1.0, 1.0]
    assert first.V[5] == pytest.approx(0.426686)
    assert every.V[5] == pytest.approx((0.426686 + 0.6206) / 2)
    assert every.V[9] == pytest.approx((0.51854 + 0.734) / 2)
    assert first.V[3] == every.V[3] == pytest.approx(0.734)


def test_bad_episode_is_rejected():
    with pytest.raises(BadInput, match="state, action, reward"):
        mc_prediction_from_episodes([[(1, "up")]], gamma=0.9)


def _uniform_policy(mdp):
    return np.full((mdp.n_states, mdp.n_actions), 1.0 / mdp.n_actions)


@pytest.mark.parametrize("first_visit", [True, False])
def test_generated_prediction_matches_exact_evaluation(first_visit):
    # Uniform random walk on the lecture's 3x3 Q-learning grid (goal 8, +1, gamma 0.9).
    mdp = q_learning_grid_3x3()
    pi = _uniform_policy(mdp)
    exact = evaluate_exact(mdp, pi).V
    res = mc_prediction(mdp, pi, episodes=40_000, first_visit=first_visit, seed=7)
    np.testing.assert_allclose(res.V, exact, atol=0.01)
    assert res.V[8] == 0.0 and res.Q is None


def _optimal_everywhere(res, mdp, vi):
    live = np.flatnonzero(~mdp.terminal)
    return all(vi.ties[s, res.policy[s]] for s in live)


def test_mc_es_finds_the_optimal_policy():
    from coilbot.planning import value_iteration

    mdp = q_learning_grid_3x3()
    vi = value_iteration(mdp)
    res = mc_exploring_starts(mdp, episodes=3000, seed=1)
    assert _optimal_everywhere(res, mdp, vi)
    live = ~mdp.terminal
    # Averages still carry returns of the early, worse policies, so V sits a little below v*.
    assert np.all(res.V[live] <= vi.V[live] + 1e-12)
    np.testing.assert_allclose(res.V[live], vi.V[live], atol=0.02)


def test_on_policy_mc_control_finds_the_optimal_policy():
    from coilbot.planning import value_iteration

    # (On the 4x3 grid state 2's two best actions differ by 0.04 in q*; sample averages
    # that keep early returns need far more episodes there, so the test uses the 3x3 grid.)
    mdp = q_learning_grid_3x3()
    vi = value_iteration(mdp)
    results = mc_on_policy(mdp, episodes=5000, epsilon=0.1, seeds=range(4))
    for res in results:
        assert _optimal_everywhere(res, mdp, vi), res.policy_labels()


def test_off_policy_mc_control_with_weighted_importance_sampling():
    from coilbot.planning import value_iteration

    mdp = q_learning_grid_3x3()
    vi = value_iteration(mdp)
    res = mc_off_policy(mdp, episodes=5000, epsilon=0.5, seed=2)
    assert _optimal_everywhere(res, mdp, vi)
    live = ~mdp.terminal
    assert np.all(res.V[live] <= vi.V[live] + 1e-12)
    np.testing.assert_allclose(res.V[live], vi.V[live], atol=0.02)
