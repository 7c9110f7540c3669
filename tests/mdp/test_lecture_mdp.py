"""The worked numbers of the lecture's chapter "Markov Decision Processes".

Lecture = seed ``000_...txt`` (ME5406 Part I).  Slides are named by the
section of the lecture's navigation bar they sit under, since the PDF
extraction lost the page numbers.  Misprinted slide values are listed in
``docs/lecture_errata.md``; each test below that meets one says what the
slide shows.
"""

import numpy as np
import pytest

from coilbot.mdp.examples import cleaning_robot, grid_world_4x3
from coilbot.mdp.model import TabularMDP
from coilbot.planning import evaluate_exact, policy_evaluation, q_value_iteration, value_iteration

LEFT, RIGHT = 0, 1  # action indices of the labels -1 and +1


def _row(mdp, s, a):
    """Dense distribution of s' for (s, a), as a dict {s': p}."""
    nxt, p, _ = mdp.successors(mdp.state_index(s), mdp.action_index(a))
    return {mdp.states[n]: float(q) for n, q in zip(nxt, p)}


# -- "Elements": transition and reward functions --------------------------------


def test_deterministic_transition_function_table():
    # f̄(0, ±1) = 0, f̄(1, +1) = 2, f̄(1, -1) = 0, ..., f̄(4, +1) = 5, f̄(5, ±1) = 5.
    mdp = cleaning_robot()
    expected = {(0, -1): 0, (0, 1): 0, (1, 1): 2, (1, -1): 0, (2, 1): 3, (2, -1): 1,
                (3, 1): 4, (3, -1): 2, (4, 1): 5, (4, -1): 3, (5, -1): 5, (5, 1): 5}
    for (s, a), s2 in expected.items():
        assert _row(mdp, s, a) == {s2: 1.0}


def test_deterministic_reward_function():
    # r̄(1, -1, 0) = 1, r̄(4, +1, 5) = 5, 0 for every other (s, a, s').
    mdp = cleaning_robot()
    rewards = mdp.dense_rewards()
    nonzero = {(int(a), int(s), int(s2)) for a, s, s2 in zip(*np.nonzero(rewards))}
    assert nonzero == {(LEFT, 1, 0), (RIGHT, 4, 5)}
    assert rewards[LEFT, 1, 0] == 1.0 and rewards[RIGHT, 4, 5] == 5.0


def test_stochastic_transition_example_f_2_1():
    # f(2, 1, 3) = 0.8, f(2, 1, 2) = 0.15, f(2, 1, 1) = 0.05.
    assert _row(cleaning_robot(stochastic=True), 2, 1) == {1: 0.05, 2: 0.15, 3: 0.8}


def test_stochastic_transition_table_of_the_value_iteration_slide():
    # The full f(s, a, s') table, rows (s, a) in the slide's order.
    table = {
        (0, -1): [1, 0, 0, 0, 0, 0], (1, -1): [0.8, 0.15, 0.05, 0, 0, 0],
        (2, -1): [0, 0.8, 0.15, 0.05, 0, 0], (3, -1): [0, 0, 0.8, 0.15, 0.05, 0],
        (4, -1): [0, 0, 0, 0.8, 0.15, 0.05], (5, -1): [0, 0, 0, 0, 0, 1],
        (0, 1): [1, 0, 0, 0, 0, 0], (1, 1): [0.05, 0.15, 0.8, 0, 0, 0],
        (2, 1): [0, 0.05, 0.15, 0.8, 0, 0], (3, 1): [0, 0, 0.05, 0.15, 0.8, 0],
        (4, 1): [0, 0, 0, 0.05, 0.15, 0.8], (5, 1): [0, 0, 0, 0, 0, 1],
    }
    P = cleaning_robot(stochastic=True).dense_P()
    for (s, a), row in table.items():
        np.testing.assert_array_equal(P[LEFT if a == -1 else RIGHT, s], row)


def test_expected_reward_of_four_outcomes_is_5_2():
    # r(s, a) = 0.4 × 5 + 0.3 × 10 + 0.2 × 1 + 0.1 × 0 = 5.2.
    mdp = TabularMDP.from_transitions(
        5, 1, [0, 0, 0, 0, 1, 2, 3, 4], [0] * 8, [1, 2, 3, 4, 1, 2, 3, 4],
        [0.4, 0.3, 0.2, 0.1, 1, 1, 1, 1], [5, 10, 1, 0, 0, 0, 0, 0], gamma=0.9,
    )
    assert mdp.R[0, 0] == pytest.approx(5.2, abs=1e-12)


# The "cans" reward model: rewards depend on the state reached, ρ(r | s').
CANS = {3: {0: 1.0}, 4: {0: 1.0}, 5: {0: 0.4, 1: 0.2, 3: 0.3, 5: 0.1}}


def _expected(dist: dict) -> float:
    return sum(r * p for r, p in dist.items())


def test_expected_reward_at_state_5_is_1_6():
    # r(5) = 0·0.4 + 1·0.2 + 3·0.3 + 5·0.1 = 1.6.
    assert _expected(CANS[5]) == pytest.approx(1.6, abs=1e-12)


def test_expected_reward_r_4_plus1_with_cans_is_1_28():
    # r(4, +1) = Σ_r Σ_s' r f(4, +1, s') ρ(r | s') = 1·0.8·0.2 + 3·0.8·0.3 + 5·0.8·0.1 = 1.28,
    # with f from the stochastic robot: put E[ρ(·|s')] on each transition and let
    # TabularMDP derive R(s, a).
    robot = cleaning_robot(stochastic=True)
    P = robot.dense_P()
    r_of_next = np.array([_expected(CANS[s]) if s in CANS else 0.0 for s in range(6)])
    R3 = np.broadcast_to(r_of_next, P.shape) * (P > 0)
    cans = TabularMDP.from_dense(P, R3, gamma=0.5, terminal=[0, 5])
    assert cans.R[4, RIGHT] == pytest.approx(1.28, abs=1e-12)
    assert P[RIGHT, 4] @ r_of_next == pytest.approx(1.28, abs=1e-12)


# -- "Value Functions": returns and v_π ---------------------------------------------

PI = np.array([0, LEFT, RIGHT, RIGHT, RIGHT, 0])  # π(1) = -1, π(2..4) = +1; 0 and 5 terminal


def _rollout_return(mdp: TabularMDP, s: int, actions, gamma: float) -> float:
    """Return of a deterministic trajectory, R_{t+1} + γ R_{t+2} + ..."""
    G, discount = 0.0, 1.0
    for a in actions:
        nxt, p, r = mdp.successors(s, a)
        assert p.tolist() == [1.0]
        G += discount * float(r[0])
        discount *= gamma
        s = int(nxt[0])
    return G


def test_return_from_state_2_moving_right_is_1_25():
    # G_t = ρ̄(2,1,3) + 0.5 ρ̄(3,1,4) + 0.5² ρ̄(4,1,5) = 0 + 0 + 0.25·5 = 1.25.
    mdp = cleaning_robot()
    assert _rollout_return(mdp, 2, [RIGHT] * 3, 0.5) == pytest.approx(1.25, abs=1e-12)


def _solve_v(mdp: TabularMDP, policy) -> np.ndarray:
    """v_π from (I - γ P_π) v = r_π over the non-terminal states, NumPy only."""
    S = mdp.n_states
    P = mdp.dense_P()
    P_pi = P[policy, np.arange(S)]
    r_pi = mdp.R[np.arange(S), policy]
    live = ~mdp.terminal
    v = np.zeros(S)
    v[live] = np.linalg.solve(np.eye(live.sum()) - mdp.gamma * P_pi[np.ix_(live, live)], r_pi[live])
    return v


def test_v_pi_of_state_2_is_1_25_and_the_other_states():
    # Slide: v_π(2) = G_t = 1.25 (deterministic transitions and policy).  By hand,
    # v_π(1) = 1, v_π(3) = 0.5·5 = 2.5, v_π(4) = 5.
    mdp = cleaning_robot()
    v = _solve_v(mdp, PI)
    np.testing.assert_allclose(v, [0, 1, 1.25, 2.5, 5, 0], atol=1e-12)
    np.testing.assert_allclose(evaluate_exact(mdp, PI).V, v, atol=1e-12)


# -- "Bellman": the linear system for q_π ------------------------------------------


def _q_system(mdp: TabularMDP, policy):
    """Coefficients of q_π(s, π(s)) = c_s + Σ_s' M[s, s'] q_π(s', π(s')), live states only."""
    S = mdp.n_states
    P = mdp.dense_P()
    live = np.flatnonzero(~mdp.terminal)
    M = mdp.gamma * P[policy, np.arange(S)][np.ix_(live, live)]
    c = mdp.R[live, policy[live]]
    return live, M, c


def test_bellman_system_for_q_pi_has_the_slide_coefficients():
    # q_π(1,-1) = 0.8 + 0.075 q_π(1,-1) + 0.025 q_π(2,1)
    # q_π(2, 1) = 0.025 q_π(1,-1) + 0.075 q_π(2,1) + 0.4 q_π(3,1)
    # q_π(3, 1) = 0.025 q_π(2,1) + 0.075 q_π(3,1) + 0.4 q_π(4,1)
    # q_π(4, 1) = 0.025 q_π(3,1) + 0.075 q_π(4,1) + 4
    live, M, c = _q_system(cleaning_robot(stochastic=True), PI)
    assert live.tolist() == [1, 2, 3, 4]
    np.testing.assert_allclose(M, [[0.075, 0.025, 0, 0], [0.025, 0.075, 0.4, 0],
                                   [0, 0.025, 0.075, 0.4], [0, 0, 0.025, 0.075]], atol=1e-15)
    np.testing.assert_allclose(c, [0.8, 0, 0, 4], atol=1e-15)


def test_bellman_system_solution_numpy():
    # Slide: q_π(1,-1) = 0.89, q_π(2,1) = 0.85, q_π(3,1) = 1.92, q_π(4,1) = 4.38.
    live, M, c = _q_system(cleaning_robot(stochastic=True), PI)
    q = np.linalg.solve(np.eye(len(live)) - M, c)
    np.testing.assert_allclose(np.round(q, 2), [0.89, 0.85, 1.92, 4.38], atol=1e-12)
    # Exact rational solution (Gauss-Jordan in fractions): (202996, 194852, 437908, 1000484) / 228625.
    np.testing.assert_allclose(q, np.array([202996, 194852, 437908, 1000484]) / 228625, rtol=1e-13)


def test_bellman_system_solution_via_planning():
    mdp = cleaning_robot(stochastic=True)
    live, M, c = _q_system(mdp, PI)
    q = np.linalg.solve(np.eye(len(live)) - M, c)
    exact = evaluate_exact(mdp, PI)
    np.testing.assert_allclose(exact.Q[live, PI[live]], q, atol=1e-12)
    np.testing.assert_allclose(exact.V[live], q, atol=1e-12)  # v_π(s) = q_π(s, π(s))
    assert exact.V[0] == exact.V[5] == 0.0
    for sweep in ("sync", "in-place"):
        it = policy_evaluation(mdp, PI, theta=1e-13, sweep=sweep)
        np.testing.assert_allclose(it.V[live], q, atol=1e-11)


def test_q_pi_general_form_matches_the_bellman_equation_for_q():
    # q_π(s, a) = Σ p(s'|s,a) [r + γ Σ_a' π(a'|s') q_π(s', a')] for every pair, both actions.
    mdp = cleaning_robot(stochastic=True)
    Q = evaluate_exact(mdp, PI).Q
    P, Rt = mdp.dense_P(), mdp.dense_rewards()
    v_next = Q[np.arange(6), PI] * ~mdp.terminal
    for s in range(1, 5):
        for a in (LEFT, RIGHT):
            assert Q[s, a] == pytest.approx(P[a, s] @ (Rt[a, s] + 0.5 * v_next), abs=1e-12)


# -- "Optimality": the 4×3 grid world's action values ------------------------------

# The lecture's figure, q(s, a) for a1..a4 = up, right, down, left, cell numbers
# 1..12 from the bottom-left (6 = wall, 8 = -1, 12 = +1).  Printed to 2 decimals.
FIG_Q = {
    1: (0.49, 0.41, 0.44, 0.45), 2: (0.40, 0.42, 0.40, 0.43), 3: (0.48, 0.29, 0.41, 0.40),
    4: (-0.65, 0.13, 0.27, 0.28), 5: (0.57, 0.51, 0.46, 0.51), 7: (0.57, -0.60, 0.30, 0.53),
    9: (0.59, 0.64, 0.53, 0.57), 10: (0.67, 0.74, 0.67, 0.60), 11: (0.77, 0.85, 0.57, 0.66),
}


def test_grid_4x3_figure_is_q_star_with_gamma_0_9_noise_0_2():
    mdp = grid_world_4x3()
    res = q_value_iteration(mdp, theta=1e-12)
    for cell, q in FIG_Q.items():
        np.testing.assert_allclose(res.Q[mdp.state_index(cell)], q, atol=0.0051, err_msg=f"cell {cell}")
    # The figure writes 1.0 and -1.0 in the exit cells.
    assert res.V[mdp.state_index(12)] == pytest.approx(1.0)
    assert res.V[mdp.state_index(8)] == pytest.approx(-1.0)
    vi = value_iteration(mdp, theta=1e-12)
    np.testing.assert_allclose(vi.V, res.V, atol=1e-10)


def test_grid_4x3_named_action_values():
    # q_π(1,a1) = 0.49, q_π(2,a3) = 0.40, q_π(3,a2) = 0.29, q_π(4,a2) = 0.13,
    # q_π(5,a2) = 0.51, q_π(7,a3) = 0.30, q_π(9,a1) = 0.59, q_π(10,a4) = 0.60,
    # q_π(11,a1) = 0.77; and q_π1(11,a2) = 0.85 > q_π2(11,a3) = 0.57.
    mdp = grid_world_4x3()
    Q = q_value_iteration(mdp, theta=1e-12).Q
    a = {f"a{k + 1}": mdp.action_index(n) for k, n in enumerate(("up", "right", "down", "left"))}
    named = [(1, "a1", 0.49), (2, "a3", 0.40), (3, "a2", 0.29), (4, "a2", 0.13), (5, "a2", 0.51),
             (7, "a3", 0.30), (9, "a1", 0.59), (10, "a4", 0.60), (11, "a1", 0.77), (11, "a2", 0.85),
             (11, "a3", 0.57)]
    for cell, act, value in named:
        assert Q[mdp.state_index(cell), a[act]] == pytest.approx(value, abs=0.0051), (cell, act)


def test_grid_4x3_optimal_policy_of_the_figure():
    # Greedy in q*: up at 1, left at 2 (the long way round the -1), up at 3, left at 4,
    # up at 5 and 7, right along the top row.
    mdp = grid_world_4x3()
    res = q_value_iteration(mdp, theta=1e-12)
    want = {1: "up", 2: "left", 3: "up", 4: "left", 5: "up", 7: "up", 9: "right", 10: "right", 11: "right"}
    for cell, act in want.items():
        assert mdp.actions[res.policy[mdp.state_index(cell)]] == act, cell


def test_grid_4x3_russell_norvig_utilities():
    # Russell & Norvig (AIMA, Fig. 17.3): R = -0.04, γ = 1, noise 0.2.
    mdp = grid_world_4x3(step_reward=-0.04, gamma=1.0)
    V = value_iteration(mdp, theta=1e-12).V
    aima = {1: 0.705, 2: 0.655, 3: 0.611, 4: 0.388, 5: 0.762, 7: 0.660, 9: 0.812, 10: 0.868, 11: 0.918}
    for cell, u in aima.items():
        assert V[mdp.state_index(cell)] == pytest.approx(u, abs=5e-4), cell
