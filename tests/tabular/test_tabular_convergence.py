"""Every control method reaches the value-iteration policy on small MDPs."""

import numpy as np
import pytest

from coilbot.mdp.builders import waypoint_mdp
from coilbot.mdp.examples import grid_world_4x3, q_learning_grid_3x3
from coilbot.planning import evaluate_exact, value_iteration
from coilbot.tabular import CONTROL, inverse_visits, linear

DETERMINISTIC = {"grid-3x3": q_learning_grid_3x3, "board-2x2": lambda: waypoint_mdp(2)}


def _kwargs(algo, episodes):
    kw = dict(episodes=episodes, seeds=range(5))
    if algo in ("sarsa", "q-learning", "expected-sarsa"):
        kw.update(alpha=linear(0.5, 0.01), epsilon=linear(0.5, 0.01))
    return kw


def _wrong_states(res, mdp, vi):
    return [mdp.states[s] for s in np.flatnonzero(~mdp.terminal) if not vi.ties[s, res.policy[s]]]


@pytest.mark.parametrize("name", DETERMINISTIC)
@pytest.mark.parametrize("algo", sorted(CONTROL))
def test_optimal_policy_in_every_state(name, algo):
    mdp = DETERMINISTIC[name]()
    vi = value_iteration(mdp)
    for res in CONTROL[algo](mdp, **_kwargs(algo, 3000)):
        assert _wrong_states(res, mdp, vi) == [], (algo, res.seed)


@pytest.mark.parametrize("algo", ["q-learning", "expected-sarsa", "mc-es"])
def test_stochastic_4x3_grid(algo):
    # 20 % slips, -0.04 a step, gamma 0.9; q*'s closest call is a gap of 0.037 in state 2.
    mdp = grid_world_4x3(exit_action=False, step_reward=-0.04)
    vi = value_iteration(mdp)
    kw = dict(episodes=20_000, seeds=range(5))
    if algo != "mc-es":
        kw.update(alpha=inverse_visits(), epsilon=linear(0.5, 0.0))
    for res in CONTROL[algo](mdp, **kw):
        assert _wrong_states(res, mdp, vi) == [], res.seed
        np.testing.assert_allclose(evaluate_exact(mdp, res.policy).V, vi.V, atol=1e-9)
