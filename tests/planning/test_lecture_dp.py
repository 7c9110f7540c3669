"""The worked numbers of the lecture's chapter "Dynamic Programming".

Lecture = seed ``000_...txt`` (ME5406 Part I).  Covered: iterative policy
evaluation of the equiprobable random policy on the 4×4 grid world (the V_k
tables and the hand computations of V_1(5), V_2(5), V_3(5)) with Sutton &
Barto Figure 4.1's converged values, greedy improvement at state 5, and
both Q-value-iteration tables of the cleaning robot.  Misprints are listed
in ``docs/lecture_errata.md``; each test says what the slide shows.

Sweep order.  The 4×4 tables are *synchronous* sweeps (V_{k+1} computed from
V_k only: the slide's V_2(5) and V_3(5) use V_1 and V_2 values of the
neighbours, and the tables are Sutton & Barto's, who sweep synchronously),
although the lecture's algorithm box is written in place.  The Q tables are
*in place*, state order then action order (the slide says so, and Q_1(2, -1)
= 0.5 uses the Q(1, -1) = 1 computed just before).  Both are checked below
against the alternative order, which does not reproduce the slides.
"""

import numpy as np
import pytest

from coilbot.mdp.examples import cleaning_robot, grid_world_4x4
from coilbot.planning import (
    backward_induction,
    evaluate_exact,
    greedy_policy,
    modified_policy_iteration,
    policy_evaluation,
    policy_iteration,
    q_value_iteration,
    value_iteration,
)

RANDOM = np.full((16, 4), 0.25)
UP, RIGHT, DOWN, LEFT = range(4)


def _grid(rows: str) -> np.ndarray:
    return np.array([[float(x) for x in r.split()] for r in rows.strip().splitlines()]).reshape(-1)


# -- Policy evaluation on the 4×4 grid world ---------------------------------------


def test_grid_4x4_layout():
    mdp = grid_world_4x4()
    assert mdp.states == tuple(range(16)) and mdp.actions == ("up", "right", "down", "left")
    assert np.flatnonzero(mdp.terminal).tolist() == [0, 15]
    assert mdp.gamma == 1.0
    np.testing.assert_array_equal(mdp.R[~mdp.terminal], -1.0)


def test_v1_v2_v3_of_state_5_by_hand():
    # V_1(5) = 0.25·1·[-1 + 0]·4 = -1.0; V_2(5) = 0.25·[-1 + (-1)]·4 = -2.0;
    # V_3(5) = 0.25·[-1 + V_2(1)] + 0.25·[-1 + V_2(6)] + 0.25·[-1 + V_2(4)] + 0.25·[-1 + V_2(9)].
    # Slide: "0.25·[-1 + (-1.7)]·2 + 0.25·[-1 + (-2.0)]·2 = -2.85 ≈ -2.9" — it uses the
    # rounded V_2(1) = V_2(4) = -1.7; exactly they are -1.75 and V_3(5) = -2.875 (≈ -2.9).
    res = policy_evaluation(grid_world_4x4(), RANDOM, sweep="sync", max_iter=3, trace=True)
    V = res.trace
    assert V[1][5] == -1.0 and V[2][5] == -2.0
    assert V[2][1] == V[2][4] == -1.75 and V[2][6] == V[2][9] == -2.0
    assert V[3][5] == pytest.approx(0.25 * (-1 - 1.75) * 2 + 0.25 * (-1 - 2.0) * 2, abs=1e-15)
    assert V[3][5] == pytest.approx(-2.875, abs=1e-15)
    assert round(V[3][5], 1) == -2.9


def test_policy_evaluation_sweeps_k0_to_k3_and_k10():
    res = policy_evaluation(grid_world_4x4(), RANDOM, sweep="sync", max_iter=10, trace=True)
    V = res.trace
    assert V.shape == (11, 16)
    np.testing.assert_array_equal(V[0], 0.0)  # the slide's "k = 1" table, all 0.0, is V_0
    # k = 1 (missing from the slides): -1 everywhere but the terminal corners.
    np.testing.assert_array_equal(V[1], np.where(np.isin(np.arange(16), [0, 15]), 0.0, -1.0))
    # k = 2: this is the table the slide labels "k = ∞"; the slide prints "2.0" at
    # state 5, which is -2.0 (sign lost).  -1.7 is -1.75 rounded, as S&B print it.
    k2 = _grid("""0.0 -1.7 -2.0 -2.0
                  -1.7 -2.0 -2.0 -2.0
                  -2.0 -2.0 -2.0 -1.7
                  -2.0 -2.0 -1.7 0.0""")
    np.testing.assert_allclose(V[2], k2, atol=0.051)
    # k = 3: the slide prints "2.0" at state 5, which is -2.9 (= -2.875); the rest match.
    k3 = _grid("""0.0 -2.4 -2.9 -3.0
                  -2.4 -2.9 -3.0 -2.9
                  -2.9 -3.0 -2.9 -2.4
                  -3.0 -2.9 -2.4 0.0""")
    np.testing.assert_allclose(V[3], k3, atol=0.051)
    # k = 10, as printed.
    k10 = _grid("""0.0 -6.1 -8.4 -9.0
                   -6.1 -7.7 -8.4 -8.4
                   -8.4 -8.4 -7.7 -6.1
                   -9.0 -8.4 -6.1 0.0""")
    np.testing.assert_allclose(V[10], k10, atol=0.051)
    assert res.deltas[0] == 1.0 and res.deltas[1] == 1.0  # |V_1 - V_0| and |V_2 - V_1| at state 5


def _sync_sweep_numpy(mdp, V):
    """One synchronous sweep of the random policy from mdp.P and mdp.R only."""
    new = np.mean([mdp.R[:, a] + mdp.gamma * (mdp.P[a] @ V) for a in range(mdp.n_actions)], axis=0)
    return np.where(mdp.terminal, 0.0, new)


def test_sweeps_match_a_numpy_reference():
    mdp = grid_world_4x4()
    res = policy_evaluation(mdp, RANDOM, sweep="sync", max_iter=10, trace=True)
    V = np.zeros(16)
    for k in range(1, 11):
        V = _sync_sweep_numpy(mdp, V)
        np.testing.assert_allclose(res.trace[k], V, atol=1e-12)


def test_in_place_sweeps_do_not_reproduce_the_tables_but_converge_to_the_same_values():
    # In place, state order: V_1(2) already sees V_1(1) = -1, so V_1(2) = -1.25, not the -1
    # of the synchronous table.
    mdp = grid_world_4x4()
    first = policy_evaluation(mdp, RANDOM, sweep="in-place", max_iter=1, trace=True).trace[1]
    assert first[1] == -1.0 and first[2] == -1.25 and first[5] == -1.5
    sync = policy_evaluation(mdp, RANDOM, sweep="sync", theta=1e-10)
    inplace = policy_evaluation(mdp, RANDOM, sweep="in-place", theta=1e-10)
    np.testing.assert_allclose(inplace.V, sync.V, atol=1e-8)
    assert inplace.iterations < sync.iterations  # Gauss-Seidel converges faster here


# Sutton & Barto (2nd ed.) Figure 4.1, k = ∞.  The slide labelled "k = ∞" shows the k = 2
# table instead (see above).
SB_V = _grid("""  0 -14 -20 -22
                -14 -18 -20 -20
                -20 -20 -18 -14
                -22 -20 -14   0""")


def test_sutton_barto_figure_4_1_converged_values():
    mdp = grid_world_4x4()
    exact = evaluate_exact(mdp, RANDOM)
    np.testing.assert_allclose(exact.V, SB_V, atol=1e-9)  # the values are integers exactly
    it = policy_evaluation(mdp, RANDOM, sweep="sync", theta=1e-10)
    assert it.converged
    np.testing.assert_allclose(it.V, SB_V, atol=1e-7)
    assert it.deltas[-1] < 1e-10 <= it.deltas[-2]


def test_greedy_policy_of_random_values_is_optimal():
    # S&B Figure 4.1, right column: greedy w.r.t. v_random is optimal; ties at every
    # state whose two moves towards the nearest corner are equally short.
    mdp = grid_world_4x4()
    g = greedy_policy(mdp, SB_V)
    pe = evaluate_exact(mdp, g.policy)
    np.testing.assert_allclose(pe.V, -_distance_to_corner(), atol=1e-12)
    assert g.tied_actions(1) == (LEFT,)
    assert g.tied_actions(5) == (UP, LEFT)
    assert g.tied_actions(6) == (DOWN, LEFT)  # neighbours 10 and 5 at -18, 2 and 7 at -20


def _distance_to_corner() -> np.ndarray:
    r, c = np.divmod(np.arange(16), 4)
    return np.minimum(r + c, (3 - r) + (3 - c)).astype(float)


# -- Greedy improvement at state 5 ------------------------------------------------


K10 = _grid("""0.0 -6.1 -8.4 -9.0
               -6.1 -7.7 -8.4 -8.4
               -8.4 -8.4 -7.7 -6.1
               -9.0 -8.4 -6.1 0.0""")


def test_greedy_improvement_at_state_5_from_the_slide_values():
    # π'(5) = argmax_a [-1 + v_π(s')]_{s' = 1, 4, 6, 9} = {up, left};
    # q(5, up) = -1 - 6.1 = -7.1 > -7.7 = v_π(5) (same for left).
    mdp = grid_world_4x4()
    g = greedy_policy(mdp, K10)
    assert g.tied_actions(5) == (UP, LEFT)
    assert mdp.actions[g.policy[5]] == "up"  # ties go to the first action in label order
    assert g.Q[5, UP] == pytest.approx(-7.1, abs=1e-12) and g.Q[5, LEFT] == pytest.approx(-7.1, abs=1e-12)
    np.testing.assert_allclose(g.Q[5, [RIGHT, DOWN]], [-9.4, -9.4], atol=1e-12)
    assert g.Q[5, UP] > K10[5]


def test_greedy_improvement_at_state_5_from_the_computed_v10():
    mdp = grid_world_4x4()
    V10 = policy_evaluation(mdp, RANDOM, sweep="sync", max_iter=10).V
    g = greedy_policy(mdp, V10)
    assert g.tied_actions(5) == (UP, LEFT)
    assert round(g.Q[5, UP], 1) == -7.1 and round(V10[5], 1) == -7.7
    # π(5) = right in the slide's assumption; the improved action is strictly better:
    assert g.Q[5, UP] > V10[5] and g.Q[5, UP] > g.Q[5, RIGHT]


def test_policy_and_value_iteration_on_4x4_reach_the_shortest_paths():
    mdp = grid_world_4x4()
    vi = value_iteration(mdp, theta=1e-12)
    np.testing.assert_allclose(vi.V, -_distance_to_corner(), atol=1e-12)
    assert vi.iterations == 4  # 3 sweeps to settle the farthest states, 1 to see no change
    # γ = 1: policy iteration must start from a policy that terminates: its default one,
    # or a given one (always left, then up in column 0).
    np.testing.assert_allclose(policy_iteration(mdp).V, -_distance_to_corner(), atol=1e-9)
    start = np.where(np.arange(16) % 4 == 0, UP, LEFT)
    pi = policy_iteration(mdp, policy0=start)
    np.testing.assert_allclose(pi.V, -_distance_to_corner(), atol=1e-9)
    # At state 5 up and left tie; policy iteration keeps the incumbent (left) rather than cycle.
    assert pi.converged and mdp.actions[pi.policy[5]] == "left" and set(pi.tied_actions(5)) == {UP, LEFT}
    mpi = modified_policy_iteration(mdp.with_gamma(0.999), m=3, theta=1e-12)
    np.testing.assert_allclose(mpi.V, value_iteration(mdp.with_gamma(0.999), theta=1e-12).V, atol=1e-9)


# -- Q-value iteration on the cleaning robot --------------------------------------

# Deterministic robot, γ = 0.5: rows Q_k, pairs (Q(s, -1), Q(s, +1)) for s = 0..5.
DET_TABLE = {
    0: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
    1: [0, 0, 1, 0, 0.5, 0, 0.25, 0, 0.125, 5, 0, 0],
    # Slide prints Q_2(3, +1) = 0.250; it is 0.5·max Q(4, ·) = 0.5·5 = 2.5 (the next entry of
    # the same row, Q_2(4, -1) = 1.25 = 0.5·2.5, and the Q_3 row confirm it).
    2: [0, 0, 1, 0.25, 0.5, 0.125, 0.25, 2.5, 1.25, 5, 0, 0],
    3: [0, 0, 1, 0.25, 0.5, 1.25, 0.625, 2.5, 1.25, 5, 0, 0],
    4: [0, 0, 1, 0.625, 0.5, 1.25, 0.625, 2.5, 1.25, 5, 0, 0],
    5: [0, 0, 1, 0.625, 0.5, 1.25, 0.625, 2.5, 1.25, 5, 0, 0],
}

# Stochastic robot (0.8 / 0.15 / 0.05), γ = 0.5, printed to 3 decimals.
STO_TABLE = {
    1: [0, 0, 0.800, 0.110, 0.320, 0.044, 0.128, 0.018, 0.301, 4.026, 0, 0],
    # Slide prints Q_2(1, -1) = 8.868: it is 0.8·(1 + 0) + 0.15·0.5·max Q(1, ·) + 0.05·0.5·max Q(2, ·)
    # = 0.8 + 0.15·0.5·0.8 + 0.05·0.5·0.32 = 0.868.
    2: [0, 0, 0.868, 0.243, 0.374, 0.101, 0.260, 1.639, 1.208, 4.343, 0, 0],
    3: [0, 0, 0.874, 0.265, 0.419, 0.709, 0.515, 1.878, 1.327, 4.373, 0, 0],
    4: [0, 0, 0.883, 0.400, 0.453, 0.826, 0.581, 1.911, 1.342, 4.376, 0, 0],
    12: [0, 0, 0.888, 0.458, 0.467, 0.852, 0.594, 1.915, 1.344, 4.376, 0, 0],
    22: [0, 0, 0.888, 0.458, 0.467, 0.852, 0.594, 1.915, 1.344, 4.376, 0, 0],
}


def _q_inplace_reference(mdp, sweeps):
    """The lecture's box, literally: loop over (s, a) in state then action order, in place."""
    Q = np.zeros((mdp.n_states, mdp.n_actions))
    out = [Q.copy()]
    for _ in range(sweeps):
        for s in range(mdp.n_states):
            if mdp.terminal[s]:
                continue
            for a in range(mdp.n_actions):
                nxt, p, r = mdp.successors(s, a)
                best = np.where(mdp.terminal[nxt], 0.0, Q[nxt].max(axis=1))
                Q[s, a] = float(np.sum(p * (r + mdp.gamma * best)))
        out.append(Q.copy())
    return np.array(out)


def test_q_value_iteration_k1_hand_computations():
    # Deterministic: Q(0, 1) = 0, Q(1, -1) = 1 + 0.5·max[0, 0] = 1, Q(1, 1) = 0,
    # Q(2, -1) = 0 + 0.5·max[Q(1, -1), Q(1, 1)] = 0.5; k = 2: Q(1, 1) = 0.5·max[0.5, 0] = 0.25.
    det = q_value_iteration(cleaning_robot(), sweep="in-place", max_iter=2, trace=True).trace
    assert det[1][0, 1] == 0 and det[1][1, 0] == 1 and det[1][1, 1] == 0 and det[1][2, 0] == 0.5
    assert det[2][1, 1] == 0.25
    # Stochastic: Q(1, -1) = 0.8(1 + 0) + 0.15·0.5·0 + 0.05·0.5·0 = 0.8;
    # Q(1, 1) = 0.05(1 + 0) + 0.15·0.5·max[0.8, 0] + 0.8·0.5·0 = 0.11.
    sto = q_value_iteration(cleaning_robot(stochastic=True), sweep="in-place", max_iter=1, trace=True).trace
    assert sto[1][1, 0] == pytest.approx(0.8, abs=1e-15)
    assert sto[1][1, 1] == pytest.approx(0.11, abs=1e-15)


def test_q_value_iteration_deterministic_table():
    mdp = cleaning_robot()
    res = q_value_iteration(mdp, sweep="in-place", theta=1e-10, trace=True)
    assert res.iterations == 5  # Q_5 = Q_4: the fifth sweep changes nothing and stops
    assert res.converged and res.deltas[-1] == 0.0
    for k, row in DET_TABLE.items():
        np.testing.assert_allclose(res.trace[k].reshape(-1), row, atol=1e-15, err_msg=f"Q_{k}")
    np.testing.assert_allclose(res.trace, _q_inplace_reference(mdp, 5), atol=1e-15)
    assert [mdp.actions[a] for a in res.policy[1:5]] == [-1, 1, 1, 1]


def test_q_value_iteration_stochastic_table():
    mdp = cleaning_robot(stochastic=True)
    res = q_value_iteration(mdp, sweep="in-place", theta=1e-300, max_iter=22, trace=True)
    for k, row in STO_TABLE.items():
        np.testing.assert_allclose(res.trace[k].reshape(-1), row, atol=5e-4 + 1e-12, err_msg=f"Q_{k}")
    np.testing.assert_allclose(res.trace, _q_inplace_reference(mdp, 22), atol=1e-14)
    assert res.deltas[21] < 1e-15  # by Q_22 the table has stopped changing to machine precision
    assert [mdp.actions[a] for a in res.policy[1:5]] == [-1, 1, 1, 1]
    # The fixed point is q* of the optimal policy, which is the policy of the Bellman slide:
    # Q*(1,-1), Q*(2,1), Q*(3,1), Q*(4,1) are its q_π (0.89, 0.85, 1.92, 4.38).
    q_pi = np.array([202996, 194852, 437908, 1000484]) / 228625
    np.testing.assert_allclose(res.Q[[1, 2, 3, 4], [0, 1, 1, 1]], q_pi, atol=1e-13)


def test_synchronous_q_iteration_does_not_give_the_slide_rows():
    # Synchronously, Q_1(2, -1) = 0.5·max Q_0(1, ·) = 0, not the slide's 0.5: the slide is in place.
    det = q_value_iteration(cleaning_robot(), sweep="sync", max_iter=1, trace=True).trace
    assert det[1][2, 0] == 0.0 and det[1][1, 0] == 1.0
    # Both orders reach the same fixed point.
    a = q_value_iteration(cleaning_robot(stochastic=True), sweep="sync", theta=1e-13).Q
    b = q_value_iteration(cleaning_robot(stochastic=True), sweep="in-place", theta=1e-13).Q
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_value_iteration_v_form_agrees_with_q_form():
    for stochastic in (False, True):
        mdp = cleaning_robot(stochastic=stochastic)
        q = q_value_iteration(mdp, sweep="in-place", theta=1e-13)
        v = value_iteration(mdp, sweep="in-place", theta=1e-13)
        np.testing.assert_allclose(v.V, q.Q.max(axis=1), atol=1e-12)
        np.testing.assert_array_equal(v.policy, q.policy)


def test_finite_horizon_returns_of_the_robot():
    # Three decisions from state 2: right, right, right earns the return 1.25 of the "Value
    # Functions" slide; with two decisions the can is out of reach and going left to the
    # charger, 0 + 0.5·1 = 0.5, is best.
    mdp = cleaning_robot()
    bi = backward_induction(mdp, 3)
    np.testing.assert_allclose(bi.V[0], [0, 1, 1.25, 2.5, 5, 0], atol=1e-15)
    assert bi.V[1][2] == 0.5 and mdp.actions[bi.policy[1][2]] == -1
    assert [mdp.actions[a] for a in bi.policy[0][1:5]] == [-1, 1, 1, 1]


def test_synchronous_q_iteration_is_backward_induction():
    # Q_k of synchronous sweeps from Q_0 = 0 is the k-stage optimal Q.
    mdp = cleaning_robot(stochastic=True)
    tr = q_value_iteration(mdp, sweep="sync", theta=1e-300, max_iter=6, trace=True).trace
    for k in range(1, 7):
        np.testing.assert_allclose(tr[k], backward_induction(mdp, k).Q[0], atol=1e-14)
