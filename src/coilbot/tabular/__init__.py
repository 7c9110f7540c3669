"""Model-free tabular learning: Monte Carlo, TD(0), SARSA, Q-learning, Expected SARSA, the paper's SARSA.

Every learner takes a :class:`~coilbot.mdp.model.TabularMDP` or a Gymnasium
id/env with discrete spaces and returns a frozen
:class:`~coilbot.tabular.common.LearnResult` (Q/V, greedy policy, per-episode
returns and lengths).  Compiled kernels and readable reference loops give
the same numbers bit for bit for the same seed.
"""

from coilbot.tabular.common import DEFAULT_MAX_STEPS, LearnResult, resolve
from coilbot.tabular.monte_carlo import (
    MCPrediction,
    episode_returns,
    mc_exploring_starts,
    mc_off_policy,
    mc_on_policy,
    mc_prediction,
    mc_prediction_from_episodes,
    visit_returns,
)
from coilbot.tabular.schedules import (
    Schedule,
    constant,
    epsilon_greedy,
    epsilon_greedy_probs,
    exponential,
    inverse_episode,
    inverse_step,
    inverse_visits,
    linear,
    paper_alpha,
    paper_epsilon,
)
from coilbot.tabular.td import (
    expected_sarsa,
    expected_sarsa_error,
    paper_sarsa,
    q_learning,
    q_learning_error,
    replay,
    sarsa,
    sarsa_error,
    td0_error,
    td0_prediction,
)

#: Control learners by CLI name.
CONTROL = {
    "sarsa": sarsa,
    "paper-sarsa": paper_sarsa,
    "q-learning": q_learning,
    "expected-sarsa": expected_sarsa,
    "mc-es": mc_exploring_starts,
    "mc-soft": mc_on_policy,
    "mc-off-policy": mc_off_policy,
}

__all__ = [
    "CONTROL", "DEFAULT_MAX_STEPS", "LearnResult", "MCPrediction", "Schedule", "constant", "episode_returns",
    "epsilon_greedy", "epsilon_greedy_probs", "expected_sarsa", "expected_sarsa_error", "exponential",
    "inverse_episode", "inverse_step", "inverse_visits", "linear", "mc_exploring_starts",
    "mc_off_policy", "mc_on_policy", "mc_prediction", "mc_prediction_from_episodes", "paper_alpha",
    "paper_epsilon", "paper_sarsa", "q_learning", "q_learning_error", "replay", "resolve", "sarsa", "sarsa_error",
    "td0_error", "td0_prediction", "visit_returns",
]
