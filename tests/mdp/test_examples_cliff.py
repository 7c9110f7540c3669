"""Cliff walking (Sutton & Barto Example 6.6) against Gymnasium's CliffWalking-v1.

Comparable: every row of every state but the goal (transition probabilities,
rewards, the terminal mask), for the plain and the slippery variants.  Not
comparable, by design: the goal's own row (a reward-free self-loop here;
Gymnasium lists ordinary moves out of state 47, which no episode ever
takes).  See :func:`coilbot.mdp.examples.cliff_walking`.
"""

import gymnasium as gym
import numpy as np
import pytest

from coilbot.mdp.examples import CLIFF_CELLS, CLIFF_GOAL, CLIFF_START, cliff_walking
from coilbot.mdp.model import TabularMDP
from coilbot.planning import evaluate_exact, value_iteration

UP, RIGHT, DOWN, LEFT = range(4)


def _gym(slippery: bool) -> TabularMDP:
    env = gym.make("CliffWalking-v1", is_slippery=slippery)
    try:
        return TabularMDP.from_gymnasium(env.unwrapped.P, gamma=1.0)
    finally:
        env.close()


@pytest.mark.parametrize("slippery", [False, True])
def test_matches_gymnasium_except_the_goal_row(slippery):
    ours, theirs = cliff_walking(slippery=slippery), _gym(slippery)
    assert ours.n_states == theirs.n_states == 48 and ours.n_actions == theirs.n_actions == 4
    np.testing.assert_array_equal(ours.terminal, theirs.terminal)
    live = np.arange(48) != CLIFF_GOAL
    np.testing.assert_allclose(ours.dense_P()[:, live], theirs.dense_P()[:, live], atol=1e-15)
    np.testing.assert_allclose(ours.dense_rewards()[:, live], theirs.dense_rewards()[:, live], atol=1e-12)
    np.testing.assert_allclose(ours.R, theirs.R, atol=1e-12)
    # The goal row is where they differ: ours stays put, Gymnasium's moves out.
    assert ours.successors(CLIFF_GOAL, UP)[0].tolist() == [CLIFF_GOAL]
    assert 35 in theirs.successors(CLIFF_GOAL, UP)[0].tolist()
    # ...which no solver sees, since both mark 47 terminal.
    np.testing.assert_allclose(value_iteration(ours, theta=1e-10).V, value_iteration(theirs, theta=1e-10).V,
                               atol=1e-9)


def test_matches_gymnasium_step():
    env = gym.make("CliffWalking-v1")
    env.reset(seed=0)
    ours = cliff_walking()
    s2, r, terminated, _, _ = env.step(RIGHT)  # from the start into the cliff
    assert (s2, r, terminated) == (CLIFF_START, -100, False)
    nxt, p, rew = ours.successors(CLIFF_START, RIGHT)
    assert (nxt.tolist(), p.tolist(), rew.tolist()) == ([CLIFF_START], [1.0], [-100.0])
    env.close()


def test_layout():
    mdp = cliff_walking()
    assert mdp.actions == ("up", "right", "down", "left") and mdp.gamma == 1.0
    assert np.flatnonzero(mdp.terminal).tolist() == [CLIFF_GOAL]
    assert CLIFF_CELLS == tuple(range(37, 47))
    # Entering the goal costs -1 like any other step.
    nxt, p, r = mdp.successors(35, DOWN)
    assert nxt.tolist() == [CLIFF_GOAL] and r.tolist() == [-1.0]
    # Bumping into the edge costs -1 and stays.
    nxt, p, r = mdp.successors(0, UP)
    assert nxt.tolist() == [0] and r.tolist() == [-1.0]


def test_slippery_merges_coinciding_outcomes():
    # From the start, "right": 1/3 into the cliff (-100, back to 36), 1/3 down into the edge
    # (-1, stays at 36), 1/3 up to 24 (-1).  One transition to 36 with p = 2/3 and r = -50.5.
    nxt, p, r = cliff_walking(slippery=True).successors(CLIFF_START, RIGHT)
    assert nxt.tolist() == [24, 36]
    np.testing.assert_allclose(p, [1 / 3, 2 / 3], atol=1e-15)
    np.testing.assert_allclose(r, [-1.0, -50.5], atol=1e-12)


def test_optimal_path_along_the_cliff_costs_13():
    # S&B Example 6.6: the optimal path runs along the edge of the cliff, 13 steps.
    mdp = cliff_walking()
    vi = value_iteration(mdp, theta=1e-10)
    assert vi.V[CLIFF_START] == pytest.approx(-13.0, abs=1e-12)
    s, path = CLIFF_START, []
    while s != CLIFF_GOAL:
        a = int(vi.policy[s])
        path.append(mdp.actions[a])
        s = int(mdp.successors(s, a)[0][0])
    assert path == ["up"] + ["right"] * 11 + ["down"]


def test_safe_path_costs_17():
    # The "safe path" of S&B Figure 6.4: up to the top row, across, and down: 3 + 11 + 3 steps.
    r, c = np.divmod(np.arange(48), 12)
    policy = np.where(c == 11, DOWN, np.where(r == 0, RIGHT, UP))
    v = evaluate_exact(cliff_walking(), policy).V
    assert v[CLIFF_START] == pytest.approx(-17.0, abs=1e-12)
    assert v[0] == pytest.approx(-14.0, abs=1e-12)
