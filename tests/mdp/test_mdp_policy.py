"""coilbot.mdp.policy and the sampling/removal methods of TabularMDP, on hand-computed examples."""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.builders import lattice_mdp, waypoint_mdp
from coilbot.mdp.model import TabularMDP, sample_index
from coilbot.mdp.policy import TIE_TOL, as_policy_matrix, greedy_from_q, greedy_path


def chain():
    """States a, b, c, end on a line (end terminal); R: right w.p. 0.7, else stay; L: left (a stays); F: 0.5 / 0.5."""
    rows = []
    for x in range(3):
        rows += [(x, 0, x, 0.3), (x, 0, x + 1, 0.7), (x, 1, max(x - 1, 0), 1.0), (x, 2, x, 0.5), (x, 2, x + 1, 0.5)]
    s, a, n, p = zip(*rows)
    return TabularMDP.from_transitions(4, 3, s, a, n, p, np.zeros(len(p)), gamma=0.9, terminal=[3],
                                       states=["a", "b", "c", "end"], actions=["R", "L", "F"], name="chain")


# -- greedy_from_q ------------------------------------------------------------------------------


def test_greedy_ties_by_hand():
    Q = np.array([[1.0, 3.0, 3.0], [2.0, 2.0 + 1e-12, 0.0], [5.0, 5.0, 5.0]])
    terminal = np.array([False, False, True])
    policy, ties = greedy_from_q(Q, terminal)
    # Row 0: actions 1 and 2 tie exactly; row 1: 2 and 2 + 1e-12 tie within TIE_TOL; row 2 is terminal.
    assert policy.tolist() == [1, 0, 0]
    assert ties.tolist() == [[False, True, True], [True, True, False], [False, False, False]]
    exact, exact_ties = greedy_from_q(Q, terminal, tol=0.0)
    # Exact maxima only: 2 + 1e-12 beats 2, the learners' np.argmax.
    assert exact.tolist() == [1, 1, 0] and exact_ties[1].tolist() == [False, True, False]
    assert exact[:2].tolist() == np.argmax(Q, axis=1)[:2].tolist()


def test_tie_tolerance_is_relative_to_the_value():
    # 1e-7 apart at -500: within 1e-9 * 500 = 5e-7, so a tie for planners (first action); not for learners.
    Q = np.array([[-500.0000001, -500.0]])
    assert greedy_from_q(Q)[0].tolist() == [0] and greedy_from_q(Q)[1].tolist() == [[True, True]]
    assert greedy_from_q(Q, tol=0.0)[0].tolist() == [1]
    assert TIE_TOL == 1e-9


# -- as_policy_matrix ----------------------------------------------------------------------------


def test_action_indices_become_one_hot_rows():
    m = chain()
    pi = as_policy_matrix([0, 1, 2, 0], m)
    np.testing.assert_array_equal(pi, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0]])
    np.testing.assert_array_equal(as_policy_matrix(np.array([0.0, 1.0, 2.0, 0.0]), m), pi)  # integral floats
    with pytest.raises(BadInput, match="action index in 0..2"):
        as_policy_matrix([0, 3, 0, 0], m)
    with pytest.raises(BadInput, match="action index in 0..2"):
        as_policy_matrix([0, 0.5, 0, 0], m)
    with pytest.raises(BadInput, match="dtype bool"):
        as_policy_matrix(np.array([True, False, True, False]), m)
    with pytest.raises(BadInput, match=r"shape \(3,\)"):
        as_policy_matrix([0, 1, 2], m)


def test_dict_policies_use_labels_and_default_to_the_first_action():
    m = chain()
    pi = as_policy_matrix({"b": "L", "c": {"R": 0.25, "F": 0.75}}, m)
    np.testing.assert_array_equal(pi, [[1, 0, 0], [0, 1, 0], [0.25, 0, 0.75], [1, 0, 0]])
    with pytest.raises(BadInput, match="unknown action label 'X'"):
        as_policy_matrix({"a": "X"}, m)
    with pytest.raises(BadInput, match="needs an MDP"):
        as_policy_matrix({0: 1}, (4, 3))


def test_probability_rows_checked_except_at_terminal_states():
    m = chain()
    pi = np.array([[0.5, 0.5, 0.0], [0.0, 1.0, 0.0], [1 / 3, 1 / 3, 1 / 3], [0.0, 0.0, 0.0]])
    out = as_policy_matrix(pi, m)
    np.testing.assert_array_equal(out, pi)
    assert out is not pi
    bad = pi.copy()
    bad[1] = [0.5, 0.4, 0.0]
    with pytest.raises(BadInput, match="state 'b' sum to 0.9, expected 1"):
        as_policy_matrix(bad, m)
    # Without a model every row counts, the all-zero last row included.
    with pytest.raises(BadInput, match="state 3 sum to 0, expected 1"):
        as_policy_matrix(pi, (4, 3))
    neg = pi.copy()
    neg[0] = [1.5, -0.5, 0.0]
    with pytest.raises(BadInput, match="non-negative"):
        as_policy_matrix(neg, m)


# -- greedy_path --------------------------------------------------------------------------------


def test_greedy_path_reaches_cycles_and_stops_at_the_cap():
    m = chain()
    # R: the most likely successor (0.7) is one step right.
    assert greedy_path(m, [0, 0, 0, 0], 0) == ([0, 1, 2, 3], True)
    # L at b sends a back... and R at a forward again: b a b is a cycle.
    assert greedy_path(m, [0, 1, 0, 0], 1) == ([1, 0, 1], False)
    # F splits 0.5 / 0.5: the lower state index wins the tie, so F at b stays at b.
    assert greedy_path(m, [0, 2, 0, 0], 1) == ([1, 1], False)
    assert greedy_path(m, [0, 0, 0, 0], 0, cap=2) == ([0, 1, 2], False)
    assert greedy_path(m, [0, 0, 0, 0], 3) == ([3], True)  # starts at the terminal


# -- TabularMDP: cumulative rows, sampling, removing an action ------------------------------------


def test_cumprob_by_hand_and_read_only():
    m = chain()
    # Row (a, R): 0.3 stay, 0.7 right; row (a, L): one entry; row (a, F): 0.5, 0.5.
    np.testing.assert_array_equal(m.cumprob[:5], [0.3, 1.0, 1.0, 0.5, 1.0])
    assert m.cumprob is m.cumprob  # cached
    with pytest.raises(ValueError, match="read-only"):
        m.cumprob[0] = 0.0


def test_cumprob_is_the_per_row_cumsum_bit_for_bit():
    rng = np.random.default_rng(1)
    P = rng.random((5, 40, 40)) * (rng.random((5, 40, 40)) < 0.3)
    P[:, :, 0] += 1e-3
    P /= P.sum(axis=2, keepdims=True)
    for mdp in (TabularMDP.from_dense(P, np.zeros((40, 5)), gamma=0.9), lattice_mdp(4, "stochastic"),
                waypoint_mdp(3, "stochastic", slip=(0.7, 0.1, 0.1))):
        T = mdp.transitions
        ref = np.empty(T.nnz)
        for row in range(T.shape[0]):
            lo, hi = T.indptr[row], T.indptr[row + 1]
            ref[lo:hi] = np.cumsum(T.data[lo:hi])
        assert np.array_equal(mdp.cumprob, ref)


def test_sample_picks_by_the_cumulative_row():
    m = chain()
    # (b, R): entries b (0.3), c (0.7) -> u < 0.3 stays, else moves.
    assert m.sample(1, 0, 0.0) == (1, 0.0)
    assert m.sample(1, 0, np.nextafter(0.3, 0)) == (1, 0.0)
    assert m.sample(1, 0, 0.3) == (2, 0.0)
    assert m.sample(1, 0, 0.999999) == (2, 0.0)
    # A draw at or above a row's rounded total still lands on the last entry.
    assert sample_index(np.array([0.2, 0.6, 0.9999999999]), 0, 3, 0.99999999999) == 2
    assert sample_index(np.array([0.0, 0.5]), 0, 2, 0.0) == 1  # a zero-probability entry is never drawn


def test_without_action_removes_rows_and_renumbers():
    m = chain()
    two = m.without_action("L")
    assert two.actions == ("R", "F") and two.n_actions == 2 and two.name == "chain without L"
    for s in range(4):
        for new, old in ((0, 0), (1, 2)):
            for x, y in zip(two.successors(s, new), m.successors(s, old)):
                np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(two.terminal, m.terminal)
    assert two.states == m.states and two.gamma == m.gamma
    only_f = two.without_action("R")
    assert only_f.actions == ("F",)
    with pytest.raises(BadInput, match="only action"):
        only_f.without_action("F")
