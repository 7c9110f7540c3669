"""Cliff walking for the paper's Figs. 5 and 7 (Sutton & Barto Example 6.6, Figs. 6.4 and 6.3), small runs."""

import numpy as np

from coilbot.experiments import paper_figures
from coilbot.mdp.examples import CLIFF_GOAL, CLIFF_START


def test_sarsa_walks_safe_q_learning_walks_the_edge():
    curves = paper_figures.cliff_curves(10)
    q, s = curves["Q-learning"], curves["SARSA"]
    # Q-learning's greedy path is the optimal 13 steps along the cliff (up, 11 x right, down).
    assert q["seed0_greedy_path"] == [CLIFF_START, 24, *range(25, 36), CLIFF_GOAL]
    assert s["seed0_reaches_goal"] and len(s["seed0_greedy_path"]) - 1 > 13
    # ...yet SARSA collects more reward online (S&B Fig. 6.4: about -25 against -50; measured -26.6 and -49.4).
    assert s["online_mean_after_100"] > q["online_mean_after_100"] + 15
    assert len(q["mean_return"]) == paper_figures.CLIFF_EPISODES


def test_alpha_sweep_has_the_textbook_shape():
    sweep = paper_figures.cliff_alpha_sweep(5, 300, 3)
    assert sweep["alphas"] == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    L = sweep["learners"]
    # Expected SARSA is the best asymptotically at every alpha >= 0.3 and does not degrade at alpha = 1, where
    # SARSA does (S&B Fig. 6.3); measured at alpha = 1: -28 against -85.
    for k in range(2, 10):
        assert L["Expected SARSA"]["asymptotic"][k] > max(L["SARSA"]["asymptotic"][k], L["Q-learning"]["asymptotic"][k])
    assert L["SARSA"]["asymptotic"][-1] < min(L["SARSA"]["asymptotic"][2:6]) - 20
    # Small steps learn slowly: interim performance improves from alpha = 0.1 to 0.5 for all three.
    for st in L.values():
        assert st["interim"][4] > st["interim"][0] + 40
        assert np.all(np.isfinite(st["interim"] + st["asymptotic"]))
