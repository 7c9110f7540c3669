"""Exact planning on a TabularMDP: evaluation, improvement, iteration, backward induction.

Every solver returns a frozen :class:`PlanningResult` (or, for finite
horizons, :class:`FiniteHorizonResult`) holding ``V``, ``Q``, the greedy
policy (first action in label order on ties), the full tie mask, the sweep
count and the per-sweep max change.  Stopping rules are described in
:mod:`coilbot.planning.iteration`.
"""

from coilbot.planning.backward import FiniteHorizonResult, backward_induction
from coilbot.planning.evaluation import evaluate_exact, greedy_policy, policy_evaluation
from coilbot.planning.iteration import (
    modified_policy_iteration,
    policy_iteration,
    q_value_iteration,
    value_iteration,
)
from coilbot.planning.result import PlanningResult, q_from_v

__all__ = [
    "FiniteHorizonResult",
    "PlanningResult",
    "backward_induction",
    "evaluate_exact",
    "greedy_policy",
    "modified_policy_iteration",
    "policy_evaluation",
    "policy_iteration",
    "q_from_v",
    "q_value_iteration",
    "value_iteration",
]
