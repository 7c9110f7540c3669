"""Coil patterns for waypoint moves, found with the simulator and verified under noise.

* :mod:`coilbot.actuation.patterns` — the currents: :class:`PatternParams`,
  :class:`ActuationPattern` (every coil slot with a ``present`` mask), one
  function per kind of move, :func:`pattern_for_move`, :func:`batch_patterns`,
  :func:`neighbourhood_pattern` (centre → corner with four or nine coils).
* :mod:`coilbot.actuation.paths` — moves in the simulator: one pattern, a
  planned waypoint path, the rest position of each waypoint's hold.
* :mod:`coilbot.actuation.verify` — Monte Carlo verification: :class:`MoveReport`,
  :func:`verify_move`, :func:`verify_pattern`, :func:`representative_moves`.
* :mod:`coilbot.actuation.estimate` — outcome statistics of every move from
  rollouts (counts, probabilities, Wilson intervals); the MDP built from them
  is :func:`coilbot.mdp.physics.physics_mdp`.
* :mod:`coilbot.actuation.separation` — which moves of two robots may share
  a phase, derived from two-robot rollouts (coil sharing and disturbance per
  move type and offset), shipped as a table; the planners' rule on top of it
  is :class:`coilbot.planning.mapf.physics.PhysicsRule`.

The layer sits above :mod:`coilbot.physics` and below :mod:`coilbot.mdp`.
"""

from coilbot.actuation.estimate import MoveOutcomes, estimate_outcomes, move_outcome_counts, wilson_interval
from coilbot.actuation.paths import (
    REST_TIME,
    PathRun,
    path_actions,
    path_duration,
    rest_positions,
    simulate_path,
    simulate_pattern,
)
from coilbot.actuation.patterns import (
    DEFAULT_PARAMS,
    GRAVITY_SAFE_PARAMS,
    SUCCESS_RADIUS,
    ActuationPattern,
    PatternParams,
    batch_patterns,
    check_board,
    coil_array,
    neighbourhood_pattern,
    params_for,
    pattern_for_move,
)
from coilbot.actuation.verify import MoveReport, report_from_rollout, representative_moves, verify_move, verify_pattern

__all__ = [
    "DEFAULT_PARAMS",
    "GRAVITY_SAFE_PARAMS",
    "REST_TIME",
    "SUCCESS_RADIUS",
    "ActuationPattern",
    "MoveOutcomes",
    "MoveReport",
    "PathRun",
    "PatternParams",
    "batch_patterns",
    "check_board",
    "coil_array",
    "estimate_outcomes",
    "move_outcome_counts",
    "neighbourhood_pattern",
    "params_for",
    "path_actions",
    "path_duration",
    "pattern_for_move",
    "report_from_rollout",
    "representative_moves",
    "rest_positions",
    "simulate_path",
    "simulate_pattern",
    "verify_move",
    "verify_pattern",
    "wilson_interval",
]
