"""Waypoint and lattice MDP builders: sizes, hand-checked rows, obstacles, goal."""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, WAYPOINT_ACTIONS
from coilbot.mdp.builders import (
    OFF,
    lattice_label,
    lattice_mdp,
    paper_goal,
    paper_start,
    waypoint_label,
    waypoint_mdp,
)


def row(mdp, state, action):
    """{next-state label: (probability, reward)} of one (state, action)."""
    nxt, p, r = mdp.successors(mdp.state_index(state), mdp.action_index(action))
    return {mdp.states[k]: (float(pp), float(rr)) for k, pp, rr in zip(nxt, p, r)}


@pytest.mark.parametrize(("n", "W"), [(11, 265), (4, 41), (1, 5)])
@pytest.mark.parametrize("case", ["deterministic", "stochastic"])
def test_waypoint_states_in_paper_order_then_off(n, W, case):
    m = waypoint_mdp(n, case)
    assert m.n_states == W + 1
    assert m.states[:W] == tuple(range(1, W + 1))
    assert m.states[W] == OFF
    assert m.actions == WAYPOINT_ACTIONS
    P = m.dense_P()
    np.testing.assert_allclose(P.sum(axis=2), 1.0, atol=1e-12)
    # terminal: the goal (centre of coil (1,1) = state n + 2) and "off"
    assert set(np.array(m.states, dtype=object)[m.terminal]) == {n + 2, OFF}


def test_paper_numbering_helpers():
    # Row 0 holds 1..12, row 1 13..23; row 21 starts after 11*12 + 10*11 = 242.
    assert paper_start(11) == (21, 21) and waypoint_label(11, 21, 21) == 253
    assert paper_goal(11) == (1, 1) and waypoint_label(11, 1, 1) == 13
    # The paper's example: 138 is the last centre of row 11, 85 is (7, 7).
    assert waypoint_label(11, 11, 21) == 138 and waypoint_label(11, 7, 7) == 85
    assert paper_start(4) == (7, 7) and waypoint_label(4, 7, 7) == 4 * 5 + 3 * 4 + 4


def test_deterministic_hand_rows():
    m = waypoint_mdp(11)
    # 138 = (11, 21): NW -> (10, 20) = 116 + 10 = 126; NE -> (10, 22) = 127.
    assert row(m, 138, "NW") == {126: (1.0, -5.0)}
    assert row(m, 138, "NE") == {127: (1.0, -5.0)}
    assert row(m, 138, "SW") == {149: (1.0, -5.0)}
    assert row(m, 138, "STAY") == {138: (1.0, -5.0)}
    # corner state 1 = (0, 0): NE leaves the board, SE enters the goal (1, 1) = 13
    assert row(m, 1, "NE") == {OFF: (1.0, -500.0)}
    assert row(m, 1, "NW") == {OFF: (1.0, -500.0)}
    assert row(m, 1, "SE") == {13: (1.0, 500.0)}
    assert m.R[m.state_index(1), m.action_index("SE")] == 500.0


def test_stochastic_hand_rows():
    m = waypoint_mdp(11, "stochastic")
    # intended NW 0.8, no motion 0.1, neighbouring diagonals NE and SW 0.05 each
    assert row(m, 138, "NW") == {126: (0.8, -5.0), 138: (0.1, -5.0), 127: (0.05, -5.0), 149: (0.05, -5.0)}
    # 127 = (10, 22) on the right edge: NE (0.8) and SE (0.05) leave, NW (0.05) reaches (9, 21) = 115
    r = row(m, 127, "NE")
    assert r == {OFF: (pytest.approx(0.85), -500.0), 127: (0.1, -5.0), 115: (0.05, -5.0)}
    assert m.R[m.state_index(127), m.action_index("NE")] == pytest.approx(0.85 * -500 + 0.15 * -5)
    # STAY always stays, even with slip
    assert row(m, 138, "STAY") == {138: (1.0, -5.0)}
    # into the goal from (2, 2) = 25 by NW, with slip: NE -> (1, 3) = 14, SW -> (3, 1) = 36
    assert row(m, 25, "NW") == {13: (0.8, 500.0), 25: (0.1, -5.0), 14: (0.05, -5.0), 36: (0.05, -5.0)}


def test_custom_rewards_and_slip():
    m = waypoint_mdp(4, "stochastic", step_reward=-15, goal_reward=10, edge_reward=-7, gamma=0.5, slip=(0.6, 0.2, 0.1))
    assert m.gamma == 0.5
    # 4x4: row 0 holds 1..5, row 1 6..9; state 1 SE -> 6 = (1, 1) goal
    assert row(m, 1, "SE") == {6: (0.6, 10.0), 1: (0.2, -15.0), OFF: (pytest.approx(0.2), -7.0)}


def test_obstacles_block_and_are_unreachable():
    m = waypoint_mdp(11, obstacles=[126])
    assert row(m, 138, "NW") == {138: (1.0, -5.0)}  # blocked: stays put
    assert m.terminal[m.state_index(126)]
    P = m.dense_P()
    into = P[:, ~m.terminal, m.state_index(126)]
    assert into.max() == 0.0  # no non-terminal state can reach the obstacle
    m1 = waypoint_mdp(11, "stochastic", obstacles=[126])
    assert row(m1, 138, "NW") == {138: (pytest.approx(0.9), -5.0), 127: (0.05, -5.0), 149: (0.05, -5.0)}
    ms = waypoint_mdp(11, "stochastic", obstacles=[126, (12, 20)])  # a paper number and a lattice point
    # (12, 20) = 149 is blocked too, so the SW slip also stays
    assert row(ms, 138, "NW") == {138: (pytest.approx(0.95), -5.0), 127: (0.05, -5.0)}


def test_goal_choice_and_bad_inputs():
    m = waypoint_mdp(11, goal=85)
    assert m.terminal[m.state_index(85)] and not m.terminal[m.state_index(13)]
    # entering 85 from (8, 8) = 93 + 4 = 97 by NW
    assert row(m, 97, "NW") == {85: (1.0, 500.0)}
    with pytest.raises(BadInput, match="obstacle"):
        waypoint_mdp(11, goal=85, obstacles=[85])
    with pytest.raises(BadInput, match="1..265"):
        waypoint_mdp(11, obstacles=[266])
    with pytest.raises(BadInput, match="edge midpoint"):
        waypoint_mdp(11, goal=(0, 1))
    with pytest.raises(BadInput, match="case"):
        waypoint_mdp(11, "slippery")
    with pytest.raises(BadInput, match="slip"):
        waypoint_mdp(11, "stochastic", slip=(0.8, 0.1, 0.1))


def test_outcomes_callable_replaces_slip():
    def half_lost(r, c, action):
        if action == "STAY":
            return [((r, c), 1.0)]
        # the physics engineer's model may send the robot off the board (None)
        # or to any waypoint, with repeated destinations
        return [((r, c), 0.25), ((r, c), 0.25), (None, 0.5)]

    m = waypoint_mdp(4, outcomes=half_lost)
    assert row(m, 10, "NE") == {10: (0.5, -5.0), OFF: (0.5, -500.0)}
    assert m.name == "waypoint-4x4-custom"

    def to_midpoint(r, c, action):
        return [((r, c + 1), 1.0)]

    with pytest.raises(BadInput, match="not a state"):
        waypoint_mdp(4, outcomes=to_midpoint)

    def bad_sum(r, c, action):
        return [((r, c), 0.7)]

    with pytest.raises(BadInput, match="sum to"):
        waypoint_mdp(4, outcomes=bad_sum)


def _dense_value_iteration(mdp, sweeps=500):
    # Reference backup, written out densely: V = max_a sum_s' P (r + gamma V).
    P, Rw = mdp.dense_P(), mdp.dense_rewards()
    V = np.zeros(mdp.n_states)
    for _ in range(sweeps):
        Q = (P * (Rw + mdp.gamma * V[None, None, :])).sum(axis=2).T
        V = np.where(mdp.terminal, 0.0, Q.max(axis=1))
    return V


def test_deterministic_values_match_closed_form():
    m = waypoint_mdp(4)
    V = _dense_value_iteration(m)
    # From the paper start (7, 7) = state 36 the goal (1, 1) is 6 diagonal moves away:
    # five steps at -5 then +500 on the sixth.
    k = 6
    expected = sum(-5 * 0.9**j for j in range(k - 1)) + 500 * 0.9 ** (k - 1)
    assert V[m.state_index(36)] == pytest.approx(expected, rel=1e-9)
    assert V[m.state_index(6)] == 0.0 and V[m.state_index(OFF)] == 0.0


def test_lattice_mdp_layout_and_rows():
    m = lattice_mdp(11)
    assert m.n_states == 23 * 23 + 1 and m.states[-1] == OFF
    assert m.states[5 * 23 + 7] == "5,7" == lattice_label(5, 7)
    assert m.actions == LATTICE_ACTIONS
    np.testing.assert_allclose(m.dense_P().sum(axis=2), 1.0, atol=1e-12)
    assert row(m, "0,0", "N") == {OFF: (1.0, -1.0)}
    assert row(m, "0,1", "W") == {"0,0": (1.0, -0.01)}
    assert row(m, "2,2", "NW") == {"1,1": (1.0, 1.0)}
    assert m.terminal[m.state_index("1,1")] and m.terminal.sum() == 2
    s = lattice_mdp(11, "stochastic")
    assert row(s, "5,5", "N") == {"4,5": (0.8, -0.01), "5,5": (0.1, -0.01), "4,4": (0.05, -0.01), "4,6": (0.05, -0.01)}
    # corner of the lattice, moving NW: intended, N and W all leave
    assert row(s, "0,0", "NW") == {OFF: (pytest.approx(0.9), -1.0), "0,0": (0.1, -0.01)}
    np.testing.assert_allclose(s.dense_P().sum(axis=2), 1.0, atol=1e-12)


def test_lattice_obstacles_goal_and_paper_rewards():
    m = lattice_mdp(4, goal="3,3", obstacles=[(3, 2), "2,3"], step_reward=-5, goal_reward=500, edge_reward=-500)
    assert row(m, "3,1", "E") == {"3,1": (1.0, -5.0)}
    assert row(m, "2,2", "SE") == {"3,3": (1.0, 500.0)}
    assert m.terminal[m.state_index("3,2")] and m.terminal[m.state_index("2,3")]
    with pytest.raises(BadInput, match="lattice point"):
        lattice_mdp(4, obstacles=["a,b"])
    with pytest.raises(BadInput, match="off the"):
        lattice_mdp(4, goal=(9, 9))
