"""A named benchmark suite for several robots: every controller on the same tasks, one metrics record each.

:data:`~coilbot.bench.tasks.TASKS` names the tasks (swap-2, cross-4,
gather-8, random-N on 4×4, 11×11 and 16×16, with and without obstacles);
random instances come from fixed seeds.  :func:`run_suite` runs every
applicable controller of :data:`CONTROLLERS` on every instance:

* the joint planners: ``exact`` (joint-state search; 2 robots, at most
  :data:`EXACT_STATES` joint states), ``cbs`` (up to 8 robots) and
  ``prioritized``, all for the sum of costs;
* the learned policies: ``iql`` (independent Q-learning per robot,
  :func:`coilbot.tabular.multi.independent_learning`, trained on the
  instance), ``jal`` (the two-robot joint-action learner) and ``dqn`` (a
  parameter-shared DQN checkpoint on the pixel env, read from
  ``data/checkpoints/multi_pixels11``, on the task it was trained for,
  pixels-2).  No such checkpoint is shipped yet (training one to 90 %
  needs more compute than the runs so far had); until one is, every
  ``dqn`` record says so in its ``note``.

Each result is measured on two models:

``"waypoint"``
    The plan or the greedy roll-out on the waypoint graph under the move
    rule (:mod:`coilbot.envs.multi_core`).
``"sim"``
    The same moves executed phase by phase on the multi-magnet simulator
    (:class:`coilbot.envs.multi_physics.MultiPhysicsEnv`, nominal noise,
    pair forces): a plan open loop (each phase the plan's move from the
    waypoint nearest the robot), a learned policy closed loop on the
    nearest waypoints.  This is the virtual rig's plant without its camera
    and re-planning loop (the N-robot closed loop of ``coilbot run`` is
    not part of this suite yet).

**The record** (one per task, instance, controller and model), the JSON
schema ``docs/bench_schema.json``:

``success`` : bool
    Every robot ends on its goal (waypoint) / within 0.5 mm of it (sim).
``makespan`` : int or null
    Phases until every robot is on its goal (null without success).
``sum_of_moves`` : int
    Waypoint moves made (holds not counted).
``contacts`` : int
    Waypoint model: phases in which two robots come closer than the magnet
    diameter (3.125 mm) while moving linearly; sim: contacts begun.
``separation_violations`` : int
    Pairs of moves in one phase that the rule refuses (plans, penalised
    moves) plus refused moves (learned policies under ``"hold"``).
``energy_A2s`` : float or null
    ``Σ_coils Σ I² t`` of the coil patterns of every phase (holds included),
    A²·s; null when two robots' patterns drive one coil with different
    currents in some phase (no board frame exists: the separation rule on
    small boards allows that, a coil-sharing rule would not).
``final_error_mm`` : float
    Mean distance of the robots' final positions from their goals, mm.
``time_s`` : float
    Planning time (planners), training plus roll-out time (learned), or
    the simulation's wall time (sim).
``note`` : str
    Why a controller failed or was skipped ("" otherwise).
"""

from coilbot.bench.suite import CONTROLLERS, MODELS, SCHEMA, run_suite, summarise
from coilbot.bench.tasks import TASKS, BenchTask, get_tasks

__all__ = ["CONTROLLERS", "MODELS", "SCHEMA", "TASKS", "BenchTask", "get_tasks", "run_suite", "summarise"]
