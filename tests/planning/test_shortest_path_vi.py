"""Value iteration on the waypoint MDPs agrees with the shortest-path planner."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilbot.layout import Lattice
from coilbot.mdp.builders import waypoint_mdp
from coilbot.planning import value_iteration
from coilbot.planning.shortest_path import backward_recursion, waypoint_graph


def closed_form(k, step=-5.0, goal=500.0, gamma=0.9):
    # k moves: k - 1 ordinary steps, then the goal reward, discounted.
    return step * (1 - gamma ** (k - 1)) / (1 - gamma) + goal * gamma ** (k - 1)


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 4), data=st.data())
def test_deterministic_values_are_the_closed_form_of_the_fewest_moves(n, data):
    W = Lattice(n).n_waypoints
    goal = data.draw(st.integers(1, W))
    obstacles = data.draw(st.lists(st.sampled_from([k for k in range(1, W + 1) if k != goal]), unique=True,
                                   max_size=W // 3))
    mdp = waypoint_mdp(n, goal=goal, obstacles=obstacles)
    res = value_iteration(mdp, theta=1e-12)
    steps, _, _ = backward_recursion(waypoint_graph(n, goal, cost="steps", obstacles=obstacles))
    live = ~mdp.terminal[:W]
    # A shorter path is always worth more than a longer one (and than the -500 edge),
    # so the optimal value is the closed form at the fewest moves.
    for s in np.flatnonzero(live):
        k = steps[s]
        # states cut off from the goal would rather stay forever: -5 / (1 - 0.9) = -50
        expected = closed_form(k) if np.isfinite(k) else -50.0
        assert res.V[s] == pytest.approx(expected, rel=1e-8, abs=1e-8)


def test_stochastic_is_never_better_than_deterministic():
    # Every slip outcome is also a move the deterministic robot could choose,
    # so slipping can only lose value.
    det = value_iteration(waypoint_mdp(11)).V
    sto = value_iteration(waypoint_mdp(11, "stochastic")).V
    assert np.all(sto <= det + 1e-9)
    assert sto[252] < det[252]  # paper start, state 253
    # one step from the goal: V = 0.8*500 + 0.1*(-5 + 0.9 V) + 0.1 * (side moves)
    # state 25 (2, 2) NW: sides 14 and 36 are one move from the goal too.
    m = waypoint_mdp(11, "stochastic")
    res = value_iteration(m)
    v14, v36, v25 = res.V[13], res.V[35], res.V[24]
    assert m.actions[res.policy[24]] == "NW"
    assert v25 == pytest.approx(0.8 * 500 + 0.1 * (-5 + 0.9 * v25) + 0.05 * (-5 + 0.9 * v14) + 0.05 * (-5 + 0.9 * v36))
