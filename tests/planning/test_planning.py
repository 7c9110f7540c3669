"""Planning algorithms against hand-computed values and against each other."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP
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


def chain(gamma=1.0):
    """0 -> 1 -> 2 (terminal), reward -1 per move; action 1 stays put with reward -3."""
    s = [0, 0, 1, 1]
    a = [0, 1, 0, 1]
    s2 = [1, 0, 2, 1]
    return TabularMDP.from_transitions(3, 2, s, a, s2, [1, 1, 1, 1], [-1, -3, -1, -3], gamma=gamma, terminal=[2])


def random_mdp(seed, S=12, A=3, k=3, gamma=0.9):
    rng = np.random.default_rng(seed)
    s = np.repeat(np.arange(S), A * k)
    a = np.tile(np.repeat(np.arange(A), k), S)
    s2 = np.concatenate([rng.choice(S, k, replace=False) for _ in range(S * A)])
    p = rng.random(S * A * k) + 0.05
    p /= np.repeat(np.add.reduceat(p, np.arange(0, S * A * k, k)), k)
    r = rng.normal(size=S * A * k)
    return TabularMDP.from_transitions(S, A, s, a, s2, p, r, gamma=gamma)


def test_chain_by_hand():
    m = chain()
    res = value_iteration(m)
    np.testing.assert_allclose(res.V, [-2.0, -1.0, 0.0])
    assert res.policy.tolist() == [0, 0, 0]
    # Q(0, stay) = -3 + V(0) = -5;  Q(1, stay) = -3 + V(1) = -4.
    np.testing.assert_allclose(res.Q, [[-2, -5], [-1, -4], [0, 0]])
    assert res.converged and res.deltas[-1] < 1e-10


def test_sync_sweeps_by_hand():
    # Synchronous VI from 0 on the chain: sweep 1 gives [-1, -1]; sweep 2 [-2, -1]; sweep 3 no change.
    res = value_iteration(chain(), trace=True)
    np.testing.assert_allclose(res.trace[:, :2], [[0, 0], [-1, -1], [-2, -1], [-2, -1]])
    np.testing.assert_allclose(res.deltas, [1, 1, 0])
    # In place, state 0 is updated before state 1: [-1, -1] then [-2, -1] then no change.
    res_ip = value_iteration(chain(), sweep="in-place", trace=True)
    np.testing.assert_allclose(res_ip.trace[1:, :2], [[-1, -1], [-2, -1], [-2, -1]])


def test_inplace_uses_new_values_at_once():
    # Reversed chain 1 -> 0 -> terminal: in place, state 0's new value is seen by state 1 in the same sweep.
    m = TabularMDP.from_transitions(3, 1, [0, 1], [0, 0], [2, 0], [1, 1], [-1, -1], gamma=1.0, terminal=[2])
    ip = value_iteration(m, sweep="in-place", max_iter=1)
    sync = value_iteration(m, sweep="sync", max_iter=1)
    np.testing.assert_allclose(ip.V, [-1, -2, 0])
    np.testing.assert_allclose(sync.V, [-1, -1, 0])
    assert not sync.converged and sync.iterations == 1


def test_discounted_self_loop_geometric_series():
    m = TabularMDP.from_transitions(1, 1, [0], [0], [0], [1.0], [1.0], gamma=0.9)
    for res in (value_iteration(m, theta=1e-12), evaluate_exact(m, [0]), q_value_iteration(m, theta=1e-12)):
        assert res.V[0] == pytest.approx(10.0, abs=1e-9)


def test_evaluation_exact_equals_iterative_and_linear_system():
    m = random_mdp(1)
    pi = np.full((m.n_states, m.n_actions), 1 / m.n_actions)
    exact = evaluate_exact(m, pi)
    # Reference: dense (I - γ P_π) V = R_π.
    P_pi = np.einsum("sa,ast->st", pi, m.dense_P())
    R_pi = (pi * m.R).sum(axis=1)
    V_ref = np.linalg.solve(np.eye(m.n_states) - m.gamma * P_pi, R_pi)
    np.testing.assert_allclose(exact.V, V_ref, atol=1e-10)
    for sweep in ("sync", "in-place"):
        it = policy_evaluation(m, pi, sweep=sweep, theta=1e-12)
        np.testing.assert_allclose(it.V, V_ref, atol=1e-9)
    # In-place converges in fewer sweeps than synchronous here.
    assert policy_evaluation(m, pi, sweep="in-place").iterations < policy_evaluation(m, pi).iterations


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.5, 0.95))
def test_all_solvers_agree(seed, gamma):
    m = random_mdp(seed, gamma=gamma)
    ref = value_iteration(m, theta=1e-12)
    for res in (
        value_iteration(m, theta=1e-12, sweep="in-place"),
        q_value_iteration(m, theta=1e-12),
        q_value_iteration(m, theta=1e-12, sweep="in-place"),
        policy_iteration(m),
        policy_iteration(m, evaluation="iterative", theta=1e-12),
        modified_policy_iteration(m, m=3, theta=1e-12),
    ):
        np.testing.assert_allclose(res.V, ref.V, atol=1e-8)
        assert np.all(res.ties[np.arange(m.n_states), res.policy])
    # Bellman optimality holds at the fixed point: V = max_a Q.
    np.testing.assert_allclose(ref.V, ref.Q.max(axis=1), atol=1e-10)


def test_ties_first_action_and_full_set():
    # Two identical actions into the terminal state: a tie.
    m = TabularMDP.from_transitions(2, 3, [0, 0, 0], [0, 1, 2], [1, 1, 1], [1, 1, 1], [-2, -1, -1],
                                    gamma=0.9, terminal=[1], actions=["a", "b", "c"])
    res = value_iteration(m)
    assert res.policy[0] == 1 and res.tied_actions(0) == (1, 2)
    assert res.tied_actions(1) == ()


def test_greedy_improvement_from_given_values():
    m = chain()
    g = greedy_policy(m, [-10.0, -1.0, 0.0])
    # Q(0, go) = -1 + V(1) = -2 beats Q(0, stay) = -3 - 10.
    np.testing.assert_allclose(g.Q[0], [-2.0, -13.0])
    assert g.policy.tolist() == [0, 0, 0]


def test_policy_iteration_counts_rounds():
    m = chain()
    res = policy_iteration(m, policy0=[0, 0, 0])
    assert res.iterations == 1 and res.converged
    # Starting from "stay" is improper under gamma = 1: refused with a reason.
    with pytest.raises(BadInput, match="never reaches a terminal state"):
        policy_iteration(m, policy0=[1, 1, 0])


def test_undiscounted_guard_and_bounded_sweeps():
    m = chain()
    with pytest.raises(BadInput, match="never reaches a terminal state from state 0"):
        policy_evaluation(m, [1, 1, 0])
    res = policy_evaluation(m, [1, 1, 0], max_iter=4)
    assert res.iterations == 4 and not res.converged
    np.testing.assert_allclose(res.V[:2], [-12, -12])
    loop = TabularMDP.from_transitions(1, 1, [0], [0], [0], [1.0], [1.0], gamma=1.0)
    with pytest.raises(BadInput, match="gamma = 1"):
        value_iteration(loop)


def test_epsilon_rule_stops_on_span():
    m = random_mdp(3)
    res = value_iteration(m, epsilon=0.01)
    thresh = 0.01 * (1 - m.gamma) / m.gamma
    assert res.converged
    # The rule is on the span of the last change, and the policy is 0.01-optimal.
    opt = value_iteration(m, theta=1e-12)
    assert np.all(opt.V - evaluate_exact(m, res.policy).V <= 0.01 + 1e-12)
    assert res.iterations < opt.iterations and thresh > 0


def test_backward_induction_by_hand():
    m = chain(gamma=1.0)
    # With one decision left and terminal cost 100 everywhere (value -100):
    # state 1 should move into the terminal state (-1) rather than end outside it.
    fh = backward_induction(m, 2, terminal_values=[-100.0, -100.0, -100.0])
    np.testing.assert_allclose(fh.V[2], [-100, -100, 0])
    np.testing.assert_allclose(fh.V[1], [-101, -1, 0])
    np.testing.assert_allclose(fh.V[0], [-2, -1, 0])
    assert fh.policy[0].tolist() == [0, 0, 0] and fh.horizon == 2
    # Forbidding ending outside the terminal state with -inf still works.
    fh_inf = backward_induction(m, 1, terminal_values=[-np.inf, -np.inf, 0])
    assert fh_inf.V[0, 0] == -np.inf and fh_inf.V[0, 1] == -1


@pytest.mark.parametrize("bad", [dict(theta=0), dict(sweep="jacobi"), dict(max_iter=-1)])
def test_bad_arguments(bad):
    with pytest.raises(BadInput):
        value_iteration(random_mdp(0), **bad)


def test_undiscounted_policy_iteration_starts_from_a_proper_policy():
    # Greedy on immediate reward would pick "stay" nowhere here, so build a case where it would:
    # staying costs 0 (improper, infinite loop), moving costs -1.
    m = TabularMDP.from_transitions(3, 2, [0, 0, 1, 1], [0, 1, 0, 1], [0, 1, 1, 2], [1, 1, 1, 1],
                                    [0, -1, 0, -1], gamma=1.0, terminal=[2], actions=["stay", "go"])
    from coilbot.planning.result import proper_policy

    assert proper_policy(m).tolist() == [1, 1, 0]
    with pytest.raises(BadInput, match="never reaches"):
        evaluate_exact(m, [0, 0, 0])
    res = policy_iteration(m)
    # The proper start is evaluated (-2, -1); improvement keeps it: staying forever is worth 0,
    # but from the evaluated values Q(0, stay) = 0 + V(0) = -2 ties Q(0, go) = -1 + V(1) = -2.
    np.testing.assert_allclose(res.V, [-2, -1, 0])
    assert res.policy.tolist() == [1, 1, 0]


def test_policy_iteration_from_a_stochastic_policy():
    # Sutton & Barto's 4x4 grid from the equiprobable policy: its first evaluation is Figure 4.1's
    # k = inf values, and one improvement already gives an optimal policy.
    from coilbot.mdp.examples import grid_world_4x4

    m = grid_world_4x4()
    uniform = np.full((16, 4), 0.25)
    first = policy_iteration(m, policy0=uniform, max_iter=1)
    assert first.deltas[0] == pytest.approx(22.0)  # |V_uniform(3)| = 22 from V = 0
    res = policy_iteration(m, policy0=uniform)
    expected = [-min(r + c, 6 - r - c) for r in range(4) for c in range(4)]
    np.testing.assert_allclose(res.V, expected, atol=1e-9)
    assert res.converged and res.iterations == 2


def positive_cycle():
    """States 0 <-> 1 pay +1 per move ("loop"); "exit" ends in terminal 2 with reward 0.

    γ = 1: a terminal is reachable from everywhere, but looping forever is worth +inf.
    """
    s, a, s2 = [0, 0, 1, 1], [0, 1, 0, 1], [1, 2, 0, 2]
    return TabularMDP.from_transitions(3, 2, s, a, s2, [1] * 4, [1, 0, 1, 0], gamma=1.0, terminal=[2],
                                       actions=["loop", "exit"])


@pytest.mark.parametrize("solve", [
    lambda m, **kw: value_iteration(m, **kw),
    lambda m, **kw: value_iteration(m, sweep="in-place", **kw),
    lambda m, **kw: q_value_iteration(m, **kw),
    lambda m, **kw: q_value_iteration(m, sweep="in-place", **kw),
    lambda m, **kw: modified_policy_iteration(m, **kw),
])
def test_unbounded_values_stop_with_bad_input(solve):
    # V_k(0) = k: each sweep adds exactly 1, forever; the guard stops after S + 1 = 3 (at least 100) sweeps.
    with pytest.raises(BadInput, match="values still grow by [12] per sweep after 101 sweeps"):
        solve(positive_cycle())
    res = solve(positive_cycle(), max_iter=50)  # an explicit bound is the caller's choice: no error
    assert res.iterations == 50 and not res.converged


def test_values_that_overflow_stop_with_bad_input():
    # V_1 = 1e308 + 0.9 * 0 at state 0; sweep 2 gives 1e308 + 0.9e308 = inf, and inf - inf = NaN after.
    big = TabularMDP.from_transitions(2, 2, [0, 0], [0, 1], [0, 1], [1, 1], [1e308, -1e308], gamma=0.9, terminal=[1])
    for solve in (value_iteration, q_value_iteration):
        with pytest.raises(BadInput, match="NaN or infinite at sweep 2"):
            solve(big)
    with pytest.raises(BadInput, match="NaN or infinite"):  # in its first evaluation round
        modified_policy_iteration(big)
    with pytest.raises(BadInput, match="NaN or infinite"):
        policy_evaluation(big, [0, 0])
    with pytest.raises(BadInput, match="NaN or infinite"):
        policy_iteration(big)


def test_long_undiscounted_chain_is_not_mistaken_for_divergence():
    # A chain of 300 states, +1 per move to the terminal: V(s) = 300 - s.  For 300 sweeps the
    # largest change is exactly +1 (the far end still learns its distance): a plateau as long
    # as the longest path, which the guard's window (S + 1) must outlast.
    S = 301
    s = np.arange(S - 1)
    m = TabularMDP.from_transitions(S, 1, s, np.zeros(S - 1), s + 1, np.ones(S - 1), np.ones(S - 1), gamma=1.0,
                                    terminal=[S - 1])
    res = value_iteration(m)
    assert res.converged and res.iterations == 301
    np.testing.assert_array_equal(res.V, np.arange(S)[::-1])


def test_default_sweep_limit_is_bad_input(monkeypatch):
    monkeypatch.setenv("COILBOT_MAX_SWEEPS", "5")
    m = random_mdp(0, gamma=0.99)  # needs ~2000 sweeps to reach θ = 1e-10
    with pytest.raises(BadInput, match="did not converge within 5 sweeps .*; pass max_iter"):
        value_iteration(m)
    with pytest.raises(BadInput, match="within 5 sweeps"):
        policy_evaluation(m, np.zeros(m.n_states, dtype=int))
    assert value_iteration(m, max_iter=5).iterations == 5
