"""Cross-checks against pymdptoolbox (the Python port of MATLAB's MDPtoolbox)."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("mdptoolbox", reason="pymdptoolbox is a test-only peer (extra 'peers')")
import mdptoolbox.example  # noqa: E402
import mdptoolbox.mdp  # noqa: E402

from coilbot.mdp.model import TabularMDP  # noqa: E402
from coilbot.planning import backward_induction, policy_iteration, value_iteration  # noqa: E402


def _toolbox_run(cls, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        solver = cls(*args, **kwargs)
        solver.run()
    return solver


def test_small_example_from_its_docstring():
    P, R = mdptoolbox.example.small()
    m = TabularMDP.from_dense(P, R, gamma=0.9)
    tb = _toolbox_run(mdptoolbox.mdp.ValueIteration, P, R, 0.9)
    # Same stopping rule, same sweeps, same values: MDPtoolbox documents V = (40.0486..., 33.6537...).
    ours = value_iteration(m, epsilon=0.01, max_iter=tb.iter)
    np.testing.assert_allclose(ours.V, tb.V, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.V, [40.048625392716815, 33.65371175967546], atol=1e-12)
    assert tuple(ours.policy) == tb.policy == (1, 0)


@pytest.mark.parametrize("S", [3, 10])
def test_forest_value_and_policy_iteration(S):
    P, R = mdptoolbox.example.forest(S=S)
    m = TabularMDP.from_dense(P, R, gamma=0.96)
    pi_tb = _toolbox_run(mdptoolbox.mdp.PolicyIteration, P, R, 0.96)
    ours = policy_iteration(m)
    np.testing.assert_allclose(ours.V, pi_tb.V, atol=1e-9)
    assert tuple(ours.policy) == pi_tb.policy
    vi_tb = _toolbox_run(mdptoolbox.mdp.ValueIteration, P, R, 0.96, epsilon=1e-6, max_iter=100_000)
    assert tuple(value_iteration(m, theta=1e-12).policy) == vi_tb.policy


def test_forest_finite_horizon():
    P, R = mdptoolbox.example.forest()
    m = TabularMDP.from_dense(P, R, gamma=0.9)
    h = np.array([0.0, 1.0, 2.0])
    tb = _toolbox_run(mdptoolbox.mdp.FiniteHorizon, P, R, 0.9, 4, h=h)
    ours = backward_induction(m, 4, terminal_values=h)
    # MDPtoolbox stores V as (S, N+1) and policy as (S, N), stage 0 first.
    np.testing.assert_allclose(ours.V.T, tb.V, atol=1e-12)
    np.testing.assert_array_equal(ours.policy.T, tb.policy)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    S=st.integers(2, 15),
    A=st.integers(1, 4),
    gamma=st.floats(0.3, 0.95),
)
def test_random_mdps_match(seed, S, A, gamma):
    P, R = _rand(seed, S, A)
    m = TabularMDP.from_dense(P, R, gamma=gamma)
    tb = _toolbox_run(mdptoolbox.mdp.PolicyIteration, P, R, gamma)
    ours = policy_iteration(m)
    np.testing.assert_allclose(ours.V, tb.V, atol=1e-8)
    # Policies agree wherever the optimum is unique.
    unique = ours.ties.sum(axis=1) == 1
    np.testing.assert_array_equal(np.asarray(tb.policy)[unique], ours.policy[unique])
    vi = value_iteration(m, theta=1e-12)
    np.testing.assert_allclose(vi.V, tb.V, atol=1e-7)


def _rand(seed, S, A):
    # Our own seeded generator: mdptoolbox.example.rand uses NumPy's global RNG.
    rng = np.random.default_rng(seed)
    P = rng.random((A, S, S)) * (rng.random((A, S, S)) < 0.6)
    P[:, :, 0] += 1e-3
    P /= P.sum(axis=2, keepdims=True)
    R = rng.normal(size=(S, A))
    return P, R
