"""The compiled kernels equal the readable reference loops bit for bit, on any thread count."""

import numba
import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.mdp.builders import waypoint_mdp
from coilbot.mdp.examples import grid_world_4x3
from coilbot.tabular import (
    CONTROL,
    Schedule,
    _kernels,
    inverse_step,
    inverse_visits,
    linear,
    mc_prediction,
    paper_sarsa,
    q_learning,
    sarsa,
    td0_prediction,
)
from coilbot.tabular.rng import CounterStream, stream_key, uniform_at


def test_stream_matches_its_compiled_twin():
    key = stream_key(12345)
    for k in (0, 1, 2, 1000, 2**40):
        assert _kernels._u(np.uint64(key), np.uint64(k)) == uniform_at(key, k)
    rng = CounterStream(key)
    draws = [rng.uniform() for _ in range(20_000)]
    assert 0.0 <= min(draws) and max(draws) < 1.0
    assert abs(np.mean(draws) - 0.5) < 0.01 and abs(np.var(draws) - 1 / 12) < 0.005
    # splitmix64's published first output for state 0 (x = 0 + GOLDEN): 0xE220A8397B1DCDAF.
    assert uniform_at(0, 0) == (0xE220A8397B1DCDAF >> 11) * 2.0**-53


def test_bad_seed():
    with pytest.raises(BadInput, match="seed"):
        stream_key(-1)


# A stochastic MDP with slips (several successors per row) and one with rewards everywhere.
MDPS = {
    "board-2x2-stochastic": waypoint_mdp(2, "stochastic"),
    "grid-4x3": grid_world_4x3(exit_action=False, step_reward=-0.04),
}
ALPHAS = {"linear": linear(0.5, 0.05), "1/k": inverse_step(), "1/N": inverse_visits()}


@pytest.mark.parametrize("mdp_name", MDPS)
@pytest.mark.parametrize("algo", ["sarsa", "q-learning", "expected-sarsa", "paper-sarsa", "paper-sarsa/steps",
                                  "paper-sarsa/1 step"])
@pytest.mark.parametrize("alpha_name", ALPHAS)
def test_td_control_compiled_equals_reference(mdp_name, algo, alpha_name):
    mdp = MDPS[mdp_name]
    kw = dict(episodes=60, alpha=ALPHAS[alpha_name], epsilon=linear(0.6, 0.05), seeds=[3, 11], snapshots=[30])
    if algo.startswith("paper-sarsa"):
        # The policy-update window in episodes, in steps, and refreshed before every choice.
        kw["window"] = 1 if algo.endswith("1 step") else 4
        if "/" in algo:
            kw["window_unit"] = "steps"
        algo = "paper-sarsa"
    fast = CONTROL[algo](mdp, **kw)
    ref = CONTROL[algo](mdp, engine="reference", **kw)
    for f, r in zip(fast, ref):
        np.testing.assert_array_equal(f.Q, r.Q)
        np.testing.assert_array_equal(f.lengths, r.lengths)
        np.testing.assert_array_equal(f.returns, r.returns)
        np.testing.assert_array_equal(f.snapshots[30], r.snapshots[30])
    assert not np.array_equal(fast[0].Q, fast[1].Q)  # two seeds, two streams


@pytest.mark.parametrize("mdp_name", MDPS)
@pytest.mark.parametrize("algo", ["mc-es", "mc-soft", "mc-off-policy"])
def test_mc_control_compiled_equals_reference(mdp_name, algo):
    mdp = MDPS[mdp_name]
    kw = dict(episodes=80, seeds=[5, 6])
    fast = CONTROL[algo](mdp, **kw)
    ref = CONTROL[algo](mdp, engine="reference", **kw)
    for f, r in zip(fast, ref):
        np.testing.assert_array_equal(f.Q, r.Q)
        np.testing.assert_array_equal(f.lengths, r.lengths)


@pytest.mark.parametrize("first_visit", [True, False])
def test_prediction_compiled_equals_reference(first_visit):
    mdp = MDPS["grid-4x3"]
    pi = np.full((mdp.n_states, mdp.n_actions), 0.25)
    for fn, kw in ((mc_prediction, dict(first_visit=first_visit)), (td0_prediction, dict(alpha=inverse_visits()))):
        f = fn(mdp, pi, episodes=100, seed=9, **kw)
        r = fn(mdp, pi, episodes=100, seed=9, engine="reference", **kw)
        np.testing.assert_array_equal(f.V, r.V)
        np.testing.assert_array_equal(f.lengths, r.lengths)


def test_seeds_side_by_side_equal_seeds_alone_on_any_thread_count():
    mdp = waypoint_mdp(4, "stochastic")
    batch = paper_sarsa(mdp, episodes=100, seeds=range(6), start=waypoint_mdp(4).states[-2])
    alone = paper_sarsa(mdp, episodes=100, seed=4, start=waypoint_mdp(4).states[-2])
    np.testing.assert_array_equal(batch[4].Q, alone.Q)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        single = paper_sarsa(mdp, episodes=100, seeds=range(6), start=waypoint_mdp(4).states[-2])
    finally:
        numba.set_num_threads(before)
    for a, b in zip(batch, single):
        np.testing.assert_array_equal(a.Q, b.Q)
        np.testing.assert_array_equal(a.lengths, b.lengths)


def test_generator_seed_is_reproducible():
    mdp = MDPS["grid-4x3"]
    a = sarsa(mdp, episodes=20, seed=np.random.default_rng(1))
    b = sarsa(mdp, episodes=20, seed=np.random.default_rng(1))
    np.testing.assert_array_equal(a.Q, b.Q)


def test_bad_arguments():
    mdp = MDPS["grid-4x3"]
    with pytest.raises(BadInput, match="episodes"):
        q_learning(mdp, episodes=0)
    with pytest.raises(BadInput, match=r"\[0, 1\]"):
        q_learning(mdp, episodes=5, epsilon=1.5)
    with pytest.raises(BadInput, match="step-dependent"):
        q_learning(mdp, episodes=5, epsilon=inverse_step())
    with pytest.raises(BadInput, match="engine"):
        q_learning(mdp, episodes=5, engine="fast")
    with pytest.raises(BadInput, match="kind"):
        Schedule("cosine")
    with pytest.raises(BadInput, match="unknown state"):
        q_learning(mdp, episodes=5, start="nowhere")
