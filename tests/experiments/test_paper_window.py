"""The paper SARSA's policy-update window W counted in steps or in episodes, traced by hand.

A two-state MDP: from state 0, "stay" returns to 0 with reward -1 and
"exit" enters the terminal state 1 with reward 0.  Q starts at
Q(0) = [0, -0.5], so the first greedy table says "stay".  With ε = 0,
α = 1 and γ = 1 the behaviour is exactly the frozen table, and each run can
be followed on paper (SARSA: the next action is chosen before Q(s, a) is
updated).
"""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP
from coilbot.tabular import paper_sarsa


def _stay_or_exit() -> TabularMDP:
    return TabularMDP.from_transitions(
        2, 2, [0, 0, 1, 1], [0, 1, 0, 1], [0, 1, 1, 1], [1, 1, 1, 1], [-1.0, 0.0, 0.0, 0.0],
        gamma=1.0, terminal=[1], actions=["stay", "exit"])


def _run(window, unit, engine, episodes=3, max_steps=20):
    return paper_sarsa(_stay_or_exit(), episodes=episodes, window=window, window_unit=unit, alpha=1.0, epsilon=0.0,
                       start=0, max_steps=max_steps, q_init=np.array([[0.0, -0.5], [0.0, 0.0]]), engine=engine)


@pytest.mark.parametrize("engine", ["reference", "compiled"])
def test_window_of_one_step_refreshes_before_every_choice(engine):
    # Choice 0: table [0, -0.5] -> stay.  Step 1 (r -1): refresh, Q(0) still [0, -0.5] -> stay; Q(0,stay) = -1.
    # Step 2 (r -1): refresh, [-1, -0.5] -> exit; Q(0,stay) = -1 + Q(0,exit) = -1.5.  Step 3: exit, Q(0,exit) = 0.
    # Episode 2: refreshed, [-1.5, 0] -> exit at once.
    res = _run(1, "steps", engine)
    assert res.lengths.tolist() == [3, 1, 1]
    assert res.returns.tolist() == [-2.0, 0.0, 0.0]
    np.testing.assert_array_equal(res.Q[0], [-1.5, 0.0])


@pytest.mark.parametrize("engine", ["reference", "compiled"])
def test_window_of_five_steps_holds_the_table_for_five_transitions(engine):
    # Stays for transitions 1..5 (Q(0,stay) -> -1, -2, -3, -4); the choice after the 5th refreshes
    # ([-4, -0.5] -> exit), then Q(0,stay) = -1 + (-0.5) = -1.5; the 6th transition exits.
    # Episode 2 starts one transition after that refresh: the table (exit) is kept.
    res = _run(5, "steps", engine)
    assert res.lengths.tolist() == [6, 1, 1]
    assert res.returns.tolist() == [-5.0, 0.0, 0.0]
    np.testing.assert_array_equal(res.Q[0], [-1.5, 0.0])


@pytest.mark.parametrize("engine", ["reference", "compiled"])
def test_window_of_five_episodes_holds_the_table_for_five_episodes(engine):
    # The table from episode 1 says stay until episode 6 refreshes it: five capped episodes, then exit.
    res = _run(5, "episodes", engine, episodes=6)
    assert res.lengths.tolist() == [20] * 5 + [1]
    assert res.returns.tolist() == [-20.0] * 5 + [0.0]


def test_unknown_window_unit_is_bad_input():
    with pytest.raises(BadInput, match="window_unit"):
        _run(5, "transitions", "reference")
