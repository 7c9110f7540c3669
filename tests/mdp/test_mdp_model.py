"""TabularMDP: construction, validation messages, derived quantities, Gymnasium round trip."""

import gymnasium
import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP


def two_state():
    # P[a, s, s'] and transition rewards r(s, a, s').
    P = np.array([[[0.5, 0.5], [0.0, 1.0]], [[1.0, 0.0], [0.2, 0.8]]])
    R = np.array([[[1.0, 3.0], [0.0, 2.0]], [[4.0, 0.0], [10.0, 0.0]]])
    return TabularMDP.from_dense(P, R, gamma=0.9, states=["a", "b"], actions=["x", "y"])


def test_expected_rewards_by_hand():
    m = two_state()
    # R(a, x) = 0.5*1 + 0.5*3 = 2;  R(b, y) = 0.2*10 + 0.8*0 = 2;  R(a, y) = 4;  R(b, x) = 2.
    np.testing.assert_allclose(m.R, [[2.0, 4.0], [2.0, 2.0]])
    np.testing.assert_allclose(m.dense_P()[1], [[1.0, 0.0], [0.2, 0.8]])
    np.testing.assert_allclose(m.dense_rewards()[0, 0], [1.0, 3.0])
    nxt, p, r = m.successors(1, 1)
    assert list(nxt) == [0, 1] and list(p) == [0.2, 0.8] and list(r) == [10.0, 0.0]


def test_expected_reward_matrix_form():
    P = np.array([[[1.0, 0.0], [0.0, 1.0]]])
    m = TabularMDP.from_dense(P, np.array([[3.0], [-1.0]]), gamma=0.5)
    np.testing.assert_allclose(m.R, [[3.0], [-1.0]])


def test_arrays_are_read_only():
    m = two_state()
    with pytest.raises(ValueError, match="read-only"):
        m.rewards[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        m.transitions.data[0] = 0.3


def test_labels_lookup():
    m = TabularMDP.from_dense(np.ones((1, 2, 2)) / 2, np.zeros((2, 1)), gamma=0.9, states=[10, 20])
    assert m.state_index(20) == 1 and m.state_index("20") == 1
    with pytest.raises(BadInput, match="unknown state label 30"):
        m.state_index(30)


def test_terminal_rows_get_self_loops_and_zero_reward():
    m = TabularMDP.from_transitions(2, 1, [0], [0], [1], [1.0], [5.0], gamma=1.0, terminal=[1])
    assert m.terminal.tolist() == [False, True]
    np.testing.assert_allclose(m.dense_P()[0], [[0, 1], [0, 1]])
    np.testing.assert_allclose(m.R, [[5.0], [0.0]])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(p=[0.5, 0.4]), r"state 0, action 0 sum to 0.9"),
        (dict(p=[1.2, -0.2]), r"negative probability -0.2 for state 0, action 0"),
        (dict(gamma=1.5), r"discount gamma must be a number in \[0, 1\], got 1.5"),
        (dict(s_next=[0, 0]), r"given more than once"),
        (dict(s_next=[0, 2]), r"next-state index 2 of transition 1 is outside 0..1"),
        (dict(states=["u", "u"]), r"duplicate state label 'u'"),
    ],
)
def test_validation_names_the_offender(kwargs, message):
    args = dict(s=[0, 0], a=[0, 0], s_next=[0, 1], p=[0.5, 0.5], r=[0.0, 0.0], gamma=0.9, states=None)
    args.update(kwargs)
    full = dict(args)
    full.setdefault("terminal", [1])
    with pytest.raises(BadInput, match=message):
        TabularMDP.from_transitions(2, 1, full["s"], full["a"], full["s_next"], full["p"], full["r"],
                                    gamma=full["gamma"], terminal=full["terminal"], states=full["states"])


def test_missing_row_of_live_state_is_an_error():
    with pytest.raises(BadInput, match="state 1, action 0 sum to 0"):
        TabularMDP.from_transitions(2, 1, [0], [0], [1], [1.0], [0.0], gamma=0.9)


def test_gymnasium_round_trip_frozen_lake():
    env = gymnasium.make("FrozenLake-v1", is_slippery=True)
    P = env.unwrapped.P
    m = TabularMDP.from_gymnasium(P, gamma=0.99)
    assert (m.n_states, m.n_actions) == (16, 4)
    # Holes and the goal are entered with terminated=True.
    assert sorted(np.flatnonzero(m.terminal)) == [5, 7, 11, 12, 15]
    # Slippery: from state 0 action 1 (down) the robot goes left/down/right with 1/3 each.
    dense = m.dense_P()
    np.testing.assert_allclose(dense[1, 0, [0, 1, 4]], [1 / 3, 1 / 3, 1 / 3])
    back = TabularMDP.from_gymnasium(m.to_gymnasium(), gamma=0.99)
    np.testing.assert_allclose(back.dense_P(), dense)
    np.testing.assert_allclose(back.R, m.R)
    # Reaching the goal (15) from 14 pays 1 with probability 1/3 under "right".
    assert m.R[14, 2] == pytest.approx(1 / 3)


def test_labels_whose_text_collides_are_refused():
    # 1 and "1" would both be the JSON key "1" of every result: one state's values would overwrite the other's.
    from coilbot.mdp.model import label_table, label_text

    with pytest.raises(BadInput, match=r"state labels 1 \(position 0\) and '1' \(position 2\) have the same text '1'"):
        label_table([1, "a", "1"], "state")
    with pytest.raises(BadInput, match="same text '7'"):
        TabularMDP.from_transitions(2, 1, [0, 1], [0, 0], [1, 1], [1, 1], [0, 0], gamma=0.9, states=[np.int64(7), "7"])
    assert label_table([1, "01", "a"], "state") == {1: 0, "01": 1, "a": 2}
    assert [label_text(x) for x in (1, np.int64(-3), "x")] == ["1", "-3", "x"]
